// SPDX-License-Identifier: BSD-3-Clause
// Uniform-sampling, ISS 3D and Harris 3D key points: closed-form geometry (planes, cube corners),
// brute force, degenerate inputs, parameter checks and equality across thread counts.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <random>
#include <tuple>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/keypoints/harris_3d.hpp"
#include "pointkit/keypoints/iss.hpp"
#include "pointkit/keypoints/uniform_keypoints.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pk = pointkit;

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

pk::PointCloud make_cloud(std::vector<Eigen::Vector3f> pts,
                          std::vector<Eigen::Vector3f> normals = {}) {
    pk::PointCloud c;
    c.positions = std::move(pts);
    c.normals = std::move(normals);
    c.width = static_cast<uint32_t>(c.positions.size());
    c.height = 1;
    return c;
}

/// Surface of the axis-aligned cube [0, side]^3 on a grid of `steps` cells per edge, with
/// outward normals (edge and corner points once, with the normal of the first face found).
pk::PointCloud cube_surface(float side, int steps, float jitter = 0.0f) {
    std::vector<Eigen::Vector3f> pts;
    std::vector<Eigen::Vector3f> normals;
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> noise(-jitter, jitter);
    const float h = side / static_cast<float>(steps);
    for (int i = 0; i <= steps; ++i) {
        for (int j = 0; j <= steps; ++j) {
            for (int k = 0; k <= steps; ++k) {
                const bool on =
                    i == 0 || j == 0 || k == 0 || i == steps || j == steps || k == steps;
                if (!on) continue;
                Eigen::Vector3f p(static_cast<float>(i) * h, static_cast<float>(j) * h,
                                  static_cast<float>(k) * h);
                Eigen::Vector3f n = Eigen::Vector3f::Zero();
                if (i == 0)
                    n.x() = -1;
                else if (i == steps)
                    n.x() = 1;
                else if (j == 0)
                    n.y() = -1;
                else if (j == steps)
                    n.y() = 1;
                else if (k == 0)
                    n.z() = -1;
                else
                    n.z() = 1;
                if (jitter > 0.0f) p += Eigen::Vector3f(noise(rng), noise(rng), noise(rng));
                pts.push_back(p);
                normals.push_back(n);
            }
        }
    }
    return make_cloud(std::move(pts), std::move(normals));
}

std::vector<Eigen::Vector3f> cube_corners(float side) {
    std::vector<Eigen::Vector3f> c;
    for (int m = 0; m < 8; ++m)
        c.emplace_back((m & 1) ? side : 0.0f, (m & 2) ? side : 0.0f, (m & 4) ? side : 0.0f);
    return c;
}

float distance_to_nearest(const Eigen::Vector3f& p, const std::vector<Eigen::Vector3f>& set) {
    float best = std::numeric_limits<float>::infinity();
    for (const auto& q : set) best = std::min(best, (p - q).norm());
    return best;
}

pk::PointCloud plane_grid(int steps, float h) {
    std::vector<Eigen::Vector3f> pts;
    std::vector<Eigen::Vector3f> normals;
    for (int i = 0; i < steps; ++i)
        for (int j = 0; j < steps; ++j) {
            pts.emplace_back(static_cast<float>(i) * h, static_cast<float>(j) * h, 0.0f);
            normals.emplace_back(0.0f, 0.0f, 1.0f);
        }
    return make_cloud(std::move(pts), std::move(normals));
}

// ---------------------------------------------------------------- uniform sampling

TEST(UniformKeypoints, OnePointPerVoxelNearestTheCentre) {
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> u(-0.2f, 0.3f);
    std::vector<Eigen::Vector3f> pts;
    for (int i = 0; i < 3000; ++i) pts.emplace_back(u(rng), u(rng), u(rng));
    pts.emplace_back(kNaN, 0.0f, 0.0f);
    const pk::PointCloud cloud = make_cloud(pts);
    const float leaf = 0.05f;
    const pk::Indices kept = pk::uniform_keypoints(cloud, {.radius = leaf});
    ASSERT_TRUE(std::is_sorted(kept.begin(), kept.end()));
    // Brute force: for every occupied voxel, the nearest point to its centre.
    auto cell = [&](const Eigen::Vector3f& p) {
        return Eigen::Array3i(static_cast<int>(std::floor(p.x() * (1.0f / leaf))),
                              static_cast<int>(std::floor(p.y() * (1.0f / leaf))),
                              static_cast<int>(std::floor(p.z() * (1.0f / leaf))));
    };
    std::map<std::tuple<int, int, int>, std::pair<double, int>> best;
    for (std::size_t i = 0; i + 1 < pts.size(); ++i) {
        const Eigen::Array3i c = cell(pts[i]);
        const Eigen::Vector3f centre = (c.cast<float>() + 0.5f).matrix() * leaf;
        const double d = (pts[i] - centre).cast<double>().squaredNorm();
        const auto key = std::make_tuple(c.x(), c.y(), c.z());
        auto it = best.find(key);
        if (it == best.end() || d < it->second.first) best[key] = {d, static_cast<int>(i)};
    }
    ASSERT_EQ(kept.size(), best.size());
    std::size_t same = 0;
    for (const auto& [key, v] : best)
        if (std::binary_search(kept.begin(), kept.end(), v.second)) ++same;
    // PCL's float arithmetic (with its +1 term) may resolve a few near-ties differently.
    EXPECT_GE(static_cast<double>(same), 0.99 * static_cast<double>(best.size()));
    EXPECT_EQ(kept, pk::uniform_keypoints(cloud, {.radius = leaf, .threads = 1}));
    EXPECT_EQ(kept, pk::uniform_keypoints(cloud, {.radius = leaf, .threads = 2}));
}

TEST(UniformKeypoints, EmptyAndInvalid) {
    EXPECT_TRUE(pk::uniform_keypoints(pk::PointCloud{}).empty());
    EXPECT_TRUE(pk::uniform_keypoints(make_cloud({Eigen::Vector3f(kNaN, kNaN, kNaN)})).empty());
    const pk::PointCloud one = make_cloud({Eigen::Vector3f(1, 2, 3)});
    EXPECT_EQ(pk::uniform_keypoints(one), pk::Indices{0});
    EXPECT_THROW((void)pk::uniform_keypoints(one, {.radius = 0.0f}), pk::InvalidArgument);
    EXPECT_THROW((void)pk::uniform_keypoints(one, {.radius = -1.0f}), pk::InvalidArgument);
    EXPECT_THROW((void)pk::uniform_keypoints(one, {.radius = kNaN}), pk::InvalidArgument);
}

// ---------------------------------------------------------------- ISS

TEST(IssKeypoints, PlaneHasNone) {
    const pk::PointCloud plane = plane_grid(30, 0.01f);
    const pk::KdTree tree(plane);
    const auto r =
        pk::detect_iss_keypoints(plane, tree, {.salient_radius = 0.03f, .non_max_radius = 0.02f});
    EXPECT_TRUE(r.indices.empty());
}

TEST(IssKeypoints, CubeCornersAreKeyPoints) {
    const float side = 0.2f;
    const pk::PointCloud cube = cube_surface(side, 20);
    const pk::KdTree tree(cube);
    const auto r =
        pk::detect_iss_keypoints(cube, tree, {.salient_radius = 0.03f, .non_max_radius = 0.12f});
    ASSERT_FALSE(r.indices.empty());
    ASSERT_EQ(r.indices.size(), r.positions.size());
    ASSERT_EQ(r.indices.size(), r.responses.size());
    // The scatter is most isotropic where three faces meet: every key point is near a corner,
    // and every corner has one.
    for (const auto& p : r.positions) EXPECT_LT(distance_to_nearest(p, cube_corners(side)), 0.05f);
    for (const auto& c : cube_corners(side)) EXPECT_LT(distance_to_nearest(c, r.positions), 0.05f);
    for (const float v : r.responses) EXPECT_GT(v, 0.0f);
}

TEST(IssKeypoints, ThreadsNaNAndBorders) {
    pk::PointCloud cube = cube_surface(0.2f, 20, 0.002f);
    cube.positions[5] = Eigen::Vector3f(kNaN, kNaN, kNaN);
    const pk::KdTree tree(cube);
    const pk::IssParams p{.salient_radius = 0.03f, .non_max_radius = 0.02f, .threads = 1};
    pk::IssParams p2 = p;
    p2.threads = 2;
    const auto a = pk::detect_iss_keypoints(cube, tree, p);
    const auto b = pk::detect_iss_keypoints(cube, tree, p2);
    EXPECT_EQ(a.indices, b.indices);
    EXPECT_EQ(a.responses, b.responses);
    EXPECT_FALSE(a.indices.empty());
    for (const int i : a.indices) EXPECT_NE(i, 5);
    // A closed smooth surface has no border: border removal changes nothing.
    std::vector<Eigen::Vector3f> sphere;
    const int count = 4000;
    for (int i = 0; i < count; ++i) {  // Fibonacci sphere, radius 0.1 m
        const float z = 1.0f - 2.0f * (static_cast<float>(i) + 0.5f) / count;
        const float rho = std::sqrt(1.0f - z * z);
        const float phi = 2.399963f * static_cast<float>(i);
        sphere.emplace_back(rho * std::cos(phi), rho * std::sin(phi), z);
    }
    std::vector<Eigen::Vector3f> radial = sphere;
    for (auto& q : sphere) q *= 0.1f;
    const pk::PointCloud ball = make_cloud(sphere, radial);
    const pk::KdTree btree(ball);
    pk::IssParams pb{.salient_radius = 0.02f, .non_max_radius = 0.015f};
    const auto plain = pk::detect_iss_keypoints(ball, btree, pb);
    pb.border_radius = 0.015f;
    EXPECT_EQ(pk::detect_iss_keypoints(ball, btree, pb).indices, plain.indices);
    // An open patch: its rim is a border; no key point survives within the border radius of it.
    const pk::PointCloud plane = plane_grid(20, 0.01f);
    const pk::KdTree ptree(plane);
    const auto rim = pk::detect_iss_keypoints(
        plane, ptree, {.salient_radius = 0.03f, .non_max_radius = 0.02f, .border_radius = 0.015f});
    EXPECT_TRUE(rim.indices.empty());
}

TEST(IssKeypoints, InvalidParameters) {
    const pk::PointCloud cube = cube_surface(0.2f, 5);
    const pk::KdTree tree(cube);
    EXPECT_THROW((void)pk::detect_iss_keypoints(cube, tree, {}), pk::InvalidArgument);
    EXPECT_THROW((void)pk::detect_iss_keypoints(cube, tree, {.salient_radius = 0.03f}),
                 pk::InvalidArgument);
    EXPECT_THROW((void)pk::detect_iss_keypoints(
                     cube, tree, {.salient_radius = 0.03f, .non_max_radius = 0.02f, .gamma_21 = 0}),
                 pk::InvalidArgument);
    EXPECT_THROW(
        (void)pk::detect_iss_keypoints(
            cube, tree, {.salient_radius = 0.03f, .non_max_radius = 0.02f, .min_neighbors = 0}),
        pk::InvalidArgument);
    pk::PointCloud bare = cube;
    bare.normals.clear();
    EXPECT_THROW(
        (void)pk::detect_iss_keypoints(
            bare, tree, {.salient_radius = 0.03f, .non_max_radius = 0.02f, .border_radius = 0.02f}),
        pk::InvalidArgument);
    const pk::PointCloud other = plane_grid(3, 0.01f);
    EXPECT_THROW((void)pk::detect_iss_keypoints(other, tree,
                                                {.salient_radius = 0.03f, .non_max_radius = 0.02f}),
                 pk::InvalidArgument);
    const pk::PointCloud empty;
    const pk::KdTree etree(empty);
    EXPECT_TRUE(
        pk::detect_iss_keypoints(empty, etree, {.salient_radius = 0.03f, .non_max_radius = 0.02f})
            .indices.empty());
}

// ---------------------------------------------------------------- Harris 3D

TEST(HarrisKeypoints, PlaneResponseIsZero) {
    const pk::PointCloud plane = plane_grid(10, 0.01f);
    const pk::KdTree tree(plane);
    for (const auto method : {pk::HarrisResponse::kHarris, pk::HarrisResponse::kNoble,
                              pk::HarrisResponse::kLowe, pk::HarrisResponse::kTomasi}) {
        const auto r = pk::detect_harris_keypoints(
            plane, tree, {.radius = 0.02f, .method = method, .non_max_suppression = false});
        ASSERT_EQ(r.indices.size(), plane.size());
        // C = n n^T: det = 0, trace = 1, smallest eigenvalue 0.
        for (const float v : r.responses) EXPECT_NEAR(v, 0.0f, 1e-6f);
    }
}

TEST(HarrisKeypoints, TomasiFindsCubeCorners) {
    const float side = 0.2f;
    const pk::PointCloud cube = cube_surface(side, 20);
    const pk::KdTree tree(cube);
    const auto r = pk::detect_harris_keypoints(cube, tree,
                                               {.radius = 0.03f,
                                                .method = pk::HarrisResponse::kTomasi,
                                                .threshold = 1e-3f,
                                                .refine = false});
    ASSERT_FALSE(r.indices.empty());
    // Only where three faces meet do the normals span 3-D (smallest eigenvalue > 0).
    for (const auto& p : r.positions) EXPECT_LT(distance_to_nearest(p, cube_corners(side)), 0.03f);
    for (const auto& c : cube_corners(side)) EXPECT_LT(distance_to_nearest(c, r.positions), 0.03f);
    // Refinement moves the corner to the intersection of the three tangent planes.
    const auto refined = pk::detect_harris_keypoints(cube, tree,
                                                     {.radius = 0.03f,
                                                      .method = pk::HarrisResponse::kTomasi,
                                                      .threshold = 1e-3f,
                                                      .refine = true});
    ASSERT_EQ(refined.indices, r.indices);
    for (const auto& p : refined.positions)
        EXPECT_LT(distance_to_nearest(p, cube_corners(side)), 1e-4f);
}

TEST(HarrisKeypoints, ThreadsComputedNormalsAndNaN) {
    pk::PointCloud cube = cube_surface(0.2f, 20, 0.002f);
    cube.positions[3] = Eigen::Vector3f(kNaN, 0.0f, 0.0f);
    pk::PointCloud bare = cube;
    bare.normals.clear();
    const pk::KdTree tree(bare);
    for (const auto method :
         {pk::HarrisResponse::kHarris, pk::HarrisResponse::kNoble, pk::HarrisResponse::kLowe,
          pk::HarrisResponse::kTomasi, pk::HarrisResponse::kCurvature}) {
        const auto a = pk::detect_harris_keypoints(
            bare, tree, {.radius = 0.02f, .method = method, .threads = 1});
        const auto b = pk::detect_harris_keypoints(
            bare, tree, {.radius = 0.02f, .method = method, .threads = 2});
        EXPECT_EQ(a.indices, b.indices);
        EXPECT_EQ(a.responses, b.responses);
        for (std::size_t k = 0; k < a.positions.size(); ++k)
            EXPECT_EQ(a.positions[k], b.positions[k]);
        EXPECT_FALSE(a.indices.empty());
        for (const int i : a.indices) EXPECT_NE(i, 3);
    }
    // Curvature from a cloud with normals but no curvatures: nothing to respond with.
    EXPECT_THROW((void)pk::detect_harris_keypoints(
                     cube, tree, {.radius = 0.02f, .method = pk::HarrisResponse::kCurvature}),
                 pk::InvalidArgument);
}

TEST(HarrisKeypoints, InvalidParameters) {
    const pk::PointCloud cube = cube_surface(0.2f, 5);
    const pk::KdTree tree(cube);
    EXPECT_THROW((void)pk::detect_harris_keypoints(cube, tree, {.radius = 0.0f}),
                 pk::InvalidArgument);
    EXPECT_THROW((void)pk::detect_harris_keypoints(cube, tree, {.radius = kNaN}),
                 pk::InvalidArgument);
    EXPECT_THROW((void)pk::detect_harris_keypoints(cube, tree, {.threshold = kNaN}),
                 pk::InvalidArgument);
    EXPECT_THROW((void)pk::detect_harris_keypoints(cube, tree,
                                                   {.method = static_cast<pk::HarrisResponse>(9)}),
                 pk::InvalidArgument);
    const pk::PointCloud empty;
    const pk::KdTree etree(empty);
    EXPECT_TRUE(pk::detect_harris_keypoints(empty, etree).indices.empty());
}

}  // namespace
