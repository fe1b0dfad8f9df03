// SPDX-License-Identifier: BSD-3-Clause
// pointkit::compute_normals against pcl::NormalEstimation on real scans: same NaN rows, normals
// within 0.5 deg (same sign), curvature within 1e-3 relative. The few rows that disagree are
// explained by the test itself (see classify()) and their fraction is bounded.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>
#include <string>

#include <pcl/common/centroid.h>
#include <pcl/features/normal_3d.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>

#include <Eigen/Eigenvalues>

#include "pointkit/features/normals.hpp"
#include "test_data.hpp"

namespace pk = pointkit;

namespace {

struct Scan {
    pcl::PointCloud<pcl::PointXYZ>::Ptr pcl_cloud{new pcl::PointCloud<pcl::PointXYZ>};
    pk::PointCloud cloud;
};

/// Element-by-element copy of the PCL cloud (positions, organization, sensor origin).
void copy_to_pointkit(Scan& s) {
    const auto& pc = *s.pcl_cloud;
    s.cloud.positions.reserve(pc.size());
    for (const auto& p : pc) s.cloud.positions.emplace_back(p.x, p.y, p.z);
    s.cloud.width = pc.width;
    s.cloud.height = pc.height;
    s.cloud.sensor_origin =
        Eigen::Vector3f(pc.sensor_origin_.x(), pc.sensor_origin_.y(), pc.sensor_origin_.z());
}

Scan load_pcd(const std::string& relative) {
    Scan s;
    if (pcl::io::loadPCDFile(pk::testing::data_path(relative).string(), *s.pcl_cloud) != 0)
        ADD_FAILURE() << "PCL could not read " << relative;
    copy_to_pointkit(s);
    return s;
}

/// The vertices of an ASCII Stanford range-scan PLY (x y z per line after the header).
Scan load_stanford_ply(const std::string& relative) {
    Scan s;
    std::ifstream in(pk::testing::data_path(relative));
    std::string line;
    std::size_t vertices = 0;
    while (std::getline(in, line) && line.rfind("end_header", 0) != 0) {
        std::istringstream ls(line);
        std::string a, b;
        ls >> a >> b;
        if (a == "element" && b == "vertex") ls >> vertices;
    }
    for (std::size_t i = 0; i < vertices && std::getline(in, line); ++i) {
        std::istringstream ls(line);
        pcl::PointXYZ p;
        ls >> p.x >> p.y >> p.z;
        s.pcl_cloud->push_back(p);
    }
    s.pcl_cloud->is_dense = true;
    copy_to_pointkit(s);
    return s;
}

enum class Why { kAgree, kNearDegenerate, kPclFloat, kGrazing, kKnnTie, kUnexplained };

struct Stats {
    std::size_t rows = 0, nan_mismatch = 0, nan_collinear = 0, both_nan = 0, compared = 0;
    std::size_t by_why[6] = {0, 0, 0, 0, 0, 0};
    double max_angle = 0.0;  // over agreeing rows [deg]
    double max_curv_rel = 0.0;
    double within_0_1deg = 0.0;
};

constexpr double kMaxAngleDeg = 0.5;
constexpr double kMaxCurvatureRel = 1e-3;

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return std::atan2(a.cross(b).norm(), a.dot(b)) * 180.0 / std::numbers::pi;
}

/// Why a row may legitimately differ from PCL, from the neighbourhood PCL used:
///  - near-degenerate: l1 / l0 < 1.5 (eigenvalues in double), so the smallest eigenvector is
///    ill-conditioned whatever the precision, or the eigen-gap is too small for PCL's float
///    (FLT_EPSILON * l2 / (l1 - l0) > 1e-3 rad: nearly collinear points along a scan line);
///  - PCL float precision: PCL's own algorithm (computeMeanAndCovarianceMatrix, eigen33,
///    flipNormalTowardsViewpoint) run in double on the same neighbours agrees with pointkit
///    (0.01 deg, curvature 1e-5 relative) while PCL's float result does not. Typical cases: PCL's
///    computeRoots takes l0 = 0 when det(C / max|C|) < FLT_EPSILON (curvature 0 on flat
///    patches), and small float eigen-gaps on tiny neighbourhoods (3-5 points on a scan line);
///  - grazing: the view ray is almost in the tangent plane (|cos| < 1e-3), so rounding of the
///    dot product decides the sign;
///  - k-th neighbour tie (k mode): the k-th and (k+1)-th distances are equal (range scans on a
///    regular grid), so the k-nearest set is ambiguous; pointkit keeps the lower indices, FLANN
///    whichever its traversal met first.
Why classify(const Scan& s, const pcl::Indices& nn, const Eigen::Vector3f& p,
             const Eigen::Vector3f& vp, const Eigen::Vector3d& ours, const Eigen::Vector3d& theirs,
             float curv_ours, float curv_theirs) {
    const double angle = angle_deg(ours, theirs);
    const bool flipped = angle >= 180.0 - kMaxAngleDeg;
    const double rel = std::abs(static_cast<double>(curv_ours) - curv_theirs) /
                       std::max(static_cast<double>(curv_theirs), 1e-30);
    const bool curv_ok = rel <= kMaxCurvatureRel;
    if (angle <= kMaxAngleDeg && curv_ok) return Why::kAgree;

    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    Eigen::Vector4d centroid = Eigen::Vector4d::Zero();
    pcl::computeMeanAndCovarianceMatrix(*s.pcl_cloud, nn, cov, centroid);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov, Eigen::EigenvaluesOnly);
    const Eigen::Vector3d l = es.eigenvalues();
    // PCL's float eigenvector is only good to about FLT_EPSILON * l2 / (l1 - l0) radians.
    const double float_resolution =
        std::numeric_limits<float>::epsilon() * l(2) / std::max(l(1) - l(0), 1e-300);
    if (l(1) < 1.5 * l(0) || float_resolution > 1e-3) return Why::kNearDegenerate;

    double lambda0 = 0.0;
    Eigen::Vector3d n_double = Eigen::Vector3d::Zero();
    pcl::eigen33(cov, lambda0, n_double);
    const Eigen::Vector3d ray = (vp - p).cast<double>();
    if (ray.dot(n_double) < 0.0) n_double = -n_double;
    const double trace = cov.trace();
    const double curv_double = trace != 0.0 ? std::abs(lambda0 / trace) : 0.0;
    const bool ours_match_double = angle_deg(ours, n_double) <= 0.01 &&
                                   std::abs(curv_ours - curv_double) <= 1e-5 * curv_double + 1e-9;
    if (ours_match_double) return Why::kPclFloat;
    if (flipped && std::abs(ray.normalized().dot(ours)) < 1e-3 && curv_ok) return Why::kGrazing;
    std::printf("    l = %.3g %.3g %.3g, double-PCL curvature %.6g, angle to double-PCL %.4f\n",
                l(0), l(1), l(2), curv_double, angle_deg(ours, n_double));
    return Why::kUnexplained;
}

/// True when PCL's neighbourhood of row i lies on a line as far as float can tell (the plane is
/// undefined, so whether either side returns NaN is down to rounding).
bool collinear_for_float(const Scan& s, const pcl::Indices& nn) {
    if (nn.size() < 3) return false;
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    Eigen::Vector4d centroid = Eigen::Vector4d::Zero();
    pcl::computeMeanAndCovarianceMatrix(*s.pcl_cloud, nn, cov, centroid);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov, Eigen::EigenvaluesOnly);
    const Eigen::Vector3d l = es.eigenvalues();
    return std::numeric_limits<float>::epsilon() * l(2) > 1e-3 * (l(1) - l(0));
}

Stats compare(const Scan& s, const pcl::PointCloud<pcl::Normal>& ref, const pk::NormalResult& got,
              const pcl::search::KdTree<pcl::PointXYZ>& pcl_tree, const pk::KdTree& tree,
              float radius, int k) {
    Stats st;
    st.rows = ref.size();
    EXPECT_EQ(got.normals.size(), ref.size());
    pcl::Indices nn;
    std::vector<float> d;
    std::size_t tight = 0;
    std::size_t printed = 0;
    for (std::size_t i = 0; i < ref.size() && i < got.normals.size(); ++i) {
        const auto& r = ref[i];
        const bool ref_nan = !std::isfinite(r.normal_x);
        const bool got_nan = !pk::is_finite(got.normals[i]);
        if (ref_nan || got_nan) {
            if (ref_nan != got_nan) {
                if (k > 0)
                    pcl_tree.nearestKSearch((*s.pcl_cloud)[i], k, nn, d);
                else
                    pcl_tree.radiusSearch((*s.pcl_cloud)[i], radius, nn, d);
                if (collinear_for_float(s, nn)) {
                    ++st.nan_collinear;
                } else {
                    ++st.nan_mismatch;
                    std::printf("  NaN mismatch row %zu: PCL %s, pointkit %s\n", i,
                                ref_nan ? "NaN" : "finite", got_nan ? "NaN" : "finite");
                }
            } else
                ++st.both_nan;
            continue;
        }
        ++st.compared;
        const Eigen::Vector3d ours = got.normals[i].cast<double>();
        const Eigen::Vector3d theirs(r.normal_x, r.normal_y, r.normal_z);
        const float curv = got.curvatures[i];
        const double rel = std::abs(static_cast<double>(curv) - r.curvature) /
                           std::max(static_cast<double>(r.curvature), 1e-30);
        const double angle = angle_deg(ours, theirs);
        if (angle <= kMaxAngleDeg && rel <= kMaxCurvatureRel) {
            ++st.by_why[0];
            st.max_angle = std::max(st.max_angle, angle);
            st.max_curv_rel = std::max(st.max_curv_rel, rel);
            tight += angle <= 0.1 ? 1 : 0;
            continue;
        }
        const Eigen::Vector3f& p = s.cloud.positions[i];
        if (k > 0)
            pcl_tree.nearestKSearch((*s.pcl_cloud)[i], k, nn, d);
        else
            pcl_tree.radiusSearch((*s.pcl_cloud)[i], radius, nn, d);
        Why why = classify(s, nn, p, got.viewpoint, ours, theirs, curv, r.curvature);
        if (why == Why::kUnexplained && k > 0) {
            pk::Indices more;
            std::vector<float> more_d;
            if (tree.knn(p, k + 1, more, more_d) == k + 1 && more_d[k - 1] == more_d[k])
                why = Why::kKnnTie;
        }
        ++st.by_why[static_cast<int>(why)];
        if (why == Why::kUnexplained && printed++ < 5) {  // diagnostics for a failing run
            pk::Indices ours_nn;
            std::vector<float> ours_d;
            if (k > 0)
                tree.knn(p, k, ours_nn, ours_d);
            else
                tree.radius(p, radius, ours_nn, ours_d);
            std::printf(
                "  unexplained row %zu: angle %.3f deg, curvature %.6g vs PCL %.6g, %zu nn (ours "
                "%zu)\n",
                i, angle, static_cast<double>(curv), static_cast<double>(r.curvature), nn.size(),
                ours_nn.size());
        }
    }
    st.within_0_1deg = st.compared ? static_cast<double>(tight) / st.compared : 1.0;
    return st;
}

void run_parity(const Scan& s, const char* name, float radius, int k, double max_explained) {
    pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
    ne.setInputCloud(s.pcl_cloud);
    auto pcl_tree = std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>();
    ne.setSearchMethod(pcl_tree);
    if (k > 0)
        ne.setKSearch(k);
    else
        ne.setRadiusSearch(radius);
    pcl::PointCloud<pcl::Normal> ref;
    ne.compute(ref);

    const pk::KdTree tree(s.cloud);
    pk::NormalParams params;
    params.radius = k > 0 ? 0.0f : radius;
    params.k = k;
    const auto got = pk::compute_normals(s.cloud, tree, params);

    const Stats st = compare(s, ref, got, *pcl_tree, tree, radius, k);
    const double n = static_cast<double>(std::max<std::size_t>(st.compared, 1));
    std::printf(
        "[parity] %s (%s %g): %zu rows, %zu NaN in both, %zu NaN mismatches (+%zu collinear); "
        "of %zu compared: "
        "%.4f%% agree (%.2f%% within 0.1 deg; max %.4f deg, max curvature rel %.2e), "
        "near-degenerate %zu, PCL float precision %zu, grazing %zu, k-th tie %zu, unexplained "
        "%zu\n",
        name, k > 0 ? "k" : "radius", k > 0 ? static_cast<double>(k) : radius, st.rows, st.both_nan,
        st.nan_mismatch, st.nan_collinear, st.compared, 100.0 * st.by_why[0] / n,
        100.0 * st.within_0_1deg, st.max_angle, st.max_curv_rel, st.by_why[1], st.by_why[2],
        st.by_why[3], st.by_why[4], st.by_why[5]);
    EXPECT_EQ(st.nan_mismatch, 0u) << name;
    EXPECT_EQ(st.by_why[5], 0u) << name << ": rows that differ for no known reason";
    const double explained = static_cast<double>(st.by_why[1] + st.by_why[2] + st.by_why[3] +
                                                 st.by_why[4] + st.nan_collinear) /
                             n;
    EXPECT_LE(explained, max_explained) << name;
    EXPECT_LE(got.invalid, st.both_nan + st.nan_collinear) << name;
}

}  // namespace

TEST(NormalsParity, Bun0KNearest) {
    POINTKIT_REQUIRE_DATA("pcl-test/bun0.pcd");
    const auto s = load_pcd("pcl-test/bun0.pcd");
    run_parity(s, "bun0", 0.0f, 10, 0.01);
}

TEST(NormalsParity, Bun0Radius) {
    POINTKIT_REQUIRE_DATA("pcl-test/bun0.pcd");
    const auto s = load_pcd("pcl-test/bun0.pcd");
    run_parity(s, "bun0", 0.01f, 0, 0.07);  // measured 5.8%: PCL float (l0 = 0 shortcut)
}

TEST(NormalsParity, TableSceneMugWithNaNs) {
    POINTKIT_REQUIRE_DATA("pcl-test/table_scene_mug_stereo_textured.pcd");
    const auto s = load_pcd("pcl-test/table_scene_mug_stereo_textured.pcd");
    ASSERT_FALSE(s.cloud.is_dense());
    run_parity(s, "table_scene_mug", 0.01f, 0, 0.001);  // measured 0.023%
}

TEST(NormalsParity, MilkSceneOrganizedKinect) {
    POINTKIT_REQUIRE_DATA(
        "pcl-tutorials/correspondence_grouping/milk_cartoon_all_small_clorox.pcd");
    const auto s =
        load_pcd("pcl-tutorials/correspondence_grouping/milk_cartoon_all_small_clorox.pcd");
    run_parity(s, "milk_scene", 0.01f, 0, 0.05);  // measured 3.6%: PCL float
}

TEST(NormalsParity, StanfordBunnyRangeScan) {
    POINTKIT_REQUIRE_DATA("stanford-bunny-scans/bun000.ply");
    const auto s = load_stanford_ply("stanford-bunny-scans/bun000.ply");
    ASSERT_GT(s.cloud.size(), 40000u);
    run_parity(s, "bun000", 0.0f, 20, 0.01);    // measured 0.7%: k-th ties on the grid
    run_parity(s, "bun000", 0.003f, 0, 0.001);  // measured 0.04%
}
