// SPDX-License-Identifier: BSD-3-Clause
// libFuzzer entry point: the same bytes as OFF, OBJ and STL; a successful read must validate.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "pointkit/core/error.hpp"
#include "pointkit/io/obj.hpp"
#include "pointkit/io/off.hpp"
#include "pointkit/io/stl.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
    const std::string_view bytes(reinterpret_cast<const char*>(data), size);
    try {
        pointkit::read_off_from_memory(bytes, "fuzz.off").validate();
    } catch (const pointkit::ParseError&) {
    }
    try {
        pointkit::read_obj_from_memory(bytes, "fuzz.obj").validate();
    } catch (const pointkit::ParseError&) {
    }
    try {
        pointkit::read_stl_from_memory(bytes, "fuzz.stl").validate();
    } catch (const pointkit::ParseError&) {
    }
    return 0;
}
