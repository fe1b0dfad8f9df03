// SPDX-License-Identifier: BSD-3-Clause
// Turntable axis calibration on synthetic depth scenes with a known rig: a table disc seen by a
// tilted camera, a floor below, a wall behind, a load on the table hiding part of the rim.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "pointkit/core/error.hpp"
#include "pointkit/scanner/axis_calibration.hpp"

namespace pk = pointkit;

namespace {

struct Rig {
    Eigen::Isometry3f world_to_camera;  // world: z up, table centre at (0, 0, 0.5)
    Eigen::Vector3f centre_world{0.0f, 0.0f, 0.5f};
    float radius = 0.2f;
};

Rig make_rig() {
    // Camera 1.2 m in front of the table (world -y), 0.6 m above the table top, looking at it.
    const Eigen::Vector3f eye(0.05f, -1.2f, 1.1f);
    const Eigen::Vector3f target(0.0f, 0.0f, 0.55f);
    const Eigen::Vector3f z = (target - eye).normalized();                     // camera forward
    const Eigen::Vector3f x = z.cross(Eigen::Vector3f::UnitZ()).normalized();  // camera right
    const Eigen::Vector3f y = z.cross(x);                                      // camera down
    Eigen::Matrix3f r;
    r.row(0) = x;
    r.row(1) = y;
    r.row(2) = z;
    Rig rig;
    rig.world_to_camera.linear() = r;
    rig.world_to_camera.translation() = -r * eye;
    return rig;
}

/// A frame: table disc (with a cylinder load of radius `load` at its centre when > 0), floor,
/// wall; 1 mm noise; the part of the disc behind the load from the camera is left out.
pk::PointCloud make_frame(const Rig& rig, float load, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    std::normal_distribution<float> n(0.0f, 0.001f);
    pk::PointCloud c;
    const Eigen::Vector3f eye_world = rig.world_to_camera.inverse().translation();
    auto add = [&](const Eigen::Vector3f& w) {
        c.positions.push_back(rig.world_to_camera * w + Eigen::Vector3f(n(rng), n(rng), n(rng)));
    };
    for (int i = 0; i < 20000; ++i) {
        const float r = rig.radius * std::sqrt(u(rng));
        const float a = 2.0f * std::numbers::pi_v<float> * u(rng);
        const Eigen::Vector3f p =
            rig.centre_world + Eigen::Vector3f(r * std::cos(a), r * std::sin(a), 0.0f);
        if (load > 0.0f) {
            // Hidden when the ray from the eye passes through the load's footprint first.
            const Eigen::Vector2f e = eye_world.head<2>() - rig.centre_world.head<2>();
            const Eigen::Vector2f q = p.head<2>() - rig.centre_world.head<2>();
            const Eigen::Vector2f d = (q - e).normalized();
            const float t = -e.dot(d);
            const float dist = (e + t * d).norm();
            if (q.norm() <= load || (dist < load && t > 0.0f && t < (q - e).norm())) continue;
        }
        add(p);
    }
    for (int i = 0; i < 15000; ++i)  // floor at z = 0
        add(Eigen::Vector3f(2.0f * u(rng) - 1.0f, 1.5f * u(rng) - 0.2f, 0.0f));
    for (int i = 0; i < 15000; ++i)  // wall behind at y = 1
        add(Eigen::Vector3f(2.0f * u(rng) - 1.0f, 1.0f, 1.5f * u(rng)));
    if (load > 0.0f)
        for (int i = 0; i < 8000; ++i) {  // the load: a cylinder 0.4 m high
            const float a = 2.0f * std::numbers::pi_v<float> * u(rng);
            add(rig.centre_world +
                Eigen::Vector3f(load * std::cos(a), load * std::sin(a), 0.4f * u(rng)));
        }
    c.positions.push_back(Eigen::Vector3f::Constant(std::nanf("")));
    c.width = static_cast<uint32_t>(c.positions.size());
    return c;
}

double angle_deg(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
    return std::acos(
               std::clamp(static_cast<double>(a.normalized().dot(b.normalized())), -1.0, 1.0)) *
           180.0 / std::numbers::pi;
}

}  // namespace

TEST(AxisCalibration, EmptyTableGivesTheAxisWithinAMillimetre) {
    const Rig rig = make_rig();
    const std::vector<pk::PointCloud> frames{make_frame(rig, 0.0f, 1), make_frame(rig, 0.0f, 2)};
    const auto cal = pk::calibrate_turntable_axis(frames);
    const Eigen::Vector3f axis_cam = rig.world_to_camera.linear() * Eigen::Vector3f::UnitZ();
    const Eigen::Vector3f centre_cam = rig.world_to_camera * rig.centre_world;
    EXPECT_LT(angle_deg(cal.direction, axis_cam), 0.2) << cal.summary;
    EXPECT_LT((cal.origin - centre_cam).norm(), 0.001f) << cal.summary;
    EXPECT_NEAR(cal.table_radius, rig.radius, 0.002f);
    EXPECT_TRUE(cal.passed) << cal.summary;
    EXPECT_GT(cal.rim_coverage, 0.9f);
    EXPECT_LT(cal.plane_rms, 0.0015f);
}

TEST(AxisCalibration, LoadedTableStillFindsTheCentre) {
    const Rig rig = make_rig();
    const std::vector<pk::PointCloud> frames{make_frame(rig, 0.1f, 3)};
    const auto cal = pk::calibrate_turntable_axis(frames);
    const Eigen::Vector3f centre_cam = rig.world_to_camera * rig.centre_world;
    EXPECT_LT((cal.origin - centre_cam).norm(), 0.002f) << cal.summary;
    EXPECT_TRUE(cal.passed) << cal.summary;
    EXPECT_LT(cal.rim_coverage, 0.95f) << "the load hides part of the rim";
}

TEST(AxisCalibration, MotionTurnsTheObjectAboutTheAxis) {
    const Rig rig = make_rig();
    const std::vector<pk::PointCloud> frames{make_frame(rig, 0.0f, 4)};
    const auto cal = pk::calibrate_turntable_axis(frames);
    // A point on the rim, turned by 90° about the world z axis, is where the motion puts it.
    const Eigen::Vector3f p_world = rig.centre_world + Eigen::Vector3f(rig.radius, 0.0f, 0.0f);
    const Eigen::Vector3f q_world = rig.centre_world + Eigen::Vector3f(0.0f, rig.radius, 0.0f);
    const Eigen::Vector3f moved =
        pk::turntable_motion(cal, std::numbers::pi / 2.0) * (rig.world_to_camera * p_world);
    EXPECT_LT((moved - rig.world_to_camera * q_world).norm(), 0.002f);
}

TEST(AxisCalibration, NoTableIsAClearError) {
    const Rig rig = make_rig();
    pk::PointCloud wall;
    for (int i = 0; i < 5000; ++i)
        wall.positions.push_back(rig.world_to_camera *
                                 Eigen::Vector3f(0.001f * static_cast<float>(i % 100), 1.0f,
                                                 0.01f * static_cast<float>(i / 100)));
    wall.width = static_cast<uint32_t>(wall.positions.size());
    const std::vector<pk::PointCloud> frames{wall};
    try {
        (void)pk::calibrate_turntable_axis(frames);
        FAIL() << "a wall was taken for a table";
    } catch (const pk::InvalidArgument& e) {
        EXPECT_NE(std::string(e.what()).find("is the table in view"), std::string::npos)
            << e.what();
    }
    EXPECT_THROW((void)pk::calibrate_turntable_axis(std::vector<pk::PointCloud>{}),
                 pk::InvalidArgument);
    pk::AxisCalibrationParams bad;
    bad.max_tilt_degrees = 95.0f;
    EXPECT_THROW((void)pk::calibrate_turntable_axis(frames, bad), pk::InvalidArgument);
}

TEST(AxisCalibration, NoisyTableFailsTheQualityCheck) {
    const Rig rig = make_rig();
    pk::PointCloud noisy = make_frame(rig, 0.0f, 5);
    std::mt19937 rng(9);
    std::normal_distribution<float> n(0.0f, 0.006f);
    for (auto& p : noisy.positions) p += Eigen::Vector3f(n(rng), n(rng), n(rng));
    pk::AxisCalibrationParams params;
    params.plane_threshold = 0.02f;
    const auto cal = pk::calibrate_turntable_axis(std::vector<pk::PointCloud>{noisy}, params);
    EXPECT_FALSE(cal.passed) << cal.summary;
    EXPECT_NE(cal.summary.find("FAIL"), std::string::npos);
}
