// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Name generators for INSTANTIATE_TEST_SUITE_P, so that ctest names are stable and readable
/// (tests/CMakeLists.txt discovers tests with NO_PRETTY_VALUES, so a case without a generator is
/// named by its index; with pretty values CMake 3.25 would name a struct case by the bytes gtest
/// prints for it, pointers included, which change from build to build).

#include <gtest/gtest.h>

#include <cctype>
#include <string>
#include <string_view>

#include "pointkit/io/ply.hpp"
#include "pointkit/io/point_cloud_io.hpp"

namespace pointkit::testing {

/// `text` with every character gtest does not allow in a test name replaced by '_'.
inline std::string test_name(std::string_view text) {
    std::string name(text);
    for (char& c : name) {
        if (std::isalnum(static_cast<unsigned char>(c)) == 0) {
            c = '_';
        }
    }
    return name.empty() ? std::string("unnamed") : name;
}

/// Names a case by its `label` member.
struct ByLabel {
    template <class Case>
    std::string operator()(const ::testing::TestParamInfo<Case>& info) const {
        return test_name(info.param.label);
    }
};

/// Names a case by its position and the stem of its `file` member ("0_bun0").
struct ByFile {
    template <class Case>
    std::string operator()(const ::testing::TestParamInfo<Case>& info) const {
        std::string_view file = info.param.file;
        if (const auto slash = file.find_last_of('/'); slash != std::string_view::npos) {
            file.remove_prefix(slash + 1);
        }
        if (const auto dot = file.find_last_of('.'); dot != std::string_view::npos) {
            file = file.substr(0, dot);
        }
        return std::to_string(info.index) + "_" + test_name(file);
    }
};

/// Names a PCD or PLY encoding case ("ascii", "binary", ...).
struct ByEncoding {
    std::string operator()(const ::testing::TestParamInfo<PcdEncoding>& info) const {
        switch (info.param) {
            case PcdEncoding::kAscii:
                return "ascii";
            case PcdEncoding::kBinary:
                return "binary";
            case PcdEncoding::kBinaryCompressed:
                return "binary_compressed";
        }
        return "unknown";
    }
    std::string operator()(const ::testing::TestParamInfo<PlyEncoding>& info) const {
        switch (info.param) {
            case PlyEncoding::kAscii:
                return "ascii";
            case PlyEncoding::kBinaryLittleEndian:
                return "binary_little_endian";
            case PlyEncoding::kBinaryBigEndian:
                return "binary_big_endian";
        }
        return "unknown";
    }
};

}  // namespace pointkit::testing
