// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <numbers>
#include <random>
#include <vector>

#include "cgal_meshes.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/render/icosphere.hpp"
#include "pointkit/render/view_sphere.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pk = pointkit;

namespace {

/// Distance from p to triangle (a, b, c) (Ericson, Real-Time Collision Detection, 5.1.5).
double point_triangle_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                               const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
    const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
    const double d1 = ab.dot(ap), d2 = ac.dot(ap);
    if (d1 <= 0 && d2 <= 0) return (p - a).norm();
    const Eigen::Vector3d bp = p - b;
    const double d3 = ab.dot(bp), d4 = ac.dot(bp);
    if (d3 >= 0 && d4 <= d3) return (p - b).norm();
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) return (p - (a + d1 / (d1 - d3) * ab)).norm();
    const Eigen::Vector3d cp = p - c;
    const double d5 = ab.dot(cp), d6 = ac.dot(cp);
    if (d6 >= 0 && d5 <= d6) return (p - c).norm();
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) return (p - (a + d2 / (d2 - d6) * ac)).norm();
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
        return (p - (b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b))).norm();
    const double denom = 1.0 / (va + vb + vc);
    return (p - (a + ab * (vb * denom) + ac * (vc * denom))).norm();
}

Eigen::Vector3d vertex(const pk::Mesh& m, int i) {
    return m.vertices[static_cast<std::size_t>(i)].cast<double>();
}

/// Fused views in the model frame, with the triangle each point came from.
struct Fused {
    std::vector<Eigen::Vector3f> points;
    std::vector<uint32_t> triangles;
};
Fused fuse(const pk::ViewSphereResult& r) {
    Fused f;
    for (const auto& v : r.views)
        for (std::size_t i = 0; i < v.cloud.size(); ++i) {
            if (!pk::is_finite(v.cloud.positions[i])) continue;
            f.points.push_back(v.T_model_view * v.cloud.positions[i]);
            f.triangles.push_back(v.cloud.labels[i]);
        }
    return f;
}

/// Fraction of the mesh area within `tol` of a fused point, estimated from `samples` points
/// drawn uniformly by area (seeded).
double covered_area(const pk::Mesh& m, const Fused& f, double tol, int samples) {
    std::vector<double> cdf;
    double total = 0.0;
    for (const auto& t : m.triangles) {
        total +=
            0.5 *
            (vertex(m, t[1]) - vertex(m, t[0])).cross(vertex(m, t[2]) - vertex(m, t[0])).norm();
        cdf.push_back(total);
    }
    const pk::KdTree tree(std::span<const Eigen::Vector3f>(f.points));
    std::mt19937_64 rng(1234);
    std::uniform_real_distribution<double> uni(0.0, 1.0);
    int covered = 0;
    pk::Indices idx;
    std::vector<float> d2;
    for (int s = 0; s < samples; ++s) {
        const auto it = std::lower_bound(cdf.begin(), cdf.end(), uni(rng) * total);
        const auto& t = m.triangles[static_cast<std::size_t>(std::min<std::ptrdiff_t>(
            it - cdf.begin(), static_cast<std::ptrdiff_t>(cdf.size()) - 1))];
        double r1 = std::sqrt(uni(rng)), r2 = uni(rng);
        const Eigen::Vector3d p = (1 - r1) * vertex(m, t[0]) + r1 * (1 - r2) * vertex(m, t[1]) +
                                  r1 * r2 * vertex(m, t[2]);
        if (tree.knn(p.cast<float>(), 1, idx, d2) == 1 && std::sqrt(d2[0]) <= tol) ++covered;
    }
    return static_cast<double>(covered) / samples;
}

void expect_views_reproduce_the_model(const pk::Mesh& m, const pk::ViewSphereParams& params,
                                      double min_coverage, const char* what) {
    pk::ViewSphereParams p = params;
    p.triangle_labels = true;
    const pk::ViewSphereResult r = pk::render_view_sphere(m, p);
    const Fused f = fuse(r);
    ASSERT_GT(f.points.size(), 1000u) << what;
    const double tol = 1e-4 * r.bounding_radius;
    // Every fused point lies on the triangle it was rendered from...
    double worst = 0.0;
    for (std::size_t i = 0; i < f.points.size(); ++i) {
        const auto& t = m.triangles[f.triangles[i]];
        worst = std::max(worst, point_triangle_distance(f.points[i].cast<double>(), vertex(m, t[0]),
                                                        vertex(m, t[1]), vertex(m, t[2])));
    }
    EXPECT_LE(worst, tol) << what;
    // ...and, by brute force over all triangles for a sample of points, on the mesh.
    for (std::size_t i = 0; i < f.points.size(); i += f.points.size() / 97) {
        double best = 1e300;
        for (const auto& t : m.triangles)
            best =
                std::min(best, point_triangle_distance(f.points[i].cast<double>(), vertex(m, t[0]),
                                                       vertex(m, t[1]), vertex(m, t[2])));
        EXPECT_LE(best, tol) << what << " point " << i;
    }
    // The views cover the surface: within two pixel footprints of a fused point.
    const double footprint = r.distance * p.view_angle / p.resolution;
    const double coverage = covered_area(m, f, 2.0 * footprint, 20000);
    EXPECT_GE(coverage, min_coverage) << what;
    std::printf(
        "[ info     ] %s: %zu views, %zu fused points, worst distance %.2e R, coverage %.2f%%\n",
        what, r.views.size(), f.points.size(), worst / r.bounding_radius, 100.0 * coverage);
}

}  // namespace

TEST(ViewSphere, DirectionsAreTheIcosphereFaceCentres) {
    const auto faces = pk::view_sphere_directions(1, false);
    EXPECT_EQ(faces.size(), 80u);
    const auto verts = pk::view_sphere_directions(1, true);
    EXPECT_EQ(verts.size(), 42u);
    EXPECT_EQ(pk::view_sphere_directions(0, false).size(), 20u);
    EXPECT_EQ(pk::view_sphere_directions(2, false).size(), 320u);
    Eigen::Vector3f sum = Eigen::Vector3f::Zero();
    for (const auto& d : faces) {
        EXPECT_NEAR(d.norm(), 1.0f, 1e-6f);
        sum += d;
    }
    EXPECT_LT(sum.norm(), 1e-4f);  // symmetric layout
    EXPECT_THROW((void)pk::view_sphere_directions(7, false), pk::InvalidArgument);
}

TEST(ViewSphere, CamerasLookAtTheCentreFromTheFittingDistance) {
    const pk::Mesh m = pk::make_icosphere(3, 0.25f, Eigen::Vector3f(1, 2, 3));
    const pk::ViewSphereResult r = pk::render_view_sphere(m);
    ASSERT_EQ(r.views.size(), 80u);
    EXPECT_TRUE((r.center - Eigen::Vector3f(1, 2, 3)).norm() < 1e-5f);
    EXPECT_NEAR(r.bounding_radius, 0.25f, 1e-5f);
    EXPECT_NEAR(r.distance, 0.25 / std::sin(57.0 * std::numbers::pi / 360.0) * 1.05, 1e-5);
    EXPECT_EQ(r.camera.width, 150u);
    const auto dirs = pk::view_sphere_directions(1, false);
    for (std::size_t i = 0; i < r.views.size(); ++i) {
        const auto& v = r.views[i];
        EXPECT_TRUE((v.T_model_view.translation() - (r.center + r.distance * dirs[i])).norm() <
                    1e-4f);
        EXPECT_NEAR(v.T_model_view.linear().col(2).dot(-dirs[i]), 1.0f, 1e-5f);
        EXPECT_EQ(v.cloud.height, 1u);  // unorganized by default, as PCL
        EXPECT_EQ(v.cloud.count_invalid(), 0u);
        EXPECT_GT(v.cloud.size(), 10000u);  // a sphere filling ~2/3 of the image
        // A sphere seen from distance d shows the cap cos > r/d: (1 - r/d) / 2 of its area.
        EXPECT_NEAR(v.visible_fraction, (1.0 - 0.25 / r.distance) / 2.0, 0.02);
    }
}

TEST(ViewSphere, FusedViewsOfAnIcosphereReproduceIt) {
    expect_views_reproduce_the_model(
        pk::make_icosphere(4, 0.1f, Eigen::Vector3f(0.3f, -0.2f, 0.5f)), {}, 0.99, "icosphere");
}

TEST(ViewSphere, FusedViewsOfARealMeshReproduceIt) {
    POINTKIT_REQUIRE_CGAL_MESH(path, "elephant.off");
    expect_views_reproduce_the_model(pk::read_mesh(path), {}, 0.95, "elephant.off");
}

TEST(ViewSphere, FusedViewsOfAHumanFigureReproduceIt) {
    POINTKIT_REQUIRE_CGAL_MESH(path, "man.off");
    const pk::Mesh m = pk::read_mesh(path);
    const auto t0 = std::chrono::steady_clock::now();
    const pk::ViewSphereResult r = pk::render_view_sphere(m);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("[ info     ] man.off (%zu triangles): 80 views of 150 x 150 in %.3f s\n",
                m.triangles.size(), s);
    EXPECT_EQ(r.views.size(), 80u);
    // No time limit here: the machine is shared; bench/bench_render.cpp measures speed.
    expect_views_reproduce_the_model(m, {}, 0.95, "man.off");
}

TEST(ViewSphere, OrganizedNoisyAndThreadIndependent) {
    const pk::Mesh m = pk::make_icosphere(3, 1.0f, Eigen::Vector3f(0, 0, 0));  // seen from 2.2 m
    const pk::SensorModel kinect = pk::kinect_v2_sensor();
    pk::ViewSphereParams p{.level = 0,
                           .resolution = 64,
                           .organized = true,
                           .sensor = &kinect,
                           .seed = 9,
                           .threads = 1};
    const pk::ViewSphereResult a = pk::render_view_sphere(m, p);
    p.threads = 2;
    const pk::ViewSphereResult b = pk::render_view_sphere(m, p);
    ASSERT_EQ(a.views.size(), 20u);
    for (std::size_t i = 0; i < a.views.size(); ++i) {
        EXPECT_EQ(a.views[i].cloud.width, 64u);
        EXPECT_EQ(a.views[i].cloud.height, 64u);
        EXPECT_EQ(std::memcmp(a.views[i].cloud.positions.data(), b.views[i].cloud.positions.data(),
                              a.views[i].cloud.size() * sizeof(Eigen::Vector3f)),
                  0);
    }
    // Noise: depths are quantised to 1 mm and differ from the ideal render.
    p.sensor = nullptr;
    const pk::ViewSphereResult ideal = pk::render_view_sphere(m, p);
    std::size_t differ = 0;
    for (std::size_t i = 0; i < a.views[0].cloud.size(); ++i) {
        const auto& q = a.views[0].cloud.positions[i];
        if (!pk::is_finite(q)) continue;
        EXPECT_NEAR(q.z() * 1000.0f, std::round(q.z() * 1000.0f), 2e-3f);
        differ += q != ideal.views[0].cloud.positions[i] ? 1 : 0;
    }
    EXPECT_GT(differ, 100u);
}

TEST(ViewSphere, InvalidInputs) {
    EXPECT_THROW((void)pk::render_view_sphere(pk::Mesh{}), pk::InvalidArgument);
    const pk::Mesh m = pk::make_icosphere(1);
    EXPECT_THROW((void)pk::render_view_sphere(m, {.level = 7}), pk::InvalidArgument);
    EXPECT_THROW((void)pk::render_view_sphere(m, {.resolution = 0}), pk::InvalidArgument);
    EXPECT_THROW((void)pk::render_view_sphere(m, {.view_angle = 4.0}), pk::InvalidArgument);
    EXPECT_THROW((void)pk::render_view_sphere(m, {.distance = 0.5f}), pk::InvalidArgument);
    EXPECT_THROW((void)pk::render_view_sphere(m, {.fit_margin = 0.5f}), pk::InvalidArgument);
    pk::Mesh flat;
    flat.vertices = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
    flat.triangles = {{0, 1, 2}};
    EXPECT_THROW((void)pk::render_view_sphere(flat), pk::InvalidArgument);
}
