// SPDX-License-Identifier: BSD-3-Clause
// pointkit features <global descriptor>: one row (per region for CVFH / OUR-CVFH) in PCL's
// layout, normals computed when the input has none, one-line errors.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "cli_run.hpp"
#include "pointkit/io/point_cloud_io.hpp"

namespace fs = std::filesystem;
namespace pk = pointkit;
using pk::testing::CliRun;
using pk::testing::run_cli;
using pk::testing::scratch;

namespace {

fs::path blob_file() {
    const fs::path in = scratch() / "global_sphere.pcd";
    if (!fs::exists(in)) {
        const CliRun g =
            run_cli("generate sphere -o '" + in.string() + "' --points 4000 --size 0.1 --seed 4");
        EXPECT_EQ(g.code, 0) << g.err;
    }
    return in;
}

struct Expect {
    const char* name;
    const char* stored;
    int dim;
};

TEST(CliFeaturesGlobal, EveryGlobalDescriptorWritesItsPclLayout) {
    const fs::path in = blob_file();
    for (const Expect& e :
         {Expect{"vfh", "vfh", 308}, Expect{"cvfh", "vfh", 308}, Expect{"ourcvfh", "vfh", 308},
          Expect{"esf", "esf", 640}, Expect{"gfpfh", "gfpfh", 16}, Expect{"grsd", "grsd", 21},
          Expect{"gpfh", "pfh", 125}, Expect{"crh", "crh", 90}}) {
        const fs::path out = scratch() / (std::string("global_") + e.name + ".pcd");
        const CliRun r = run_cli(std::string("features ") + e.name + " '" + in.string() + "' -o '" +
                                 out.string() + "' --threads 2");
        ASSERT_EQ(r.code, 0) << e.name << ": " << r.err;
        EXPECT_NE(r.out.find("rows written"), std::string::npos) << r.out;
        const pk::Descriptors d = pk::read_descriptors(out);
        EXPECT_EQ(d.name, e.stored) << e.name;
        EXPECT_EQ(d.dim, e.dim) << e.name;
        EXPECT_GE(d.rows(), 1u) << e.name;
        EXPECT_EQ(d.count_invalid(), 0u) << e.name;
    }
}

TEST(CliFeaturesGlobal, GfpfhCountsEveryPairOfLeavesAndRejectsAnEmptyCloud) {
    const fs::path in = blob_file();
    const fs::path out = scratch() / "global_gfpfh_leaf.pcd";
    const CliRun r = run_cli("features gfpfh '" + in.string() + "' -o '" + out.string() +
                             "' --leaf 0.02 --label-radius 0.015");
    ASSERT_EQ(r.code, 0) << r.err;
    const pk::Descriptors d = pk::read_descriptors(out);
    double lines = 0.0;
    for (const float v : d.row(0)) lines += v;
    const double n = 0.5 + std::sqrt(0.25 + 2.0 * lines);  // n leaves give n (n - 1) / 2 lines
    EXPECT_NEAR(n, std::round(n), 1e-9);

    const fs::path empty = scratch() / "global_empty.pcd";
    {
        std::ofstream f(empty);
        f << "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 0\nHEIGHT 1\n"
             "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 0\nDATA ascii\n";
    }
    const CliRun bad = run_cli("features esf '" + empty.string() + "' -o '" +
                               (scratch() / "global_never.pcd").string() + "'");
    EXPECT_EQ(bad.code, 2);
    EXPECT_NE(bad.err.find("global_empty.pcd"), std::string::npos) << bad.err;
    EXPECT_FALSE(fs::exists(scratch() / "global_never.pcd"));
}

}  // namespace
