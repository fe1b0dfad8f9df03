// SPDX-License-Identifier: BSD-3-Clause
// libFuzzer entry point: PLY bytes (all encodings) as a cloud, as a mesh, and header inspection.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "pointkit/core/error.hpp"
#include "pointkit/io/ply.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
    const std::string_view bytes(reinterpret_cast<const char*>(data), size);
    try {
        pointkit::read_ply_from_memory(bytes, "fuzz.ply").validate();
    } catch (const pointkit::ParseError&) {
    }
    try {
        pointkit::read_ply_mesh_from_memory(bytes, "fuzz.ply").validate();
    } catch (const pointkit::ParseError&) {
    }
    try {
        (void)pointkit::inspect_ply_from_memory(bytes, "fuzz.ply");
    } catch (const pointkit::ParseError&) {
    }
    return 0;
}
