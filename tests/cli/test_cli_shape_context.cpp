// SPDX-License-Identifier: BSD-3-Clause
// `pointkit features 3dsc | usc | spin-image`: the PCD each writes (PCL's field names and sizes),
// the one-line summary, and key points.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include <Eigen/Core>

#include "cli_run.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "test_data.hpp"

namespace pk = pointkit;
namespace fs = std::filesystem;

using pointkit::testing::CliRun;
using pointkit::testing::count_lines;
using pointkit::testing::run_cli;
using pointkit::testing::scratch;

namespace {

fs::path sphere_file() {
    const fs::path in = scratch() / "sc_sphere.pcd";
    if (!fs::exists(in)) {
        const CliRun g =
            run_cli("generate sphere -o '" + in.string() + "' --points 3000 --size 0.1 --seed 5");
        EXPECT_EQ(g.code, 0) << g.err;
    }
    return in;
}

/// The fields of a PCD file as `name[count] ...`.
std::string fields_of(const fs::path& file) {
    std::string fields;
    for (const auto& f : pk::inspect_cloud_file(file).fields)
        fields += f.name + "[" + std::to_string(f.count) + "] ";
    return fields;
}

/// Runs `features <name>` at uniform key points; returns the file it wrote.
fs::path run_descriptor(const std::string& name, const std::string& extra = {}) {
    const fs::path out = scratch() / ("sc_" + name + ".pcd");
    const CliRun r =
        run_cli("features " + name + " '" + sphere_file().string() + "' -o '" + out.string() +
                "' --radius 0.04 --normal-radius 0.015 " + "--keypoints uniform:0.03" + extra);
    EXPECT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(count_lines(r.out), 1) << r.out;
    EXPECT_EQ(r.err, "");
    return out;
}

}  // namespace

TEST(CliShapeContext, ThreeDscWritesShapeContext1980) {
    const fs::path file = run_descriptor("3dsc");
    EXPECT_EQ(fields_of(file), "shape_context[1980] rf[9] ");
    const pk::Descriptors d = pk::read_descriptors(file);
    EXPECT_EQ(d.name, "3dsc");
    EXPECT_EQ(d.dim, 1980);
    ASSERT_GT(d.rows(), 0u);
    EXPECT_EQ(d.count_invalid(), 0u);
    // PCL's rf of 3DSC is zeros (its x axes are random); the file carries them as such.
    ASSERT_EQ(d.frames.size(), 9 * d.rows());
    for (const float v : d.frames) EXPECT_EQ(v, 0.0f);
}

TEST(CliShapeContext, UscWritesUniqueShapeContext1960WithFrames) {
    const fs::path file = run_descriptor("usc");
    EXPECT_EQ(fields_of(file), "shape_context[1960] rf[9] ");
    const pk::Descriptors d = pk::read_descriptors(file);
    EXPECT_EQ(d.name, "usc");
    EXPECT_EQ(d.dim, 1960);
    ASSERT_GT(d.rows(), 0u);
    ASSERT_EQ(d.frames.size(), 9 * d.rows());
    for (std::size_t i = 0; i < d.rows(); ++i) {
        if (!d.is_valid(i)) continue;
        Eigen::Matrix3f f;
        for (int k = 0; k < 9; ++k) f(k / 3, k % 3) = d.frames[9 * i + static_cast<std::size_t>(k)];
        EXPECT_NEAR((f * f.transpose() - Eigen::Matrix3f::Identity()).norm(), 0.0f, 1e-4f) << i;
    }
}

TEST(CliShapeContext, SpinImageWritesHistogram153) {
    const fs::path file = run_descriptor("spin-image");
    EXPECT_EQ(fields_of(file), "histogram[153] ");
    const pk::Descriptors d = pk::read_descriptors(file);
    EXPECT_EQ(d.name, "spin_image");
    EXPECT_EQ(d.dim, 153);
    ASSERT_GT(d.rows(), 0u);
    EXPECT_EQ(d.count_invalid(), 0u);
    for (std::size_t i = 0; i < d.rows(); ++i) {
        double sum = 0.0;
        for (const float v : d.row(i)) sum += v;
        EXPECT_NEAR(sum, 1.0, 1e-5) << i;
    }
}
