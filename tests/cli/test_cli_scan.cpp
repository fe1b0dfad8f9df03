// SPDX-License-Identifier: BSD-3-Clause
// `pointkit scan`: a virtual scan into a session folder, a dropped turntable, --resume.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "cli_run.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/render/icosphere.hpp"

namespace fs = std::filesystem;
using pointkit::testing::run_cli;
using pointkit::testing::scratch;
using pointkit::testing::slurp;

TEST(CliScan, DroppedTableResumesToACompleteSession) {
    const fs::path mesh = scratch() / "egg.ply";
    pointkit::Mesh m = pointkit::make_icosphere(2, 0.12f);
    for (auto& v : m.vertices) v.y() *= 1.8f;
    pointkit::write_mesh(mesh, m);
    const fs::path session = scratch() / "scan-session";
    fs::remove_all(session);
    const std::string base = "scan --camera virtual:'" + mesh.string() + "' --session '" +
                             session.string() + "' --frames 4 --sensor ideal";
    const auto first = run_cli(base + " --sim-fail-after 2");
    EXPECT_EQ(first.code, 2) << first.err;
    EXPECT_NE(first.err.find("keeps 3 of 4 frames"), std::string::npos) << first.err;
    EXPECT_EQ(pointkit::testing::count_lines(first.err), 1) << first.err;
    EXPECT_TRUE(fs::exists(session / "frames" / "frame_0002.pcd"));
    EXPECT_FALSE(fs::exists(session / "frames" / "frame_0003.pcd"));

    const auto again = run_cli(base);
    EXPECT_EQ(again.code, 2) << "a non-empty session folder is not overwritten";

    const auto resumed = run_cli(base + " --resume");
    ASSERT_EQ(resumed.code, 0) << resumed.err;
    EXPECT_NE(resumed.out.find("4 frames captured (1 this run)"), std::string::npos) << resumed.out;
    const std::string manifest = slurp(session / "session.json");
    EXPECT_NE(manifest.find("frames/frame_0003.pcd"), std::string::npos);
    EXPECT_NE(manifest.find("\"angle_degrees\": 270.0"), std::string::npos) << manifest;
}

TEST(CliScan, BadConfigurationFailsBeforeAnyWork) {
    const fs::path session = scratch() / "never-created";
    fs::remove_all(session);
    EXPECT_EQ(run_cli("scan --camera webcam:0 --session '" + session.string() + "'").code, 2);
    EXPECT_EQ(
        run_cli("scan --camera virtual:x.off --turntable usb --session '" + session.string() + "'")
            .code,
        2);
    EXPECT_FALSE(fs::exists(session)) << "nothing is created for a bad configuration";
    const auto missing = run_cli("scan --camera virtual:/nonexistent/man.off --session '" +
                                 (scratch() / "s2").string() + "'");
    EXPECT_EQ(missing.code, 2);
    EXPECT_NE(missing.err.find("/nonexistent/man.off"), std::string::npos) << missing.err;
}
