// SPDX-License-Identifier: BSD-3-Clause
// Recognition against PCL 1.13 on the correspondence-grouping tutorial's data (milk.pcd in the
// Kinect scene milk_cartoon_all_small_clorox.pcd):
// 1. grouping parity: pointkit's key points, BOARD frames and SHOT correspondences are given to
//    both pcl::Hough3DGrouping / pcl::GeometricConsistencyGrouping and pointkit's groupings; the
//    groups must be the same (same count; PCL's RANSAC-filtered groups inside pointkit's
//    pre-RANSAC groups) with poses that agree (both come from RANSAC on 3-point samples).
// 2. acceptance (issue 9): PCL's tutorial pipeline end to end (its normals, key points, SHOT,
//    BOARD with hole search, Hough voting) gives the reference pose; pointkit's local pipeline
//    must report exactly one detection within 1 cm and 2 degrees of it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <pcl/console/print.h>
#include <pcl/features/board.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/features/shot_omp.h>
#include <pcl/filters/uniform_sampling.h>
#include <pcl/io/pcd_io.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>
#include <pcl/recognition/cg/geometric_consistency.h>
#include <pcl/recognition/cg/hough_3d.h>

#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/recognition/correspondence_grouping.hpp"
#include "pointkit/recognition/local_pipeline.hpp"
#include "pointkit/registration/feature_matching.hpp"
#include "pointkit/registration/transformation_estimation.hpp"
#include "test_data.hpp"

namespace pk = pointkit;

namespace {

constexpr const char* kModel = "pcl-tutorials/correspondence_grouping/milk.pcd";
constexpr const char* kScene =
    "pcl-tutorials/correspondence_grouping/milk_cartoon_all_small_clorox.pcd";

using PclPoint = pcl::PointXYZRGBA;
using PclCloud = pcl::PointCloud<PclPoint>;

double angle_deg(const Eigen::Matrix3f& a, const Eigen::Matrix3f& b) {
    const Eigen::AngleAxisd d((a.transpose() * b).cast<double>());
    return d.angle() * 180.0 / 3.14159265358979323846;
}

PclCloud::Ptr to_pcl(const std::vector<Eigen::Vector3f>& points) {
    PclCloud::Ptr out(new PclCloud);
    for (const auto& p : points) {
        PclPoint q;
        q.x = p.x();
        q.y = p.y();
        q.z = p.z();
        out->push_back(q);
    }
    return out;
}

pcl::PointCloud<pcl::ReferenceFrame>::Ptr to_pcl(const std::vector<Eigen::Matrix3f>& frames) {
    pcl::PointCloud<pcl::ReferenceFrame>::Ptr out(new pcl::PointCloud<pcl::ReferenceFrame>);
    for (const auto& f : frames) {
        pcl::ReferenceFrame r;
        for (int k = 0; k < 3; ++k) {
            r.x_axis[k] = f(0, k);
            r.y_axis[k] = f(1, k);
            r.z_axis[k] = f(2, k);
        }
        out->push_back(r);
    }
    return out;
}

struct Prepared {
    pk::LocalModel model;
    pk::LocalModel scene;  // the scene described like a model (same stages)
    pk::Correspondences corrs;
};

const Prepared& prepared() {
    static const Prepared p = [] {
        Prepared out;
        const pk::LocalPipelineParams params;
        out.model = pk::prepare_local_model(pk::read_point_cloud(pk::testing::data_path(kModel)),
                                            "milk", params);
        // The scene key points of the tutorial are at 3 cm, not the model's 1 cm.
        pk::LocalPipelineParams scene_params = params;
        scene_params.model_keypoint_radius = params.scene_keypoint_radius;
        out.scene = pk::prepare_local_model(pk::read_point_cloud(pk::testing::data_path(kScene)),
                                            "scene", scene_params);
        const pk::FeatureMatches m =
            pk::match_features(out.scene.descriptors, out.model.descriptors, 1);
        for (std::size_t q = 0; q < m.num_queries(); ++q) {
            if (m.neighbors(q)[0] >= 0 && m.distances(q)[0] < params.match_threshold)
                out.corrs.push_back({m.neighbors(q)[0], static_cast<int>(q), m.distances(q)[0]});
        }
        return out;
    }();
    return p;
}

pcl::CorrespondencesPtr to_pcl(const pk::Correspondences& corrs) {
    pcl::CorrespondencesPtr out(new pcl::Correspondences);
    for (const auto& c : corrs) out->emplace_back(c.query, c.match, c.distance);
    return out;
}

/// The least-squares pose of a group's RANSAC inliers (both sides' RANSAC keeps the pose of its
/// best 3-point sample, which differs with the random draws; the refit on the inliers does not).
Eigen::Isometry3d refit(const pk::Correspondences& inliers) {
    const Prepared& p = prepared();
    return pk::estimate_rigid_svd(p.model.keypoint_positions, p.scene.keypoint_positions, inliers)
        .T_target_source;
}

/// The groups must be PCL's: same count and order, PCL's RANSAC-filtered group inside pointkit's
/// pre-RANSAC group; for groups large enough to fix a pose (>= 8 inliers) the RANSAC inlier sets
/// the same for most and the least-squares poses of the inliers close.
void expect_same_groups(const std::vector<pk::CorrespondenceGroup>& ours,
                        const std::vector<pcl::Correspondences>& theirs, const char* what) {
    ASSERT_EQ(ours.size(), theirs.size()) << what;
    std::size_t large = 0;  // groups of >= 8 inliers (a 4-member group has several 3-inlier fits)
    std::size_t same_inliers = 0;
    double worst_t = 0.0;
    double worst_a = 0.0;
    for (std::size_t g = 0; g < ours.size(); ++g) {
        std::set<std::pair<int, int>> consensus;
        for (const auto& c : ours[g].consensus) consensus.insert({c.query, c.match});
        std::size_t inside = 0;
        for (const auto& c : theirs[g]) inside += consensus.count({c.index_query, c.index_match});
        EXPECT_EQ(inside, theirs[g].size()) << what << " group " << g;
        std::set<std::pair<int, int>> a;
        std::set<std::pair<int, int>> b;
        pk::Correspondences their_inliers;
        for (const auto& c : ours[g].correspondences) a.insert({c.query, c.match});
        for (const auto& c : theirs[g]) {
            b.insert({c.index_query, c.index_match});
            their_inliers.push_back({c.index_query, c.index_match, c.distance});
        }
        if (theirs[g].size() >= 8) {
            ++large;
            same_inliers += a == b ? 1 : 0;
            const Eigen::Isometry3d mine = refit(ours[g].correspondences);
            const Eigen::Isometry3d pcl_pose = refit(their_inliers);
            const double dt = (mine.translation() - pcl_pose.translation()).norm();
            const double da =
                angle_deg(mine.linear().cast<float>(), pcl_pose.linear().cast<float>());
            worst_t = std::max(worst_t, dt);
            worst_a = std::max(worst_a, da);
            EXPECT_LT(dt, 0.003) << what << " group " << g;
            EXPECT_LT(da, 1.0) << what << " group " << g;
        }
    }
    std::printf(
        "%s: %zu groups as PCL's; of the %zu with >= 8 inliers %zu have the same RANSAC"
        " inliers, refit poses within %.2f mm, %.2f deg\n",
        what, ours.size(), large, same_inliers, worst_t * 1e3, worst_a);
    EXPECT_GE(static_cast<double>(same_inliers), 0.75 * static_cast<double>(large)) << what;
}

}  // namespace

TEST(RecognitionParity, Hough3dGroupsAsPcl) {
    POINTKIT_REQUIRE_DATA(kModel);
    POINTKIT_REQUIRE_DATA(kScene);
    pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
    const Prepared& p = prepared();
    ASSERT_GT(p.corrs.size(), 20u);
    for (const bool interpolation : {true, false}) {
        pcl::Hough3DGrouping<PclPoint, PclPoint, pcl::ReferenceFrame, pcl::ReferenceFrame> h;
        h.setHoughBinSize(0.01);
        h.setHoughThreshold(interpolation ? 5.0 : 3.0);
        h.setUseInterpolation(interpolation);
        h.setUseDistanceWeight(false);
        h.setInputCloud(to_pcl(p.model.keypoint_positions));
        h.setInputRf(to_pcl(p.model.frames));
        h.setSceneCloud(to_pcl(p.scene.keypoint_positions));
        h.setSceneRf(to_pcl(p.scene.frames));
        h.setModelSceneCorrespondences(to_pcl(p.corrs));
        std::vector<Eigen::Matrix4f, Eigen::aligned_allocator<Eigen::Matrix4f>> poses;
        std::vector<pcl::Correspondences> groups;
        h.recognize(poses, groups);
        const auto ours = pk::group_hough_3d(p.model.keypoint_positions, p.model.frames,
                                             p.scene.keypoint_positions, p.scene.frames, p.corrs,
                                             {.bin_size = 0.01f,
                                              .threshold = interpolation ? 5.0 : 3.0,
                                              .interpolation = interpolation});
        expect_same_groups(ours, groups, interpolation ? "hough" : "hough (no interpolation)");
    }
}

TEST(RecognitionParity, GeometricConsistencyGroupsAsPcl) {
    POINTKIT_REQUIRE_DATA(kModel);
    POINTKIT_REQUIRE_DATA(kScene);
    pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
    const Prepared& p = prepared();
    for (const auto& [size, threshold] : {std::pair{0.01f, 5}, std::pair{0.008f, 3}}) {
        pcl::GeometricConsistencyGrouping<PclPoint, PclPoint> gc;
        gc.setGCSize(size);
        gc.setGCThreshold(threshold);
        gc.setInputCloud(to_pcl(p.model.keypoint_positions));
        gc.setSceneCloud(to_pcl(p.scene.keypoint_positions));
        gc.setModelSceneCorrespondences(to_pcl(p.corrs));
        std::vector<Eigen::Matrix4f, Eigen::aligned_allocator<Eigen::Matrix4f>> poses;
        std::vector<pcl::Correspondences> groups;
        gc.recognize(poses, groups);
        const auto ours = pk::group_geometric_consistency(
            p.model.keypoint_positions, p.scene.keypoint_positions, p.corrs,
            {.consensus_size = size, .threshold = threshold});
        expect_same_groups(ours, groups, threshold == 5 ? "gc (10 mm, 5)" : "gc (8 mm, 3)");
    }
}

namespace {

/// PCL's correspondence-grouping tutorial, verbatim in its parameters.
struct TutorialResult {
    std::vector<Eigen::Matrix4f, Eigen::aligned_allocator<Eigen::Matrix4f>> hough;
    std::vector<pcl::Correspondences> hough_groups;
    std::vector<Eigen::Matrix4f, Eigen::aligned_allocator<Eigen::Matrix4f>> gc;
    std::size_t correspondences = 0;
};

TutorialResult run_pcl_tutorial() {
    TutorialResult r;
    PclCloud::Ptr model(new PclCloud), scene(new PclCloud);
    pcl::io::loadPCDFile(pk::testing::data_path(kModel).string(), *model);
    pcl::io::loadPCDFile(pk::testing::data_path(kScene).string(), *scene);
    pcl::PointCloud<pcl::Normal>::Ptr model_n(new pcl::PointCloud<pcl::Normal>);
    pcl::PointCloud<pcl::Normal>::Ptr scene_n(new pcl::PointCloud<pcl::Normal>);
    pcl::NormalEstimationOMP<PclPoint, pcl::Normal> ne;
    ne.setKSearch(10);
    ne.setInputCloud(model);
    ne.compute(*model_n);
    ne.setInputCloud(scene);
    ne.compute(*scene_n);
    PclCloud::Ptr model_kp(new PclCloud), scene_kp(new PclCloud);
    pcl::UniformSampling<PclPoint> us;
    us.setInputCloud(model);
    us.setRadiusSearch(0.01);
    us.filter(*model_kp);
    us.setInputCloud(scene);
    us.setRadiusSearch(0.03);
    us.filter(*scene_kp);
    pcl::PointCloud<pcl::SHOT352>::Ptr model_d(new pcl::PointCloud<pcl::SHOT352>);
    pcl::PointCloud<pcl::SHOT352>::Ptr scene_d(new pcl::PointCloud<pcl::SHOT352>);
    pcl::SHOTEstimationOMP<PclPoint, pcl::Normal, pcl::SHOT352> de;
    de.setRadiusSearch(0.02);
    de.setInputCloud(model_kp);
    de.setInputNormals(model_n);
    de.setSearchSurface(model);
    de.compute(*model_d);
    de.setInputCloud(scene_kp);
    de.setInputNormals(scene_n);
    de.setSearchSurface(scene);
    de.compute(*scene_d);
    pcl::CorrespondencesPtr corrs(new pcl::Correspondences);
    pcl::KdTreeFLANN<pcl::SHOT352> search;
    search.setInputCloud(model_d);
    for (std::size_t i = 0; i < scene_d->size(); ++i) {
        std::vector<int> idx(1);
        std::vector<float> d2(1);
        if (!std::isfinite((*scene_d)[i].descriptor[0])) continue;
        const int found = search.nearestKSearch((*scene_d)[i], 1, idx, d2);
        if (found == 1 && d2[0] < 0.25f) corrs->emplace_back(idx[0], static_cast<int>(i), d2[0]);
    }
    r.correspondences = corrs->size();
    pcl::PointCloud<pcl::ReferenceFrame>::Ptr model_rf(new pcl::PointCloud<pcl::ReferenceFrame>);
    pcl::PointCloud<pcl::ReferenceFrame>::Ptr scene_rf(new pcl::PointCloud<pcl::ReferenceFrame>);
    pcl::BOARDLocalReferenceFrameEstimation<PclPoint, pcl::Normal, pcl::ReferenceFrame> rf;
    rf.setFindHoles(true);
    rf.setRadiusSearch(0.015f);
    rf.setInputCloud(model_kp);
    rf.setInputNormals(model_n);
    rf.setSearchSurface(model);
    rf.compute(*model_rf);
    rf.setInputCloud(scene_kp);
    rf.setInputNormals(scene_n);
    rf.setSearchSurface(scene);
    rf.compute(*scene_rf);
    pcl::Hough3DGrouping<PclPoint, PclPoint, pcl::ReferenceFrame, pcl::ReferenceFrame> h;
    h.setHoughBinSize(0.01f);
    h.setHoughThreshold(5.0f);
    h.setUseInterpolation(true);
    h.setUseDistanceWeight(false);
    h.setInputCloud(model_kp);
    h.setInputRf(model_rf);
    h.setSceneCloud(scene_kp);
    h.setSceneRf(scene_rf);
    h.setModelSceneCorrespondences(corrs);
    h.recognize(r.hough, r.hough_groups);
    pcl::GeometricConsistencyGrouping<PclPoint, PclPoint> gc;
    gc.setGCSize(0.01f);
    gc.setGCThreshold(5.0f);
    gc.setInputCloud(model_kp);
    gc.setSceneCloud(scene_kp);
    gc.setModelSceneCorrespondences(corrs);
    std::vector<pcl::Correspondences> gc_groups;
    gc.recognize(r.gc, gc_groups);
    return r;
}

}  // namespace

TEST(RecognitionParity, LocalPipelineFindsTheMilkCartonOnceAtPclsPose) {
    POINTKIT_REQUIRE_DATA(kModel);
    POINTKIT_REQUIRE_DATA(kScene);
    pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
    const TutorialResult pcl_result = run_pcl_tutorial();
    std::printf("PCL tutorial: %zu correspondences, %zu Hough instance(s), %zu GC instance(s)\n",
                pcl_result.correspondences, pcl_result.hough.size(), pcl_result.gc.size());
    ASSERT_EQ(pcl_result.hough.size(), 1u);

    const pk::LocalPipelineParams params;
    const std::vector<pk::LocalModel> models = {pk::prepare_local_model(
        pk::read_point_cloud(pk::testing::data_path(kModel)), "milk", params)};
    const pk::PointCloud scene = pk::read_point_cloud(pk::testing::data_path(kScene));
    for (const auto grouping :
         {pk::GroupingMethod::kHough3d, pk::GroupingMethod::kGeometricConsistency}) {
        pk::LocalPipelineParams p = params;
        p.grouping = grouping;
        const std::vector<pk::LocalModel> m =
            grouping == pk::GroupingMethod::kHough3d
                ? models
                : std::vector<pk::LocalModel>{pk::prepare_local_model(
                      pk::read_point_cloud(pk::testing::data_path(kModel)), "milk", p)};
        const pk::LocalPipelineResult r = pk::recognize_local(scene, m, p);
        const char* what = grouping == pk::GroupingMethod::kHough3d ? "hough" : "gc";
        std::printf(
            "pointkit %s: %zu scene key points, %zu correspondences, %zu hypotheses, %zu"
            " detection(s)\n",
            what, r.scene_keypoints, r.correspondences[0], r.hypotheses.size(),
            r.detections.size());
        for (const auto& h : r.hypotheses) {
            const Eigen::Matrix4f& T = pcl_result.hough[0];
            std::printf(
                "  hypothesis: %zu corrs, accepted %d, score %.1f, inliers %d / %d visible,"
                " %d outliers, %d clutter; diff to PCL %.2f mm %.2f deg\n",
                h.group.correspondences.size(), h.verdict.accepted ? 1 : 0, h.verdict.score,
                h.verdict.inliers, h.verdict.visible, h.verdict.outliers, h.verdict.clutter,
                1e3 * (h.T_scene_model.translation() - T.block<3, 1>(0, 3)).norm(),
                angle_deg(h.T_scene_model.linear(), T.block<3, 3>(0, 0)));
        }
        ASSERT_EQ(r.detections.size(), 1u) << what;
        const Eigen::Matrix4f& T = pcl_result.hough[0];
        EXPECT_LT((r.detections[0].T_scene_model.translation() - T.block<3, 1>(0, 3)).norm(), 0.01f)
            << what;
        EXPECT_LT(angle_deg(r.detections[0].T_scene_model.linear(), T.block<3, 3>(0, 0)), 2.0)
            << what;
    }
}
