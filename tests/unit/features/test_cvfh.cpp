// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/features/cvfh.hpp"
#include "pointkit/features/normals.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pk = pointkit;

namespace {

/// Two perpendicular 0.2 x 0.2 m plates meeting along an edge (an open "L"), 5 mm grid, with
/// PCA normals (r = 15 mm) facing the camera at the origin; the plates are 0.6-0.8 m away.
pk::PointCloud l_shape() {
    pk::PointCloud c;
    constexpr float kStep = 0.005f;
    for (int i = 0; i < 40; ++i)
        for (int j = 0; j < 40; ++j) {
            const float a = static_cast<float>(i) * kStep, b = static_cast<float>(j) * kStep;
            c.positions.emplace_back(a - 0.1f, b - 0.1f, 0.8f);             // plate facing -z
            if (i > 0) c.positions.emplace_back(0.1f, b - 0.1f, 0.8f - a);  // plate facing -x
        }
    c.width = static_cast<uint32_t>(c.size());
    return pk::with_normals(c, {.radius = 0.015f, .viewpoint = Eigen::Vector3f::Zero()});
}

TEST(Cvfh, OneRegionPerPlate) {
    const pk::PointCloud c = l_shape();
    const pk::CvfhResult r = pk::compute_cvfh(c);
    ASSERT_EQ(r.descriptors.rows(), 2u);
    ASSERT_EQ(r.centroids.size(), 2u);
    ASSERT_EQ(r.regions.size(), 2u);
    EXPECT_EQ(r.invalid, 0u);
    // The regions are the plates without their edge (high curvature there).
    bool saw_z = false, saw_x = false;
    for (std::size_t k = 0; k < 2; ++k) {
        const Eigen::Vector3f& n = r.normals[k];
        EXPECT_NEAR(n.norm(), 1.0f, 1e-5f);
        if (std::fabs(n.z()) > 0.99f) {
            saw_z = true;
            EXPECT_LT(n.z(), 0.0f);  // facing the camera
            EXPECT_NEAR(r.centroids[k].z(), 0.8f, 1e-3f);
        } else if (std::fabs(n.x()) > 0.99f) {
            saw_x = true;
            EXPECT_NEAR(r.centroids[k].x(), 0.1f, 1e-3f);
        }
        EXPECT_GT(r.regions[k].size(), 1000u);
        EXPECT_LT(r.regions[k].size(), 1600u);
    }
    EXPECT_TRUE(saw_z && saw_x);
    // Each row is the whole cluster's VFH about its region: distances normalised, counts
    // (no bin normalisation), so every histogram sums to the number of points.
    for (std::size_t k = 0; k < 2; ++k) {
        float s = 0.0f;
        for (int b = 180; b < pk::kVfhSize; ++b)
            s += r.descriptors.row(k)[static_cast<std::size_t>(b)];
        EXPECT_FLOAT_EQ(s, static_cast<float>(c.size()));
    }
}

TEST(Cvfh, RowsAreVfhAboutTheRegions) {
    const pk::PointCloud c = l_shape();
    const pk::CvfhResult r = pk::compute_cvfh(c, {.normalize_bins = true});
    for (std::size_t k = 0; k < r.descriptors.rows(); ++k) {
        pk::VfhParams p;
        p.normalize_distances = true;
        p.size_component = true;
        p.centroid = r.centroids[k];
        p.normal = r.normals[k];
        p.viewpoint = Eigen::Vector3f::Zero();
        const auto v = pk::compute_vfh(c, p);
        for (int b = 0; b < pk::kVfhSize; ++b)
            EXPECT_EQ(r.descriptors.row(k)[static_cast<std::size_t>(b)],
                      v.descriptors.row(0)[static_cast<std::size_t>(b)]);
    }
}

TEST(Cvfh, FallbackAndThreads) {
    const pk::PointCloud c = l_shape();
    // More points required than the cloud has: one VFH about the centroid.
    const pk::CvfhResult f = pk::compute_cvfh(c, {.min_points = 100000});
    ASSERT_EQ(f.descriptors.rows(), 1u);
    EXPECT_EQ(f.regions[0].size(), c.size());
    const pk::CvfhResult a = pk::compute_cvfh(c, {.threads = 1});
    const pk::CvfhResult b = pk::compute_cvfh(c, {.threads = 2});
    EXPECT_EQ(a.descriptors.data, b.descriptors.data);
    EXPECT_EQ(a.regions, b.regions);
    // Indices select a sub-cluster: one plate only.
    std::vector<int> plate;
    for (int i = 0; i < static_cast<int>(c.size()); ++i)
        if (std::fabs(c.positions[static_cast<std::size_t>(i)].z() - 0.8f) < 1e-6f &&
            c.positions[static_cast<std::size_t>(i)].x() < 0.09f)
            plate.push_back(i);
    EXPECT_EQ(pk::compute_cvfh(c, {}, plate).descriptors.rows(), 1u);
}

TEST(Cvfh, DegenerateAndErrors) {
    EXPECT_EQ(pk::compute_cvfh(pk::PointCloud{}).invalid, 1u);
    pk::PointCloud c = l_shape();
    pk::PointCloud no_curv = c;
    no_curv.curvatures.clear();
    EXPECT_THROW((void)pk::compute_cvfh(no_curv), pk::InvalidArgument);
    EXPECT_THROW((void)pk::compute_cvfh(c, {.cluster_tolerance = 0.0f}), pk::InvalidArgument);
    EXPECT_THROW((void)pk::compute_cvfh(c, {.min_points = 0}), pk::InvalidArgument);
    EXPECT_THROW((void)pk::compute_cvfh(c, {.eps_angle = NAN}), pk::InvalidArgument);
}

}  // namespace

namespace {

TEST(OurCvfh, FramesAndShapeDistribution) {
    const pk::PointCloud c = l_shape();
    const pk::OurCvfhResult r = pk::compute_our_cvfh(c);
    ASSERT_EQ(r.region_axes.size(), 2u);
    std::size_t frames = 0;
    for (const int a : r.region_axes) {
        EXPECT_TRUE(a == 1 || a == 2 || a == 4) << a;
        frames += static_cast<std::size_t>(a);
    }
    ASSERT_EQ(r.descriptors.rows(), frames);
    ASSERT_EQ(r.transforms.size(), frames);
    for (std::size_t k = 0; k < frames; ++k) {
        EXPECT_TRUE(r.valid_transforms[k]);
        // Orthonormal axes; PCL builds y = x cross z, so the frame is a reflection (det -1).
        const Eigen::Matrix3f R = r.transforms[k].block<3, 3>(0, 0);
        EXPECT_LT((R * R.transpose() - Eigen::Matrix3f::Identity()).cwiseAbs().maxCoeff(), 1e-4f);
        EXPECT_NEAR(R.determinant(), -1.0f, 1e-4f);
        // The octant distribution (bins 135..238) holds one unit per point (counts mode).
        float s = 0.0f;
        for (int b = 135; b < 239; ++b) s += r.descriptors.row(k)[static_cast<std::size_t>(b)];
        EXPECT_NEAR(s, static_cast<float>(c.size()), 1e-2f * static_cast<float>(c.size()));
    }
    // Thread count does not matter.
    pk::OurCvfhParams one;
    one.cvfh.threads = 1;
    pk::OurCvfhParams two;
    two.cvfh.threads = 2;
    EXPECT_EQ(pk::compute_our_cvfh(c, one).descriptors.data,
              pk::compute_our_cvfh(c, two).descriptors.data);
    // No region: the VFH fallback with an invalid frame.
    pk::OurCvfhParams none;
    none.cvfh.min_points = 1000000;
    const auto f = pk::compute_our_cvfh(c, none);
    ASSERT_EQ(f.descriptors.rows(), 1u);
    EXPECT_FALSE(f.valid_transforms[0]);
    EXPECT_EQ(pk::compute_our_cvfh(pk::PointCloud{}).invalid, 1u);
}

/// CVFH's regions as pcl::CVFHEstimation grows them: a breadth-first search per seed over
/// k-d tree radius searches among the low-curvature points, with their recomputed normals.
std::vector<pk::Indices> bfs_regions(const pk::PointCloud& c, const pk::CvfhParams& p) {
    std::vector<int> filtered;
    pk::PointCloud f;
    for (std::size_t i = 0; i < c.size(); ++i) {
        if (c.curvatures[i] > p.curvature_threshold) continue;
        filtered.push_back(static_cast<int>(i));
        f.positions.push_back(c.positions[i]);
    }
    const pk::KdTree tree(f);
    f.normals = pk::compute_normals(
                    f, tree,
                    {.radius = p.normal_radius, .viewpoint = Eigen::Vector3f::Zero(), .threads = 1})
                    .normals;
    std::vector<char> done(f.size(), 0);
    std::vector<pk::Indices> regions;
    pk::Indices nn;
    std::vector<float> d2;
    for (std::size_t i = 0; i < f.size(); ++i) {
        if (done[i]) continue;
        done[i] = 1;
        if (!pk::is_finite(f.normals[i])) continue;
        std::vector<int> queue{static_cast<int>(i)};
        for (std::size_t q = 0; q < queue.size(); ++q) {
            const auto seed = static_cast<std::size_t>(queue[q]);
            tree.radius(f.positions[seed], p.cluster_tolerance, nn, d2);
            for (const int j : nn) {
                const auto u = static_cast<std::size_t>(j);
                if (done[u]) continue;
                const Eigen::Vector3f& a = f.normals[seed];
                const Eigen::Vector3f& b = f.normals[u];
                const float dot = a.x() * b.x() + (a.y() * b.y() + a.z() * b.z());
                if (std::acos(static_cast<double>(dot)) < p.eps_angle) {
                    done[u] = 1;
                    queue.push_back(j);
                }
            }
        }
        if (queue.size() < static_cast<std::size_t>(p.min_points)) continue;
        std::sort(queue.begin(), queue.end());
        pk::Indices r;
        for (const int k : queue) r.push_back(filtered[static_cast<std::size_t>(k)]);
        regions.push_back(std::move(r));
    }
    return regions;
}

TEST(Cvfh, GridRegionGrowingIsTheSearchPerSeed) {
    // Noisy creased sheets on a lattice of half the tolerance (pairs at exactly the tolerance,
    // points on voxel faces), far from the origin too, and beyond the grid's key range.
    std::mt19937 rng(5);
    std::normal_distribution<float> g(0.0f, 1.0f);
    for (const float offset : {0.0f, -3.7f, 20000.0f}) {
        pk::PointCloud c;
        for (int i = 0; i < 60; ++i)
            for (int j = 0; j < 50; ++j) {
                const float x = 0.0075f * static_cast<float>(i) - 0.2f + offset;
                const float y = 0.0075f * static_cast<float>(j) - 0.2f;
                const float z = 0.7f + 0.3f * std::fabs(0.0075f * static_cast<float>(i - 30)) +
                                0.1f * std::sin(40.0f * y) + 0.002f * g(rng);
                c.positions.emplace_back(x, y, z);
            }
        c.width = static_cast<uint32_t>(c.size());
        c = pk::with_normals(c, {.radius = 0.02f, .viewpoint = Eigen::Vector3f::Zero()});
        for (const float eps : {0.05f, 0.125f}) {
            const pk::CvfhParams p{.curvature_threshold = 0.05f,
                                   .cluster_tolerance = 0.015f,
                                   .eps_angle = eps,
                                   .min_points = 5,
                                   .normal_radius = 0.012f,
                                   .threads = 2};
            const auto want = bfs_regions(c, p);
            const pk::CvfhResult got = pk::compute_cvfh(c, p);
            if (want.empty()) continue;
            ASSERT_GT(want.size(), 1u) << "offset " << offset << " eps " << eps;
            ASSERT_EQ(got.regions.size(), want.size()) << "offset " << offset << " eps " << eps;
            for (std::size_t r = 0; r < want.size(); ++r)
                EXPECT_EQ(got.regions[r], want[r]) << "offset " << offset << " region " << r;
        }
    }
}

}  // namespace
