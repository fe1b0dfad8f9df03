// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "pointkit/core/error.hpp"
#include "pointkit/features/crh.hpp"

namespace pk = pointkit;

namespace {

/// An asymmetric bumpy patch seen by a camera at the origin: points around `centre`, normals
/// of z = f(x, y) oriented towards the camera.
pk::PointCloud bumpy_view(const Eigen::Vector3f& centre, unsigned seed = 11) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-0.1f, 0.1f);
    pk::PointCloud c;
    for (int i = 0; i < 2000; ++i) {
        const float x = u(rng), y = 0.6f * u(rng) + 0.02f;
        const float z =
            0.05f * std::sin(20.0f * x) + 0.03f * std::cos(13.0f * y + 1.0f) + 0.2f * x * y;
        const float dzdx = std::cos(20.0f * x) + 0.2f * y;
        const float dzdy = -0.39f * std::sin(13.0f * y + 1.0f) + 0.2f * x;
        Eigen::Vector3f n(dzdx, dzdy, -1.0f);  // towards -z, the camera
        c.positions.push_back(centre + Eigen::Vector3f(x, y, -z));
        c.normals.push_back(Eigen::Vector3f(n.x(), n.y(), n.z()).normalized());
    }
    c.width = static_cast<uint32_t>(c.size());
    return c;
}

Eigen::Vector3f centroid(const pk::PointCloud& c) {
    Eigen::Vector3f s = Eigen::Vector3f::Zero();
    for (const auto& p : c.positions) s += p;
    return s / static_cast<float>(c.size());
}

/// The view rotated by `deg` about the ray from the camera through its centroid.
pk::PointCloud rolled(const pk::PointCloud& c, float deg) {
    const Eigen::Vector3f axis = centroid(c).normalized();
    const Eigen::Matrix3f R =
        Eigen::AngleAxisf(deg * std::numbers::pi_v<float> / 180.0f, axis).toRotationMatrix();
    pk::PointCloud out = c;
    for (std::size_t i = 0; i < c.size(); ++i) {
        out.positions[i] = R * c.positions[i];
        out.normals[i] = R * c.normals[i];
    }
    return out;
}

double mean_distance(const pk::PointCloud& a, const pk::PointCloud& b, const Eigen::Matrix4f& T) {
    double s = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) {
        const Eigen::Vector4f p = T * b.positions[i].homogeneous();
        s += (a.positions[i] - p.head<3>()).norm();
    }
    return s / static_cast<double>(a.size());
}

TEST(Crh, SpectrumOfTheHistogram) {
    const pk::PointCloud v = bumpy_view(Eigen::Vector3f(0.0f, 0.0f, 1.0f));
    const auto r = pk::compute_crh(v, centroid(v));
    ASSERT_EQ(r.descriptors.dim, pk::kCrhSize);
    const auto h = r.descriptors.row(0);
    EXPECT_EQ(h[0], 1.0f);
    // |X_k| <= X_0 = 1 for the DFT of a non-negative histogram summing to 1.
    for (int k = 1; k < 45; ++k)
        EXPECT_LE(
            std::hypot(h[static_cast<std::size_t>(2 * k - 1)], h[static_cast<std::size_t>(2 * k)]),
            1.0f + 1e-5f);
}

class CrhRollRecovery : public ::testing::TestWithParam<float> {};

TEST_P(CrhRollRecovery, RecoversTheRollWithinOneBin) {
    const float deg = GetParam();
    for (const Eigen::Vector3f& centre :
         {Eigen::Vector3f(0.0f, 0.0f, 1.0f), Eigen::Vector3f(0.3f, -0.2f, 0.9f)}) {
        const pk::PointCloud target = bumpy_view(centre);
        const pk::PointCloud input = rolled(target, deg);
        const Eigen::Vector3f ct = centroid(target), ci = centroid(input);
        const auto rt = pk::compute_crh(target, ct);
        const auto ri = pk::compute_crh(input, ci);
        const auto rolls = pk::align_crh(ri.descriptors.row(0), rt.descriptors.row(0), ci, ct);
        ASSERT_FALSE(rolls.empty());
        // PCL's convention: the input is the target rolled by -angle_deg.
        const float err = std::fabs(std::remainder(-rolls[0].angle_deg - deg, 360.0f));
        EXPECT_LE(err, 4.0f) << "roll " << deg << " found " << rolls[0].angle_deg;
        // The transform brings the target view onto the input view (4 degrees of roll on a
        // 0.1 m patch: < 1 cm on average).
        EXPECT_LT(mean_distance(input, target, rolls[0].T_input_target), 0.01) << deg;
    }
}

INSTANTIATE_TEST_SUITE_P(Angles, CrhRollRecovery,
                         ::testing::Values(0.0f, 10.0f, 37.0f, 90.0f, 151.0f, 200.0f, 275.0f,
                                           333.0f));

TEST(Crh, DegenerateAndErrors) {
    pk::PointCloud empty;
    EXPECT_EQ(pk::compute_crh(empty, Eigen::Vector3f(0, 0, 1)).invalid, 1u);
    pk::PointCloud along;  // every normal along the ray: no votes
    along.positions.emplace_back(0.0f, 0.0f, 1.0f);
    along.normals.emplace_back(0.0f, 0.0f, -1.0f);
    along.width = 1;
    EXPECT_EQ(pk::compute_crh(along, Eigen::Vector3f(0, 0, 1)).invalid, 1u);
    EXPECT_THROW((void)pk::compute_crh(along, Eigen::Vector3f(NAN, 0, 1)), pk::InvalidArgument);
    const std::vector<float> short_crh(10, 0.0f), ok(pk::kCrhSize, 0.5f);
    EXPECT_THROW((void)pk::align_crh(short_crh, ok, {0, 0, 1}, {0, 0, 1}), pk::InvalidArgument);
    EXPECT_THROW((void)pk::align_crh(ok, ok, {0, 0, 1}, {0, 0, 1}, {.max_peaks = 0}),
                 pk::InvalidArgument);
}

}  // namespace
