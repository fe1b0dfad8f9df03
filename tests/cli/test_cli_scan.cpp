// SPDX-License-Identifier: BSD-3-Clause
// `pointkit scan`: a virtual scan into a session folder, a dropped turntable, --resume.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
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

namespace {

/// An egg (taller than wide, bumpy so that it is not a solid of revolution) as a mesh file.
fs::path egg_mesh() {
    const fs::path mesh = scratch() / "scan-egg.ply";
    pointkit::Mesh m = pointkit::make_icosphere(3, 0.12f);
    for (auto& v : m.vertices) {
        v.y() *= 1.8f;
        v.x() += 0.02f * std::sin(15.0f * v.y());
    }
    pointkit::write_mesh(mesh, m);
    return mesh;
}

void write_text(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

}  // namespace

TEST(CliScan, ScanToAWatertightMeshWithReportAndConfig) {
    const fs::path mesh = egg_mesh();
    const fs::path out = scratch() / "scan-egg.stl";
    const fs::path session = scratch() / "scan-egg.session";
    const fs::path report = scratch() / "scan-egg.json";
    const fs::path config = scratch() / "scan-egg-config.json";
    fs::remove_all(session);
    fs::remove(out);
    write_text(config, R"({"poisson_depth": 6, "mls_radius": 0.01, "icp_iterations": 20})");
    const auto r = run_cli("scan --camera virtual:'" + mesh.string() + "' --frames 8 -o '" +
                           out.string() + "' --config '" + config.string() + "' --report '" +
                           report.string() + "' --evaluate");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_TRUE(fs::exists(out));
    EXPECT_TRUE(fs::exists(session / "session.json")) << "the default session is <output>.session";
    EXPECT_NE(r.out.find("watertight, edge-manifold"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("stages: acquisition"), std::string::npos) << r.out;
    const std::string json = slurp(report);
    for (const char* key :
         {"\"stages\"", "\"preprocess\"", "\"registration\"", "\"poisson\"", "\"loop_closure\"",
          "\"odometry_rotation_deg\"", "\"icp_rmse_mm\"", "\"watertight\": true", "\"chamfer_mm\""})
        EXPECT_NE(json.find(key), std::string::npos) << key << "\n" << json;
    const pointkit::Mesh m = pointkit::read_mesh(out);
    EXPECT_GT(m.triangles.size(), 100u);

    // The session is complete: --resume only processes it again.
    const auto again = run_cli("scan --camera virtual:'" + mesh.string() + "' --frames 8 -o '" +
                               out.string() + "' --config '" + config.string() + "' --resume");
    EXPECT_EQ(again.code, 0) << again.err;
    EXPECT_NE(again.out.find("already captured"), std::string::npos) << again.out;
}

TEST(CliScan, BadProcessingConfigurationIsOneLineBeforeAnyWork) {
    const fs::path mesh = egg_mesh();
    const fs::path out = scratch() / "never.stl";
    const fs::path session = scratch() / "never.session";
    fs::remove_all(session);
    const auto one_line_error = [&](const std::string& args, const std::string& needle) {
        const auto r = run_cli(args);
        EXPECT_EQ(r.code, 2) << args << "\n" << r.err;
        EXPECT_EQ(pointkit::testing::count_lines(r.err), 1) << r.err;
        EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
        EXPECT_FALSE(fs::exists(session)) << "nothing is created for a bad configuration: " << args;
    };
    const std::string base =
        "scan --camera virtual:'" + mesh.string() + "' -o '" + out.string() + "'";
    const fs::path empty_box = scratch() / "empty-box.json";
    write_text(empty_box, R"({"crop_bottom": 1.0, "crop_top": 0.5})");
    one_line_error(base + " --config '" + empty_box.string() + "'", "crop box is empty");
    const fs::path unknown = scratch() / "unknown-key.json";
    write_text(unknown, R"({"poisson_detph": 9})");
    one_line_error(base + " --config '" + unknown.string() + "'", "poisson_detph");
    one_line_error(base + " --config /nonexistent/config.json", "/nonexistent/config.json");
    one_line_error(base + " --turntable serial:/dev/pointkit-no-such-port",
                   "/dev/pointkit-no-such-port");
    one_line_error("scan --camera virtual:/nonexistent/man.off -o '" + out.string() + "'",
                   "/nonexistent/man.off");
    one_line_error(base + "x.txt", "mesh format");
}

TEST(CliScan, PrintConfigIsAValidConfig) {
    const auto r = run_cli("scan --print-config");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("\"poisson_depth\": 8"), std::string::npos) << r.out;
    const fs::path cfg = scratch() / "printed-config.json";
    write_text(cfg, r.out);
    const fs::path session = scratch() / "never2.session";
    fs::remove_all(session);
    // Accepted (then fails on the unreadable mesh, after the config was read).
    const auto use =
        run_cli("scan --camera virtual:/nonexistent/x.off -o '" +
                (scratch() / "never2.stl").string() + "' --config '" + cfg.string() + "'");
    EXPECT_NE(use.err.find("/nonexistent/x.off"), std::string::npos) << use.err;
}
