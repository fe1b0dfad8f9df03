// SPDX-License-Identifier: BSD-3-Clause
// libFuzzer entry point: model library bytes (.pkdb) through the loader's validation. A library
// that loads must be consistent: every view's arrays are readable, every global set's rows, and
// its bytes are the input's.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>

#include "pointkit/core/error.hpp"
#include "pointkit/recognition/model_library.hpp"

namespace {

float touch(std::span<const float> values) {
    float sum = 0.0f;
    for (const float v : values) sum += v;
    return sum;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
    try {
        const pointkit::ModelLibrary lib = pointkit::load_model_library_from_memory(
            {reinterpret_cast<const std::byte*>(data), size}, "fuzz.pkdb");
        volatile float sink = 0.0f;
        for (std::size_t i = 0; i < lib.view_count(); ++i) {
            const pointkit::LibraryView v = lib.view(i);
            if (v.model < 0 || static_cast<std::size_t>(v.model) >= lib.models().size())
                __builtin_trap();
            if (v.normals.size() != v.positions.size() ||
                v.curvatures.size() != v.positions.size() ||
                v.keypoint_positions.size() != v.keypoints.size() ||
                v.frames.size() != v.keypoints.size() ||
                v.descriptors.size() !=
                    v.keypoints.size() * static_cast<std::size_t>(lib.descriptor_dim()))
                __builtin_trap();
            for (const int32_t k : v.keypoints) {
                if (k < 0 || static_cast<std::size_t>(k) >= v.positions.size()) __builtin_trap();
                sink = sink + v.positions[static_cast<std::size_t>(k)].x();
            }
            sink = sink + touch(v.descriptors) + touch(v.curvatures);
            if (!v.frames.empty()) sink = sink + v.frames.back()(2, 2);
            if (!v.normals.empty()) sink = sink + v.normals.back().z();
        }
        for (const auto& g : lib.global_descriptors()) {
            if (g.view_offsets.size() != lib.view_count() + 1 ||
                g.view_offsets.back() != g.rows() || g.crh.size() != g.rows() * pointkit::kCrhBins)
                __builtin_trap();
            sink = sink + touch(g.data) + touch(g.crh);
        }
        // The global pipeline's fused model clouds (optional): one normal per point.
        for (std::size_t m = 0; m < lib.models().size(); ++m) {
            const pointkit::PointCloud c = lib.global_model_cloud(m);
            if (c.normals.size() != c.positions.size()) __builtin_trap();
            if (!c.empty()) sink = sink + c.positions.back().x() + c.normals.back().y();
        }
        const auto bytes = lib.bytes();
        if (bytes.size() != size || (size > 0 && std::memcmp(bytes.data(), data, size) != 0))
            __builtin_trap();
        (void)sink;
    } catch (const pointkit::IoError&) {
    }
    return 0;
}
