// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "pointkit/core/error.hpp"
#include "pointkit/surface/grid_projection.hpp"
#include "pointkit/surface/mesh_check.hpp"

namespace pointkit {
namespace {

constexpr double kPi = 3.14159265358979323846;

/// Fibonacci points on a sphere of `radius` around `centre`, outward normals.
PointCloud sphere(int n, float radius, const Eigen::Vector3f& centre = Eigen::Vector3f::Zero()) {
    PointCloud c;
    const double golden = kPi * (3.0 - std::sqrt(5.0));
    for (int i = 0; i < n; ++i) {
        const double z = 1.0 - 2.0 * (i + 0.5) / n;
        const double r = std::sqrt(1.0 - z * z);
        const double phi = golden * i;
        const Eigen::Vector3f u(static_cast<float>(r * std::cos(phi)),
                                static_cast<float>(r * std::sin(phi)), static_cast<float>(z));
        c.positions.push_back(centre + radius * u);
        c.normals.push_back(u);
    }
    c.width = static_cast<uint32_t>(n);
    return c;
}

// Closed form: 20,000 points on a sphere of radius 0.1 m, 5 mm cells: every vertex within 1% of
// the radius, the quads close the sphere (each edge shared by two quads), all facing outwards.
TEST(GridProjection, SphereVerticesOnTheSurfaceAndOutward) {
    const Eigen::Vector3f centre(0.013f, -0.021f, 0.037f);
    const PointCloud cloud = sphere(20000, 0.1f, centre);
    const GridProjectionResult r = grid_projection(cloud, {.resolution = 0.005, .padding_size = 2});
    ASSERT_GT(r.quads.size(), 1000u);
    EXPECT_EQ(r.mesh.triangles.size(), 2 * r.quads.size());
    double worst = 0.0;
    for (const auto& v : r.mesh.vertices)
        worst = std::max(worst, std::abs(static_cast<double>((v - centre).norm()) - 0.1));
    EXPECT_LT(worst, 0.001) << "largest radial error " << worst;
    // Every quad that is not degenerate faces away from the centre.
    std::size_t inward = 0;
    std::size_t degenerate = 0;
    for (const auto& q : r.quads) {
        const Eigen::Vector3f a = r.mesh.vertices[static_cast<std::size_t>(q[0])];
        const Eigen::Vector3f b = r.mesh.vertices[static_cast<std::size_t>(q[1])];
        const Eigen::Vector3f c = r.mesh.vertices[static_cast<std::size_t>(q[2])];
        const Eigen::Vector3f d = r.mesh.vertices[static_cast<std::size_t>(q[3])];
        const Eigen::Vector3f n = (c - a).cross(d - b);
        if (n.norm() < 1e-8f) {
            ++degenerate;
            continue;
        }
        if (n.dot((a + b + c + d) / 4.0f - centre) <= 0.0f) ++inward;
    }
    EXPECT_EQ(inward, 0u);
    EXPECT_LT(degenerate, r.quads.size() / 100);

    const MeshCheckResult chk = check_mesh(r.mesh);
    EXPECT_TRUE(chk.watertight);
    EXPECT_EQ(chk.genus, 0);
    EXPECT_EQ(r.removed, 0u);
    EXPECT_GT(chk.volume, 0.0);
    const double sphere_volume = 4.0 / 3.0 * kPi * 1e-3;
    EXPECT_NEAR(chk.volume, sphere_volume, 0.03 * sphere_volume);
}

TEST(GridProjection, OrientFalseKeepsPclOrder) {
    const PointCloud cloud = sphere(5000, 0.1f);
    const GridProjectionResult a = grid_projection(cloud, {.resolution = 0.01, .padding_size = 2});
    const GridProjectionResult b =
        grid_projection(cloud, {.resolution = 0.01, .padding_size = 2, .orient = false});
    ASSERT_EQ(a.quads.size(), b.quads.size());
    EXPECT_EQ(a.removed, 0u);
    EXPECT_GT(a.flipped, 0u);
    EXPECT_EQ(b.flipped, 0u);
    // The same quads; a flip keeps the first and third corners and swaps the others.
    std::size_t flipped = 0;
    for (std::size_t i = 0; i < a.quads.size(); ++i) {
        auto va = [&](int k) { return a.mesh.vertices[static_cast<std::size_t>(a.quads[i][k])]; };
        auto vb = [&](int k) { return b.mesh.vertices[static_cast<std::size_t>(b.quads[i][k])]; };
        EXPECT_EQ(va(0), vb(0));
        EXPECT_EQ(va(2), vb(2));
        flipped += va(1) == vb(1) ? 0 : 1;
    }
    EXPECT_EQ(flipped, a.flipped);
}

TEST(GridProjection, SameResultForAnyThreadCount) {
    const PointCloud cloud = sphere(8000, 0.1f);
    const GridProjectionResult a =
        grid_projection(cloud, {.resolution = 0.008, .padding_size = 2, .threads = 1});
    const GridProjectionResult b =
        grid_projection(cloud, {.resolution = 0.008, .padding_size = 2, .threads = 2});
    ASSERT_EQ(a.quads.size(), b.quads.size());
    ASSERT_EQ(a.mesh.vertices.size(), b.mesh.vertices.size());
    for (std::size_t i = 0; i < a.quads.size(); ++i) EXPECT_EQ(a.quads[i], b.quads[i]);
    for (std::size_t i = 0; i < a.mesh.vertices.size(); ++i)
        EXPECT_EQ(a.mesh.vertices[i], b.mesh.vertices[i]);
}

// A cloud larger than the unit box is scaled into it (PCL's behaviour): the same shape scaled
// by 10 with the same resolution gives the same quads, ten times larger.
TEST(GridProjection, LargeCloudsAreScaledIntoTheUnitBox) {
    PointCloud small = sphere(5000, 0.1f);
    PointCloud big = small;
    for (auto& p : big.positions) p *= 50.0f;  // bounding box 10 > 1
    const float side = 10.0f;
    for (auto& p : small.positions) p *= 50.0f / side;  // the scaled-down copy: box 1
    const GridProjectionResult a = grid_projection(big, {.resolution = 0.1, .padding_size = 2});
    const GridProjectionResult b =
        grid_projection(small, {.resolution = 0.1, .padding_size = 2, .scale_to_unit_box = false});
    EXPECT_NEAR(a.scale_factor, side, 0.01);
    EXPECT_EQ(b.scale_factor, 1.0);
    ASSERT_GT(b.quads.size(), 100u);
    EXPECT_NEAR(static_cast<double>(a.quads.size()), static_cast<double>(b.quads.size()),
                0.01 * static_cast<double>(b.quads.size()));
}

TEST(GridProjection, NonFinitePointsAreIgnored) {
    PointCloud clean = sphere(5000, 0.1f);
    PointCloud dirty = clean;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    dirty.positions.insert(dirty.positions.begin() + 10, Eigen::Vector3f(nan, 0.0f, 0.0f));
    dirty.normals.insert(dirty.normals.begin() + 10, Eigen::Vector3f(0.0f, 0.0f, 1.0f));
    dirty.positions.insert(dirty.positions.begin() + 20, Eigen::Vector3f(0.2f, 0.2f, 0.2f));
    dirty.normals.insert(dirty.normals.begin() + 20, Eigen::Vector3f(nan, nan, nan));
    dirty.width = static_cast<uint32_t>(dirty.positions.size());
    const GridProjectionResult a = grid_projection(clean, {.resolution = 0.01, .padding_size = 2});
    const GridProjectionResult b = grid_projection(dirty, {.resolution = 0.01, .padding_size = 2});
    ASSERT_EQ(a.quads.size(), b.quads.size());
    for (std::size_t i = 0; i < a.mesh.vertices.size(); ++i)
        EXPECT_EQ(a.mesh.vertices[i], b.mesh.vertices[i]);
}

TEST(GridProjection, DegenerateInputs) {
    EXPECT_TRUE(grid_projection(PointCloud{}).mesh.empty());
    PointCloud few = sphere(5, 0.1f);
    EXPECT_TRUE(grid_projection(few, {.resolution = 0.01}).mesh.empty());
}

TEST(GridProjection, RejectsBadInput) {
    const PointCloud cloud = sphere(100, 0.1f);
    EXPECT_THROW((void)grid_projection(cloud, {.resolution = 0.0}), InvalidArgument);
    EXPECT_THROW((void)grid_projection(cloud, {.resolution = -1.0}), InvalidArgument);
    EXPECT_THROW((void)grid_projection(cloud, {.padding_size = 0}), InvalidArgument);
    EXPECT_THROW((void)grid_projection(cloud, {.nearest_neighbors = 0}), InvalidArgument);
    EXPECT_THROW((void)grid_projection(cloud, {.max_binary_search_level = -1}), InvalidArgument);
    EXPECT_THROW((void)grid_projection(cloud, {.resolution = 1e-9}), InvalidArgument);
    PointCloud no_normals = cloud;
    no_normals.normals.clear();
    EXPECT_THROW((void)grid_projection(no_normals), InvalidArgument);
}

TEST(GridProjection, ProgressCanCancel) {
    const PointCloud cloud = sphere(2000, 0.1f);
    const ProgressCallback stop = [](double, std::string_view) { return false; };
    EXPECT_THROW((void)grid_projection(cloud, {.resolution = 0.01, .progress = &stop}), Cancelled);
}

}  // namespace
}  // namespace pointkit
