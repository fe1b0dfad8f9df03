// SPDX-License-Identifier: BSD-3-Clause
// pointkit::compute_integral_image_normals against pcl::IntegralImageNormalEstimation on the
// organized Kinect milk scene (640 x 480): same NaN rows, the fraction of normals within 1 and 5
// degrees, curvature agreement. Thresholds sit just below the figures measured (in comments).
// PCL forms the covariance and solves it in float, pointkit in double: the disagreements are
// where PCL's float cancellation shows (thin, nearly flat windows).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include <pcl/features/integral_image_normal.h>
#include <pcl/point_types.h>

#include <Eigen/Eigenvalues>

#include "pointkit/features/integral_image_normals.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "test_data.hpp"

namespace pk = pointkit;

namespace {

constexpr const char* kMilkScene =
    "pcl-tutorials/correspondence_grouping/milk_cartoon_all_small_clorox.pcd";

using PclEstimator = pcl::IntegralImageNormalEstimation<pcl::PointXYZ, pcl::Normal>;

/// Element-by-element copy into PCL's type (organization and sensor origin kept).
pcl::PointCloud<pcl::PointXYZ>::Ptr to_pcl(const pk::PointCloud& c) {
    pcl::PointCloud<pcl::PointXYZ>::Ptr out(new pcl::PointCloud<pcl::PointXYZ>);
    out->resize(c.size());
    for (std::size_t i = 0; i < c.size(); ++i) {
        (*out)[i].x = c.positions[i].x();
        (*out)[i].y = c.positions[i].y();
        (*out)[i].z = c.positions[i].z();
    }
    out->width = c.width;
    out->height = c.height;
    out->is_dense = false;
    out->sensor_origin_ =
        Eigen::Vector4f(c.sensor_origin.x(), c.sensor_origin.y(), c.sensor_origin.z(), 0.0f);
    return out;
}

struct Agreement {
    std::size_t nan_mismatch = 0;  // rows NaN in one and not the other
    std::size_t both_valid = 0;
    double within_1deg = 0.0;  // fractions of both_valid
    double within_5deg = 0.0;
    double curvature_within_1pct = 0.0;  // |dc| <= 0.01 * max(c, 1e-3), of both_valid
};

Agreement compare(const pk::NormalResult& ours, const pcl::PointCloud<pcl::Normal>& theirs,
                  bool with_curvature) {
    Agreement a;
    std::size_t n1 = 0, n5 = 0, nc = 0;
    for (std::size_t i = 0; i < theirs.size(); ++i) {
        const Eigen::Vector3f p(theirs[i].normal_x, theirs[i].normal_y, theirs[i].normal_z);
        const bool pv = pk::is_finite(p);
        const bool kv = pk::is_finite(ours.normals[i]);
        if (pv != kv) ++a.nan_mismatch;
        if (!pv || !kv) continue;
        ++a.both_valid;
        const Eigen::Vector3d x = p.cast<double>(), y = ours.normals[i].cast<double>();
        const double deg = std::atan2(x.cross(y).norm(), x.dot(y)) * 180.0 / std::numbers::pi;
        n1 += deg <= 1.0 ? 1 : 0;
        n5 += deg <= 5.0 ? 1 : 0;
        if (with_curvature) {
            const double cp = theirs[i].curvature, ck = ours.curvatures[i];
            nc += std::abs(cp - ck) <= 0.01 * std::max(cp, 1e-3) ? 1 : 0;
        } else {
            EXPECT_TRUE(std::isnan(ours.curvatures[i]) && std::isnan(theirs[i].curvature));
        }
    }
    const auto denom = static_cast<double>(std::max<std::size_t>(a.both_valid, 1));
    a.within_1deg = static_cast<double>(n1) / denom;
    a.within_5deg = static_cast<double>(n5) / denom;
    a.curvature_within_1pct = static_cast<double>(nc) / denom;
    return a;
}

/// Curvature and normal of the window of pixel (x, y) from its points directly (two-pass
/// covariance in double): the ground truth both libraries approximate from integral images.
struct Reference {
    double curvature = 0.0;
    Eigen::Vector3d normal = Eigen::Vector3d::Zero();
};
Reference reference(const pk::PointCloud& cloud, int x, int y, int s) {
    std::vector<Eigen::Vector3d> pts;
    for (int r = y - s / 2; r < y - s / 2 + s; ++r)
        for (int c = x - s / 2; c < x - s / 2 + s; ++c) {
            const Eigen::Vector3f& p = cloud.at(static_cast<uint32_t>(r), static_cast<uint32_t>(c));
            if (pk::is_finite(p)) pts.push_back(p.cast<double>());
        }
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& p : pts) mean += p;
    mean /= static_cast<double>(pts.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (const auto& p : pts) cov += (p - mean) * (p - mean).transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
    return {std::max(es.eigenvalues()(0), 0.0) / cov.trace(), es.eigenvectors().col(0)};
}

double angle_deg(const Eigen::Vector3d& x, const Eigen::Vector3d& y) {
    return std::atan2(x.cross(y).norm(), std::abs(x.dot(y))) * 180.0 / std::numbers::pi;
}

struct Case {
    const char* label;
    pk::IntegralNormalMethod method;
    PclEstimator::NormalEstimationMethod pcl_method;
    pk::IntegralBorderPolicy border;
    double min_1deg;
    double min_5deg;
    double min_curvature;
    double max_nan_mismatch;  // fraction of all rows
    bool crop = false;        // the central 440 x 280 pixels, so the border holds data
};

// Readable names in ctest and gtest output instead of the struct's bytes.
void PrintTo(const Case& c, std::ostream* os) { *os << c.label; }

/// The central part of the scene (the Kinect frame's outer ring of pixels has no returns, which
/// would make the border policies agree trivially).
pk::PointCloud crop_center(const pk::PointCloud& c) {
    constexpr uint32_t kX0 = 100, kY0 = 100, kW = 440, kH = 280;
    pk::PointCloud out;
    for (uint32_t r = kY0; r < kY0 + kH; ++r)
        for (uint32_t col = kX0; col < kX0 + kW; ++col) out.positions.push_back(c.at(r, col));
    out.width = kW;
    out.height = kH;
    out.sensor_origin = c.sensor_origin;
    return out;
}

class IntegralNormalsParity : public ::testing::TestWithParam<Case> {};

TEST_P(IntegralNormalsParity, MilkScene) {
    POINTKIT_REQUIRE_DATA(kMilkScene);
    const Case& c = GetParam();
    const pk::PointCloud scene = pk::read_point_cloud(pk::testing::data_path(kMilkScene));
    ASSERT_EQ(scene.width, 640u);
    ASSERT_EQ(scene.height, 480u);
    const pk::PointCloud cloud = c.crop ? crop_center(scene) : scene;

    PclEstimator pcl_ne;
    pcl_ne.setNormalEstimationMethod(c.pcl_method);
    pcl_ne.setMaxDepthChangeFactor(0.02f);
    pcl_ne.setNormalSmoothingSize(10.0f);
    pcl_ne.setBorderPolicy(c.border == pk::IntegralBorderPolicy::kMirror
                               ? PclEstimator::BORDER_POLICY_MIRROR
                               : PclEstimator::BORDER_POLICY_IGNORE);
    pcl_ne.setInputCloud(to_pcl(cloud));
    pcl::PointCloud<pcl::Normal> theirs;
    pcl_ne.compute(theirs);
    ASSERT_EQ(theirs.size(), cloud.size());

    const pk::NormalResult ours =
        pk::compute_integral_image_normals(cloud, {.method = c.method,
                                                   .smoothing_size = 10.0f,
                                                   .max_depth_change_factor = 0.02f,
                                                   .border = c.border});
    const bool with_curvature = c.method == pk::IntegralNormalMethod::kCovarianceMatrix;
    const Agreement a = compare(ours, theirs, with_curvature);
    std::printf(
        "[%s] valid %zu, NaN mismatches %zu, within 1 deg %.6f, within 5 deg %.6f, "
        "curvature within 1%% %.4f\n",
        c.label, a.both_valid, a.nan_mismatch, a.within_1deg, a.within_5deg,
        a.curvature_within_1pct);
    EXPECT_GT(a.both_valid, cloud.size() / 2);
    std::printf("[%s] %zu of %zu rows NaN\n", c.label, ours.invalid, cloud.size());
    EXPECT_LE(static_cast<double>(a.nan_mismatch), c.max_nan_mismatch * cloud.size());
    EXPECT_GE(a.within_1deg, c.min_1deg);
    EXPECT_GE(a.within_5deg, c.min_5deg);
    if (!with_curvature) return;
    EXPECT_GE(a.curvature_within_1pct, c.min_curvature);

    // Who is right where the two disagree: every 7th pixel with both normals, against the
    // window's own points (window side from PCL's distance map, away from the image border).
    const float* distance = pcl_ne.getDistanceMap();
    std::size_t sampled = 0, ours_1pct = 0, pcl_1pct = 0, ours_01deg = 0, pcl_01deg = 0;
    for (std::size_t i = 0; i < cloud.size(); i += 7) {
        const int x = static_cast<int>(i % cloud.width), y = static_cast<int>(i / cloud.width);
        if (x < 10 || y < 10 || x >= static_cast<int>(cloud.width) - 10 ||
            y >= static_cast<int>(cloud.height) - 10)
            continue;
        if (!pk::is_finite(ours.normals[i]) || !std::isfinite(theirs[i].normal_x)) continue;
        const int s = static_cast<int>(std::min(distance[i], 10.0f));
        const Reference ref = reference(cloud, x, y, s);
        const auto close = [&](double curvature) {
            return std::abs(curvature - ref.curvature) <= 0.01 * std::max(ref.curvature, 1e-3);
        };
        ++sampled;
        ours_1pct += close(ours.curvatures[i]) ? 1 : 0;
        pcl_1pct += close(theirs[i].curvature) ? 1 : 0;
        ours_01deg += angle_deg(ours.normals[i].cast<double>(), ref.normal) <= 0.1 ? 1 : 0;
        const Eigen::Vector3d pn(theirs[i].normal_x, theirs[i].normal_y, theirs[i].normal_z);
        pcl_01deg += angle_deg(pn, ref.normal) <= 0.1 ? 1 : 0;
    }
    const auto frac = [&](std::size_t k) { return static_cast<double>(k) / sampled; };
    std::printf(
        "[%s] against the window's points (%zu samples): curvature within 1%%: pointkit "
        "%.4f, PCL %.4f; normal within 0.1 deg: pointkit %.4f, PCL %.4f\n",
        c.label, sampled, frac(ours_1pct), frac(pcl_1pct), frac(ours_01deg), frac(pcl_01deg));
    ASSERT_GT(sampled, 10000u);
    // Measured: pointkit 1.0000 and 1.0000; PCL 0.33 and 0.92 (full scene).
    EXPECT_GE(frac(ours_1pct), 0.999);
    EXPECT_GE(frac(ours_01deg), 0.999);
}

using M = pk::IntegralNormalMethod;
using B = pk::IntegralBorderPolicy;
INSTANTIATE_TEST_SUITE_P(
    Methods, IntegralNormalsParity,
    ::testing::Values(
        // label, methods, border, min within 1 deg, min within 5 deg, min curvature within 1%,
        // max NaN mismatches (fraction of rows), cropped. Measured in the comments.
        // 0.993404, 0.999898, 0.3348 (PCL's float covariance: see the reference check), 0
        Case{"covariance", M::kCovarianceMatrix, PclEstimator::COVARIANCE_MATRIX, B::kIgnore, 0.993,
             0.9998, 0.33, 0.0, false},
        // 1.000000, 1.000000, -, 0
        Case{"3d gradient", M::kAverage3dGradient, PclEstimator::AVERAGE_3D_GRADIENT, B::kIgnore,
             0.9999, 0.9999, 0.0, 0.0, false},
        // 1.000000, 1.000000, -, 0
        Case{"simple gradient", M::kSimple3dGradient, PclEstimator::SIMPLE_3D_GRADIENT, B::kIgnore,
             0.9999, 0.9999, 0.0, 0.0, false},
        // 0.008159, 0.051643, -, 1206 rows: pointkit's deliberate deviation (the vertical tangent
        // points, see the header). With PCL's points it measured 1.000000, 1.000000, 0 rows.
        Case{"depth change", M::kAverageDepthChange, PclEstimator::AVERAGE_DEPTH_CHANGE, B::kIgnore,
             0.005, 0.04, 0.0, 0.005, false},
        // 0.995974, 0.999980, 0.2972, 0
        Case{"covariance cropped", M::kCovarianceMatrix, PclEstimator::COVARIANCE_MATRIX,
             B::kIgnore, 0.995, 0.9999, 0.29, 0.0, true},
        // 0.995303, 0.999861, 0.2984, 4 rows (windows of a few reflected points on a line,
        // where PCL's float solver and pointkit's double one disagree on degeneracy)
        Case{"covariance mirror", M::kCovarianceMatrix, PclEstimator::COVARIANCE_MATRIX, B::kMirror,
             0.995, 0.9998, 0.29, 5e-5, true},
        // 1.000000, 1.000000, -, 0
        Case{"3d gradient mirror", M::kAverage3dGradient, PclEstimator::AVERAGE_3D_GRADIENT,
             B::kMirror, 0.9999, 0.9999, 0.0, 0.0, true}),
    [](const ::testing::TestParamInfo<Case>& info) {
        std::string s = info.param.label;
        std::replace(s.begin(), s.end(), ' ', '_');
        return s;
    });

}  // namespace
