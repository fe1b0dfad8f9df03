// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <vector>

#include "cgal_meshes.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/render/camera.hpp"
#include "pointkit/render/icosphere.hpp"
#include "pointkit/render/rasterizer.hpp"

namespace pk = pointkit;

namespace {

const Eigen::Isometry3f kIdentity = Eigen::Isometry3f::Identity();

pk::Mesh quad(const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& c,
              const Eigen::Vector3f& d) {
    pk::Mesh m;
    m.vertices = {a, b, c, d};
    m.triangles = {{0, 1, 2}, {0, 2, 3}};
    return m;
}

/// Depth z of the ray through pixel (u, v) on the sphere (center, r), or NaN on a miss; also
/// the ray's distance from the centre (relative to the ray's unit direction).
double ray_sphere_depth(const pk::PinholeCamera& cam, int u, int v, const Eigen::Vector3d& c,
                        double r, double* miss_distance = nullptr) {
    const Eigen::Vector3d d = cam.ray(u, v);  // z = 1
    const Eigen::Vector3d dn = d.normalized();
    const double tc = dn.dot(c);
    const double dist2 = c.squaredNorm() - tc * tc;
    if (miss_distance != nullptr) *miss_distance = std::sqrt(std::max(dist2, 0.0));
    if (dist2 > r * r) return std::numeric_limits<double>::quiet_NaN();
    const double t = tc - std::sqrt(r * r - dist2);  // distance along the unit ray
    return t * dn.z();
}

bool same_bits(const std::vector<float>& a, const std::vector<float>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

}  // namespace

TEST(Camera, FromFovSpansTheFieldEdgeToEdge) {
    const auto cam = pk::PinholeCamera::from_fov(512, 424, 70.6 * std::numbers::pi / 180.0,
                                                 60.0 * std::numbers::pi / 180.0);
    EXPECT_NEAR(cam.horizontal_fov() * 180.0 / std::numbers::pi, 70.6, 1e-9);
    EXPECT_NEAR(cam.vertical_fov() * 180.0 / std::numbers::pi, 60.0, 1e-9);
    EXPECT_DOUBLE_EQ(cam.cx, 255.5);
    EXPECT_DOUBLE_EQ(cam.cy, 211.5);
    // The left image edge (u = -0.5) is at half the horizontal field of view.
    const Eigen::Vector3d left = cam.ray(-0.5, cam.cy);
    EXPECT_NEAR(std::atan2(-left.x(), left.z()), 35.3 * std::numbers::pi / 180.0, 1e-12);
    const Eigen::Vector2d q = cam.project(cam.ray(17.25, 300.5) * 3.0);
    EXPECT_NEAR(q.x(), 17.25, 1e-9);
    EXPECT_NEAR(q.y(), 300.5, 1e-9);
    const auto sq = pk::PinholeCamera::from_vertical_fov(150, 100, 1.0);
    EXPECT_DOUBLE_EQ(sq.fx, sq.fy);
    EXPECT_THROW((void)pk::PinholeCamera::from_fov(0, 10, 1.0, 1.0), pk::InvalidArgument);
    EXPECT_THROW((void)pk::PinholeCamera::from_fov(10, 10, 3.2, 1.0), pk::InvalidArgument);
    pk::PinholeCamera bad = cam;
    bad.fx = -1.0;
    EXPECT_THROW(bad.validate(), pk::InvalidArgument);
}

TEST(Camera, LookAtPointsTheOpticalAxisAtTheTargetWithImageUp) {
    const Eigen::Vector3f eye(1.0f, 2.0f, 3.0f);
    const Eigen::Isometry3f T = pk::look_at(eye, Eigen::Vector3f::Zero());
    EXPECT_TRUE((T.translation() - eye).norm() < 1e-6f);
    const Eigen::Vector3f z = T.linear().col(2);
    EXPECT_NEAR(z.dot(-eye.normalized()), 1.0f, 1e-6f);
    EXPECT_NEAR(T.linear().determinant(), 1.0f, 1e-5f);
    EXPECT_LT(T.linear().col(1).dot(Eigen::Vector3f::UnitY()), 0.0f);  // image y is down
    // Up parallel to the view direction falls back instead of failing.
    const Eigen::Isometry3f Tp = pk::look_at(Eigen::Vector3f(0, 2, 0), Eigen::Vector3f::Zero());
    EXPECT_NEAR(Tp.linear().determinant(), 1.0f, 1e-5f);
    EXPECT_THROW((void)pk::look_at(eye, eye), pk::InvalidArgument);
}

TEST(Icosphere, CountsRadiusAndOutwardWinding) {
    for (int level = 0; level <= 3; ++level) {
        const pk::Mesh m = pk::make_icosphere(level, 2.0f, Eigen::Vector3f(1, 0, 0));
        const auto p = static_cast<std::size_t>(1) << (2 * level);
        EXPECT_EQ(m.triangles.size(), 20 * p);
        EXPECT_EQ(m.vertices.size(), 10 * p + 2);
        for (const auto& v : m.vertices)
            EXPECT_NEAR((v - Eigen::Vector3f(1, 0, 0)).norm(), 2.0f, 1e-5f);
        for (const auto& t : m.triangles) {
            const Eigen::Vector3f a = m.vertices[static_cast<std::size_t>(t[0])];
            const Eigen::Vector3f b = m.vertices[static_cast<std::size_t>(t[1])];
            const Eigen::Vector3f c = m.vertices[static_cast<std::size_t>(t[2])];
            const Eigen::Vector3f n = (b - a).cross(c - a);
            EXPECT_GT(n.dot((a + b + c) / 3.0f - Eigen::Vector3f(1, 0, 0)), 0.0f);
        }
    }
    EXPECT_THROW((void)pk::make_icosphere(-1), pk::InvalidArgument);
    EXPECT_THROW((void)pk::make_icosphere(1, 0.0f), pk::InvalidArgument);
}

TEST(Rasterizer, FrontoParallelPlaneHasItsDistanceEverywhere) {
    const auto cam = pk::PinholeCamera::from_fov(64, 48, 1.0, 0.8);
    const float z = 2.5f;
    const pk::Mesh m = quad({-10, -10, z}, {10, -10, z}, {10, 10, z}, {-10, 10, z});
    const pk::DepthImage img = pk::render_depth(m, cam, kIdentity);
    ASSERT_EQ(img.size(), 64u * 48u);
    EXPECT_EQ(img.valid_count(), img.size());
    for (const float d : img.depth) EXPECT_FLOAT_EQ(d, z);
}

TEST(Rasterizer, TiltedPlaneDepthIsTheRayPlaneIntersection) {
    const auto cam = pk::PinholeCamera::from_fov(80, 60, 1.2, 0.9);
    // Plane through (0, 0, 3) with normal (0.3, -0.2, -1) (facing the camera).
    const Eigen::Vector3d n = Eigen::Vector3d(0.3, -0.2, -1.0).normalized();
    const Eigen::Vector3d p0(0, 0, 3);
    const Eigen::Vector3d e1 = n.unitOrthogonal();
    const Eigen::Vector3d e2 = n.cross(e1);
    const auto corner = [&](double a, double b) { return (p0 + a * e1 + b * e2).cast<float>(); };
    const pk::Mesh m = quad(corner(-9, -9), corner(9, -9), corner(9, 9), corner(-9, 9));
    const pk::DepthImage img = pk::render_depth(m, cam, kIdentity);
    EXPECT_EQ(img.valid_count(), img.size());
    for (uint32_t v = 0; v < cam.height; ++v)
        for (uint32_t u = 0; u < cam.width; ++u) {
            const Eigen::Vector3d d = cam.ray(u, v);
            const double expected = n.dot(p0) / n.dot(d);
            EXPECT_NEAR(img.at(v, u), expected, 1e-6 * expected) << u << "," << v;
        }
}

TEST(Rasterizer, SphereDepthMatchesTheAnalyticRaySphereIntersection) {
    // A level-7 icosphere (327,680 triangles) is within 1.3e-5 R of the sphere, so every pixel
    // whose centre ray meets the sphere away from its rim must agree to 1e-4 relative.
    const Eigen::Vector3d c(0.1, -0.05, 2.0);
    const double r = 0.5;
    const pk::Mesh m = pk::make_icosphere(7, static_cast<float>(r), c.cast<float>());
    const auto cam =
        pk::PinholeCamera::from_vertical_fov(150, 150, 57.0 * std::numbers::pi / 180.0);
    const pk::DepthImage img = pk::render_depth(m, cam, kIdentity);
    std::size_t compared = 0, rim = 0;
    for (uint32_t v = 0; v < cam.height; ++v)
        for (uint32_t u = 0; u < cam.width; ++u) {
            double dist = 0.0;
            const double expected =
                ray_sphere_depth(cam, static_cast<int>(u), static_cast<int>(v), c, r, &dist);
            const float got = img.at(v, u);
            // Within 0.1% of the rim the flat facets and the sphere legitimately disagree
            // (grazing rays); there the pixel may hit or miss either.
            if (std::abs(dist - r) < 1e-3 * r) {
                ++rim;
                continue;
            }
            if (std::isnan(expected)) {
                EXPECT_TRUE(std::isnan(got)) << u << "," << v;
                continue;
            }
            ASSERT_FALSE(std::isnan(got)) << u << "," << v;
            EXPECT_NEAR(got, expected, 1e-4 * expected) << u << "," << v;
            ++compared;
        }
    EXPECT_GT(compared, 3500u);
    EXPECT_LT(rim, 20u);
}

TEST(Rasterizer, IcosphereSilhouetteLiesBetweenInscribedAndCircumscribedDiscs) {
    const Eigen::Vector3d c(-0.2, 0.15, 3.0);
    const double r = 0.8;
    for (int level : {1, 3}) {
        const pk::Mesh m = pk::make_icosphere(level, static_cast<float>(r), c.cast<float>());
        // The polytope contains the ball of its smallest face distance and lies in the sphere.
        double r_in = r;
        for (const auto& t : m.triangles) {
            const Eigen::Vector3d a = m.vertices[static_cast<std::size_t>(t[0])].cast<double>() - c;
            const Eigen::Vector3d b = m.vertices[static_cast<std::size_t>(t[1])].cast<double>() - c;
            const Eigen::Vector3d d = m.vertices[static_cast<std::size_t>(t[2])].cast<double>() - c;
            r_in = std::min(r_in, std::abs((b - a).cross(d - a).normalized().dot(a)));
        }
        const auto cam = pk::PinholeCamera::from_vertical_fov(200, 160, 0.7);
        const pk::DepthImage img = pk::render_depth(m, cam, kIdentity);
        std::size_t hits = 0, analytic = 0;
        for (uint32_t v = 0; v < cam.height; ++v)
            for (uint32_t u = 0; u < cam.width; ++u) {
                double dist = 0.0;
                const double z =
                    ray_sphere_depth(cam, static_cast<int>(u), static_cast<int>(v), c, r, &dist);
                const bool hit = !std::isnan(img.at(v, u));
                hits += hit ? 1 : 0;
                analytic += std::isnan(z) ? 0 : 1;
                if (dist < r_in * (1 - 1e-6)) {
                    EXPECT_TRUE(hit) << "level " << level << " " << u << "," << v;
                }
                if (dist > r * (1 + 1e-6)) {
                    EXPECT_FALSE(hit) << "level " << level << " " << u << "," << v;
                }
            }
        EXPECT_LE(hits, analytic);
        EXPECT_GT(static_cast<double>(hits),
                  (level == 1 ? 0.85 : 0.98) * static_cast<double>(analytic));
    }
}

TEST(Rasterizer, TopLeftRuleGivesSharedEdgePixelsToExactlyOneTriangle) {
    // A camera whose pixel centres project to integer world coordinates on the plane z = 1
    // (fx = fy = 1, principal point at the origin): every mesh edge below passes exactly through
    // pixel centres.
    pk::PinholeCamera cam;
    cam.width = 9;
    cam.height = 9;
    cam.fx = cam.fy = 1.0;
    cam.cx = cam.cy = 0.0;
    // Left square [0,4]x[0,8] is triangle 0/1, right square [4,8]x[0,8] triangles 2/3; the shared
    // column x = 4 (a left edge of the right square) must belong to the right square. Lower ids
    // win depth ties, so a double hit would show the left square's id.
    pk::Mesh m;
    m.vertices = {{0, 0, 1}, {4, 0, 1}, {4, 8, 1}, {0, 8, 1}, {8, 0, 1}, {8, 8, 1}};
    m.triangles = {{0, 1, 2}, {0, 2, 3}, {1, 4, 5}, {1, 5, 2}};
    const pk::DepthImage img = pk::render_depth(m, cam, kIdentity);
    for (uint32_t v = 0; v < 9; ++v)
        for (uint32_t u = 0; u < 9; ++u) {
            const int32_t t = img.triangles[v * 9 + u];
            const bool on_right_or_bottom_border = u == 8 || v == 8;
            if (on_right_or_bottom_border) {
                EXPECT_EQ(t, -1) << u << "," << v;  // right and bottom edges are not owned
                continue;
            }
            ASSERT_GE(t, 0) << "crack at " << u << "," << v;
            if (u >= 4) {
                EXPECT_GE(t, 2) << u << "," << v;
            } else {
                EXPECT_LE(t, 1) << u << "," << v;
            }
        }
    // The diagonal of each square (shared by its two triangles) is covered once, no cracks.
    EXPECT_EQ(img.valid_count(), 64u);
}

TEST(Rasterizer, FineGridPlaneHasNoCracks) {
    // 40 x 40 grid of quads with vertices exactly on pixel centres, random-ish triangle order.
    pk::PinholeCamera cam;
    cam.width = 81;
    cam.height = 81;
    cam.fx = cam.fy = 4.0;  // world (i, j) on z = 2 projects to pixel (2i, 2j)
    cam.cx = cam.cy = 0.0;
    pk::Mesh m;
    const int n = 40;
    for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i)
            m.vertices.emplace_back(static_cast<float>(i), static_cast<float>(j), 2.0f);
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const int a = j * (n + 1) + i, b = a + 1, c = a + n + 2, d = a + n + 1;
            if ((i + j) % 2 == 0) {
                m.triangles.emplace_back(a, b, c);
                m.triangles.emplace_back(a, c, d);
            } else {
                m.triangles.emplace_back(b, d, a);
                m.triangles.emplace_back(b, c, d);
            }
        }
    const pk::DepthImage img = pk::render_depth(m, cam, kIdentity);
    for (uint32_t v = 0; v < 80; ++v)
        for (uint32_t u = 0; u < 80; ++u) ASSERT_FALSE(std::isnan(img.at(v, u))) << u << "," << v;
}

TEST(Rasterizer, BackFaceCullingKeepsTheNearSideOfAClosedMesh) {
    const pk::Mesh m = pk::make_icosphere(3, 0.5f, Eigen::Vector3f(0, 0, 2));
    const auto cam = pk::PinholeCamera::from_vertical_fov(60, 60, 0.8);
    const pk::DepthImage all = pk::render_depth(m, cam, kIdentity);
    const pk::DepthImage back =
        pk::render_depth(m, cam, kIdentity, {.culling = pk::FaceCulling::kBack});
    const pk::DepthImage front =
        pk::render_depth(m, cam, kIdentity, {.culling = pk::FaceCulling::kFront});
    EXPECT_TRUE(same_bits(all.depth, back.depth));
    std::size_t compared = 0;
    for (std::size_t i = 0; i < all.size(); ++i) {
        EXPECT_EQ(std::isnan(all.depth[i]), std::isnan(front.depth[i])) << i;
        if (!std::isnan(all.depth[i])) {
            EXPECT_GT(front.depth[i], all.depth[i]) << i;
            ++compared;
        }
    }
    EXPECT_GT(compared, 100u);
}

TEST(Rasterizer, NearPlaneClippingKeepsTheVisiblePartOfAGroundPlane) {
    // A floor y = 1 under the camera, extending behind it: triangles cross the near plane.
    const auto cam = pk::PinholeCamera::from_fov(64, 64, 1.4, 1.4);
    const pk::Mesh m = quad({-20, 1, -20}, {-20, 1, 20}, {20, 1, 20}, {20, 1, -20});
    const pk::DepthImage img = pk::render_depth(m, cam, kIdentity, {.near_clip = 0.05f});
    std::size_t hits = 0;
    for (uint32_t v = 0; v < cam.height; ++v)
        for (uint32_t u = 0; u < cam.width; ++u) {
            const Eigen::Vector3d d = cam.ray(u, v);
            const double z = d.y() > 0 ? 1.0 / d.y() : std::numeric_limits<double>::infinity();
            const bool expect_hit = z >= 0.05 && std::abs(d.x() * z) < 20 && z < 20;
            const float got = img.at(v, u);
            if (!expect_hit) {
                EXPECT_TRUE(std::isnan(got)) << u << "," << v;
                continue;
            }
            ASSERT_FALSE(std::isnan(got)) << u << "," << v;
            EXPECT_NEAR(got, z, 1e-6 * z);
            ++hits;
        }
    EXPECT_GT(hits, 1000u);
    // far_clip drops what lies beyond it.
    const pk::DepthImage near_only = pk::render_depth(m, cam, kIdentity, {.far_clip = 3.0f});
    for (const float z : near_only.depth) {
        if (!std::isnan(z)) {
            EXPECT_LE(z, 3.0f);
        }
    }
    EXPECT_LT(near_only.valid_count(), hits);
}

TEST(Rasterizer, CameraPoseMovesTheView) {
    // A sphere seen from a posed camera matches the analytic sphere in that camera's frame.
    const auto cam = pk::PinholeCamera::from_vertical_fov(50, 40, 0.9);
    const Eigen::Vector3f centre(0.2f, 0.0f, 0.1f);
    const Eigen::Isometry3f T_mesh_camera = pk::look_at(Eigen::Vector3f(3, 1, -2), centre);
    const pk::Mesh m = pk::make_icosphere(4, 0.6f, centre);
    const pk::DepthImage img = pk::render_depth(m, cam, T_mesh_camera);
    const Eigen::Vector3d c_cam = (T_mesh_camera.inverse() * centre).cast<double>();
    std::size_t inner = 0;
    for (uint32_t v = 0; v < cam.height; ++v)
        for (uint32_t u = 0; u < cam.width; ++u) {
            double dist = 0.0;
            const double z =
                ray_sphere_depth(cam, static_cast<int>(u), static_cast<int>(v), c_cam, 0.6, &dist);
            if (dist > 0.9 * 0.6) continue;
            ASSERT_FALSE(std::isnan(img.at(v, u))) << u << "," << v;
            EXPECT_NEAR(img.at(v, u), z, 3e-3)
                << u << "," << v;  // level-4 facets: sagitta < 0.5 mm
            ++inner;
        }
    EXPECT_GT(inner, 100u);
}

TEST(Rasterizer, ImageIsIdenticalForAnyThreadCountAndTileSize) {
    const pk::Mesh m = pk::make_icosphere(4, 0.5f, Eigen::Vector3f(0.05f, 0, 1.5f));
    const auto cam = pk::PinholeCamera::from_vertical_fov(173, 131, 0.9);
    const pk::DepthImage a = pk::render_depth(m, cam, kIdentity, {.tile_size = 32, .threads = 1});
    for (int threads : {1, 2, 3})
        for (int tile : {1, 7, 32, 512}) {
            const pk::DepthImage b = pk::render_depth(
                m, cam, kIdentity, {.normals = true, .tile_size = tile, .threads = threads});
            EXPECT_TRUE(same_bits(a.depth, b.depth)) << threads << " threads, tile " << tile;
            EXPECT_EQ(a.triangles, b.triangles) << threads << " threads, tile " << tile;
        }
}

TEST(Rasterizer, EmptyDegenerateAndInvalidInputs) {
    const auto cam = pk::PinholeCamera::from_vertical_fov(10, 10, 0.9);
    const pk::DepthImage empty = pk::render_depth(pk::Mesh{}, cam, kIdentity);
    EXPECT_EQ(empty.valid_count(), 0u);
    EXPECT_EQ(empty.size(), 100u);
    // Zero-area and NaN triangles draw nothing.
    pk::Mesh m;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    m.vertices = {{0, 0, 1}, {0.1f, 0, 1}, {0.2f, 0, 1}, {nan, 0, 1}, {0, 0.1f, 1}};
    m.triangles = {{0, 1, 2}, {0, 3, 4}};
    EXPECT_EQ(pk::render_depth(m, cam, kIdentity).valid_count(), 0u);
    // Everything behind the camera draws nothing.
    const pk::Mesh behind = quad({-1, -1, -1}, {1, -1, -1}, {1, 1, -1}, {-1, 1, -1});
    EXPECT_EQ(pk::render_depth(behind, cam, kIdentity).valid_count(), 0u);
    pk::Mesh bad = m;
    bad.triangles.emplace_back(0, 1, 9);
    EXPECT_THROW((void)pk::render_depth(bad, cam, kIdentity), pk::InvalidArgument);
    EXPECT_THROW((void)pk::render_depth(m, cam, kIdentity, {.near_clip = 0.0f}),
                 pk::InvalidArgument);
    EXPECT_THROW((void)pk::render_depth(m, cam, kIdentity, {.near_clip = 2.0f, .far_clip = 1.0f}),
                 pk::InvalidArgument);
    EXPECT_THROW((void)pk::render_depth(m, cam, kIdentity, {.tile_size = 0}), pk::InvalidArgument);
    pk::PinholeCamera bad_cam = cam;
    bad_cam.width = 0;
    EXPECT_THROW((void)pk::render_depth(m, bad_cam, kIdentity), pk::InvalidArgument);
}

TEST(DepthToCloud, OrganizedAndUnorganizedBackProjection) {
    const pk::Mesh m = pk::make_icosphere(3, 0.4f, Eigen::Vector3f(0, 0, 1.5f));
    const auto cam = pk::PinholeCamera::from_vertical_fov(40, 30, 0.9);
    const pk::DepthImage img = pk::render_depth(m, cam, kIdentity, {.normals = true});
    const pk::PointCloud org = pk::depth_to_cloud(img, cam, {.triangle_labels = true});
    EXPECT_EQ(org.width, 40u);
    EXPECT_EQ(org.height, 30u);
    EXPECT_EQ(org.size() - org.count_invalid(), img.valid_count());
    EXPECT_TRUE(org.has_normals());
    ASSERT_TRUE(org.has_labels());
    for (std::size_t i = 0; i < org.size(); ++i) {
        if (!pk::is_finite(org.positions[i])) {
            EXPECT_EQ(org.labels[i], 0xFFFFFFFFu);
            continue;
        }
        EXPECT_FLOAT_EQ(org.positions[i].z(), img.depth[i]);
        // The point lies on its triangle's plane; the normal faces the camera (front face).
        const auto& t = m.triangles[org.labels[i]];
        const Eigen::Vector3f a = m.vertices[static_cast<std::size_t>(t[0])];
        EXPECT_NEAR(org.normals[i].dot(org.positions[i] - a), 0.0f, 1e-5f);
        EXPECT_LT(org.normals[i].dot(org.positions[i]), 0.0f);
    }
    // Into another frame: points move, the sensor pose is recorded.
    const Eigen::Isometry3f T = pk::look_at(Eigen::Vector3f(1, 2, 3), Eigen::Vector3f::Zero());
    const pk::PointCloud un =
        pk::depth_to_cloud(img, cam, {.organized = false, .T_frame_camera = T});
    EXPECT_EQ(un.size(), img.valid_count());
    EXPECT_EQ(un.height, 1u);
    EXPECT_EQ(un.count_invalid(), 0u);
    EXPECT_TRUE((un.sensor_origin - T.translation()).norm() < 1e-6f);
    EXPECT_TRUE(un.sensor_orientation.toRotationMatrix().isApprox(T.linear(), 1e-5f));
    std::size_t k = 0;
    for (std::size_t i = 0; i < org.size(); ++i) {
        if (!pk::is_finite(org.positions[i])) continue;
        EXPECT_TRUE((un.positions[k] - T * org.positions[i]).norm() < 1e-5f);
        ++k;
    }
    pk::PinholeCamera other = cam;
    other.width = 41;
    EXPECT_THROW((void)pk::depth_to_cloud(img, other), pk::InvalidArgument);
}

TEST(Rasterizer, RealMeshPointsLieOnTheirTriangles) {
    POINTKIT_REQUIRE_CGAL_MESH(path, "elephant.off");
    const pk::Mesh m = pk::read_mesh(path);
    ASSERT_GT(m.triangles.size(), 1000u);
    Eigen::Vector3f lo = m.vertices[0], hi = m.vertices[0];
    for (const auto& v : m.vertices) {
        lo = lo.cwiseMin(v);
        hi = hi.cwiseMax(v);
    }
    const Eigen::Vector3f centre = (lo + hi) / 2;
    const float size = (hi - lo).norm();
    const auto cam = pk::PinholeCamera::from_vertical_fov(120, 120, 0.9);
    const Eigen::Isometry3f T =
        pk::look_at(centre + Eigen::Vector3f(0.3f, 0.4f, 1.0f).normalized() * 1.2f * size, centre);
    const pk::DepthImage img = pk::render_depth(m, cam, T, {.normals = true});
    const pk::PointCloud cloud = pk::depth_to_cloud(
        img, cam, {.organized = false, .T_frame_camera = T, .triangle_labels = true});
    EXPECT_GT(cloud.size(), 1000u);
    for (std::size_t i = 0; i < cloud.size(); ++i) {
        const auto& t = m.triangles[cloud.labels[i]];
        const Eigen::Vector3f a = m.vertices[static_cast<std::size_t>(t[0])];
        const Eigen::Vector3f n = cloud.normals[i];
        EXPECT_NEAR(n.dot(cloud.positions[i] - a), 0.0f, 1e-5f * size);
    }
}
