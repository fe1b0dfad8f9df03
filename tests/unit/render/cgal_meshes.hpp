// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Real meshes from Debian's libcgal-demo (/usr/share/doc/libcgal-dev/data.tar.gz): a test
// extracts the one file it needs to a temporary folder, or skips when the package is absent.

#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "test_data.hpp"

namespace pointkit::testing {

inline const char* kCgalMeshTarball = "/usr/share/doc/libcgal-dev/data.tar.gz";

/// Path of data/meshes/<name> extracted from the CGAL data tarball, or empty when the tarball
/// or the member is missing.
inline std::filesystem::path cgal_mesh(const std::string& name) {
    if (!std::filesystem::exists(kCgalMeshTarball)) return {};
    const std::filesystem::path dir = temp_dir("cgal");
    const std::filesystem::path out = dir / "data" / "meshes" / name;
    if (std::filesystem::exists(out)) return out;
    const std::string cmd = std::string("tar -xzf '") + kCgalMeshTarball + "' -C '" + dir.string() +
                            "' 'data/meshes/" + name + "' 2>/dev/null";
    if (std::system(cmd.c_str()) != 0 || !std::filesystem::exists(out)) return {};
    return out;
}

}  // namespace pointkit::testing

/// Declares `var` as the path of CGAL mesh `name`, or skips the test (install libcgal-demo).
#define POINTKIT_REQUIRE_CGAL_MESH(var, name)                               \
    const std::filesystem::path var = ::pointkit::testing::cgal_mesh(name); \
    if (var.empty())                                                        \
    GTEST_SKIP() << "CGAL mesh " << (name) << " not found in "              \
                 << ::pointkit::testing::kCgalMeshTarball << " (apt-get install libcgal-demo)"
