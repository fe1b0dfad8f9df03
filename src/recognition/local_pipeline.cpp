// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/recognition/local_pipeline.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/features/fpfh.hpp"
#include "pointkit/features/local_reference_frame.hpp"
#include "pointkit/features/normals.hpp"
#include "pointkit/features/rops.hpp"
#include "pointkit/features/shape_context.hpp"
#include "pointkit/features/shot.hpp"
#include "pointkit/features/spin_image.hpp"
#include "pointkit/filters/uniform_sampling.hpp"
#include "pointkit/keypoints/iss.hpp"
#include "pointkit/keypoints/uniform_keypoints.hpp"
#include "pointkit/registration/icp.hpp"
#include "pointkit/search/kdtree.hpp"
#include "pointkit/surface/greedy_triangulation.hpp"
#include "pointkit/surface/organized_fast_mesh.hpp"
#include "recognition/detail/local_models.hpp"
#include "recognition/detail/nearest_descriptor.hpp"

namespace pointkit {

namespace {

void check_radius(float value, const char* name) {
    if (!(value > 0.0f) || !std::isfinite(value)) {
        throw InvalidArgument(std::string("local pipeline: ") + name +
                              " must be finite and > 0, got " + std::to_string(value));
    }
}

void validate(const LocalPipelineParams& p) {
    if (p.normal_k < 3) {
        throw InvalidArgument("local pipeline: normal_k must be >= 3, got " +
                              std::to_string(p.normal_k));
    }
    check_radius(p.model_keypoint_radius, "model_keypoint_radius");
    check_radius(p.scene_keypoint_radius, "scene_keypoint_radius");
    check_radius(p.descriptor_radius, "descriptor_radius");
    check_radius(p.lrf_radius, "lrf_radius");
    if (!(p.match_threshold > 0.0f) || std::isnan(p.match_threshold)) {
        throw InvalidArgument("local pipeline: match_threshold must be > 0, got " +
                              std::to_string(p.match_threshold));
    }
    if (p.icp_iterations < 0) {
        throw InvalidArgument("local pipeline: icp_iterations must be >= 0, got " +
                              std::to_string(p.icp_iterations));
    }
    if (p.icp_iterations > 0) check_radius(p.icp_max_distance, "icp_max_distance");
    if (p.max_hypotheses < 0) {
        throw InvalidArgument("local pipeline: max_hypotheses must be >= 0 (0 = no cap), got " +
                              std::to_string(p.max_hypotheses));
    }
    if (p.keypoints == LocalKeypoints::kIss) check_radius(p.iss_salient_ratio, "iss_salient_ratio");
    if (!(p.verification_resolution >= 0.0f) || !std::isfinite(p.verification_resolution)) {
        throw InvalidArgument(
            "local pipeline: verification_resolution must be finite and >= 0, got " +
            std::to_string(p.verification_resolution));
    }
}

void progress(const LocalPipelineParams& p, double fraction, std::string_view stage) {
    if (p.progress != nullptr) report_progress(*p.progress, fraction, stage);
}

/// RoPS at the key points of `cloud` (with normals; `tree` over its points): on its grid mesh
/// when organized (vertex i = point i, so the tree serves the mesh), else on its greedy
/// triangulation (key points that are no vertex of it get invalid rows).
Descriptors rops_at(const PointCloud& cloud, const KdTree& tree, const Indices& keypoints,
                    const LocalPipelineParams& p) {
    const RopsParams rp{.support_radius = p.descriptor_radius, .threads = p.threads};
    if (cloud.is_organized()) {
        const Mesh mesh = organized_fast_mesh(cloud, p.rops_mesh);
        return compute_rops(mesh, tree, rp, keypoints).descriptors;
    }
    GreedyTriangulationParams gp;
    gp.search_radius = 0.25f * p.descriptor_radius;
    gp.threads = p.threads;
    const GreedyTriangulationResult g = greedy_triangulation(cloud, gp);
    std::vector<int> vertex_of(cloud.size(), -1);
    for (std::size_t v = 0; v < g.point_indices.size(); ++v)
        vertex_of[static_cast<std::size_t>(g.point_indices[v])] = static_cast<int>(v);
    Indices queries;
    std::vector<std::size_t> rows;
    for (std::size_t k = 0; k < keypoints.size(); ++k) {
        const int v = vertex_of[static_cast<std::size_t>(keypoints[k])];
        if (v < 0) continue;
        queries.push_back(v);
        rows.push_back(k);
    }
    Descriptors out("rops", rops_size(rp.rotations), keypoints.size());
    for (std::size_t k = 0; k < keypoints.size(); ++k) out.set_invalid(k);
    if (queries.empty() || g.mesh.triangles.empty()) return out;
    const KdTree mesh_tree(std::span<const Eigen::Vector3f>(g.mesh.vertices));
    const Descriptors d = compute_rops(g.mesh, mesh_tree, rp, queries).descriptors;
    for (std::size_t q = 0; q < rows.size(); ++q) {
        const auto src = d.row(q);
        std::copy(src.begin(), src.end(), out.row(rows[q]).begin());
    }
    return out;
}

/// Normals, key points, SHOT and (for Hough) BOARD frames of one cloud, sharing one tree.
struct Described {
    PointCloud cloud;
    Indices keypoints;
    std::vector<Eigen::Vector3f> positions;
    Descriptors descriptors;
    std::vector<Eigen::Matrix3f> frames;
};

Described describe(const PointCloud& input, float keypoint_radius, const LocalPipelineParams& p) {
    Described d;
    const KdTree tree(input);
    NormalResult normals = compute_normals(input, tree, {.k = p.normal_k, .threads = p.threads});
    d.cloud = input;
    d.cloud.normals = std::move(normals.normals);
    d.cloud.curvatures = std::move(normals.curvatures);
    if (p.keypoints == LocalKeypoints::kIss) {
        IssParams iss = p.iss;
        iss.non_max_radius = keypoint_radius;
        iss.salient_radius = p.iss_salient_ratio * keypoint_radius;
        iss.threads = p.threads;
        iss.progress = nullptr;
        d.keypoints = detect_iss_keypoints(d.cloud, tree, iss).indices;
    } else {
        d.keypoints = uniform_keypoints(d.cloud, {.radius = keypoint_radius});
    }
    d.positions.reserve(d.keypoints.size());
    for (const int i : d.keypoints)
        d.positions.push_back(d.cloud.positions[static_cast<std::size_t>(i)]);
    const float r = p.descriptor_radius;
    switch (p.descriptor) {
        case LocalDescriptor::kShot:
            d.descriptors =
                compute_shot(d.cloud, tree, {.radius = r, .threads = p.threads}, d.keypoints)
                    .descriptors;
            break;
        case LocalDescriptor::kFpfh:
            d.descriptors =
                compute_fpfh(d.cloud, tree, {.radius = r, .threads = p.threads}, d.keypoints)
                    .descriptors;
            break;
        case LocalDescriptor::kUsc:
            d.descriptors =
                compute_usc(d.cloud, tree, {.radius = r, .threads = p.threads}, d.keypoints)
                    .descriptors;
            break;
        case LocalDescriptor::k3dsc:
            d.descriptors =
                compute_3dsc(d.cloud, tree, {.radius = r, .threads = p.threads}, d.keypoints)
                    .descriptors;
            break;
        case LocalDescriptor::kSpinImage:
            d.descriptors =
                compute_spin_image(d.cloud, tree, {.radius = r, .threads = p.threads}, d.keypoints)
                    .descriptors;
            break;
        case LocalDescriptor::kRops:
            d.descriptors = rops_at(d.cloud, tree, d.keypoints, p);
            break;
    }
    if (p.grouping == GroupingMethod::kHough3d) {
        d.frames = compute_board_lrf(d.cloud, tree, {.radius = p.lrf_radius, .threads = p.threads},
                                     d.keypoints)
                       .frames;
    }
    return d;
}

}  // namespace

namespace {

constexpr std::array<std::pair<LocalDescriptor, std::string_view>, 6> kLocalDescriptorNames{{
    {LocalDescriptor::kShot, "shot"},
    {LocalDescriptor::kFpfh, "fpfh"},
    {LocalDescriptor::kUsc, "usc"},
    {LocalDescriptor::k3dsc, "3dsc"},
    {LocalDescriptor::kSpinImage, "spin"},
    {LocalDescriptor::kRops, "rops"},
}};

}  // namespace

std::string_view to_string(LocalKeypoints keypoints) {
    return keypoints == LocalKeypoints::kIss ? "iss" : "uniform";
}

LocalKeypoints local_keypoints_from_string(std::string_view name) {
    if (name == "uniform") return LocalKeypoints::kUniform;
    if (name == "iss") return LocalKeypoints::kIss;
    throw InvalidArgument("local pipeline: unknown key point method '" + std::string(name) +
                          "' (uniform, iss)");
}

std::string_view to_string(LocalDescriptor descriptor) {
    for (const auto& [d, name] : kLocalDescriptorNames)
        if (d == descriptor) return name;
    return "unknown";
}

LocalDescriptor local_descriptor_from_string(std::string_view name) {
    for (const auto& [d, n] : kLocalDescriptorNames)
        if (n == name) return d;
    throw InvalidArgument("local pipeline: unknown descriptor '" + std::string(name) +
                          "' (shot, fpfh, usc, 3dsc, spin, rops)");
}

namespace detail {

PointCloud make_verification_cloud(const PointCloud& cloud, float resolution) {
    if (resolution <= 0.0f) return select(cloud, finite_indices(cloud));
    return select(cloud, uniform_sampling(cloud, {.leaf_size = resolution}));
}

void validate_local_params(const LocalPipelineParams& params) { validate(params); }

}  // namespace detail

LocalModel prepare_local_model(const PointCloud& model, std::string name,
                               const LocalPipelineParams& params) {
    validate(params);
    model.validate();
    if (finite_indices(model).empty()) {
        throw InvalidArgument("prepare_local_model: model '" + name + "' has no finite point");
    }
    Described d = describe(model, params.model_keypoint_radius, params);
    LocalModel m;
    m.name = std::move(name);
    m.cloud = std::move(d.cloud);
    m.keypoints = std::move(d.keypoints);
    m.keypoint_positions = std::move(d.positions);
    m.descriptors = std::move(d.descriptors);
    m.frames = std::move(d.frames);
    m.verification_cloud = detail::make_verification_cloud(m.cloud, params.verification_resolution);
    return m;
}

LocalPipelineResult recognize_local(const PointCloud& scene, std::span<const LocalModel> models,
                                    const LocalPipelineParams& params) {
    std::vector<detail::LocalModelRef> refs;
    refs.reserve(models.size());
    for (const LocalModel& m : models) {
        refs.push_back({.name = m.name,
                        .keypoint_positions = m.keypoint_positions,
                        .descriptors = {m.descriptors.data, m.descriptors.dim},
                        .frames = m.frames,
                        .verification_cloud = &m.verification_cloud});
    }
    return detail::recognize_local_refs(scene, refs, params);
}

namespace detail {

LocalPipelineResult recognize_local_refs(const PointCloud& scene,
                                         std::span<const LocalModelRef> models,
                                         const LocalPipelineParams& params,
                                         const VerificationCloudMaker& make_verification) {
    validate(params);
    scene.validate();
    LocalPipelineResult result;
    result.correspondences.assign(models.size(), 0);
    if (finite_indices(scene).empty() || models.empty()) return result;
    progress(params, 0.0, "scene descriptors");
    const Described s = describe(scene, params.scene_keypoint_radius, params);
    result.scene_keypoints = s.keypoints.size();

    // Hypotheses: group each model's correspondences.
    std::vector<LocalHypothesis> hypotheses;
    for (std::size_t mi = 0; mi < models.size(); ++mi) {
        const LocalModelRef& model = models[mi];
        if (model.descriptors.dim != s.descriptors.dim) {
            throw InvalidArgument("recognize_local: model '" + std::string(model.name) +
                                  "' has descriptors of " + std::to_string(model.descriptors.dim) +
                                  " values, the scene " + std::to_string(s.descriptors.dim));
        }
        if (params.grouping == GroupingMethod::kHough3d &&
            model.frames.size() != model.keypoint_positions.size()) {
            throw InvalidArgument("recognize_local: model '" + std::string(model.name) +
                                  "' was prepared without frames (Hough voting needs them)");
        }
        progress(params, 0.3 + 0.3 * static_cast<double>(mi) / static_cast<double>(models.size()),
                 "matching");
        // Each scene descriptor to its nearest model descriptor (PCL's tutorial: KdTreeFLANN
        // nearestKSearch k = 1, kept when the squared distance is below the threshold).
        // (Brute force through GEMM: match_features' result, several times faster for
        // 352-value descriptors.)
        const detail::NearestDescriptor matches = detail::match_nearest(
            s.descriptors, model.descriptors, params.matching, params.threads);
        Correspondences corrs;
        for (std::size_t q = 0; q < matches.index.size(); ++q) {
            const int m = matches.index[q];
            const float d2 = matches.sq_dist[q];
            if (m >= 0 && d2 < params.match_threshold)
                corrs.push_back({m, static_cast<int>(q), d2});
        }
        result.correspondences[mi] = corrs.size();
        std::vector<CorrespondenceGroup> groups =
            params.grouping == GroupingMethod::kHough3d
                ? group_hough_3d(model.keypoint_positions, model.frames, s.positions, s.frames,
                                 corrs, params.hough)
                : group_geometric_consistency(model.keypoint_positions, s.positions, corrs,
                                              params.consistency);
        for (auto& g : groups) {
            if (!g.pose_found) continue;
            LocalHypothesis h;
            h.model = static_cast<int>(mi);
            h.T_scene_model = g.T_scene_model;
            h.group = std::move(g);
            hypotheses.push_back(std::move(h));
        }
    }

    // The cap: the max_hypotheses largest consensus sets, ties at the cut included.
    if (params.max_hypotheses > 0 &&
        hypotheses.size() > static_cast<std::size_t>(params.max_hypotheses)) {
        std::vector<std::size_t> sizes;
        sizes.reserve(hypotheses.size());
        for (const LocalHypothesis& h : hypotheses) sizes.push_back(h.group.correspondences.size());
        const auto kth = sizes.begin() + (params.max_hypotheses - 1);
        std::nth_element(sizes.begin(), kth, sizes.end(), std::greater<>());
        const std::size_t cut = *kth;
        const std::size_t formed = hypotheses.size();
        std::erase_if(hypotheses, [cut](const LocalHypothesis& h) {
            return h.group.correspondences.size() < cut;
        });
        result.dropped_hypotheses = formed - hypotheses.size();
        if (result.dropped_hypotheses > 0) result.consensus_cut = static_cast<int>(cut);
    }

    // Verification clouds not given are made for the models with a hypothesis only (a library's
    // views: most have none). std::map keeps the pointers stable.
    std::map<std::size_t, PointCloud> made;
    std::vector<const PointCloud*> verification(models.size(), nullptr);
    for (const LocalHypothesis& h : hypotheses) {
        const auto mi = static_cast<std::size_t>(h.model);
        if (verification[mi] != nullptr) continue;
        verification[mi] = models[mi].verification_cloud;
        if (verification[mi] == nullptr) {
            if (!make_verification) {
                throw InvalidArgument("recognize_local: model '" + std::string(models[mi].name) +
                                      "' has no verification cloud");
            }
            verification[mi] = &made.emplace(mi, make_verification(mi)).first->second;
        }
    }

    // ICP refinement and verification on down-sampled clouds.
    progress(params, 0.6, "refinement");
    const PointCloud scene_small = make_verification_cloud(s.cloud, params.verification_resolution);
    const KdTree scene_tree(scene_small);
    std::vector<double> rmse(hypotheses.size(), 0.0);
    if (params.icp_iterations > 0 && !hypotheses.empty()) {
        IcpParams icp_params{.max_correspondence_distance = params.icp_max_distance,
                             .threads = params.threads,
                             .record_history = false};
        icp_params.criteria.max_iterations = params.icp_iterations;
        // The scene's search structure, built once for every hypothesis.
        const IcpTarget target(scene_small, scene_tree);
        for (std::size_t h = 0; h < hypotheses.size(); ++h) {
            const PointCloud& model = *verification[static_cast<std::size_t>(hypotheses[h].model)];
            const IcpResult r =
                icp(model, target, icp_params, hypotheses[h].T_scene_model.cast<double>());
            hypotheses[h].T_scene_model = r.T_target_source.cast<float>();
            rmse[h] = r.inlier_rmse;
        }
    }
    progress(params, 0.8, "verification");
    std::vector<Hypothesis> to_verify;
    to_verify.reserve(hypotheses.size());
    for (const auto& h : hypotheses) {
        to_verify.push_back({verification[static_cast<std::size_t>(h.model)], h.T_scene_model});
    }
    std::vector<HypothesisScore> verdicts;
    if (params.verify) {
        HypothesisVerificationParams v = params.verification;
        if (v.threads == 0) v.threads = params.threads;
        verdicts = verify_hypotheses(scene_small, scene_tree, to_verify, v);
    } else {
        verdicts.assign(hypotheses.size(), HypothesisScore{.accepted = true});
    }
    for (std::size_t h = 0; h < hypotheses.size(); ++h) {
        hypotheses[h].verdict = verdicts[h];
        if (!verdicts[h].accepted) continue;
        Detection d;
        d.model = hypotheses[h].model;
        d.model_name = std::string(models[static_cast<std::size_t>(d.model)].name);
        d.T_scene_model = hypotheses[h].T_scene_model;
        d.score = verdicts[h].score;
        d.inliers = verdicts[h].inliers;
        d.visible = verdicts[h].visible;
        d.correspondences = static_cast<int>(hypotheses[h].group.correspondences.size());
        d.icp_rmse = rmse[h];
        result.detections.push_back(std::move(d));
    }
    std::stable_sort(result.detections.begin(), result.detections.end(),
                     [](const Detection& a, const Detection& b) { return a.score > b.score; });
    result.hypotheses = std::move(hypotheses);
    progress(params, 1.0, "done");
    return result;
}

}  // namespace detail

}  // namespace pointkit
