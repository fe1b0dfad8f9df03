// SPDX-License-Identifier: BSD-3-Clause
// The local pipeline on a synthetic scene with a known pose: a bumpy blob (no symmetry) placed on
// a floor, seen from the origin, with NaN points. One detection at the true pose; the same
// result for 1 and 2 threads; the hypothesis cap; empty inputs and bad parameters.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "pointkit/core/error.hpp"
#include "pointkit/recognition/local_pipeline.hpp"

namespace pk = pointkit;

namespace {

/// A bumpy closed surface about 0.2 m across, ~20k points.
pk::PointCloud make_blob() {
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    pk::PointCloud blob;
    for (int i = 0; i < 20000; ++i) {
        const double theta = std::acos(2.0 * u(rng) - 1.0);
        const double phi = 2.0 * M_PI * u(rng);
        const double r = 0.08 * (1.0 + 0.25 * std::sin(3.0 * theta) * std::cos(2.0 * phi) +
                                 0.1 * std::cos(5.0 * phi) + 0.05 * std::sin(7.0 * theta));
        blob.positions.emplace_back(static_cast<float>(r * std::sin(theta) * std::cos(phi)),
                                    static_cast<float>(0.8 * r * std::sin(theta) * std::sin(phi)),
                                    static_cast<float>(1.2 * r * std::cos(theta)));
    }
    blob.width = static_cast<uint32_t>(blob.size());
    return blob;
}

/// The model's camera (model coordinates): the model is the blob's side facing it (a partial
/// view, as a scanned model), with its normals oriented towards it.
const Eigen::Vector3f kModelCamera(0.0f, 0.0f, -0.8f);

pk::PointCloud make_model() {
    const pk::PointCloud blob = make_blob();
    pk::PointCloud view;
    for (const auto& p : blob.positions)
        if (p.dot(kModelCamera - p) > 0.0f) view.positions.push_back(p);
    view.width = static_cast<uint32_t>(view.size());
    view.sensor_origin = kModelCamera;
    return view;
}

struct Scene {
    pk::PointCloud cloud;
    Eigen::Isometry3f T_scene_model = Eigen::Isometry3f::Identity();
};

/// The model view placed so that the model's camera is the scene's sensor (the origin), a floor
/// behind it, and NaN points.
Scene make_scene(const pk::PointCloud& blob) {
    Scene s;
    s.T_scene_model.linear() =
        Eigen::AngleAxisf(0.9f, Eigen::Vector3f(0.2f, 1.0f, -0.4f).normalized()).toRotationMatrix();
    s.T_scene_model.translation() = -(s.T_scene_model.linear() * kModelCamera);
    for (const auto& p : blob.positions) s.cloud.positions.push_back(s.T_scene_model * p);
    for (int i = -60; i <= 60; ++i)
        for (int j = -60; j <= 60; ++j)
            s.cloud.positions.push_back(s.T_scene_model.translation() * 1.25f +
                                        Eigen::Vector3f(0.004f * static_cast<float>(i),
                                                        0.004f * static_cast<float>(j), 0.0f));
    for (int i = 0; i < 100; ++i)
        s.cloud.positions.emplace_back(
            Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN()));
    s.cloud.width = static_cast<uint32_t>(s.cloud.size());
    return s;
}

double angle_deg(const Eigen::Matrix3f& a, const Eigen::Matrix3f& b) {
    return static_cast<double>(Eigen::AngleAxisf(a.transpose() * b).angle()) * 180.0 / M_PI;
}

}  // namespace

TEST(LocalPipeline, FindsTheBlobAtItsPoseWithEitherGrouping) {
    const pk::PointCloud blob = make_model();
    const Scene s = make_scene(blob);
    for (const auto grouping :
         {pk::GroupingMethod::kHough3d, pk::GroupingMethod::kGeometricConsistency}) {
        pk::LocalPipelineParams p;
        p.grouping = grouping;
        const std::vector<pk::LocalModel> models = {pk::prepare_local_model(blob, "blob", p)};
        EXPECT_EQ(models[0].keypoints.size(), models[0].descriptors.rows());
        const pk::LocalPipelineResult r = pk::recognize_local(s.cloud, models, p);
        ASSERT_EQ(r.detections.size(), 1u);
        const pk::Detection& d = r.detections[0];
        EXPECT_EQ(d.model, 0);
        EXPECT_EQ(d.model_name, "blob");
        EXPECT_LT((d.T_scene_model.translation() - s.T_scene_model.translation()).norm(), 0.002f);
        EXPECT_LT(angle_deg(d.T_scene_model.linear(), s.T_scene_model.linear()), 1.0);
        EXPECT_GT(d.inliers, d.visible * 9 / 10);
        EXPECT_GT(d.score, 0.0);
    }
}

TEST(LocalPipeline, FindsTheBlobWithOtherDescriptors) {
    const pk::PointCloud blob = make_model();
    const Scene s = make_scene(blob);
    struct Case {
        pk::LocalDescriptor descriptor;
        int dim;
    };
    for (const Case c :
         {Case{pk::LocalDescriptor::kFpfh, 33}, Case{pk::LocalDescriptor::kUsc, 1960},
          Case{pk::LocalDescriptor::k3dsc, 1980}, Case{pk::LocalDescriptor::kSpinImage, 153},
          // Unorganized clouds: RoPS on their greedy triangulation.
          Case{pk::LocalDescriptor::kRops, 135}}) {
        pk::LocalPipelineParams p;
        p.descriptor = c.descriptor;
        p.descriptor_radius = 0.04f;
        p.match_threshold = std::numeric_limits<float>::infinity();  // nearest neighbour only
        p.grouping = pk::GroupingMethod::kGeometricConsistency;
        const std::vector<pk::LocalModel> models = {pk::prepare_local_model(blob, "blob", p)};
        EXPECT_EQ(models[0].descriptors.dim, c.dim) << pk::to_string(c.descriptor);
        const pk::LocalPipelineResult r = pk::recognize_local(s.cloud, models, p);
        ASSERT_FALSE(r.detections.empty()) << pk::to_string(c.descriptor);
        const pk::Detection& d = r.detections[0];
        EXPECT_LT((d.T_scene_model.translation() - s.T_scene_model.translation()).norm(), 0.003f)
            << pk::to_string(c.descriptor);
        EXPECT_LT(angle_deg(d.T_scene_model.linear(), s.T_scene_model.linear()), 2.0)
            << pk::to_string(c.descriptor);
    }
    EXPECT_EQ(pk::local_descriptor_from_string("3dsc"), pk::LocalDescriptor::k3dsc);
    EXPECT_EQ(pk::to_string(pk::LocalDescriptor::kSpinImage), "spin");
    EXPECT_EQ(pk::local_descriptor_from_string("rops"), pk::LocalDescriptor::kRops);
    EXPECT_THROW((void)pk::local_descriptor_from_string("narf"), pk::InvalidArgument);
}

TEST(LocalPipeline, SameResultForOneAndTwoThreads) {
    const pk::PointCloud blob = make_model();
    const Scene s = make_scene(blob);
    std::vector<pk::LocalPipelineResult> results;
    for (const int threads : {1, 2}) {
        pk::LocalPipelineParams p;
        p.threads = threads;
        const std::vector<pk::LocalModel> models = {pk::prepare_local_model(blob, "blob", p)};
        results.push_back(pk::recognize_local(s.cloud, models, p));
    }
    ASSERT_EQ(results[0].hypotheses.size(), results[1].hypotheses.size());
    ASSERT_EQ(results[0].detections.size(), results[1].detections.size());
    EXPECT_EQ(results[0].correspondences, results[1].correspondences);
    for (std::size_t i = 0; i < results[0].detections.size(); ++i) {
        EXPECT_TRUE(results[0].detections[i].T_scene_model.matrix() ==
                    results[1].detections[i].T_scene_model.matrix());
        EXPECT_EQ(results[0].detections[i].score, results[1].detections[i].score);
        EXPECT_EQ(results[0].detections[i].inliers, results[1].detections[i].inliers);
    }
}

TEST(LocalPipeline, HypothesisCapKeepsTheLargestConsensusSetsUnchanged) {
    // FPFH without a match threshold and no verification (evaluate's ROC setting): many
    // hypotheses of various consensus sizes. With max_hypotheses K the kept ones are exactly
    // the uncapped run's with a consensus set of at least the K-th largest (ties at the cut
    // included), in the same order and bit for bit the same poses after ICP, so the top of the
    // ROC is the same; and the capped result is the same for 1 and 2 threads.
    const pk::PointCloud blob = make_model();
    const Scene s = make_scene(blob);
    pk::LocalPipelineParams p;
    p.descriptor = pk::LocalDescriptor::kFpfh;
    p.descriptor_radius = 0.04f;
    p.match_threshold = std::numeric_limits<float>::infinity();
    p.grouping = pk::GroupingMethod::kGeometricConsistency;
    p.scene_keypoint_radius = 0.015f;
    p.consistency = {.consensus_size = 0.008f, .threshold = 3};
    p.verify = false;
    p.threads = 1;
    const std::vector<pk::LocalModel> models = {pk::prepare_local_model(blob, "blob", p)};
    const pk::LocalPipelineResult all = pk::recognize_local(s.cloud, models, p);
    EXPECT_EQ(all.dropped_hypotheses, 0u);
    EXPECT_EQ(all.consensus_cut, 0);
    ASSERT_GE(all.hypotheses.size(), 6u);

    std::vector<std::size_t> sizes;
    std::size_t smallest = std::numeric_limits<std::size_t>::max(), largest = 0;
    for (const auto& h : all.hypotheses) {
        sizes.push_back(h.group.correspondences.size());
        smallest = std::min(smallest, sizes.back());
        largest = std::max(largest, sizes.back());
    }
    std::sort(sizes.begin(), sizes.end(), std::greater<>());
    ASSERT_GT(largest, smallest);  // something to cut
    // A K whose cut lies inside a run of equal sizes when there is one (ties must be kept).
    std::size_t k = sizes.size() / 3;
    for (std::size_t i = 1; i < sizes.size(); ++i) {
        if (sizes[i] == sizes[i - 1] && smallest < sizes[i]) {
            k = i;  // the i-th (1-based) equals the (i+1)-th: a tie at the cut
            break;
        }
    }
    k = std::max<std::size_t>(k, 1);
    const std::size_t cut = sizes[k - 1];
    ASSERT_LT(smallest, cut);
    std::vector<const pk::LocalHypothesis*> expected;
    for (const auto& h : all.hypotheses)
        if (h.group.correspondences.size() >= cut) expected.push_back(&h);
    ASSERT_GE(expected.size(), k);

    std::vector<pk::LocalPipelineResult> capped;
    for (const int threads : {1, 2}) {
        pk::LocalPipelineParams q = p;
        q.max_hypotheses = static_cast<int>(k);
        q.threads = threads;
        capped.push_back(pk::recognize_local(s.cloud, models, q));
    }
    for (const pk::LocalPipelineResult& r : capped) {
        EXPECT_EQ(r.consensus_cut, static_cast<int>(cut));
        EXPECT_EQ(r.dropped_hypotheses, all.hypotheses.size() - expected.size());
        ASSERT_EQ(r.hypotheses.size(), expected.size());
        ASSERT_EQ(r.detections.size(), expected.size());
        for (std::size_t i = 0; i < expected.size(); ++i) {
            EXPECT_EQ(r.hypotheses[i].model, expected[i]->model);
            EXPECT_EQ(r.hypotheses[i].group.correspondences.size(),
                      expected[i]->group.correspondences.size());
            EXPECT_TRUE(r.hypotheses[i].T_scene_model.matrix() ==
                        expected[i]->T_scene_model.matrix())
                << i;
        }
    }
    // The detections above the cut, in order: those of the uncapped run.
    std::vector<const pk::Detection*> top;
    for (const auto& d : all.detections)
        if (static_cast<std::size_t>(d.correspondences) >= cut) top.push_back(&d);
    ASSERT_EQ(top.size(), capped[0].detections.size());
    for (std::size_t i = 0; i < top.size(); ++i) {
        EXPECT_EQ(capped[0].detections[i].correspondences, top[i]->correspondences);
        EXPECT_TRUE(capped[0].detections[i].T_scene_model.matrix() ==
                    top[i]->T_scene_model.matrix());
        EXPECT_EQ(capped[0].detections[i].icp_rmse, top[i]->icp_rmse);
        EXPECT_TRUE(capped[1].detections[i].T_scene_model.matrix() ==
                    capped[0].detections[i].T_scene_model.matrix());
        EXPECT_EQ(capped[1].detections[i].icp_rmse, capped[0].detections[i].icp_rmse);
    }
    // A cap at or above the number of hypotheses drops nothing; a negative one is refused.
    pk::LocalPipelineParams q = p;
    q.max_hypotheses = static_cast<int>(all.hypotheses.size());
    const pk::LocalPipelineResult none = pk::recognize_local(s.cloud, models, q);
    EXPECT_EQ(none.dropped_hypotheses, 0u);
    EXPECT_EQ(none.consensus_cut, 0);
    EXPECT_EQ(none.hypotheses.size(), all.hypotheses.size());
    q.max_hypotheses = -1;
    EXPECT_THROW((void)pk::recognize_local(s.cloud, models, q), pk::InvalidArgument);
}

TEST(LocalPipeline, EmptyInputsAndBadParameters) {
    const pk::PointCloud blob = make_model();
    const pk::LocalPipelineParams p;
    const std::vector<pk::LocalModel> models = {pk::prepare_local_model(blob, "blob", p)};
    EXPECT_TRUE(pk::recognize_local(pk::PointCloud{}, models, p).detections.empty());
    EXPECT_TRUE(pk::recognize_local(blob, {}, p).detections.empty());
    pk::PointCloud nan_cloud;
    nan_cloud.positions.assign(10,
                               Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN()));
    nan_cloud.width = 10;
    EXPECT_TRUE(pk::recognize_local(nan_cloud, models, p).detections.empty());
    EXPECT_THROW((void)pk::prepare_local_model(nan_cloud, "nan", p), pk::InvalidArgument);
    pk::LocalPipelineParams bad = p;
    bad.descriptor_radius = 0.0f;
    EXPECT_THROW((void)pk::recognize_local(blob, models, bad), pk::InvalidArgument);
    bad = p;
    bad.normal_k = 2;
    EXPECT_THROW((void)pk::prepare_local_model(blob, "blob", bad), pk::InvalidArgument);
    // Hough needs the model's frames.
    pk::LocalPipelineParams gc = p;
    gc.grouping = pk::GroupingMethod::kGeometricConsistency;
    const std::vector<pk::LocalModel> no_frames = {pk::prepare_local_model(blob, "blob", gc)};
    EXPECT_THROW((void)pk::recognize_local(blob, no_frames, p), pk::InvalidArgument);
}
