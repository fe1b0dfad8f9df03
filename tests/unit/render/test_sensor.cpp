// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <numbers>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/render/icosphere.hpp"
#include "pointkit/render/sensor.hpp"

namespace pk = pointkit;

namespace {

const Eigen::Isometry3f kIdentity = Eigen::Isometry3f::Identity();
constexpr double kDeg = std::numbers::pi / 180.0;

/// A large plane facing the camera at depth z, tilted by `tilt` [rad] about the camera's y axis.
pk::Mesh wall(float z, double tilt = 0.0) {
    const Eigen::Vector3f n(static_cast<float>(std::sin(tilt)), 0.0f,
                            -static_cast<float>(std::cos(tilt)));
    const Eigen::Vector3f e1 = Eigen::Vector3f::UnitY().cross(n).normalized();
    const Eigen::Vector3f e2 = n.cross(e1);
    const Eigen::Vector3f c(0, 0, z);
    const float s = 50.0f;
    pk::Mesh m;
    m.vertices = {c - s * e1 - s * e2, c + s * e1 - s * e2, c + s * e1 + s * e2,
                  c - s * e1 + s * e2};
    m.triangles = {{0, 1, 2}, {0, 2, 3}};
    return m;
}

bool same_bits(const std::vector<float>& a, const std::vector<float>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

}  // namespace

TEST(Sensor, KinectV2Parameters) {
    const pk::SensorModel k = pk::kinect_v2_sensor();
    EXPECT_EQ(k.camera.width, 512u);
    EXPECT_EQ(k.camera.height, 424u);
    EXPECT_NEAR(k.camera.horizontal_fov() / kDeg, 70.6, 1e-9);
    EXPECT_NEAR(k.camera.vertical_fov() / kDeg, 60.0, 1e-9);
    EXPECT_FLOAT_EQ(k.min_range, 0.5f);
    EXPECT_FLOAT_EQ(k.max_range, 4.5f);
    // Fankhauser et al.: 1.5 - 0.5 z + 0.3 z^2 [mm] head-on.
    EXPECT_NEAR(k.axial_sigma(1.0, 0.0), 1.3e-3, 1e-12);
    EXPECT_NEAR(k.axial_sigma(4.0, 0.0), 4.3e-3, 1e-12);
    // + 0.1 z^1.5 theta^2 / (pi/2 - theta)^2 [mm]: at 45 deg the fraction is 1.
    EXPECT_NEAR(k.axial_sigma(4.0, 45.0 * kDeg), 4.3e-3 + 0.8e-3, 1e-12);
    EXPECT_GT(k.axial_sigma(2.0, 70 * kDeg), k.axial_sigma(2.0, 30 * kDeg));
    EXPECT_NO_THROW(k.validate());
    EXPECT_EQ(pk::sensor_by_name("kinect2", {}).name, "kinect2");
    EXPECT_THROW((void)pk::sensor_by_name("kinect7", {}), pk::InvalidArgument);
}

TEST(Sensor, IdealSensorReturnsTheCleanImage) {
    const pk::SensorModel ideal =
        pk::ideal_sensor(pk::PinholeCamera::from_vertical_fov(64, 48, 1.0));
    const pk::Mesh m = pk::make_icosphere(3, 0.5f, Eigen::Vector3f(0, 0, 2));
    const pk::DepthImage clean = pk::render_depth(m, ideal.camera, kIdentity);
    const pk::SensorResult r = pk::simulate_sensor(clean, ideal, 7);
    EXPECT_TRUE(same_bits(clean.depth, r.image.depth));
    EXPECT_EQ(clean.triangles, r.image.triangles);
    EXPECT_EQ(r.returns, clean.valid_count());
}

TEST(Sensor, KinectAxialNoiseHasTheModelledSpreadOnAWall) {
    pk::SensorModel k = pk::kinect_v2_sensor();
    k.depth_resolution = 0.0;  // measure the Gaussian alone
    for (const float z : {1.0f, 2.0f, 4.0f}) {
        const pk::SensorResult r = pk::capture_depth(wall(z), k, kIdentity, 42);
        // The optical axis meets the wall head-on; away from it the ray is oblique. Use the
        // central 100 x 100 pixels, where the incidence angle stays below 10 deg.
        double sum = 0.0, sum2 = 0.0, sigma_sum = 0.0;
        std::size_t n = 0;
        for (uint32_t v = 162; v < 262; ++v)
            for (uint32_t u = 206; u < 306; ++u) {
                const Eigen::Vector3d ray = k.camera.ray(u, v);
                const double clean = z;  // the wall is z = const
                const double theta = std::acos(1.0 / ray.norm());
                const float d = r.image.at(v, u);
                ASSERT_FALSE(std::isnan(d));
                const double e = (d - clean) / k.axial_sigma(clean, theta);
                sum += e;
                sum2 += e * e;
                sigma_sum += k.axial_sigma(clean, theta);
                ++n;
            }
        const double mean = sum / static_cast<double>(n);
        const double sd = std::sqrt(sum2 / static_cast<double>(n) - mean * mean);
        EXPECT_NEAR(mean, 0.0, 4.0 / std::sqrt(static_cast<double>(n))) << z;
        EXPECT_NEAR(sd, 1.0, 0.03) << z;  // 10,000 samples: sd of the sd is 0.7%
    }
}

TEST(Sensor, KinectQuantisesToMillimetresAndKeepsItsRange) {
    const pk::SensorModel k = pk::kinect_v2_sensor();
    const pk::SensorResult r = pk::capture_depth(wall(1.2345f), k, kIdentity, 1);
    std::size_t checked = 0;
    for (const float d : r.image.depth) {
        if (std::isnan(d)) continue;
        const double mm = static_cast<double>(d) * 1000.0;
        EXPECT_NEAR(mm, std::round(mm), 1e-3);
        ++checked;
    }
    EXPECT_GT(checked, 100000u);
    EXPECT_EQ(pk::capture_depth(wall(5.0f), k, kIdentity, 1).returns, 0u);
    EXPECT_EQ(pk::capture_depth(wall(0.4f), k, kIdentity, 1).returns, 0u);
    const pk::SensorResult far = pk::capture_depth(wall(5.0f), k, kIdentity, 1);
    EXPECT_EQ(far.out_of_range, static_cast<std::size_t>(512 * 424));
}

TEST(Sensor, GrazingReturnsAreDropped) {
    const pk::SensorModel k = pk::kinect_v2_sensor();
    // Tilted by 85 deg: every ray near the axis meets it beyond 80 deg of incidence.
    const pk::SensorResult steep = pk::capture_depth(wall(2.0f, 85 * kDeg), k, kIdentity, 3);
    EXPECT_GT(steep.grazing, 0u);
    for (uint32_t v = 200; v < 224; ++v)
        for (uint32_t u = 240; u < 272; ++u) EXPECT_TRUE(std::isnan(steep.image.at(v, u)));
    const pk::SensorResult mild = pk::capture_depth(wall(2.0f, 30 * kDeg), k, kIdentity, 3);
    EXPECT_EQ(mild.grazing, 0u);
}

TEST(Sensor, HalfThePixelsAtADepthDiscontinuityDrop) {
    // A ball in front of a wall: its rim pixels neighbour a large depth jump.
    pk::Mesh scene = wall(3.0f);
    const pk::Mesh ball = pk::make_icosphere(4, 0.3f, Eigen::Vector3f(0, 0, 1.5f));
    const int base = static_cast<int>(scene.vertices.size());
    scene.vertices.insert(scene.vertices.end(), ball.vertices.begin(), ball.vertices.end());
    for (const auto& t : ball.triangles) scene.triangles.emplace_back(t.array() + base);
    pk::SensorModel k = pk::kinect_v2_sensor();
    k.max_incidence_angle = std::numbers::pi / 2;  // isolate the edge rule
    const pk::DepthImage clean = pk::render_depth(scene, k.camera, kIdentity, {.normals = true});
    const pk::SensorResult r = pk::simulate_sensor(clean, k, 11);
    // Count the clean pixels with a jumping 4-neighbour.
    std::size_t at_edge = 0;
    for (uint32_t v = 1; v + 1 < clean.height; ++v)
        for (uint32_t u = 1; u + 1 < clean.width; ++u) {
            const float z = clean.at(v, u);
            const float n4[4] = {clean.at(v, u + 1), clean.at(v, u - 1), clean.at(v + 1, u),
                                 clean.at(v - 1, u)};
            for (const float zn : n4)
                if (std::abs(zn - z) > 0.05f * z) {
                    ++at_edge;
                    break;
                }
        }
    ASSERT_GT(at_edge, 200u);
    const double expected = 0.5 * static_cast<double>(at_edge);
    EXPECT_NEAR(static_cast<double>(r.edge), expected, 4.0 * std::sqrt(expected));
}

TEST(Sensor, SeededDeterministicAndThreadIndependent) {
    pk::SensorModel k = pk::kinect_v2_sensor();
    k.lateral_noise = 0.7;
    k.dropout = 0.02;
    const pk::Mesh m = pk::make_icosphere(4, 0.4f, Eigen::Vector3f(0.1f, 0, 1.8f));
    const pk::DepthImage clean = pk::render_depth(m, k.camera, kIdentity, {.normals = true});
    const pk::SensorResult a = pk::simulate_sensor(clean, k, 5, 1);
    const pk::SensorResult b = pk::simulate_sensor(clean, k, 5, 2);
    const pk::SensorResult c = pk::simulate_sensor(clean, k, 6, 2);
    EXPECT_TRUE(same_bits(a.image.depth, b.image.depth));
    EXPECT_EQ(a.image.triangles, b.image.triangles);
    EXPECT_EQ(a.random, b.random);
    EXPECT_FALSE(same_bits(a.image.depth, c.image.depth));
    EXPECT_GT(a.random, 0u);
}

TEST(Sensor, InvalidInputs) {
    const pk::SensorModel k = pk::kinect_v2_sensor();
    const pk::DepthImage small =
        pk::render_depth(pk::Mesh{}, pk::PinholeCamera::from_vertical_fov(10, 10, 1.0), kIdentity);
    EXPECT_THROW((void)pk::simulate_sensor(small, k, 0), pk::InvalidArgument);
    const pk::DepthImage no_normals = pk::render_depth(wall(2.0f), k.camera, kIdentity);
    EXPECT_THROW((void)pk::simulate_sensor(no_normals, k, 0), pk::InvalidArgument);
    pk::SensorModel bad = k;
    bad.edge_dropout = 1.5;
    EXPECT_THROW(bad.validate(), pk::InvalidArgument);
    bad = k;
    bad.max_range = 0.1f;
    EXPECT_THROW(bad.validate(), pk::InvalidArgument);
    bad = k;
    bad.depth_resolution = -1.0;
    EXPECT_THROW((void)pk::capture_depth(wall(2.0f), bad, kIdentity, 0), pk::InvalidArgument);
}
