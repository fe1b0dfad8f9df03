// SPDX-License-Identifier: BSD-3-Clause
// The five captures of PCL's pairwise incremental registration tutorial (a room seen by a Kinect
// moving sideways; no ground truth): register_sequence puts them into one cloud, and its
// consecutive relative poses agree with the tutorial's own pipeline (PCL's
// IterativeClosestPointNonLinear on 5 cm voxels, normals k = 30, x-y-z-curvature
// correspondences, the tutorial's shrinking correspondence distance) — two independent methods.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <pcl/features/normal_3d.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_representation.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp_nl.h>

#include "pointkit/core/transforms.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/registration/icp.hpp"
#include "pointkit/registration/sequence_registration.hpp"
#include "test_data.hpp"

namespace pk = pointkit;

namespace {

constexpr const char* kDir = "pcl-tutorials/pairwise";

/// The tutorial's correspondence space: x, y, z and curvature.
class XyzCurvature : public pcl::PointRepresentation<pcl::PointNormal> {
  public:
    XyzCurvature() { nr_dimensions_ = 4; }
    void copyToFloatArray(const pcl::PointNormal& p, float* out) const override {
        out[0] = p.x;
        out[1] = p.y;
        out[2] = p.z;
        out[3] = p.curvature;
    }
};

pcl::PointCloud<pcl::PointNormal>::Ptr tutorial_prepare(const std::string& file) {
    pcl::PointCloud<pcl::PointXYZ>::Ptr raw(new pcl::PointCloud<pcl::PointXYZ>);
    pcl::io::loadPCDFile(file, *raw);
    pcl::PointCloud<pcl::PointXYZ>::Ptr down(new pcl::PointCloud<pcl::PointXYZ>);
    pcl::VoxelGrid<pcl::PointXYZ> grid;
    grid.setLeafSize(0.05f, 0.05f, 0.05f);
    grid.setInputCloud(raw);
    grid.filter(*down);
    pcl::PointCloud<pcl::PointNormal>::Ptr out(new pcl::PointCloud<pcl::PointNormal>);
    pcl::NormalEstimation<pcl::PointXYZ, pcl::PointNormal> ne;
    ne.setSearchMethod(
        pcl::search::KdTree<pcl::PointXYZ>::Ptr(new pcl::search::KdTree<pcl::PointXYZ>));
    ne.setKSearch(30);
    ne.setInputCloud(down);
    ne.compute(*out);
    pcl::copyPointCloud(*down, *out);
    return out;
}

/// The tutorial's pairAlign: T_source_target (maps the target cloud into the source's frame).
Eigen::Matrix4f tutorial_pair_align(const pcl::PointCloud<pcl::PointNormal>::Ptr& src,
                                    const pcl::PointCloud<pcl::PointNormal>::Ptr& tgt) {
    XyzCurvature rep;
    const float alpha[4] = {1.0f, 1.0f, 1.0f, 1.0f};
    rep.setRescaleValues(alpha);
    pcl::IterativeClosestPointNonLinear<pcl::PointNormal, pcl::PointNormal> reg;
    reg.setTransformationEpsilon(1e-6);
    reg.setMaxCorrespondenceDistance(0.1);
    reg.setPointRepresentation(pcl::make_shared<const XyzCurvature>(rep));
    reg.setInputSource(src);
    reg.setInputTarget(tgt);
    Eigen::Matrix4f Ti = Eigen::Matrix4f::Identity(), prev = Eigen::Matrix4f::Identity();
    pcl::PointCloud<pcl::PointNormal>::Ptr result = src;
    reg.setMaximumIterations(2);
    for (int i = 0; i < 30; ++i) {
        pcl::PointCloud<pcl::PointNormal>::Ptr moved(new pcl::PointCloud<pcl::PointNormal>);
        reg.setInputSource(result);
        reg.align(*moved);
        result = moved;
        Ti = reg.getFinalTransformation() * Ti;
        if (std::abs((reg.getLastIncrementalTransformation() - prev).sum()) <
            reg.getTransformationEpsilon())
            reg.setMaxCorrespondenceDistance(reg.getMaxCorrespondenceDistance() - 0.001);
        prev = reg.getLastIncrementalTransformation();
    }
    return Ti.inverse();
}

TEST(PairwiseCaptures, RegisterIntoOneCloudAndAgreeWithThePclTutorial) {
    std::vector<std::string> files;
    for (int k = 1; k <= 5; ++k) {
        const std::string rel = std::string(kDir) + "/capture000" + std::to_string(k) + ".pcd";
        POINTKIT_REQUIRE_DATA(rel);
        files.push_back(pk::testing::data_path(rel));
    }
    std::vector<pk::PointCloud> frames;
    for (const auto& f : files) frames.push_back(pk::read_point_cloud(f));
    pk::SequenceRegistrationParams p;
    p.voxel_size = 0.05f;
    p.fine_voxel_size = 0.02f;
    p.global.max_iterations = 5000;
    const pk::SequenceRegistrationResult r = pk::register_sequence(frames, p);
    ASSERT_TRUE(r.all_registered);
    ASSERT_EQ(r.poses.size(), 5u);

    // The tutorial chain: T_first_k = T_first_(k-1) * pairAlign(k-1, k).
    std::vector<pcl::PointCloud<pcl::PointNormal>::Ptr> pcl_frames;
    for (const auto& f : files) pcl_frames.push_back(tutorial_prepare(f));
    const pk::Isometry3d kIdentity = pk::Isometry3d::Identity();
    int agreeing = 0;
    for (std::size_t k = 1; k < files.size(); ++k) {
        const Eigen::Matrix4f pair = tutorial_pair_align(pcl_frames[k - 1], pcl_frames[k]);
        pk::Isometry3d T_pcl;
        T_pcl.matrix() = pair.cast<double>();
        const pk::Isometry3d T_pk = r.poses[k - 1].inverse() * r.poses[k];
        const pk::PoseDifference d = pk::pose_difference(T_pk, T_pcl);
        // Overlap of frame k with frame k-1 at pointkit's poses (2 cm voxels, 3 cm inliers).
        const pk::PointCloud a = pk::fuse_frames({&frames[k - 1], 1}, {&kIdentity, 1}, 0.02f);
        const pk::PointCloud b = pk::fuse_frames({&frames[k], 1}, {&T_pk, 1}, 0.02f);
        const pk::KdTree tree(a);
        const pk::AlignmentQuality q =
            pk::evaluate_alignment(b, tree, pk::Isometry3d::Identity(), 0.03f);
        const pk::PointCloud b_pcl = pk::fuse_frames({&frames[k], 1}, {&T_pcl, 1}, 0.02f);
        const pk::AlignmentQuality q_pcl =
            pk::evaluate_alignment(b_pcl, tree, pk::Isometry3d::Identity(), 0.03f);
        std::printf(
            "capture %zu -> %zu: |t| %.1f mm; vs the PCL tutorial %.2f deg, %.1f mm; "
            "overlap %.3f (PCL's pose %.3f), rmse %.1f mm (%.1f)\n",
            k + 1, k, T_pk.translation().norm() * 1e3, d.angle * 180.0 / M_PI, d.translation * 1e3,
            q.fitness, q_pcl.fitness, q.inlier_rmse * 1e3, q_pcl.inlier_rmse * 1e3);
        EXPECT_GT(q.fitness, 0.6) << "capture " << k + 1;
        // Never worse than the tutorial's pose; the same pose wherever the tutorial's local
        // ICP (identity start, 10 cm correspondences) found the overlap ours found.
        EXPECT_GE(q.fitness, q_pcl.fitness - 0.01) << "capture " << k + 1;
        if (q_pcl.fitness > q.fitness - 0.05) {
            ++agreeing;
            EXPECT_LT(d.angle * 180.0 / M_PI, 1.0) << "capture " << k + 1;
            EXPECT_LT(d.translation, 0.03) << "capture " << k + 1;
        }
    }
    EXPECT_GE(agreeing, 3);
    const pk::PointCloud fused = pk::fuse_frames(frames, r.poses, 0.01f);
    EXPECT_GT(fused.size(), 100000u);
}

}  // namespace
