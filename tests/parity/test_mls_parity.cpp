// SPDX-License-Identifier: BSD-3-Clause
// Moving least squares against pcl::MovingLeastSquares<PointXYZ, PointNormal> (PCL 1.13) on real
// scans: smoothed positions and normals point by point (matched through PCL's corresponding
// input indices), for every projection and order, and the deterministic upsampling modes.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/surface/mls.h>

#include "param_names.hpp"
#include "pointkit/filters/moving_least_squares.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "test_data.hpp"

namespace {

using pointkit::MlsParams;
using pointkit::MlsProjection;
using pointkit::MlsUpsampling;

struct Case {
    const char* file;
    float radius;  // [m], chosen for the scan's sampling (about 5-10 point spacings)
};

const Case kCases[] = {
    {"pcl-test/bun0.pcd", 0.03f},  // PCL's own MLS test settings
    {"pcl-test/noisy_slice_displaced.pcd", 0.05f},
    {"stanford-bunny-scans/bun000.ply", 0.003f},
};

struct Loaded {
    pointkit::PointCloud cloud;
    pcl::PointCloud<pcl::PointXYZ>::Ptr pcl;
};

Loaded load(const std::string& relative) {
    Loaded l;
    l.cloud = pointkit::read_point_cloud(pointkit::testing::data_path(relative));
    l.pcl = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
    for (const auto& p : l.cloud.positions) l.pcl->push_back({p.x(), p.y(), p.z()});
    l.cloud.normals.clear();
    l.cloud.curvatures.clear();
    return l;
}

struct PclOut {
    pcl::PointCloud<pcl::PointNormal> cloud;
    std::vector<int> sources;
};

pcl::MLSResult::ProjectionMethod to_pcl(MlsProjection p) {
    switch (p) {
        case MlsProjection::none:
            return pcl::MLSResult::NONE;
        case MlsProjection::simple:
            return pcl::MLSResult::SIMPLE;
        case MlsProjection::orthogonal:
            return pcl::MLSResult::ORTHOGONAL;
    }
    return pcl::MLSResult::SIMPLE;
}

PclOut run_pcl(const Loaded& l, const MlsParams& p) {
    pcl::MovingLeastSquares<pcl::PointXYZ, pcl::PointNormal> mls;
    mls.setInputCloud(l.pcl);
    mls.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>(false));
    mls.setSearchRadius(p.radius);
    mls.setPolynomialOrder(p.order);
    mls.setProjectionMethod(to_pcl(p.projection));
    mls.setComputeNormals(true);
    mls.setNumberOfThreads(1);  // serial: input order, as pointkit
    switch (p.upsampling) {
        case MlsUpsampling::none:
            break;
        case MlsUpsampling::sample_local_plane:
            mls.setUpsamplingMethod(decltype(mls)::SAMPLE_LOCAL_PLANE);
            mls.setUpsamplingRadius(p.upsampling_radius);
            mls.setUpsamplingStepSize(p.upsampling_step);
            break;
        case MlsUpsampling::random_uniform_density:
            mls.setUpsamplingMethod(decltype(mls)::RANDOM_UNIFORM_DENSITY);
            mls.setPointDensity(p.point_density);
            break;
        case MlsUpsampling::voxel_grid_dilation:
            mls.setUpsamplingMethod(decltype(mls)::VOXEL_GRID_DILATION);
            mls.setDilationVoxelSize(p.dilation_voxel_size);
            mls.setDilationIterations(p.dilation_iterations);
            break;
    }
    PclOut out;
    mls.process(out.cloud);
    const auto idx = mls.getCorrespondingIndices();
    out.sources.assign(idx->indices.begin(), idx->indices.end());
    return out;
}

/// Per-point agreement of two outputs that list the same points in the same order.
struct Agreement {
    double mean = 0, max = 0, p99 = 0;  // position difference [m]
    double normal_max_deg = 0;          // angle between normals, up to sign
    double normal_mean_deg = 0;
    double sign_agree = 0;  // fraction of normals with the same sign
    std::size_t n = 0;
};

Agreement compare(const pointkit::MlsResult& pk, const PclOut& pc) {
    Agreement a;
    std::vector<double> d;
    double angle_sum = 0;
    std::size_t same_sign = 0;
    std::size_t normals = 0;
    for (std::size_t i = 0; i < pk.cloud.size(); ++i) {
        const auto& p = pk.cloud.positions[i];
        const auto& q = pc.cloud[i];
        const Eigen::Vector3d diff(double(p.x()) - q.x, double(p.y()) - q.y, double(p.z()) - q.z);
        d.push_back(diff.norm());
        const Eigen::Vector3d n1 = pk.cloud.normals[i].cast<double>();
        const Eigen::Vector3d n2(q.normal_x, q.normal_y, q.normal_z);
        if (!n1.allFinite() || !n2.allFinite() || n2.norm() < 0.5) continue;
        const double dot = n1.dot(n2);
        // atan2 of |cross| and |dot|: acos near 1 would turn float rounding into 0.02 deg.
        const double deg = std::atan2(n1.cross(n2).norm(), std::abs(dot)) * 180.0 / M_PI;
        a.normal_max_deg = std::max(a.normal_max_deg, deg);
        angle_sum += deg;
        same_sign += dot > 0 ? 1 : 0;
        ++normals;
    }
    a.n = d.size();
    if (d.empty()) return a;
    for (double x : d) a.mean += x;
    a.mean /= static_cast<double>(d.size());
    std::sort(d.begin(), d.end());
    a.max = d.back();
    a.p99 = d[d.size() * 99 / 100];
    a.normal_mean_deg = normals ? angle_sum / static_cast<double>(normals) : 0;
    a.sign_agree = normals ? static_cast<double>(same_sign) / static_cast<double>(normals) : 0;
    return a;
}

void report(const std::string& what, const Agreement& a, float radius) {
    std::printf(
        "[mls parity] %-62s n=%7zu  mean %.2e (%.4f%% r)  p99 %.2e  max %.2e (%.3f%% r)  normal "
        "mean %.4f max %.3f deg  sign %.4f\n",
        what.c_str(), a.n, a.mean, 100.0 * a.mean / radius, a.p99, a.max, 100.0 * a.max / radius,
        a.normal_mean_deg, a.normal_max_deg, a.sign_agree);
}

/// Runs both and checks the same points are produced, from the same sources, in the same order,
/// with positions within `mean_tol` (mean) of the radius.
Agreement check(const Case& c, const Loaded& l, const MlsParams& p, const std::string& label,
                double mean_tol = 0.05) {
    const auto t0 = std::chrono::steady_clock::now();
    const pointkit::MlsResult pk = pointkit::moving_least_squares(l.cloud, p);
    const auto t1 = std::chrono::steady_clock::now();
    const PclOut pc = run_pcl(l, p);
    const auto t2 = std::chrono::steady_clock::now();
    std::printf("[mls parity] %s %s: pointkit %.3f s, PCL %.3f s (1 thread)\n", c.file,
                label.c_str(), std::chrono::duration<double>(t1 - t0).count(),
                std::chrono::duration<double>(t2 - t1).count());
    EXPECT_EQ(pk.cloud.size(), pc.cloud.size()) << label;
    EXPECT_EQ(pk.source_indices.size(), pc.sources.size()) << label;
    Agreement a;
    if (pk.cloud.size() != pc.cloud.size()) return a;
    if (p.upsampling != MlsUpsampling::voxel_grid_dilation) {
        EXPECT_EQ(pk.source_indices, pc.sources) << label;
    }
    a = compare(pk, pc);
    report(std::string(c.file) + " " + label, a, c.radius);
    EXPECT_LE(a.mean, mean_tol * c.radius) << label;
    return a;
}

std::string name(const MlsParams& p) {
    const char* proj[] = {"none", "simple", "orthogonal"};
    return "order " + std::to_string(p.order) + " " + proj[static_cast<int>(p.projection)];
}

class MlsParity : public ::testing::TestWithParam<Case> {};

TEST_P(MlsParity, SmoothedPositionsAndNormalsMatchPcl) {
    const Case c = GetParam();
    POINTKIT_REQUIRE_DATA(c.file);
    const Loaded l = load(c.file);
    // PCL's order-3 fit takes minutes on the noisy slice (its dynamic-size Eigen path), so that
    // scan checks orders 0-2 only.
    const int max_order = std::string(c.file).find("noisy") != std::string::npos ? 2 : 3;
    for (int order = 0; order <= max_order; ++order) {
        for (const MlsProjection proj :
             {MlsProjection::none, MlsProjection::simple, MlsProjection::orthogonal}) {
            if (order < 2 && proj != MlsProjection::simple) continue;  // all the same plane
            const MlsParams p{
                .radius = c.radius, .order = order, .projection = proj, .compute_normals = true};
            const Agreement a = check(c, l, p, name(p));
            // Far tighter than the 5% of the radius: the same algorithm in double.
            EXPECT_LE(a.mean, 1e-4 * c.radius) << name(p);
            EXPECT_LE(a.normal_mean_deg, 0.01) << name(p);
        }
    }
}

TEST_P(MlsParity, UpsamplingMatchesPcl) {
    const Case c = GetParam();
    POINTKIT_REQUIRE_DATA(c.file);
    const Loaded l = load(c.file);
    const float r = c.radius;
    check(c, l,
          {.radius = r,
           .compute_normals = true,
           .upsampling = MlsUpsampling::sample_local_plane,
           .upsampling_radius = 0.5f * r,
           .upsampling_step = 0.2f * r},
          "sample local plane");
    check(c, l,
          {.radius = r,
           .compute_normals = true,
           .upsampling = MlsUpsampling::voxel_grid_dilation,
           .dilation_voxel_size = 0.25f * r,
           .dilation_iterations = 1},
          "voxel grid dilation");
    // Random samples differ (PCL seeds from random_device); the counts are deterministic.
    const MlsParams rnd{.radius = r,
                        .compute_normals = true,
                        .upsampling = MlsUpsampling::random_uniform_density,
                        .point_density = 60};
    const pointkit::MlsResult pk = pointkit::moving_least_squares(l.cloud, rnd);
    const PclOut pc = run_pcl(l, rnd);
    EXPECT_EQ(pk.cloud.size(), pc.cloud.size());
    EXPECT_EQ(pk.source_indices, pc.sources);
    std::printf("[mls parity] %s random uniform density 60: %zu points (PCL %zu)\n", c.file,
                pk.cloud.size(), pc.cloud.size());
}

INSTANTIATE_TEST_SUITE_P(RealScans, MlsParity, ::testing::ValuesIn(kCases),
                         pointkit::testing::ByFile{});

}  // namespace
