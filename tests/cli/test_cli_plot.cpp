// SPDX-License-Identifier: BSD-3-Clause
// pointkit plot: descriptor files to PNG / SVG histogram plots.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "cli_run.hpp"
#include "pointkit/io/point_cloud_io.hpp"

namespace pk = pointkit;
namespace fs = std::filesystem;

namespace {

fs::path descriptor_file() {
    pk::Descriptors d("fpfh", 33, 4);
    for (std::size_t r = 0; r < 4; ++r)
        for (std::size_t b = 0; b < 33; ++b) d.row(r)[b] = static_cast<float>((b * (r + 1)) % 11);
    const fs::path p = pk::testing::scratch() / "plot_in.pcd";
    pk::write_descriptors(p, d);
    return p;
}

TEST(CliPlot, WritesPngAndSvg) {
    const fs::path in = descriptor_file();
    const fs::path png = pk::testing::scratch() / "hist.png";
    const fs::path svg = pk::testing::scratch() / "hist.svg";
    const auto a = pk::testing::run_cli("plot '" + in.string() + "' -o '" + png.string() + "'");
    ASSERT_EQ(a.code, 0) << a.err;
    EXPECT_EQ(pk::testing::slurp(png).substr(1, 3), "PNG");
    const auto b = pk::testing::run_cli("plot '" + in.string() + "' -o '" + svg.string() +
                                        "' --row 2 --width 300 --height 200");
    ASSERT_EQ(b.code, 0) << b.err;
    const std::string s = pk::testing::slurp(svg);
    EXPECT_NE(s.find("<svg"), std::string::npos);
    EXPECT_NE(s.find("row 2"), std::string::npos);
}

TEST(CliPlot, BadRowOrExtensionIsOneLineExitTwo) {
    const fs::path in = descriptor_file();
    const auto a = pk::testing::run_cli("plot '" + in.string() + "' -o '" +
                                        (pk::testing::scratch() / "x.png").string() + "' --row 9");
    EXPECT_EQ(a.code, 2);
    EXPECT_EQ(pk::testing::count_lines(a.err), 1) << a.err;
    const auto b = pk::testing::run_cli("plot '" + in.string() + "' -o '" +
                                        (pk::testing::scratch() / "x.jpg").string() + "'");
    EXPECT_EQ(b.code, 2);
    EXPECT_EQ(pk::testing::count_lines(b.err), 1) << b.err;
}

}  // namespace
