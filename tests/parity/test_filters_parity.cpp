// SPDX-License-Identifier: BSD-3-Clause
// Filters against PCL 1.13 on real scans: voxel grid (same centroids and attributes), uniform
// sampling, statistical and radius outlier removal, crop box and pass-through (same indices).

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <pcl/common/point_tests.h>
#include <pcl/filters/crop_box.h>
#include <pcl/filters/passthrough.h>
#include <pcl/filters/radius_outlier_removal.h>
#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/filters/uniform_sampling.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include "pointkit/filters/crop_box.hpp"
#include "pointkit/filters/pass_through.hpp"
#include "pointkit/filters/radius_outlier_removal.hpp"
#include "pointkit/filters/statistical_outlier_removal.hpp"
#include "pointkit/filters/uniform_sampling.hpp"
#include "pointkit/filters/voxel_grid.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "test_data.hpp"

namespace {

using PclCloud = pcl::PointCloud<pcl::PointXYZRGBA>;

const char* const kMug = "pcl-test/table_scene_mug_stereo_textured.pcd";
const char* const kMilk = "pcl-tutorials/correspondence_grouping/milk_cartoon_all_small_clorox.pcd";

struct Scene {
    PclCloud::Ptr pcl;           // as loaded (organized)
    PclCloud::Ptr pcl_flat;      // same points, height 1 (so PCL searches with its k-d tree)
    pointkit::PointCloud cloud;  // element-by-element copy
};

Scene load(const std::string& relative) {
    Scene s;
    s.pcl = std::make_shared<PclCloud>();
    if (pcl::io::loadPCDFile(pointkit::testing::data_path(relative).string(), *s.pcl) != 0)
        throw std::runtime_error("cannot load " + relative);
    s.pcl_flat = std::make_shared<PclCloud>(*s.pcl);
    s.pcl_flat->width = static_cast<uint32_t>(s.pcl_flat->size());
    s.pcl_flat->height = 1;
    s.cloud = pointkit::read_point_cloud(pointkit::testing::data_path(relative));
    if (s.cloud.size() != s.pcl->size() || !s.cloud.has_colors())
        throw std::runtime_error("pointkit and PCL read " + relative + " differently");
    return s;
}

pointkit::Indices finite_only(const pointkit::Indices& idx, const PclCloud& cloud) {
    pointkit::Indices out;
    for (int i : idx)
        if (pcl::isFinite(cloud[static_cast<std::size_t>(i)])) out.push_back(i);
    std::sort(out.begin(), out.end());
    return out;
}

std::size_t symmetric_difference(const pointkit::Indices& a, const pointkit::Indices& b) {
    pointkit::Indices d;
    std::set_symmetric_difference(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(d));
    return d.size();
}

class FiltersParity : public ::testing::TestWithParam<const char*> {};

TEST_P(FiltersParity, VoxelGridSameCentroidsAndColours) {
    POINTKIT_REQUIRE_DATA(GetParam());
    const Scene s = load(GetParam());
    for (const float leaf : {0.005f, 0.01f}) {
        pcl::VoxelGrid<pcl::PointXYZRGBA> vg;
        vg.setInputCloud(s.pcl);
        vg.setLeafSize(leaf, leaf, leaf);
        PclCloud ref;
        vg.filter(ref);
        const pointkit::PointCloud out =
            pointkit::voxel_grid(s.cloud, {.leaf_size = Eigen::Vector3f::Constant(leaf)});
        ASSERT_EQ(out.size(), ref.size()) << "leaf " << leaf;
        // Both are ordered by voxel index, so the comparison is element by element.
        float max_err = 0.0f;
        int colour_mismatch = 0;
        for (std::size_t i = 0; i < ref.size(); ++i) {
            const Eigen::Vector3f r(ref[i].x, ref[i].y, ref[i].z);
            max_err = std::max(max_err, (r - out.positions[i]).cwiseAbs().maxCoeff());
            const auto& c = out.colors[i];
            colour_mismatch +=
                (c.r != ref[i].r || c.g != ref[i].g || c.b != ref[i].b || c.a != ref[i].a);
        }
        EXPECT_LT(max_err, 1e-5f) << "leaf " << leaf;
        EXPECT_EQ(colour_mismatch, 0) << "leaf " << leaf;
        std::printf("[parity] %s voxel %.3f: %zu centroids, max |dx| %.2e, colours equal %d\n",
                    GetParam(), leaf, out.size(), static_cast<double>(max_err),
                    colour_mismatch == 0);
    }
}

TEST_P(FiltersParity, VoxelGridAveragesNormalsAndCurvature) {
    POINTKIT_REQUIRE_DATA(GetParam());
    Scene s = load(GetParam());
    // Seeded unit normals and curvatures on the real positions.
    std::mt19937 rng(5);
    std::normal_distribution<float> g;
    std::uniform_real_distribution<float> u(0.0f, 0.3f);
    auto ref_in = std::make_shared<pcl::PointCloud<pcl::PointXYZRGBNormal>>();
    ref_in->resize(s.cloud.size());
    s.cloud.normals.resize(s.cloud.size());
    s.cloud.curvatures.resize(s.cloud.size());
    for (std::size_t i = 0; i < s.cloud.size(); ++i) {
        const Eigen::Vector3f n = Eigen::Vector3f(g(rng), g(rng), 1.0f + g(rng)).normalized();
        s.cloud.normals[i] = n;
        s.cloud.curvatures[i] = u(rng);
        auto& p = (*ref_in)[i];
        p.x = s.cloud.positions[i].x();
        p.y = s.cloud.positions[i].y();
        p.z = s.cloud.positions[i].z();
        p.r = s.cloud.colors[i].r;
        p.g = s.cloud.colors[i].g;
        p.b = s.cloud.colors[i].b;
        p.a = s.cloud.colors[i].a;
        p.normal_x = n.x();
        p.normal_y = n.y();
        p.normal_z = n.z();
        p.curvature = s.cloud.curvatures[i];
    }
    ref_in->width = s.pcl->width;
    ref_in->height = s.pcl->height;
    ref_in->is_dense = false;
    pcl::VoxelGrid<pcl::PointXYZRGBNormal> vg;
    vg.setInputCloud(ref_in);
    vg.setLeafSize(0.01f, 0.01f, 0.01f);
    pcl::PointCloud<pcl::PointXYZRGBNormal> ref;
    vg.filter(ref);
    const pointkit::PointCloud out =
        pointkit::voxel_grid(s.cloud, {.leaf_size = Eigen::Vector3f::Constant(0.01f)});
    ASSERT_EQ(out.size(), ref.size());
    float err_n = 0.0f, err_c = 0.0f;
    for (std::size_t i = 0; i < ref.size(); ++i) {
        const Eigen::Vector3f rn(ref[i].normal_x, ref[i].normal_y, ref[i].normal_z);
        err_n = std::max(err_n, (rn - out.normals[i]).cwiseAbs().maxCoeff());
        err_c = std::max(err_c, std::abs(ref[i].curvature - out.curvatures[i]));
    }
    EXPECT_LT(err_n, 1e-5f);
    EXPECT_LT(err_c, 1e-5f);
}

TEST_P(FiltersParity, UniformSamplingSameIndices) {
    POINTKIT_REQUIRE_DATA(GetParam());
    const Scene s = load(GetParam());
    for (const float leaf : {0.005f, 0.01f, 0.02f}) {
        pcl::UniformSampling<pcl::PointXYZRGBA> us(true);
        us.setInputCloud(s.pcl);
        us.setRadiusSearch(leaf);
        PclCloud ref_cloud;
        us.filter(ref_cloud);
        std::vector<char> removed(s.pcl->size(), 0);
        for (int i : *us.getRemovedIndices()) removed[static_cast<std::size_t>(i)] = 1;
        pointkit::Indices ref;
        for (std::size_t i = 0; i < removed.size(); ++i)
            if (!removed[i]) ref.push_back(static_cast<int>(i));
        ASSERT_EQ(ref.size(), ref_cloud.size());
        const pointkit::Indices got = pointkit::uniform_sampling(s.cloud, {.leaf_size = leaf});
        EXPECT_EQ(got.size(), ref.size()) << "leaf " << leaf;
        EXPECT_EQ(symmetric_difference(got, ref), 0u) << "leaf " << leaf;
        std::printf("[parity] %s uniform %.3f: %zu indices, %zu differ\n", GetParam(), leaf,
                    got.size(), symmetric_difference(got, ref));
    }
}

TEST_P(FiltersParity, StatisticalOutlierRemovalSameKeptIndices) {
    POINTKIT_REQUIRE_DATA(GetParam());
    const Scene s = load(GetParam());
    const pointkit::KdTree tree(s.cloud);
    for (const auto& [k, mul] : {std::pair{50, 1.0}, std::pair{10, 0.5}}) {
        pcl::StatisticalOutlierRemoval<pcl::PointXYZRGBA> sor(true);
        sor.setInputCloud(s.pcl_flat);  // unorganized: PCL uses its k-d tree
        sor.setMeanK(k);
        sor.setStddevMulThresh(mul);
        pointkit::Indices ref_raw;
        sor.filter(ref_raw);
        const pointkit::Indices ref = finite_only(ref_raw, *s.pcl);  // PCL 1.13 keeps NaNs
        const pointkit::OutlierResult got =
            pointkit::statistical_outlier_removal(s.cloud, tree, {.k = k, .stddev_mul = mul});
        EXPECT_EQ(got.kept.size(), ref.size()) << "k " << k;
        EXPECT_EQ(symmetric_difference(got.kept, ref), 0u) << "k " << k;
        std::printf("[parity] %s SOR k=%d mul=%.1f: kept %zu, removed %zu, %zu differ\n",
                    GetParam(), k, mul, got.kept.size(), got.removed.size(),
                    symmetric_difference(got.kept, ref));
    }
}

TEST_P(FiltersParity, RadiusOutlierRemovalSameKeptIndices) {
    POINTKIT_REQUIRE_DATA(GetParam());
    const Scene s = load(GetParam());
    const pointkit::KdTree tree(s.cloud);
    const auto finite = std::make_shared<pcl::Indices>(pointkit::finite_indices(s.cloud));
    for (const auto& [radius, min_n] : {std::pair{0.01f, 5}, std::pair{0.005f, 2}}) {
        pcl::RadiusOutlierRemoval<pcl::PointXYZRGBA> ror(true);
        ror.setInputCloud(s.pcl_flat);
        ror.setIndices(finite);  // PCL asserts on NaN queries
        ror.setRadiusSearch(radius);
        ror.setMinNeighborsInRadius(min_n);
        pointkit::Indices ref;
        ror.filter(ref);
        std::sort(ref.begin(), ref.end());
        const pointkit::OutlierResult got = pointkit::radius_outlier_removal(
            s.cloud, tree, {.radius = radius, .min_neighbors = min_n});
        EXPECT_EQ(symmetric_difference(got.kept, ref), 0u) << "radius " << radius;
        std::printf("[parity] %s ROR r=%.3f min=%d: kept %zu, %zu differ\n", GetParam(),
                    static_cast<double>(radius), min_n, got.kept.size(),
                    symmetric_difference(got.kept, ref));
    }
}

TEST_P(FiltersParity, CropBoxSameIndices) {
    POINTKIT_REQUIRE_DATA(GetParam());
    const Scene s = load(GetParam());
    const auto b = pointkit::compute_bounds(s.cloud);
    const Eigen::Vector3f centre = 0.5f * (b.min + b.max);
    const Eigen::Vector3f half = 0.25f * (b.max - b.min);
    struct Case {
        Eigen::Vector3f translation, rotation;
        bool negative;
    };
    for (const Case& cs : {Case{Eigen::Vector3f::Zero(), Eigen::Vector3f::Zero(), false},
                           Case{centre, Eigen::Vector3f(0.3f, -0.2f, 0.7f), false},
                           Case{centre, Eigen::Vector3f(0.0f, 0.0f, 0.4f), true}}) {
        const Eigen::Vector3f lo =
            cs.translation.isZero() ? Eigen::Vector3f(centre - half) : Eigen::Vector3f(-half);
        const Eigen::Vector3f hi =
            cs.translation.isZero() ? Eigen::Vector3f(centre + half) : Eigen::Vector3f(half);
        pcl::CropBox<pcl::PointXYZRGBA> cb;
        cb.setInputCloud(s.pcl);
        cb.setMin(Eigen::Vector4f(lo.x(), lo.y(), lo.z(), 1.0f));
        cb.setMax(Eigen::Vector4f(hi.x(), hi.y(), hi.z(), 1.0f));
        cb.setTranslation(cs.translation);
        cb.setRotation(cs.rotation);
        cb.setNegative(cs.negative);
        pointkit::Indices ref;
        cb.filter(ref);
        std::sort(ref.begin(), ref.end());
        const pointkit::Indices got = pointkit::crop_box(s.cloud, {.min = lo,
                                                                   .max = hi,
                                                                   .translation = cs.translation,
                                                                   .rotation = cs.rotation,
                                                                   .negative = cs.negative});
        EXPECT_EQ(got, ref);
        // The oriented-box form of the same crop keeps the same points (up to boundary
        // rounding: the rotation is applied as R^T instead of PCL's inverted 4x4).
        if (!cs.negative && !cs.translation.isZero()) {
            const pointkit::Indices ob = pointkit::crop_oriented_box(
                s.cloud, {.center = cs.translation,
                          .size = 2.0f * half,
                          .rotation = pointkit::rotation_from_rpy(cs.rotation)});
            EXPECT_LE(symmetric_difference(ob, ref), 2u);
        }
        std::printf("[parity] %s crop box: %zu indices\n", GetParam(), got.size());
    }
}

TEST_P(FiltersParity, PassThroughSameIndices) {
    POINTKIT_REQUIRE_DATA(GetParam());
    const Scene s = load(GetParam());
    for (const bool negative : {false, true}) {
        pcl::PassThrough<pcl::PointXYZRGBA> pt;
        pt.setInputCloud(s.pcl);
        pt.setFilterFieldName("z");
        pt.setFilterLimits(0.6f, 1.1f);
        pt.setNegative(negative);
        pointkit::Indices ref;
        pt.filter(ref);
        std::sort(ref.begin(), ref.end());
        EXPECT_EQ(pointkit::pass_through(
                      s.cloud, {.field = "z", .min = 0.6f, .max = 1.1f, .negative = negative}),
                  ref);
    }
}

INSTANTIATE_TEST_SUITE_P(RealScans, FiltersParity, ::testing::Values(kMug, kMilk),
                         [](const auto& info) { return info.index == 0 ? "mug" : "milk"; });

}  // namespace
