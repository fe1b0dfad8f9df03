// SPDX-License-Identifier: BSD-3-Clause
// compute_integral_image_normals on depth images rendered here by a pinhole camera: planes
// (normal exact), a sphere (normals radial), holes, steps, border policies, threads, errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/features/integral_image_normals.hpp"

namespace pk = pointkit;

namespace {

using Method = pk::IntegralNormalMethod;
using Border = pk::IntegralBorderPolicy;

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr Method kAllMethods[] = {Method::kCovarianceMatrix, Method::kAverage3dGradient,
                                  Method::kAverageDepthChange, Method::kSimple3dGradient};

std::string name(Method m) {
    switch (m) {
        case Method::kCovarianceMatrix:
            return "covariance";
        case Method::kAverage3dGradient:
            return "3d gradient";
        case Method::kAverageDepthChange:
            return "depth change";
        case Method::kSimple3dGradient:
            return "simple gradient";
    }
    return "?";
}

/// Pinhole camera at the origin looking down +z (x right, y down), like a Kinect's depth frame.
struct Camera {
    int width = 160;
    int height = 120;
    double f = 140.0;  // focal length [pixels]
    [[nodiscard]] Eigen::Vector3d ray(int u, int v) const {
        return {(u - (width - 1) / 2.0) / f, (v - (height - 1) / 2.0) / f, 1.0};
    }
};

/// Renders `hit(ray) -> ray parameter t (NaN for no return)` into an organized cloud; the point
/// is t * ray, so its z is t.
template <typename Hit>
pk::PointCloud render(const Camera& cam, const Hit& hit) {
    pk::PointCloud c;
    c.positions.reserve(static_cast<std::size_t>(cam.width) * cam.height);
    for (int v = 0; v < cam.height; ++v)
        for (int u = 0; u < cam.width; ++u) {
            const Eigen::Vector3d d = cam.ray(u, v);
            const double t = hit(d, u, v);
            c.positions.push_back(std::isfinite(t) ? Eigen::Vector3f((t * d).cast<float>())
                                                   : Eigen::Vector3f::Constant(kNaN));
        }
    c.width = static_cast<uint32_t>(cam.width);
    c.height = static_cast<uint32_t>(cam.height);
    return c;
}

/// The plane n . p = offset (n unit), seen from the origin.
pk::PointCloud plane(const Camera& cam, const Eigen::Vector3d& n, double offset) {
    return render(cam, [&](const Eigen::Vector3d& d, int, int) { return offset / n.dot(d); });
}

/// Near intersection with the sphere |p - center| = radius, NaN when the ray misses.
double sphere_hit(const Eigen::Vector3d& d, const Eigen::Vector3d& center, double radius) {
    const double a = d.squaredNorm();
    const double b = -2.0 * d.dot(center);
    const double c = center.squaredNorm() - radius * radius;
    const double disc = b * b - 4.0 * a * c;
    if (disc < 0.0) return std::numeric_limits<double>::quiet_NaN();
    return (-b - std::sqrt(disc)) / (2.0 * a);
}

/// Angle between two vectors [deg], accurate for tiny angles.
double angle_deg(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
    const Eigen::Vector3d x = a.cast<double>(), y = b.cast<double>();
    return std::atan2(x.cross(y).norm(), x.dot(y)) * 180.0 / std::numbers::pi;
}

bool bitwise_equal(const pk::NormalResult& a, const pk::NormalResult& b) {
    return a.normals.size() == b.normals.size() && a.invalid == b.invalid &&
           std::memcmp(a.normals.data(), b.normals.data(),
                       a.normals.size() * sizeof(Eigen::Vector3f)) == 0 &&
           std::memcmp(a.curvatures.data(), b.curvatures.data(),
                       a.curvatures.size() * sizeof(float)) == 0;
}

const Eigen::Vector3d kTiltedNormal = Eigen::Vector3d(0.3, -0.2, -1.0).normalized();

}  // namespace

TEST(IntegralImageNormals, PlaneNormalIsExactForEveryMethod) {
    const Camera cam;
    const pk::PointCloud cloud = plane(cam, kTiltedNormal, -1.0);  // z around 1 m
    const Eigen::Vector3f expected = kTiltedNormal.cast<float>();  // faces the camera
    for (const Method m : kAllMethods) {
        SCOPED_TRACE(name(m));
        const auto r = pk::compute_integral_image_normals(cloud, {.method = m});
        ASSERT_EQ(r.normals.size(), cloud.size());
        std::size_t valid = 0;
        double worst = 0.0;
        for (std::size_t i = 0; i < cloud.size(); ++i) {
            if (!pk::is_finite(r.normals[i])) continue;
            ++valid;
            EXPECT_NEAR(r.normals[i].norm(), 1.0f, 1e-6f);
            worst = std::max(worst, angle_deg(r.normals[i], expected));
        }
        // kIgnore: everything but the 10-pixel border.
        EXPECT_EQ(valid, static_cast<std::size_t>((cam.width - 20) * (cam.height - 20)));
        EXPECT_EQ(r.invalid, cloud.size() - valid);
        // The depth-change method reads depths as a linear function of the pixel, which a
        // tilted plane seen in perspective is only approximately.
        EXPECT_LT(worst, m == Method::kAverageDepthChange ? 0.5 : 1e-3);
        for (std::size_t i = 0; i < cloud.size(); ++i) {
            if (m == Method::kCovarianceMatrix && pk::is_finite(r.normals[i]))
                EXPECT_LT(r.curvatures[i], 1e-6f);
            else
                EXPECT_TRUE(std::isnan(r.curvatures[i]));
        }
    }
}

TEST(IntegralImageNormals, FrontoParallelPlaneIsExactEvenForDepthChange) {
    const Camera cam;
    const pk::PointCloud cloud = plane(cam, Eigen::Vector3d(0, 0, 1), 0.8);
    const auto r =
        pk::compute_integral_image_normals(cloud, {.method = Method::kAverageDepthChange});
    for (std::size_t i = 0; i < cloud.size(); ++i) {
        if (!pk::is_finite(r.normals[i])) continue;
        EXPECT_LT(angle_deg(r.normals[i], Eigen::Vector3f(0, 0, -1)), 1e-4);
    }
    EXPECT_EQ(r.invalid, cloud.size() - static_cast<std::size_t>(140 * 100));
}

TEST(IntegralImageNormals, SphereNormalsAreRadialAwayFromItsSilhouette) {
    const Camera cam{.width = 320, .height = 240, .f = 280.0};
    const Eigen::Vector3d center(0.02, -0.01, 1.0);
    const double radius = 0.3;
    const pk::PointCloud cloud = render(
        cam, [&](const Eigen::Vector3d& d, int, int) { return sphere_hit(d, center, radius); });
    // Pixels whose 25 x 25 neighbourhood is all on the sphere: far from the silhouette, where
    // the depth-change map shrinks the window.
    const auto far_from_edge = [&](int u, int v) {
        constexpr int kMargin = 12;
        for (int dv = -kMargin; dv <= kMargin; ++dv)
            for (int du = -kMargin; du <= kMargin; ++du) {
                const int uu = u + du, vv = v + dv;
                if (uu < 0 || vv < 0 || uu >= cam.width || vv >= cam.height) return false;
                if (!pk::is_finite(cloud.at(static_cast<uint32_t>(vv), static_cast<uint32_t>(uu))))
                    return false;
            }
        return true;
    };
    struct Expect {
        Method method;
        float smoothing;
        double max_deg;
        double mean_deg;
    };
    // Measured max / mean [deg]: covariance 0.34 / 0.097, 3D gradient 0.48 / 0.12, simple
    // gradient 0.37 / 0.099 with a symmetric 9-pixel window; depth change 0.40 / 0.088 with 10
    // pixels (the window size for which its single points sit at the half windows' centres).
    for (const Expect e : {Expect{Method::kCovarianceMatrix, 9.0f, 0.4, 0.12},
                           Expect{Method::kAverage3dGradient, 9.0f, 0.55, 0.15},
                           Expect{Method::kAverageDepthChange, 10.0f, 0.5, 0.11},
                           Expect{Method::kSimple3dGradient, 9.0f, 0.45, 0.12}}) {
        SCOPED_TRACE(name(e.method));
        const auto r = pk::compute_integral_image_normals(
            cloud, {.method = e.method, .smoothing_size = e.smoothing});
        double worst = 0.0, sum = 0.0;
        int counted = 0;
        for (int v = 0; v < cam.height; ++v)
            for (int u = 0; u < cam.width; ++u) {
                if (!far_from_edge(u, v)) continue;
                const std::size_t i = static_cast<std::size_t>(v) * cam.width + u;
                ASSERT_TRUE(pk::is_finite(r.normals[i])) << u << "," << v;
                const Eigen::Vector3f radial =
                    (cloud.positions[i].cast<double>() - center).normalized().cast<float>();
                const double a = angle_deg(r.normals[i], radial);
                worst = std::max(worst, a);
                sum += a;
                ++counted;
                if (e.method == Method::kCovarianceMatrix) {
                    EXPECT_GT(r.curvatures[i], 0.0f);
                }
            }
        ASSERT_GT(counted, 10000);
        EXPECT_LT(worst, e.max_deg);
        EXPECT_LT(sum / counted, e.mean_deg);
        // Outside the sphere: no return, no normal.
        EXPECT_FALSE(pk::is_finite(r.normals[0]));
    }
}

TEST(IntegralImageNormals, HolesGiveNaNAndDoNotLeakIntoNeighbours) {
    const Camera cam;
    // A 12 x 8 hole in the middle of the tilted plane.
    const pk::PointCloud cloud = render(cam, [&](const Eigen::Vector3d& d, int u, int v) {
        if (u >= 70 && u < 82 && v >= 50 && v < 58) return std::numeric_limits<double>::quiet_NaN();
        return -1.0 / kTiltedNormal.dot(d);
    });
    const Eigen::Vector3f expected = kTiltedNormal.cast<float>();
    for (const Method m : kAllMethods) {
        SCOPED_TRACE(name(m));
        const auto r = pk::compute_integral_image_normals(cloud, {.method = m});
        std::size_t near_hole_valid = 0;
        for (int v = 10; v < cam.height - 10; ++v)
            for (int u = 10; u < cam.width - 10; ++u) {
                const std::size_t i = static_cast<std::size_t>(v) * cam.width + u;
                const bool in_hole = u >= 70 && u < 82 && v >= 50 && v < 58;
                const bool touches = u >= 69 && u <= 82 && v >= 49 && v <= 58;
                if (in_hole || touches) {
                    // Hole pixels and their finite neighbours (depth-change pixels, distance 0).
                    EXPECT_FALSE(pk::is_finite(r.normals[i])) << u << "," << v;
                    EXPECT_TRUE(std::isnan(r.curvatures[i]));
                    continue;
                }
                const bool far = u < 59 || u > 92 || v < 39 || v > 68;
                if (far) {
                    ASSERT_TRUE(pk::is_finite(r.normals[i])) << u << "," << v;
                }
                if (!pk::is_finite(r.normals[i])) continue;
                if (!far) ++near_hole_valid;
                // The shrunk windows never reach the hole, so the plane stays exact. Depth
                // change: only windows of 4k + 2 pixels put its single points at the half
                // windows' centres; shrunk ones are off by half a pixel (measured: 4.7 deg).
                if (m == Method::kAverageDepthChange && !far) continue;
                EXPECT_LT(angle_deg(r.normals[i], expected),
                          m == Method::kAverageDepthChange ? 0.5 : 1e-3)
                    << u << "," << v;
            }
        EXPECT_GT(near_hole_valid, 300u);  // windows shrink rather than give up
    }
}

TEST(IntegralImageNormals, DepthStepSeparatesTheTwoSurfaces) {
    const Camera cam;
    // Left half: fronto-parallel at 1 m; right half: the tilted plane pushed back to ~1.5 m.
    const pk::PointCloud cloud = render(cam, [&](const Eigen::Vector3d& d, int u, int) {
        return u < cam.width / 2 ? 1.0 : -1.5 / kTiltedNormal.dot(d);
    });
    for (const Method m : {Method::kCovarianceMatrix, Method::kAverage3dGradient}) {
        SCOPED_TRACE(name(m));
        const auto r = pk::compute_integral_image_normals(cloud, {.method = m});
        for (int v = 10; v < cam.height - 10; ++v)
            for (int u = 10; u < cam.width - 10; ++u) {
                const std::size_t i = static_cast<std::size_t>(v) * cam.width + u;
                if (u == cam.width / 2 - 1 || u == cam.width / 2) {
                    EXPECT_FALSE(pk::is_finite(r.normals[i]));  // on the step
                    continue;
                }
                if (!pk::is_finite(r.normals[i])) {
                    EXPECT_LE(std::abs(u - cam.width / 2), 3);  // window would be <= 2 pixels
                    continue;
                }
                const Eigen::Vector3f expected = u < cam.width / 2
                                                     ? Eigen::Vector3f(0, 0, -1)
                                                     : Eigen::Vector3f(kTiltedNormal.cast<float>());
                EXPECT_LT(angle_deg(r.normals[i], expected), 1e-3) << u << "," << v;
            }
        // A factor large enough to ignore a 0.5 m step mixes the two surfaces at the step.
        const auto mixed =
            pk::compute_integral_image_normals(cloud, {.method = m, .max_depth_change_factor = 1});
        const std::size_t i = static_cast<std::size_t>(60) * cam.width + cam.width / 2;
        ASSERT_TRUE(pk::is_finite(mixed.normals[i]));
        EXPECT_GT(angle_deg(mixed.normals[i], Eigen::Vector3f(0, 0, -1)), 1.0);
    }
}

TEST(IntegralImageNormals, BorderPolicies) {
    const Camera cam;
    const pk::PointCloud cloud = plane(cam, kTiltedNormal, -1.0);
    const Eigen::Vector3f expected = kTiltedNormal.cast<float>();
    for (const Method m :
         {Method::kCovarianceMatrix, Method::kAverage3dGradient, Method::kAverageDepthChange}) {
        SCOPED_TRACE(name(m));
        // kIgnore: exactly the pixels within int(smoothing_size) of the border are NaN.
        const auto ignore =
            pk::compute_integral_image_normals(cloud, {.method = m, .smoothing_size = 6.5f});
        for (int v = 0; v < cam.height; ++v)
            for (int u = 0; u < cam.width; ++u) {
                const bool inside = u >= 6 && u < cam.width - 6 && v >= 6 && v < cam.height - 6;
                EXPECT_EQ(
                    pk::is_finite(ignore.normals[static_cast<std::size_t>(v) * cam.width + u]),
                    inside)
                    << u << "," << v;
            }
        // kMirror: every pixel has a normal; reflected windows hold points of the same plane,
        // so the covariance and the gradients stay exact. The depth-change method pairs
        // reflected mean depths with reflected single points, which is only approximate: at the
        // border itself its left and right points coincide and the tangent degenerates, and PCL's
        // reflection drops the last column or row of a window that reaches it; it is checked
        // where its windows stay clear of the last column.
        const auto mirror = pk::compute_integral_image_normals(
            cloud, {.method = m, .smoothing_size = 6.5f, .border = Border::kMirror});
        const bool depth = m == Method::kAverageDepthChange;
        const int finite_from = depth ? 2 : 0;
        const int exact_from = depth ? 4 : 0;
        if (!depth) {
            EXPECT_EQ(mirror.invalid, 0u);
        }
        double worst = 0.0;
        for (int v = finite_from; v < cam.height - finite_from; ++v)
            for (int u = finite_from; u < cam.width - finite_from; ++u) {
                const auto& n = mirror.normals[static_cast<std::size_t>(v) * cam.width + u];
                ASSERT_TRUE(pk::is_finite(n)) << u << "," << v;
                if (std::min({u, v, cam.width - 1 - u, cam.height - 1 - v}) < exact_from) continue;
                worst = std::max(worst, angle_deg(n, expected));
            }
        EXPECT_LT(worst, depth ? 0.5 : 1e-3);
    }
}

TEST(IntegralImageNormals, DepthDependentSmoothingAndViewpoint) {
    const Camera cam;
    const pk::PointCloud cloud = plane(cam, kTiltedNormal, -1.0);
    const auto r = pk::compute_integral_image_normals(
        cloud, {.method = Method::kCovarianceMatrix, .depth_dependent_smoothing = true});
    const Eigen::Vector3f expected = kTiltedNormal.cast<float>();
    EXPECT_EQ(r.invalid, cloud.size() - static_cast<std::size_t>(140 * 100));
    for (const auto& n : r.normals)
        if (pk::is_finite(n)) {
            EXPECT_LT(angle_deg(n, expected), 1e-3);
        }

    // A viewpoint behind the plane flips every normal.
    const Eigen::Vector3f behind(0, 0, 10);
    const auto flipped = pk::compute_integral_image_normals(
        cloud, {.method = Method::kAverage3dGradient, .viewpoint = behind});
    EXPECT_EQ(flipped.viewpoint, behind);
    for (const auto& n : flipped.normals)
        if (pk::is_finite(n)) {
            EXPECT_LT(angle_deg(n, -expected), 1e-3);
        }
    // The default is the cloud's sensor origin.
    pk::PointCloud moved = cloud;
    moved.sensor_origin = behind;
    const auto by_origin =
        pk::compute_integral_image_normals(moved, {.method = Method::kAverage3dGradient});
    EXPECT_TRUE(bitwise_equal(by_origin, flipped));
}

TEST(IntegralImageNormals, SameResultForAnyThreadCount) {
    const Camera cam{.width = 200, .height = 150, .f = 170.0};
    const Eigen::Vector3d center(0.0, 0.0, 1.0);
    // A sphere in front of a wall, with a few holes: discontinuities, NaN, curved surfaces.
    const pk::PointCloud cloud = render(cam, [&](const Eigen::Vector3d& d, int u, int v) {
        if ((u * 7 + v * 13) % 97 == 0) return std::numeric_limits<double>::quiet_NaN();
        const double t = sphere_hit(d, center, 0.35);
        return std::isfinite(t) ? t : 1.6 / Eigen::Vector3d(0.1, 0.0, 1.0).normalized().dot(d);
    });
    for (const Method m : kAllMethods)
        for (const Border b : {Border::kIgnore, Border::kMirror}) {
            if (m == Method::kSimple3dGradient && b == Border::kMirror) continue;
            for (const bool depth_dependent : {false, true}) {
                SCOPED_TRACE(name(m) + (b == Border::kMirror ? " mirror" : " ignore"));
                pk::IntegralImageNormalParams p{
                    .method = m, .depth_dependent_smoothing = depth_dependent, .border = b};
                p.threads = 1;
                const auto one = pk::compute_integral_image_normals(cloud, p);
                p.threads = 2;
                const auto two = pk::compute_integral_image_normals(cloud, p);
                EXPECT_TRUE(bitwise_equal(one, two));
                EXPECT_LT(one.invalid, cloud.size() / 2);
            }
        }
}

TEST(IntegralImageNormals, ProgressIsReportedAndCancels) {
    const Camera cam;
    const pk::PointCloud cloud = plane(cam, kTiltedNormal, -1.0);
    double last = 0.0;
    const pk::ProgressCallback report = [&](double fraction, std::string_view) {
        last = fraction;
        return true;
    };
    (void)pk::compute_integral_image_normals(cloud, {.progress = &report});
    EXPECT_DOUBLE_EQ(last, 1.0);
    const pk::ProgressCallback cancel = [](double, std::string_view) { return false; };
    EXPECT_THROW((void)pk::compute_integral_image_normals(cloud, {.progress = &cancel}),
                 pk::Cancelled);
}

TEST(IntegralImageNormals, TinyImagesDoNotCrash) {
    for (const auto& [w, h] :
         {std::pair{1, 2}, std::pair{2, 2}, std::pair{3, 3}, std::pair{5, 40}}) {
        const pk::PointCloud cloud =
            plane(Camera{.width = w, .height = h, .f = 10.0}, Eigen::Vector3d(0, 0, 1), 1.0);
        for (const Method m : kAllMethods)
            for (const Border b : {Border::kIgnore, Border::kMirror}) {
                if (m == Method::kSimple3dGradient && b == Border::kMirror) continue;
                const auto r = pk::compute_integral_image_normals(
                    cloud, {.method = m, .smoothing_size = 30, .border = b});
                EXPECT_EQ(r.normals.size(), cloud.size());
            }
    }
}

TEST(IntegralImageNormals, Errors) {
    const pk::PointCloud organized = plane(Camera{}, kTiltedNormal, -1.0);
    pk::PointCloud flat = organized;
    flat.width = static_cast<uint32_t>(flat.size());
    flat.height = 1;
    EXPECT_THROW((void)pk::compute_integral_image_normals(flat), pk::InvalidArgument);
    pk::PointCloud lying = organized;
    lying.width += 1;
    EXPECT_THROW((void)pk::compute_integral_image_normals(lying), pk::InvalidArgument);
    for (const float bad : {0.0f, -1.0f, kNaN, std::numeric_limits<float>::infinity()}) {
        EXPECT_THROW((void)pk::compute_integral_image_normals(organized, {.smoothing_size = bad}),
                     pk::InvalidArgument);
        EXPECT_THROW(
            (void)pk::compute_integral_image_normals(organized, {.max_depth_change_factor = bad}),
            pk::InvalidArgument);
    }
    EXPECT_THROW((void)pk::compute_integral_image_normals(
                     organized, {.method = Method::kSimple3dGradient, .border = Border::kMirror}),
                 pk::InvalidArgument);
    EXPECT_THROW((void)pk::compute_integral_image_normals(
                     organized, {.viewpoint = Eigen::Vector3f(kNaN, 0, 0)}),
                 pk::InvalidArgument);
    EXPECT_THROW(
        (void)pk::compute_integral_image_normals(organized, {.method = static_cast<Method>(9)}),
        pk::InvalidArgument);
    try {
        (void)pk::compute_integral_image_normals(organized, {.smoothing_size = -2.0f});
        FAIL();
    } catch (const pk::InvalidArgument& e) {
        EXPECT_NE(std::string(e.what()).find("smoothing_size"), std::string::npos);
    }
}
