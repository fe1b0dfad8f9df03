// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>
#include <random>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/features/grsd.hpp"
#include "pointkit/features/rsd.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pk = pointkit;

namespace {

pk::PointCloud plane(float size = 0.2f, float step = 0.002f) {
    pk::PointCloud c;
    const int n = static_cast<int>(size / step);
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            c.positions.emplace_back(static_cast<float>(i) * step + 0.0003f,
                                     static_cast<float>(j) * step + 0.0007f, 0.5f);
            c.normals.emplace_back(0.0f, 0.0f, 1.0f);
        }
    c.width = static_cast<uint32_t>(c.size());
    return c;
}

/// Uniform points on the sphere of radius r with exact normals (seeded).
pk::PointCloud sphere(float r, int n, unsigned seed = 2) {
    std::mt19937 rng(seed);
    std::normal_distribution<float> g(0.0f, 1.0f);
    pk::PointCloud c;
    for (int i = 0; i < n; ++i) {
        Eigen::Vector3f d(g(rng), g(rng), g(rng));
        d.normalize();
        c.positions.push_back(r * d);
        c.normals.push_back(d);
    }
    c.width = static_cast<uint32_t>(c.size());
    return c;
}

/// Points on the cylinder x^2 + y^2 = r^2, |z| < 0.1, exact normals.
pk::PointCloud cylinder(float r, int n, unsigned seed = 4) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    pk::PointCloud c;
    for (int i = 0; i < n; ++i) {
        const float a = 2.0f * std::numbers::pi_v<float> * u(rng);
        c.positions.emplace_back(r * std::cos(a), r * std::sin(a), 0.2f * u(rng) - 0.1f);
        c.normals.emplace_back(std::cos(a), std::sin(a), 0.0f);
    }
    c.width = static_cast<uint32_t>(c.size());
    return c;
}

TEST(Rsd, PlaneSphereCylinder) {
    const pk::RsdParams p{.radius = 0.02f};
    {
        const pk::PointCloud c = plane();
        const pk::KdTree t(c);
        const auto r = pk::compute_rsd(c, c, t, p);
        // No curvature: both radii are the cap, corrected by 1.1 and 0.9.
        const auto row = r.radii.row(c.size() / 2 + 50);
        EXPECT_NEAR(row[0], 0.18f, 1e-6f);
        EXPECT_NEAR(row[1], 0.22f, 1e-6f);
    }
    {
        const pk::PointCloud c = sphere(0.05f, 20000);
        const pk::KdTree t(c);
        const auto r = pk::compute_rsd(c, c, t, p);
        double lo = 0, hi = 0;
        for (std::size_t i = 0; i < c.size(); ++i) {
            lo += r.radii.row(i)[0];
            hi += r.radii.row(i)[1];
        }
        lo /= static_cast<double>(c.size());
        hi /= static_cast<double>(c.size());
        // d = r a on a sphere: both radii ~ r, bracketing it after PCL's 1.1 / 0.9 correction.
        EXPECT_NEAR(lo, 0.05, 0.015);
        EXPECT_NEAR(hi, 0.05, 0.015);
        EXPECT_LT(lo, 0.05);
        EXPECT_GT(hi, 0.05);
    }
    {
        const pk::PointCloud c = cylinder(0.04f, 20000);
        const pk::KdTree t(c);
        const auto r = pk::compute_rsd(c, c, t, p);
        double lo = 0, hi = 0;
        for (std::size_t i = 0; i < c.size(); ++i) {
            lo += r.radii.row(i)[0];
            hi += r.radii.row(i)[1];
        }
        lo /= static_cast<double>(c.size());
        hi /= static_cast<double>(c.size());
        EXPECT_NEAR(lo, 0.04, 0.01);  // across the axis
        EXPECT_GT(hi, 0.15);          // along it: flat
    }
}

TEST(Rsd, HistogramsThreadsAndEdgeCases) {
    const pk::PointCloud c = sphere(0.05f, 3000);
    const pk::KdTree t(c);
    const auto a = pk::compute_rsd(
        c, c, t, {.radius = 0.02f, .subdivisions = 17, .save_histograms = true, .threads = 1});
    const auto b = pk::compute_rsd(
        c, c, t, {.radius = 0.02f, .subdivisions = 17, .save_histograms = true, .threads = 2});
    EXPECT_EQ(a.radii.data, b.radii.data);
    EXPECT_EQ(a.histograms.data, b.histograms.data);
    ASSERT_EQ(a.histograms.dim, 289);
    // Each histogram counts the neighbours but the reference point.
    pk::Indices nn;
    std::vector<float> d2;
    const int k = t.radius(c.positions[7], 0.02f, nn, d2);
    float s = 0;
    for (const float v : a.histograms.row(7)) s += v;
    EXPECT_EQ(s, static_cast<float>(k - 1));
    // Isolated point: (0, 0); NaN query: NaN row.
    pk::PointCloud q;
    q.positions.emplace_back(5.0f, 5.0f, 5.0f);
    q.positions.emplace_back(NAN, 0.0f, 0.0f);
    q.width = 2;
    const auto r = pk::compute_rsd(q, c, t, {.radius = 0.02f});
    EXPECT_EQ(r.radii.row(0)[0], 0.0f);
    EXPECT_EQ(r.radii.row(0)[1], 0.0f);
    EXPECT_FALSE(r.radii.is_valid(1));
    EXPECT_EQ(r.invalid, 1u);
    EXPECT_THROW((void)pk::compute_rsd(c, c, t, {.radius = -1.0f}), pk::InvalidArgument);
    EXPECT_THROW((void)pk::compute_rsd(c, c, t, {.subdivisions = 0}), pk::InvalidArgument);
    EXPECT_THROW((void)pk::compute_rsd(c, q, t), pk::InvalidArgument);  // tree not over surface
}

TEST(Grsd, PlaneIsAllPlaneTransitions) {
    const pk::PointCloud c = plane();
    const pk::KdTree t(c);
    const auto r = pk::compute_grsd(c, t, {.width = 0.01f});
    const auto h = r.descriptors.row(0);
    ASSERT_EQ(h.size(), static_cast<std::size_t>(pk::kGrsdSize));
    // Bin of (1, 1) is 6, of (1, 5) is 10; the border cells see more curvature, which RSD
    // reads as a plane anyway here (exact normals).
    float total = 0;
    for (const float v : h) total += v;
    EXPECT_GT(h[6], 0.0f);
    EXPECT_GT(h[10], 0.0f);
    EXPECT_EQ(h[6] + h[10], total);
    // 20 x 20 voxels, 26 neighbours each; the diagonal counts twice.
    EXPECT_EQ(h[10] + h[6] / 2, 400.0f * 26.0f);
    EXPECT_EQ(pk::compute_grsd(pk::PointCloud{}, pk::KdTree(pk::PointCloud{})).invalid, 1u);
    EXPECT_THROW((void)pk::compute_grsd(c, t, {.width = 0.0f}), pk::InvalidArgument);
    EXPECT_EQ(pk::rsd_surface_type(0.18f, 0.22f), pk::RsdSurfaceType::kPlane);
    EXPECT_EQ(pk::rsd_surface_type(0.04f, 0.2f), pk::RsdSurfaceType::kCylinder);
    EXPECT_EQ(pk::rsd_surface_type(0.01f, 0.02f), pk::RsdSurfaceType::kNoiseOrCorner);
    EXPECT_EQ(pk::rsd_surface_type(0.04f, 0.05f), pk::RsdSurfaceType::kSphere);
    EXPECT_EQ(pk::rsd_surface_type(0.02f, 0.1f), pk::RsdSurfaceType::kEdge);
}

/// GRSD as its documentation states it, from public pieces: voxel centroids (double sums in
/// index order, voxels in z, y, x order), compute_rsd of the centroids over the cloud through a
/// k-d tree, surface types and the 26-neighbour transitions of the centroids' cells.
std::vector<float> grsd_reference(const pk::PointCloud& c, float width) {
    const float inv = 1.0f / width;
    const auto cell = [inv](const Eigen::Vector3f& p) {
        return std::array<int, 3>{static_cast<int>(std::floor(p.z() * inv)),
                                  static_cast<int>(std::floor(p.y() * inv)),
                                  static_cast<int>(std::floor(p.x() * inv))};
    };
    std::map<std::array<int, 3>, std::pair<Eigen::Vector3d, int>> voxels;  // z, y, x order
    for (const auto& p : c.positions) {
        auto& v = voxels[cell(p)];
        if (v.second == 0) v.first.setZero();
        v.first += p.cast<double>();
        ++v.second;
    }
    pk::PointCloud centroids;
    for (const auto& [key, v] : voxels)
        centroids.positions.push_back((v.first / v.second).cast<float>());
    const pk::KdTree tree(c);
    const auto rsd = pk::compute_rsd(centroids, c, tree, {.radius = width});
    std::map<std::array<int, 3>, int> type_of;
    std::vector<int> type(centroids.size());
    for (std::size_t v = 0; v < centroids.size(); ++v) {
        type[v] = static_cast<int>(pk::rsd_surface_type(rsd.radii.row(v)[0], rsd.radii.row(v)[1]));
        type_of[cell(centroids.positions[v])] = type[v];
    }
    int t[6][6] = {};
    for (std::size_t v = 0; v < centroids.size(); ++v) {
        const auto k = cell(centroids.positions[v]);
        for (int dz = -1; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    if (dx == 0 && dy == 0 && dz == 0) continue;
                    const auto it = type_of.find({k[0] + dz, k[1] + dy, k[2] + dx});
                    ++t[type[v]][it == type_of.end() ? 5 : it->second];
                }
    }
    std::vector<float> h;
    for (int i = 0; i < 6; ++i)
        for (int j = i; j < 6; ++j) h.push_back(static_cast<float>(t[i][j] + t[j][i]));
    return h;
}

TEST(Grsd, GridNeighboursAreTheTreeSearchs) {
    // A lattice whose points sit on voxel faces and at exactly one width from each other,
    // with normals in every direction (and some exactly opposite), plus a noisy blob.
    pk::PointCloud c;
    std::mt19937 rng(11);
    std::normal_distribution<float> g(0.0f, 1.0f);
    for (int i = -6; i < 6; ++i)
        for (int j = -6; j < 6; ++j)
            for (int k = 0; k < 3; ++k) {
                c.positions.emplace_back(0.005f * static_cast<float>(i),
                                         0.0025f * static_cast<float>(j),
                                         0.01f * static_cast<float>(k));
                Eigen::Vector3f n(g(rng), g(rng), g(rng));
                n.normalize();
                c.normals.push_back((i + j) % 3 == 0 ? Eigen::Vector3f(-n) : n);
            }
    for (int i = 0; i < 3000; ++i) {
        c.positions.emplace_back(0.03f * g(rng), 0.02f * g(rng), 0.01f * g(rng) + 0.05f);
        Eigen::Vector3f n(g(rng), 0.2f * g(rng), 1.0f);
        c.normals.push_back(n.normalized());
    }
    // A sparse scatter: more voxels than compute_grsd runs on one thread, so 2 threads split.
    std::uniform_real_distribution<float> u(-0.5f, 0.5f);
    for (int i = 0; i < 12000; ++i) {
        c.positions.emplace_back(u(rng), u(rng), u(rng));
        Eigen::Vector3f n(g(rng), g(rng), g(rng));
        c.normals.push_back(n.normalized());
    }
    c.width = static_cast<uint32_t>(c.size());
    for (const float width : {0.01f, 0.005f, 0.0125f}) {
        const auto want = grsd_reference(c, width);
        const auto one = pk::compute_grsd(c, {.width = width, .threads = 1});
        const auto two = pk::compute_grsd(c, pk::KdTree(c), {.width = width, .threads = 2});
        const auto a = one.descriptors.row(0);
        const auto b = two.descriptors.row(0);
        ASSERT_EQ(a.size(), want.size());
        for (std::size_t i = 0; i < want.size(); ++i) {
            EXPECT_EQ(a[i], want[i]) << "width " << width << " bin " << i;
            EXPECT_EQ(b[i], a[i]) << "width " << width << " bin " << i;
        }
    }
    pk::PointCloud bare;
    bare.positions.emplace_back(0.0f, 0.0f, 0.0f);
    EXPECT_THROW((void)pk::compute_grsd(bare), pk::InvalidArgument);  // no normals
    EXPECT_THROW((void)pk::compute_grsd(c, pk::KdTree(bare)), pk::InvalidArgument);
    EXPECT_THROW((void)pk::compute_grsd(c, {.subdivisions = 0}), pk::InvalidArgument);
}

}  // namespace
