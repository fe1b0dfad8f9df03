// SPDX-License-Identifier: BSD-3-Clause
// Scan sessions: frames land on disk as they arrive; a turntable unplugged mid-scan leaves a
// resumable session with every captured frame; the resumed scan equals an uninterrupted one.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "pointkit/core/error.hpp"
#include "pointkit/render/icosphere.hpp"
#include "pointkit/render/sensor.hpp"
#include "pointkit/scanner/camera_virtual_turntable.hpp"
#include "pointkit/scanner/scan_session.hpp"
#include "test_data.hpp"

namespace pk = pointkit;
namespace fs = std::filesystem;

namespace {

pk::Mesh bumpy_object() {
    pk::Mesh m = pk::make_icosphere(3, 0.15f);
    for (auto& v : m.vertices) v.y() *= 2.0f;  // an egg, taller than wide
    for (auto& v : m.vertices) v.x() += 0.03f * std::sin(20.0f * v.y());
    return m;
}

pk::VirtualTurntableParams small_camera() {
    pk::VirtualTurntableParams p;
    pk::PinholeCamera cam = pk::kinect_v2_sensor().camera;
    p.sensor = pk::ideal_sensor(cam);
    return p;
}

fs::path fresh(const std::string& name) {
    const fs::path d = pk::testing::temp_dir("scan-session") / name;
    fs::remove_all(d);
    return d;
}

}  // namespace

TEST(ScanSession, UnpluggedTableLeavesAResumableSessionEqualToAStraightRun) {
    const pk::Mesh object = bumpy_object();
    const pk::ScanPlan plan{
        .frames = 6, .turn_degrees = 360.0, .camera = "virtual", .turntable = "sim"};

    // Straight run.
    const fs::path straight_dir = fresh("straight");
    {
        pk::SimulatedTurntable table;
        table.connect();
        pk::VirtualTurntableCamera camera(object, small_camera());
        camera.attach(&table);
        auto s = pk::ScanSession::create(straight_dir, plan);
        s.acquire(camera, table);
        EXPECT_TRUE(s.complete());
    }

    // The table drops after 2 moves: frames 0..2 are captured, the 3rd move fails.
    const fs::path dir = fresh("interrupted");
    {
        pk::SimulatedTurntable table({.fail_after_moves = 2});
        table.connect();
        pk::VirtualTurntableCamera camera(object, small_camera());
        camera.attach(&table);
        auto s = pk::ScanSession::create(dir, plan);
        try {
            s.acquire(camera, table);
            FAIL() << "the injected unplug did not surface";
        } catch (const pk::IoError& e) {
            const std::string msg = e.what();
            EXPECT_NE(msg.find("keeps 3 of 6 frames"), std::string::npos) << msg;
            EXPECT_NE(msg.find("--resume"), std::string::npos) << msg;
        }
    }
    auto resumed = pk::ScanSession::open(dir);
    ASSERT_EQ(resumed.frames().size(), 3u);
    for (int i = 0; i < 3; ++i)
        EXPECT_TRUE(fs::exists(dir / resumed.frames()[static_cast<std::size_t>(i)].file));
    EXPECT_DOUBLE_EQ(resumed.table_angle_degrees(), 120.0);
    {
        // A new connection counts from zero; the offset makes it report the session's angle.
        pk::SimulatedTurntable table;
        table.connect();
        pk::OffsetTurntable offset(table, resumed.table_angle_degrees() * M_PI / 180.0);
        pk::VirtualTurntableCamera camera(object, small_camera());
        camera.attach(&offset);
        resumed.acquire(camera, offset);
    }
    ASSERT_TRUE(resumed.complete());
    const auto straight = pk::ScanSession::open(straight_dir);
    for (std::size_t i = 0; i < 6; ++i) {
        EXPECT_DOUBLE_EQ(resumed.frames()[i].angle_degrees, 60.0 * static_cast<double>(i));
        const auto a = straight.load_frame(i);
        const auto b = resumed.load_frame(i);
        ASSERT_EQ(a.size(), b.size());
        std::size_t same = 0;
        for (std::size_t k = 0; k < a.size(); ++k) {
            const bool fa = a.positions[k].allFinite();
            const bool fb = b.positions[k].allFinite();
            same += (fa == fb && (!fa || (a.positions[k] - b.positions[k]).norm() < 1e-5f)) ? 1 : 0;
        }
        EXPECT_EQ(same, a.size()) << "frame " << i;
    }
}

TEST(ScanSession, RefusesBadPlansFoldersAndManifests) {
    EXPECT_THROW((void)pk::ScanSession::create(fresh("bad"), {.frames = 0}), pk::InvalidArgument);
    EXPECT_THROW((void)pk::ScanSession::create(fresh("bad2"), {.turn_degrees = 0.0}),
                 pk::InvalidArgument);
    const fs::path dir = fresh("used");
    (void)pk::ScanSession::create(dir, {});
    EXPECT_THROW((void)pk::ScanSession::create(dir, {}), pk::InvalidArgument) << "not empty";
    EXPECT_THROW((void)pk::ScanSession::open(fresh("nothing")), pk::IoError);
    std::ofstream(dir / "session.json") << "{ not json";
    try {
        (void)pk::ScanSession::open(dir);
        FAIL();
    } catch (const pk::ParseError& e) {
        EXPECT_NE(std::string(e.what()).find("session.json"), std::string::npos) << e.what();
    }
    std::ofstream(dir / "session.json", std::ios::trunc)
        << R"({"format":"pointkit-scan-session","version":1,"plan":{"frames":2,"turn_degrees":360},
              "table_degrees":0,"move_pending":false,
              "frames":[{"index":0,"file":"frames/frame_0000.pcd","angle_degrees":0,
                         "angle_uncertain":false,"timestamp":0,"points":10}]})";
    try {
        (void)pk::ScanSession::open(dir);
        FAIL() << "a missing frame file was accepted";
    } catch (const pk::IoError& e) {
        EXPECT_NE(std::string(e.what()).find("frame_0000.pcd"), std::string::npos) << e.what();
    }
}

namespace {

/// A camera that is unplugged after `frames` frames (next_frame throws IoError).
class DroppingCamera final : public pk::Camera {
  public:
    DroppingCamera(pk::Camera& inner, int frames) : inner_(inner), left_(frames) {}
    std::optional<pk::CameraFrame> next_frame() override {
        if (left_-- <= 0) throw pk::IoError("test camera: unplugged");
        return inner_.next_frame();
    }
    [[nodiscard]] std::string description() const override { return "dropping camera"; }

  private:
    pk::Camera& inner_;
    int left_;
};

}  // namespace

TEST(ScanSession, UnpluggedCameraLeavesEveryCapturedFrameOnDisk) {
    const pk::Mesh object = bumpy_object();
    const pk::ScanPlan plan{
        .frames = 5, .turn_degrees = 360.0, .camera = "virtual", .turntable = "sim"};
    const fs::path dir = fresh("camera-drop");
    {
        pk::SimulatedTurntable table;
        table.connect();
        pk::VirtualTurntableCamera camera(object, small_camera());
        camera.attach(&table);
        DroppingCamera dropping(camera, 2);
        auto s = pk::ScanSession::create(dir, plan);
        try {
            s.acquire(dropping, table);
            FAIL() << "the unplugged camera did not surface";
        } catch (const pk::IoError& e) {
            const std::string msg = e.what();
            EXPECT_NE(msg.find("keeps 2 of 5 frames"), std::string::npos) << msg;
            EXPECT_NE(msg.find("unplugged"), std::string::npos) << msg;
        }
    }
    auto resumed = pk::ScanSession::open(dir);
    ASSERT_EQ(resumed.frames().size(), 2u);
    for (const auto& f : resumed.frames()) EXPECT_TRUE(fs::exists(dir / f.file)) << f.file;
    {
        pk::SimulatedTurntable table;
        table.connect();
        pk::OffsetTurntable offset(table, resumed.table_angle_degrees() * M_PI / 180.0);
        pk::VirtualTurntableCamera camera(object, small_camera());
        camera.attach(&offset);
        resumed.acquire(camera, offset);
    }
    ASSERT_TRUE(resumed.complete());
    for (std::size_t i = 0; i < 5; ++i)
        EXPECT_DOUBLE_EQ(resumed.frames()[i].angle_degrees, 72.0 * static_cast<double>(i));
}
