// SPDX-License-Identifier: BSD-3-Clause
// libFuzzer entry point: PCD bytes (all encodings) into a cloud and into descriptors.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "pointkit/core/error.hpp"
#include "pointkit/io/pcd.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
    const std::string_view bytes(reinterpret_cast<const char*>(data), size);
    try {
        const auto cloud = pointkit::read_pcd_from_memory(bytes, "fuzz.pcd");
        cloud.validate();  // a successful read must give a consistent cloud
    } catch (const pointkit::ParseError&) {
    }
    try {
        (void)pointkit::read_pcd_descriptors_from_memory(bytes, "fuzz.pcd");
    } catch (const pointkit::ParseError&) {
    }
    return 0;
}
