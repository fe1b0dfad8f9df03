// SPDX-License-Identifier: BSD-3-Clause
// `pointkit features rift | intensity-gradient`: the PCD each writes (PCL's Histogram<32> and
// IntensityGradient fields), the one-line summary, key points, and the one-line error of a cloud
// without colour or intensity.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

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

/// A wavy 40 x 40 patch (1 cm spacing) with a colour texture; `colour` false writes no colours.
fs::path textured_patch(bool colour) {
    const fs::path in = scratch() / (colour ? "rift_patch.pcd" : "rift_patch_grey.pcd");
    if (!fs::exists(in)) {
        pk::PointCloud c;
        for (int i = 0; i < 40; ++i)
            for (int j = 0; j < 40; ++j) {
                const float x = 0.01f * static_cast<float>(i);
                const float y = 0.01f * static_cast<float>(j);
                c.positions.emplace_back(x, y, 0.02f * std::sin(8.0f * x));
                if (colour) {
                    const auto v = static_cast<uint8_t>(127.0f + 120.0f * std::sin(20.0f * x) *
                                                                     std::cos(15.0f * y));
                    c.colors.push_back({v, static_cast<uint8_t>(255 - v), 60, 255});
                }
            }
        c.width = static_cast<uint32_t>(c.size());
        c.height = 1;
        pk::write_point_cloud(in, c);
    }
    return in;
}

std::string fields_of(const fs::path& file) {
    std::string fields;
    for (const auto& f : pk::inspect_cloud_file(file).fields)
        fields += f.name + "[" + std::to_string(f.count) + "] ";
    return fields;
}

}  // namespace

TEST(CliRift, RiftWritesHistogram32AtKeyPoints) {
    const fs::path out = scratch() / "rift.pcd";
    const CliRun r =
        run_cli("features rift '" + textured_patch(true).string() + "' -o '" + out.string() +
                "' --radius 0.05 --normal-radius 0.02 --gradient-radius 0.025 "
                "--keypoints uniform:0.05");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(count_lines(r.out), 1) << r.out;
    EXPECT_NE(r.out.find("rift at"), std::string::npos) << r.out;
    EXPECT_EQ(r.err, "");
    EXPECT_EQ(fields_of(out), "histogram[32] ");
    const pk::Descriptors d = pk::read_descriptors(out);
    EXPECT_EQ(d.name, "rift");
    EXPECT_EQ(d.dim, 32);
    ASSERT_GT(d.rows(), 4u);
    ASSERT_LT(d.rows(), 40u * 40u);
    std::size_t valid = 0;
    for (std::size_t i = 0; i < d.rows(); ++i) {
        if (!d.is_valid(i)) continue;
        ++valid;
        double s = 0;
        for (const float v : d.row(i)) s += static_cast<double>(v) * v;
        EXPECT_NEAR(s, 1.0, 1e-4);
    }
    EXPECT_GT(valid, 0u);
}

TEST(CliRift, IntensityGradientWritesPclFields) {
    const fs::path out = scratch() / "gradient.pcd";
    const CliRun r = run_cli("features intensity-gradient '" + textured_patch(true).string() +
                             "' -o '" + out.string() + "' --radius 0.025 --normal-radius 0.02");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(count_lines(r.out), 1) << r.out;
    EXPECT_EQ(fields_of(out), "gradient_x[1] gradient_y[1] gradient_z[1] ");
    const pk::Descriptors d = pk::read_descriptors(out);
    EXPECT_EQ(d.name, "intensity_gradient");
    EXPECT_EQ(d.rows(), 1600u);
    EXPECT_LT(d.count_invalid(), d.rows());
}

TEST(CliRift, CloudWithoutColourIsAOneLineError) {
    const fs::path out = scratch() / "rift_grey.pcd";
    const CliRun r = run_cli("features rift '" + textured_patch(false).string() + "' -o '" +
                             out.string() + "' --radius 0.05");
    EXPECT_EQ(r.code, 2);
    EXPECT_EQ(count_lines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find("colours"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out));
}
