// SPDX-License-Identifier: BSD-3-Clause
// The configured data folder, compiled in this file only (see tests/CMakeLists.txt).

#include "test_data.hpp"

#include <cstdlib>

namespace pointkit::testing {

std::filesystem::path data_root() {
    if (const char* env = std::getenv("POINTKIT_DATA_DIR"); env != nullptr && *env != '\0')
        return env;
    return POINTKIT_DATA_DIR;
}

}  // namespace pointkit::testing
