// SPDX-License-Identifier: BSD-3-Clause
// Local recognition end to end on the correspondence-grouping tutorial's data (milk.pcd in the
// 307k-point Kinect scene): pointkit's local pipeline (model preparation + recognize_local with
// the tutorial's parameters, incl. ICP and hypothesis verification) against PCL's tutorial
// pipeline (NormalEstimationOMP k=10, UniformSampling 0.01 / 0.03, SHOTEstimationOMP r=0.02,
// KdTreeFLANN matching < 0.25, BOARD r=0.015 with hole search, Hough3DGrouping bin 0.01,
// threshold 5). Clouds are loaded outside the timed region for both. Then the matching stage
// alone (the scene's SHOT rows to their nearest model row): pointkit's exact GEMM matcher and, when
// built with FAISS, FAISS flat and HNSW, against PCL's KdTreeFLANN<SHOT352> (the tutorial's).

#include <algorithm>
#include <cmath>
#include <memory>
#include <utility>
#include <vector>

#include <fmt/core.h>
#include <pcl/console/print.h>
#include <pcl/features/board.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/features/shot_omp.h>
#include <pcl/filters/uniform_sampling.h>
#include <pcl/io/pcd_io.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>
#include <pcl/recognition/cg/hough_3d.h>

#include "bench_common.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/recognition/descriptor_matcher.hpp"
#include "pointkit/recognition/local_pipeline.hpp"

namespace pointkit::bench {

namespace {

constexpr const char* kModel = "pcl-tutorials/correspondence_grouping/milk.pcd";
constexpr const char* kScene =
    "pcl-tutorials/correspondence_grouping/milk_cartoon_all_small_clorox.pcd";

using PclPoint = pcl::PointXYZRGBA;
using PclCloud = pcl::PointCloud<PclPoint>;

struct PclOutput {
    std::size_t instances = 0;
    std::size_t correspondences = 0;
};

void pcl_tutorial(const PclCloud::Ptr& model, const PclCloud::Ptr& scene, int threads,
                  PclOutput& out) {
    pcl::PointCloud<pcl::Normal>::Ptr model_n(new pcl::PointCloud<pcl::Normal>);
    pcl::PointCloud<pcl::Normal>::Ptr scene_n(new pcl::PointCloud<pcl::Normal>);
    pcl::NormalEstimationOMP<PclPoint, pcl::Normal> ne(static_cast<unsigned>(threads));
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
    pcl::SHOTEstimationOMP<PclPoint, pcl::Normal, pcl::SHOT352> de(static_cast<unsigned>(threads));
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
    std::vector<int> idx(1);
    std::vector<float> d2(1);
    for (std::size_t i = 0; i < scene_d->size(); ++i) {
        if (!std::isfinite((*scene_d)[i].descriptor[0])) continue;
        if (search.nearestKSearch((*scene_d)[i], 1, idx, d2) == 1 && d2[0] < 0.25f)
            corrs->emplace_back(idx[0], static_cast<int>(i), d2[0]);
    }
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
    std::vector<Eigen::Matrix4f, Eigen::aligned_allocator<Eigen::Matrix4f>> poses;
    std::vector<pcl::Correspondences> groups;
    h.recognize(poses, groups);
    out.instances = poses.size();
    out.correspondences = corrs->size();
}

void add_cases(const Context& ctx, std::vector<Case>& cases) {
    if (!ctx.has_data(kModel) || !ctx.has_data(kScene)) return;
    pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
    auto model = std::make_shared<PointCloud>(read_point_cloud(ctx.data(kModel)));
    auto scene = std::make_shared<PointCloud>(read_point_cloud(ctx.data(kScene)));
    PclCloud::Ptr pcl_model(new PclCloud), pcl_scene(new PclCloud);
    pcl::io::loadPCDFile(ctx.data(kModel).string(), *pcl_model);
    pcl::io::loadPCDFile(ctx.data(kScene).string(), *pcl_scene);
    const int threads = ctx.threads;

    auto result = std::make_shared<LocalPipelineResult>();
    Impl ours{{},
              [=] {
                  LocalPipelineParams p;
                  p.threads = threads;
                  const std::vector<LocalModel> models = {prepare_local_model(*model, "milk", p)};
                  *result = recognize_local(*scene, models, p);
              },
              [=] {
                  return fmt::format(
                      "{} detection(s) of {} hypotheses, {} correspondences",
                      result->detections.size(), result->hypotheses.size(),
                      result->correspondences.empty() ? 0 : result->correspondences[0]);
              }};
    auto pcl_out = std::make_shared<PclOutput>();
    Impl theirs{{},
                [=] { pcl_tutorial(pcl_model, pcl_scene, threads, *pcl_out); },
                [=] {
                    return fmt::format("{} instance(s), {} correspondences (no ICP/HV)",
                                       pcl_out->instances, pcl_out->correspondences);
                }};
    cases.push_back(
        Case{"local recognition, tutorial parameters (end to end)",
             fmt::format("milk model {}k in scene {}k", model->size() / 1000, scene->size() / 1000),
             ours,
             theirs,
             {}});
}

/// The matching stage alone on the tutorial's descriptors (computed once, untimed).
void add_matching_cases(const Context& ctx, std::vector<Case>& cases) {
    if (!ctx.has_data(kModel) || !ctx.has_data(kScene)) return;
    LocalPipelineParams p;
    p.threads = ctx.threads;
    const LocalModel m = prepare_local_model(read_point_cloud(ctx.data(kModel)), "milk", p);
    p.model_keypoint_radius = p.scene_keypoint_radius;
    const LocalModel s = prepare_local_model(read_point_cloud(ctx.data(kScene)), "scene", p);
    auto model_d = std::make_shared<Descriptors>(m.descriptors);
    auto scene_d = std::make_shared<Descriptors>(s.descriptors);
    pcl::PointCloud<pcl::SHOT352>::Ptr pcl_model(new pcl::PointCloud<pcl::SHOT352>);
    for (std::size_t i = 0; i < model_d->rows(); ++i) {
        pcl::SHOT352 d;
        std::copy(model_d->row(i).begin(), model_d->row(i).end(), d.descriptor);
        pcl_model->push_back(d);
    }
    auto pcl_matches = std::make_shared<std::size_t>(0);
    const int threads = ctx.threads;
    Impl theirs{{},
                [=] {
                    pcl::KdTreeFLANN<pcl::SHOT352> search;
                    search.setInputCloud(pcl_model);
                    std::vector<int> idx(1);
                    std::vector<float> d2(1);
                    std::size_t n = 0;
                    pcl::SHOT352 q;
                    for (std::size_t i = 0; i < scene_d->rows(); ++i) {
                        if (!scene_d->is_valid(i)) continue;
                        std::copy(scene_d->row(i).begin(), scene_d->row(i).end(), q.descriptor);
                        if (search.nearestKSearch(q, 1, idx, d2) == 1 && d2[0] < 0.25f) ++n;
                    }
                    *pcl_matches = n;
                },
                [=] { return fmt::format("{} matches < 0.25", *pcl_matches); }};
    const auto exact = std::make_shared<DescriptorMatches>(nearest_descriptors(*scene_d, *model_d));
    std::vector<std::pair<DescriptorMatcher, const char*>> matchers = {
        {DescriptorMatcher::kExact, "exact GEMM"}};
    if (faiss_available()) {
        matchers.emplace_back(DescriptorMatcher::kFaissFlat, "FAISS flat");
        matchers.emplace_back(DescriptorMatcher::kFaissHnsw, "FAISS HNSW M 32 ef 64");
    }
    for (const auto& [matcher, name] : matchers) {
        auto result = std::make_shared<DescriptorMatches>();
        Impl ours{{},
                  [=] {
                      *result = nearest_descriptors(*scene_d, *model_d,
                                                    {.matcher = matcher, .threads = threads});
                  },
                  [=] {
                      std::size_t n = 0, same = 0, valid = 0;
                      for (std::size_t i = 0; i < result->index.size(); ++i) {
                          n += result->index[i] >= 0 && result->sq_dist[i] < 0.25f ? 1 : 0;
                          valid += exact->index[i] >= 0 ? 1 : 0;
                          same += exact->index[i] >= 0 && result->index[i] == exact->index[i];
                      }
                      return fmt::format("{} matches < 0.25, {:.1f}% of the exact neighbours", n,
                                         100.0 * static_cast<double>(same) /
                                             static_cast<double>(std::max<std::size_t>(valid, 1)));
                  }};
        cases.push_back(Case{
            fmt::format("SHOT nearest neighbour, {}", name),
            fmt::format("milk scene {} x model {} descriptors", scene_d->rows(), model_d->rows()),
            ours,
            theirs,
            {}});
    }
}

const Registrar kRegistrar("recognition", add_cases);
const Registrar kMatchingRegistrar("recognition-matching", add_matching_cases);

}  // namespace

}  // namespace pointkit::bench
