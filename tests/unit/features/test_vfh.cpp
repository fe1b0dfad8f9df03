// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "pointkit/core/error.hpp"
#include "pointkit/features/vfh.hpp"

namespace pk = pointkit;

namespace {

/// Points on the disc z = 0 (radius 0.1 m), normals +z.
pk::PointCloud flat_disc(int n = 200, unsigned seed = 3) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-0.1f, 0.1f);
    pk::PointCloud c;
    while (static_cast<int>(c.size()) < n) {
        const float x = u(rng), y = u(rng);
        if (x * x + y * y > 0.01f) continue;
        c.positions.emplace_back(x, y, 0.0f);
        c.normals.emplace_back(0.0f, 0.0f, 1.0f);
    }
    c.width = static_cast<uint32_t>(c.size());
    return c;
}

/// A patch of the sphere of radius 0.2 about (0, 0, 1) facing the origin, outward normals.
pk::PointCloud sphere_cap(int n = 500, unsigned seed = 5) {
    std::mt19937 rng(seed);
    std::normal_distribution<float> g(0.0f, 1.0f);
    pk::PointCloud c;
    const Eigen::Vector3f centre(0.0f, 0.0f, 1.0f);
    while (static_cast<int>(c.size()) < n) {
        Eigen::Vector3f d(g(rng), g(rng), g(rng));
        d.normalize();
        if (d.z() > -0.3f) continue;  // the part seen from the origin
        c.positions.push_back(centre + 0.2f * d);
        c.normals.push_back(d);
    }
    c.width = static_cast<uint32_t>(c.size());
    return c;
}

float sum(std::span<const float> v, int begin, int end) {
    float s = 0.0f;
    for (int i = begin; i < end; ++i) s += v[static_cast<std::size_t>(i)];
    return s;
}

TEST(Vfh, FlatDiscClosedForm) {
    const pk::PointCloud c = flat_disc();
    const auto r = pk::compute_vfh(
        c, {.viewpoint = Eigen::Vector3f(0.0f, 0.0f, 2.0f), .centroid = Eigen::Vector3f::Zero()});
    const auto h = r.descriptors.row(0);
    ASSERT_EQ(h.size(), static_cast<std::size_t>(pk::kVfhSize));
    // Every pair (centre, p) has f1 = f2 = f3 = 0: bin 22 of each, 100 / (n - 1) per point.
    const float expected = 100.0f * static_cast<float>(c.size()) / static_cast<float>(c.size() - 1);
    for (int k = 0; k < 3; ++k) {
        EXPECT_NEAR(h[static_cast<std::size_t>(k * 45 + 22)], expected, 1e-3f) << k;
        EXPECT_NEAR(sum(h, k * 45, k * 45 + 45), expected, 1e-3f) << k;
    }
    EXPECT_EQ(sum(h, 135, 180), 0.0f);  // no size component by default
    // Every normal faces the viewpoint: the last viewpoint bin holds 100.
    EXPECT_NEAR(h[307], 100.0f, 1e-3f);
    EXPECT_NEAR(sum(h, 180, 308), 100.0f, 1e-3f);
}

TEST(Vfh, SumsAndSizeComponent) {
    const pk::PointCloud c = sphere_cap();
    const auto r = pk::compute_vfh(c, {.normalize_distances = true, .size_component = true});
    const auto h = r.descriptors.row(0);
    const float n = static_cast<float>(c.size());
    for (int k = 0; k < 4; ++k)
        EXPECT_NEAR(sum(h, k * 45, k * 45 + 45), 100.0f * n / (n - 1), 1e-2f);
    EXPECT_NEAR(sum(h, 180, 308), 100.0f, 1e-3f);
    // Unnormalised: counts.
    const auto counts = pk::compute_vfh(c, {.normalize_bins = false, .size_component = true});
    EXPECT_FLOAT_EQ(sum(counts.descriptors.row(0), 180, 308), n);
    EXPECT_FLOAT_EQ(sum(counts.descriptors.row(0), 135, 180), n);
    // f2 and f3 (cosines binned as angles, as PCL) stay within the middle 15 bins.
    for (int k = 1; k < 3; ++k) {
        EXPECT_EQ(sum(h, k * 45, k * 45 + 15), 0.0f);
        EXPECT_EQ(sum(h, k * 45 + 30, k * 45 + 45), 0.0f);
    }
}

TEST(Vfh, InvariantUnderRigidMotionOfCloudAndViewpoint) {
    const pk::PointCloud c = sphere_cap();
    const Eigen::Vector3f vp(0.05f, -0.02f, 0.0f);
    Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
    T.rotate(Eigen::AngleAxisf(0.7f, Eigen::Vector3f(0.3f, 1.0f, -0.2f).normalized()));
    T.translation() = Eigen::Vector3f(0.4f, -0.1f, 0.25f);
    pk::PointCloud m = c;
    for (std::size_t i = 0; i < c.size(); ++i) {
        m.positions[i] = T * c.positions[i];
        m.normals[i] = T.linear() * c.normals[i];
    }
    const pk::VfhParams p{.viewpoint = vp, .normalize_distances = true, .size_component = true};
    pk::VfhParams pm = p;
    pm.viewpoint = T * vp;
    // Keep the results alive: row() is a view into them.
    const pk::DescriptorResult ra = pk::compute_vfh(c, p);
    const pk::DescriptorResult rb = pk::compute_vfh(m, pm);
    const auto a = ra.descriptors.row(0);
    const auto b = rb.descriptors.row(0);
    double diff = 0.0, norm = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) {
        diff += std::fabs(a[i] - b[i]);
        norm += a[i];
    }
    EXPECT_LT(diff / norm, 0.01);  // a few points may change bin in the last bit
}

TEST(Vfh, IndicesAndNonFinitePoints) {
    pk::PointCloud c = sphere_cap(300);
    const auto whole = pk::compute_vfh(c);
    // NaN positions and normals are left out.
    pk::PointCloud d = c;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    d.positions.emplace_back(nan, 0.0f, 0.0f);
    d.normals.emplace_back(0.0f, 0.0f, 1.0f);
    d.positions.emplace_back(0.0f, 0.0f, 1.0f);
    d.normals.emplace_back(nan, nan, nan);
    d.width = static_cast<uint32_t>(d.size());
    const auto with_nan = pk::compute_vfh(d);
    for (int b = 0; b < pk::kVfhSize; ++b)
        EXPECT_EQ(whole.descriptors.row(0)[static_cast<std::size_t>(b)],
                  with_nan.descriptors.row(0)[static_cast<std::size_t>(b)]);
    // A subset by indices equals the selected cloud.
    std::vector<int> idx;
    pk::PointCloud sub;
    for (int i = 0; i < 300; i += 2) {
        idx.push_back(i);
        sub.positions.push_back(c.positions[static_cast<std::size_t>(i)]);
        sub.normals.push_back(c.normals[static_cast<std::size_t>(i)]);
    }
    sub.width = static_cast<uint32_t>(sub.size());
    const auto a = pk::compute_vfh(c, {}, idx).descriptors;
    const auto b = pk::compute_vfh(sub).descriptors;
    EXPECT_EQ(a.data, b.data);
}

TEST(Vfh, DegenerateAndErrors) {
    pk::PointCloud one;
    one.positions.emplace_back(0.0f, 0.0f, 1.0f);
    one.normals.emplace_back(0.0f, 0.0f, -1.0f);
    one.width = 1;
    const auto r = pk::compute_vfh(one);
    EXPECT_EQ(r.invalid, 1u);
    EXPECT_FALSE(r.descriptors.is_valid(0));
    EXPECT_EQ(pk::compute_vfh(pk::PointCloud{}).invalid, 1u);  // empty: a NaN row
    pk::PointCloud no_normals;
    no_normals.positions.emplace_back(0.0f, 0.0f, 1.0f);
    no_normals.width = 1;
    EXPECT_THROW((void)pk::compute_vfh(no_normals), pk::InvalidArgument);
    const std::vector<int> bad{5};
    EXPECT_THROW((void)pk::compute_vfh(one, {}, bad), pk::InvalidArgument);
    EXPECT_THROW((void)pk::compute_vfh(one, {.viewpoint = Eigen::Vector3f(
                                                 std::numeric_limits<float>::infinity(), 0, 0)}),
                 pk::InvalidArgument);
}

}  // namespace
