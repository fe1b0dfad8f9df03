// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Locating the shared real data from tests. A user's clone has no ../shared: tests that need it
// call POINTKIT_REQUIRE_DATA and are skipped with a message naming the missing file.

#include <cstdlib>
#include <filesystem>
#include <string>

#include <unistd.h>

#include <gtest/gtest.h>

namespace pointkit::testing {

/// Root of the shared data: $POINTKIT_DATA_DIR if set, else the configured ../shared/data
/// (test_data.cpp).
std::filesystem::path data_root();

/// Full path of a file under the data root.
inline std::filesystem::path data_path(const std::string& relative) {
    return data_root() / relative;
}

/// A fresh temporary directory for one test (removed by the caller or left in /tmp).
inline std::filesystem::path temp_dir(const std::string& tag) {
    auto dir = std::filesystem::temp_directory_path() /
               ("pointkit-test-" + tag + "-" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    return dir;
}

}  // namespace pointkit::testing

/// Skips the current test unless data file `relative` exists under the data root.
#define POINTKIT_REQUIRE_DATA(relative)                                                           \
    do {                                                                                          \
        if (!std::filesystem::exists(::pointkit::testing::data_path(relative)))                   \
            GTEST_SKIP() << "shared data not found: " << ::pointkit::testing::data_path(relative) \
                         << " (set POINTKIT_DATA_DIR)";                                           \
    } while (0)
