// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <numbers>

#include "../render/cgal_meshes.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/render/icosphere.hpp"
#include "pointkit/scanner/axis_calibration.hpp"
#include "pointkit/scanner/camera_file_sequence.hpp"
#include "pointkit/scanner/camera_virtual_turntable.hpp"
#include "test_data.hpp"

namespace pk = pointkit;

namespace {

constexpr double kPi = std::numbers::pi;

pk::PointCloud small_cloud(float x) {
    pk::PointCloud c;
    c.positions = {{x, 0, 1}, {x, 1, 1}};
    c.width = 2;
    return c;
}

/// Two spheres side by side (radii 0.12 and 0.06): not symmetric about any vertical axis.
pk::Mesh two_spheres() {
    pk::Mesh m = pk::make_icosphere(4, 0.12f, Eigen::Vector3f(0, 0.12f, 0));
    const pk::Mesh b = pk::make_icosphere(4, 0.06f, Eigen::Vector3f(0.2f, 0.06f, 0.05f));
    const int base = static_cast<int>(m.vertices.size());
    m.vertices.insert(m.vertices.end(), b.vertices.begin(), b.vertices.end());
    for (const auto& t : b.triangles) m.triangles.emplace_back(t.array() + base);
    m.normals.clear();
    return m;
}

/// Distance from p to the nearest of the two spheres of `two_spheres()` after placement
/// (placement shifts by the bounding-box centre in x and z).
double two_spheres_distance(const Eigen::Vector3f& p, const Eigen::Vector3f& shift) {
    const Eigen::Vector3f a = Eigen::Vector3f(0, 0.12f, 0) - shift;
    const Eigen::Vector3f b = Eigen::Vector3f(0.2f, 0.06f, 0.05f) - shift;
    return std::min(std::abs((p - a).norm() - 0.12), std::abs((p - b).norm() - 0.06));
}

}  // namespace

TEST(FileSequenceCamera, GrabberTimestamps) {
    const auto t = pk::parse_grabber_timestamp("frame_20121214T142255.814212");
    ASSERT_TRUE(t.has_value());
    EXPECT_NEAR(*t, 1355494975.814212, 1e-6);
    EXPECT_FALSE(pk::parse_grabber_timestamp("frame_0001").has_value());
    EXPECT_FALSE(pk::parse_grabber_timestamp("frame_20121314T142255.814212").has_value());
}

TEST(FileSequenceCamera, ReplaysThePclGrabberSequence) {
    POINTKIT_REQUIRE_DATA("pcl-test/grabber_sequences");
    pk::FileSequenceCamera cam(pk::testing::data_path("pcl-test/grabber_sequences"));
    ASSERT_EQ(cam.files().size(), 3u);
    double last = 0.0;
    for (uint64_t i = 0; i < 3; ++i) {
        const auto f = cam.next_frame();
        ASSERT_TRUE(f.has_value());
        EXPECT_EQ(f->index, i);
        EXPECT_EQ(f->cloud.width, 640u);
        EXPECT_EQ(f->cloud.height, 480u);
        EXPECT_GT(f->timestamp, last);
        if (i > 0) {
            EXPECT_LT(f->timestamp - last, 1.0);  // ~0.25 s apart
        }
        last = f->timestamp;
    }
    EXPECT_NEAR(last, 1355494976.332395, 1e-5);
    EXPECT_FALSE(cam.next_frame().has_value());
    cam.rewind();
    EXPECT_TRUE(cam.next_frame().has_value());
    EXPECT_NE(cam.description().find("3 frames"), std::string::npos);
}

TEST(FileSequenceCamera, NameOrderMixedFormatsLoopAndErrors) {
    const auto dir = pk::testing::temp_dir("camera-seq");
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    pk::write_point_cloud(dir / "b.pcd", small_cloud(2));
    pk::write_point_cloud(dir / "a.ply", small_cloud(1));
    pk::write_point_cloud(dir / "c.pcd", small_cloud(3));
    std::ofstream(dir / "notes.txt") << "not a frame\n";
    pk::FileSequenceCamera cam(dir, {.fps = 10.0, .loop = true});
    for (int round = 0; round < 2; ++round)
        for (int i = 0; i < 3; ++i) {
            const auto f = cam.next_frame();
            ASSERT_TRUE(f.has_value());
            EXPECT_FLOAT_EQ(f->cloud.positions[0].x(), static_cast<float>(i + 1));
            EXPECT_DOUBLE_EQ(f->timestamp, (round * 3 + i) / 10.0);
        }
    EXPECT_THROW(pk::FileSequenceCamera(dir / "missing"), pk::IoError);
    const auto empty = dir / "empty";
    std::filesystem::create_directories(empty);
    EXPECT_THROW(pk::FileSequenceCamera{empty}, pk::InvalidArgument);
    EXPECT_THROW(pk::FileSequenceCamera(dir, {.fps = 0.0}), pk::InvalidArgument);
    // A corrupt frame fails when it is read, naming the file.
    std::ofstream(dir / "d.pcd") << "garbage";
    pk::FileSequenceCamera bad(dir);
    for (int i = 0; i < 3; ++i) (void)bad.next_frame();
    EXPECT_THROW((void)bad.next_frame(), pk::Error);
    std::filesystem::remove_all(dir);
}

TEST(VirtualTurntableCamera, KinectFrameShowsObjectTableAndWall) {
    const pk::Mesh object =
        pk::make_icosphere(4, 0.15f, Eigen::Vector3f(5, 5, 5));  // placed anyway
    pk::VirtualTurntableCamera cam(object, {.seed = 3}, "ball");
    const pk::CameraFrame f = cam.capture(0.0);
    ASSERT_EQ(f.cloud.width, 512u);
    ASSERT_EQ(f.cloud.height, 424u);
    EXPECT_EQ(f.index, 0u);
    const Eigen::Isometry3f T = cam.T_table_camera();
    std::size_t ball = 0, table = 0, wall = 0, other = 0;
    for (const auto& p : f.cloud.positions) {
        if (!pk::is_finite(p)) continue;
        EXPECT_GE(p.z(), 0.5f);
        EXPECT_LE(p.z(), 4.5f);
        const Eigen::Vector3f q = T * p;  // table frame
        const double to_ball = std::abs((q - Eigen::Vector3f(0, 0.15f, 0)).norm() - 0.15);
        if (to_ball < 0.012) {
            ++ball;
        } else if (std::abs(q.y()) < 0.012 &&
                   std::hypot(q.x(), q.z()) < cam.table_radius() + 0.01) {
            ++table;
        } else if (std::abs(q.z() - 1.0f) < 0.03f) {
            ++wall;
        } else {
            ++other;  // table side, rim, mixed
        }
    }
    EXPECT_GT(ball, 2000u);
    EXPECT_GT(table, 500u);
    EXPECT_GT(wall, 50000u);
    EXPECT_LT(other, (ball + table + wall) / 10);
    EXPECT_NEAR(cam.axis_direction_camera().dot(-Eigen::Vector3f::UnitY()), 1.0f, 0.1f);
}

TEST(VirtualTurntableCamera, TurnedFramesMapBackOntoThePlacedObject) {
    pk::VirtualTurntableParams p;
    p.sensor = pk::kinect_v2_sensor();
    p.sensor.axial_noise = {0, 0, 0, 0};  // exact geometry
    p.sensor.depth_resolution = 0.0;
    p.sensor.edge_dropout = 0.0;
    p.wall_distance = 0.0f;
    p.table = false;
    pk::VirtualTurntableCamera cam(two_spheres(), p);
    // Placement: base on y = 0 (already), bounding box centred in x, z.
    const Eigen::Vector3f shift((-0.12f + 0.26f) / 2, 0, (-0.12f + 0.12f) / 2);
    for (const double angle : {0.0, kPi / 3, 1.5 * kPi, -0.4}) {
        const pk::CameraFrame f = cam.capture(angle);
        const Eigen::Isometry3f back =
            pk::VirtualTurntableCamera::T_table_object(angle).inverse() * cam.T_table_camera();
        std::size_t n = 0;
        for (const auto& q : f.cloud.positions) {
            if (!pk::is_finite(q)) continue;
            EXPECT_LT(two_spheres_distance(back * q, shift), 2e-3) << angle;  // facets
            ++n;
        }
        EXPECT_GT(n, 1000u) << angle;
    }
}

TEST(VirtualTurntableCamera, FollowsAnAttachedTurntableDeterministically) {
    pk::SimulatedTurntable table;
    table.connect();
    pk::VirtualTurntableCamera a(two_spheres(), {.seed = 17});
    pk::VirtualTurntableCamera b(two_spheres(), {.seed = 17});
    a.attach(&table);
    table.rotate_by(kPi / 2);
    const auto fa = a.next_frame();
    const pk::CameraFrame fb = b.capture(kPi / 2);
    ASSERT_TRUE(fa.has_value());
    ASSERT_EQ(fa->cloud.size(), fb.cloud.size());
    EXPECT_EQ(std::memcmp(fa->cloud.positions.data(), fb.cloud.positions.data(),
                          fb.cloud.size() * sizeof(Eigen::Vector3f)),
              0);
    // The next frame uses the next seed: same angle, other noise.
    const pk::CameraFrame fc = b.capture(kPi / 2);
    EXPECT_EQ(fc.index, 1u);
    EXPECT_NE(std::memcmp(fc.cloud.positions.data(), fb.cloud.positions.data(),
                          fb.cloud.size() * sizeof(Eigen::Vector3f)),
              0);
}

TEST(VirtualTurntableCamera, AxisCalibrationRecoversTheTableAxis) {
    // The lead's calibration (plane + rim circle) run on virtual Kinect frames agrees with the
    // camera's ground-truth axis: the two modules share one convention.
    const auto check = [](pk::VirtualTurntableCamera& cam, const char* what, bool full) {
        std::vector<pk::PointCloud> frames;
        for (int i = 0; i < 4; ++i) frames.push_back(cam.capture(i * kPi / 2).cloud);
        const pk::AxisCalibration axis = pk::calibrate_turntable_axis(frames);
        const double angle =
            std::acos(std::min(1.0f, axis.direction.dot(cam.axis_direction_camera())));
        const Eigen::Vector3f o = cam.axis_origin_camera();
        std::printf("[ info     ] %s: truth (%.4f, %.4f, %.4f) radius %.4f; %s\n", what, o.x(),
                    o.y(), o.z(), cam.table_radius(), axis.summary.c_str());
        EXPECT_LT(angle * 180.0 / kPi, 1.0) << what << ": " << axis.summary;
        if (!full) return;
        EXPECT_TRUE(axis.passed) << what << ": " << axis.summary;
        EXPECT_LT((axis.origin - o).norm(), 0.005f) << what << ": " << axis.summary;
        EXPECT_NEAR(axis.table_radius, cam.table_radius(), 0.005f) << what << ": " << axis.summary;
    };
    pk::VirtualTurntableCamera ball(pk::make_icosphere(3, 0.1f), {.table_radius = 0.2f, .seed = 5});
    check(ball, "ball", true);
    POINTKIT_REQUIRE_CGAL_MESH(path, "man.off");
    // A 1.75 m human figure, as the scanner demo: from the default pose the figure hides most of
    // the rim (22% of it seen), so only the plane's direction is compared.
    pk::VirtualTurntableCamera man(pk::read_mesh(path),
                                   {.mesh_up = Eigen::Vector3f::UnitZ(), .object_height = 1.75f});
    check(man, "man.off", false);
}

TEST(VirtualTurntableCamera, InvalidConfiguration) {
    EXPECT_THROW(pk::VirtualTurntableCamera(pk::Mesh{}), pk::InvalidArgument);
    const pk::Mesh m = two_spheres();
    EXPECT_THROW(pk::VirtualTurntableCamera(m, {.mesh_up = Eigen::Vector3f::Zero()}),
                 pk::InvalidArgument);
    EXPECT_THROW(pk::VirtualTurntableCamera(m, {.object_height = -1.0f}), pk::InvalidArgument);
    EXPECT_THROW(pk::VirtualTurntableCamera(m, {.table_segments = 2}), pk::InvalidArgument);
    // A camera looking away from the table.
    const Eigen::Isometry3f away =
        pk::look_at(Eigen::Vector3f(0, 0.5f, -2), Eigen::Vector3f(0, 0.5f, -5));
    EXPECT_THROW(pk::VirtualTurntableCamera(m, {.T_table_camera = away}), pk::InvalidArgument);
    pk::VirtualTurntableCamera ok(m);
    EXPECT_THROW((void)ok.capture(std::nan("")), pk::InvalidArgument);
}
