// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/registration/sequence_registration.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/core/transforms.hpp"
#include "pointkit/features/fpfh.hpp"
#include "pointkit/features/normals.hpp"
#include "pointkit/filters/voxel_grid.hpp"
#include "pointkit/registration/icp.hpp"
#include "pointkit/search/kdtree.hpp"
#include "registration/detail/icp_match.hpp"

namespace pointkit {

namespace {

/// The settings with every "0 = derived" field resolved.
struct Resolved {
    float voxel = 0.0f;
    float fine_voxel = 0.0f;
    float normal_radius = 0.0f;
    float fine_normal_radius = 0.0f;
    float feature_radius = 0.0f;
    float coarse_distance = 0.0f;
    float fine_distance = 0.0f;
    PrerejectiveParams global;
};

void check_positive(float v, const char* name, bool allow_zero) {
    if (!std::isfinite(v) || v < 0.0f || (!allow_zero && v == 0.0f))
        throw InvalidArgument(std::string("register_sequence: ") + name + " must be finite and " +
                              (allow_zero ? ">= 0" : "> 0") + ", got " + std::to_string(v));
}

Resolved resolve(const SequenceRegistrationParams& p) {
    check_positive(p.voxel_size, "voxel_size", false);
    check_positive(p.fine_voxel_size, "fine_voxel_size", true);
    check_positive(p.normal_radius, "normal_radius", true);
    check_positive(p.feature_radius, "feature_radius", true);
    check_positive(p.coarse_icp_distance, "coarse_icp_distance", true);
    check_positive(p.fine_icp_distance, "fine_icp_distance", true);
    if (p.icp_iterations < 1)
        throw InvalidArgument("register_sequence: icp_iterations must be >= 1, got " +
                              std::to_string(p.icp_iterations));
    if (p.loop_closure_span < 0)
        throw InvalidArgument("register_sequence: loop_closure_span must be >= 0, got " +
                              std::to_string(p.loop_closure_span));
    if (p.loop_closure_rounds < 1)
        throw InvalidArgument("register_sequence: loop_closure_rounds must be >= 1, got " +
                              std::to_string(p.loop_closure_rounds));
    if (!(p.min_overlap >= 0.0f && p.min_overlap <= 1.0f))
        throw InvalidArgument("register_sequence: min_overlap must be in [0, 1], got " +
                              std::to_string(p.min_overlap));
    if (p.motion_prior && !p.motion_prior->matrix().allFinite())
        throw InvalidArgument("register_sequence: motion_prior is not finite");
    if (p.viewpoint && !is_finite(*p.viewpoint))
        throw InvalidArgument("register_sequence: viewpoint is not finite");
    Resolved r;
    r.voxel = p.voxel_size;
    r.fine_voxel = p.fine_voxel_size;
    r.normal_radius = p.normal_radius > 0.0f ? p.normal_radius : 2.0f * p.voxel_size;
    r.fine_normal_radius =
        p.fine_voxel_size > 0.0f ? 2.0f * p.fine_voxel_size : 0.5f * r.normal_radius;
    r.feature_radius = p.feature_radius > 0.0f ? p.feature_radius : 5.0f * p.voxel_size;
    r.coarse_distance = p.coarse_icp_distance > 0.0f ? p.coarse_icp_distance : 2.0f * p.voxel_size;
    r.fine_distance = p.fine_icp_distance > 0.0f
                          ? p.fine_icp_distance
                          : (p.fine_voxel_size > 0.0f ? 2.0f * p.fine_voxel_size : 0.002f);
    r.global = p.global;
    if (r.global.max_correspondence_distance == 0.0f)
        r.global.max_correspondence_distance = 1.5f * p.voxel_size;
    r.global.threads = p.threads;
    r.global.progress = nullptr;
    return r;
}

/// A cloud with normals and its k-d tree (plus FPFH for the coarse level).
struct Level {
    PointCloud cloud;
    std::unique_ptr<KdTree> tree;
    Descriptors features;
};

/// Positions and normals only (the registration needs nothing else, and fusion keeps colours
/// from the original frames).
PointCloud geometry_only(const PointCloud& c) {
    PointCloud out;
    out.positions = c.positions;
    if (c.has_normals()) out.normals = c.normals;
    out.width = static_cast<uint32_t>(out.positions.size());
    out.height = 1;
    return out;
}

PointCloud finite_points(const PointCloud& c) {
    PointCloud out;
    for (const auto& p : c.positions)
        if (is_finite(p)) out.positions.push_back(p);
    out.width = static_cast<uint32_t>(out.positions.size());
    out.height = 1;
    return out;
}

PointCloud downsample(const PointCloud& c, float voxel, int threads) {
    if (voxel <= 0.0f) return finite_points(c);
    PointCloud g = geometry_only(c);
    return voxel_grid(g, {.leaf_size = Eigen::Vector3f::Constant(voxel), .threads = threads});
}

/// PCA normals; each oriented toward `viewpoint`, or (when `reference` normals are given, as in
/// a fused model) to agree with the reference normal at the same point.
void estimate_normals(Level& level, float radius, const Eigen::Vector3f& viewpoint,
                      const std::vector<Eigen::Vector3f>* reference, int threads) {
    level.tree = std::make_unique<KdTree>(level.cloud);
    NormalResult n = compute_normals(
        level.cloud, *level.tree, {.radius = radius, .viewpoint = viewpoint, .threads = threads});
    if (reference != nullptr) {
        for (std::size_t i = 0; i < n.normals.size(); ++i) {
            const Eigen::Vector3f& r = (*reference)[i];
            if (is_finite(r) && is_finite(n.normals[i]) && n.normals[i].dot(r) < 0.0f)
                n.normals[i] = -n.normals[i];
        }
    }
    level.cloud.normals = std::move(n.normals);
}

void compute_features(Level& level, float radius, int threads) {
    level.features =
        compute_fpfh(level.cloud, *level.tree, {.radius = radius, .threads = threads}).descriptors;
}

struct Prepared {
    Level coarse;
    Level fine;
};

Prepared prepare(const PointCloud& frame, const Resolved& r, const SequenceRegistrationParams& p) {
    const Eigen::Vector3f view = p.viewpoint ? *p.viewpoint : frame.sensor_origin;
    Prepared out;
    out.coarse.cloud = downsample(frame, r.voxel, p.threads);
    estimate_normals(out.coarse, r.normal_radius, view, nullptr, p.threads);
    compute_features(out.coarse, r.feature_radius, p.threads);
    out.fine.cloud = downsample(frame, r.fine_voxel, p.threads);
    estimate_normals(out.fine, r.fine_normal_radius, view, nullptr, p.threads);
    return out;
}

/// Fused model level: the union of already-moved levels, voxelised, normals re-estimated and
/// oriented as the averaged input normals.
void rebuild_model_level(Level& model, float voxel, float normal_radius, bool with_features,
                         float feature_radius, int threads) {
    PointCloud merged =
        voxel > 0.0f ? voxel_grid(model.cloud, {.leaf_size = Eigen::Vector3f::Constant(voxel),
                                                .threads = threads})
                     : model.cloud;
    const std::vector<Eigen::Vector3f> averaged = merged.normals;
    model.cloud = std::move(merged);
    estimate_normals(model, normal_radius, Eigen::Vector3f::Zero(), &averaged, threads);
    if (with_features) compute_features(model, feature_radius, threads);
}

void append_moved(Level& model, const Level& frame, const Isometry3d& T) {
    const PointCloud moved = transform_cloud(frame.cloud, T.cast<float>());
    model.cloud.positions.insert(model.cloud.positions.end(), moved.positions.begin(),
                                 moved.positions.end());
    model.cloud.normals.insert(model.cloud.normals.end(), moved.normals.begin(),
                               moved.normals.end());
    model.cloud.width = static_cast<uint32_t>(model.cloud.positions.size());
    model.cloud.height = 1;
}

struct Refined {
    Isometry3d T = Isometry3d::Identity();
    double fitness = 0.0;
    double rmse = 0.0;
    bool valid = false;
};

/// Point-to-plane ICP (the module's icp()) of `src` onto `dst` from `guess`, stopping on a step
/// below 1e-6 m and 1e-6 rad or after p.icp_iterations.
Refined point_to_plane(const PointCloud& src, const Level& dst, const Isometry3d& guess,
                       float max_distance, const SequenceRegistrationParams& p) {
    IcpParams ip;
    ip.method = IcpMethod::kPointToPlane;
    ip.max_correspondence_distance = max_distance;
    ip.criteria.max_iterations = p.icp_iterations;
    ip.criteria.translation_threshold = 1e-6;
    ip.criteria.rotation_threshold = 1e-6;
    ip.criteria.relative_mse = 0.0;
    ip.criteria.absolute_mse = 0.0;
    ip.threads = p.threads;
    ip.record_history = false;
    const IcpResult res = icp(src, dst.cloud, *dst.tree, ip, guess);
    Refined out;
    out.valid = res.stop != IcpStop::kDegenerate && res.stop != IcpStop::kTooFewCorrespondences &&
                res.T_target_source.matrix().allFinite();
    out.T = res.T_target_source;
    out.fitness = out.valid ? res.fitness : 0.0;
    out.rmse = res.inlier_rmse;
    return out;
}

/// Coarse then fine point-to-plane ICP of `src` onto `dst` from `guess`.
Refined refine(const Prepared& src, const Level& dst_coarse, const Level& dst_fine,
               const Isometry3d& guess, const Resolved& r, const SequenceRegistrationParams& p) {
    Refined out;
    if (dst_coarse.cloud.empty() || dst_fine.cloud.empty()) return out;
    const Refined coarse =
        point_to_plane(src.coarse.cloud, dst_coarse, guess, r.coarse_distance, p);
    const Isometry3d start = coarse.valid ? coarse.T : guess;
    out = point_to_plane(src.fine.cloud, dst_fine, start, r.fine_distance, p);
    if (!out.valid) out.T = start;
    return out;
}

void report(const SequenceRegistrationParams& p, double fraction, std::string_view stage) {
    if (p.progress != nullptr && *p.progress) report_progress(*p.progress, fraction, stage);
}

/// Maximum spanning tree (Kruskal) of the edges by fitness: these edges are certain.
std::vector<char> spanning_tree(std::size_t nodes, const std::vector<PoseGraphEdge>& edges,
                                const std::vector<double>& fitness) {
    std::vector<std::size_t> order(edges.size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return fitness[a] > fitness[b]; });
    std::vector<std::size_t> parent(nodes);
    std::iota(parent.begin(), parent.end(), std::size_t{0});
    const auto find = [&](std::size_t x) {
        while (parent[x] != x) x = parent[x] = parent[parent[x]];
        return x;
    };
    std::vector<char> in_tree(edges.size(), 0);
    for (const std::size_t e : order) {
        const std::size_t a = find(static_cast<std::size_t>(edges[e].target));
        const std::size_t b = find(static_cast<std::size_t>(edges[e].source));
        if (a == b) continue;
        parent[a] = b;
        in_tree[e] = 1;
    }
    return in_tree;
}

}  // namespace

Isometry3d turntable_step(const Eigen::Vector3d& axis, const Eigen::Vector3d& point, double angle) {
    if (!axis.allFinite() || axis.norm() == 0.0 || !point.allFinite() || !std::isfinite(angle))
        throw InvalidArgument(
            "turntable_step: the axis must be finite and non-zero, the point "
            "and the angle finite");
    Isometry3d R = Isometry3d::Identity();
    R.linear() = Eigen::AngleAxisd(-angle, axis.normalized()).toRotationMatrix();
    // Rotation about the axis through `point`: x -> R (x - point) + point.
    Isometry3d T = Isometry3d::Identity();
    T.linear() = R.linear();
    T.translation() = point - R.linear() * point;
    return T;
}

SequenceRegistrationResult register_sequence(std::span<const PointCloud> frames,
                                             const SequenceRegistrationParams& params) {
    const Resolved r = resolve(params);
    if (frames.empty()) throw InvalidArgument("register_sequence: no frames");
    const std::size_t n = frames.size();
    SequenceRegistrationResult result;
    result.frames.resize(n);
    result.poses.assign(n, Isometry3d::Identity());

    std::vector<Prepared> prepared;
    prepared.reserve(n);
    for (std::size_t k = 0; k < n; ++k) {
        report(params, 0.2 * static_cast<double>(k) / static_cast<double>(n), "prepare frames");
        prepared.push_back(prepare(frames[k], r, params));
    }

    // --- Incremental pass ---------------------------------------------------------------
    Level model_coarse;
    Level model_fine;
    const bool to_model = params.target == SequenceTarget::kModel;
    result.frames[0].registered = true;
    result.frames[0].method = "first";
    result.frames[0].fitness = 1.0;
    if (to_model) {
        append_moved(model_coarse, prepared[0].coarse, Isometry3d::Identity());
        append_moved(model_fine, prepared[0].fine, Isometry3d::Identity());
        rebuild_model_level(model_coarse, r.voxel, r.normal_radius, true, r.feature_radius,
                            params.threads);
        rebuild_model_level(model_fine, r.fine_voxel, r.fine_normal_radius, false, 0.0f,
                            params.threads);
    }
    result.all_registered = true;
    for (std::size_t k = 1; k < n; ++k) {
        report(params, 0.2 + 0.4 * static_cast<double>(k) / static_cast<double>(n),
               "incremental registration");
        const Level& dst_coarse = to_model ? model_coarse : prepared[k - 1].coarse;
        const Level& dst_fine = to_model ? model_fine : prepared[k - 1].fine;
        // The target's frame: the first frame (model) or the previous frame.
        const Isometry3d T_world_dst = to_model ? Isometry3d::Identity() : result.poses[k - 1];
        const Isometry3d previous = T_world_dst.inverse() * result.poses[k - 1];

        struct Start {
            Isometry3d guess;
            const char* method;
        };
        std::vector<Start> starts;
        FrameRegistration& info = result.frames[k];
        if (params.global_alignment && !prepared[k].coarse.cloud.empty() &&
            !dst_coarse.cloud.empty()) {
            PrerejectiveParams g = r.global;
            g.seed = r.global.seed + k;
            const PrerejectiveResult ga = sample_consensus_prerejective(
                prepared[k].coarse.cloud, prepared[k].coarse.features, dst_coarse.cloud,
                dst_coarse.features, *dst_coarse.tree, g);
            info.global_converged = ga.converged;
            info.global_fitness = ga.fitness;
            if (ga.converged) starts.push_back({ga.T_target_source.cast<double>(), "global"});
        }
        if (params.motion_prior) starts.push_back({previous * *params.motion_prior, "prior"});
        if (starts.empty()) starts.push_back({previous, "previous"});

        Refined best;
        const char* method = starts.front().method;
        bool have = false;
        for (const Start& s : starts) {
            const Refined cand = refine(prepared[k], dst_coarse, dst_fine, s.guess, r, params);
            if (!have || (cand.valid && cand.fitness > best.fitness)) {
                best = cand;
                method = s.method;
                have = true;
            }
        }
        info.method = method;
        info.fitness = best.fitness;
        info.rmse = best.rmse;
        info.registered = best.valid && best.fitness >= params.min_overlap;
        result.all_registered = result.all_registered && info.registered;
        result.poses[k] = T_world_dst * (best.valid ? best.T : starts.front().guess);
        if (to_model && info.registered) {
            append_moved(model_coarse, prepared[k].coarse, result.poses[k]);
            append_moved(model_fine, prepared[k].fine, result.poses[k]);
            rebuild_model_level(model_coarse, r.voxel, r.normal_radius, true, r.feature_radius,
                                params.threads);
            rebuild_model_level(model_fine, r.fine_voxel, r.fine_normal_radius, false, 0.0f,
                                params.threads);
        }
    }
    result.initial_poses = result.poses;

    // --- Loop closure ---------------------------------------------------------------------
    if (params.loop_closure && n > 1) {
        PoseGraphParams gp = params.pose_graph;
        gp.max_correspondence_distance = r.fine_distance;
        gp.fixed_node = 0;
        gp.progress = nullptr;
        for (int round = 0; round < params.loop_closure_rounds; ++round) {
            PoseGraph graph;
            graph.poses = result.poses;
            std::vector<double> fitness;
            std::size_t pair = 0;
            const std::size_t pairs = n * (n - 1) / 2;
            for (std::size_t i = 0; i < n; ++i) {
                for (std::size_t j = i + 1; j < n; ++j, ++pair) {
                    report(params,
                           0.6 + 0.4 *
                                     (static_cast<double>(round) +
                                      static_cast<double>(pair) / static_cast<double>(pairs)) /
                                     params.loop_closure_rounds,
                           "loop closure");
                    if (params.loop_closure_span > 0 &&
                        j - i > static_cast<std::size_t>(params.loop_closure_span))
                        continue;
                    const Level& src = prepared[j].fine;
                    const Level& dst = prepared[i].fine;
                    if (src.cloud.empty() || dst.cloud.empty()) continue;
                    const Isometry3d guess = result.poses[i].inverse() * result.poses[j];
                    // Cheap overlap test on the coarse clouds before any ICP.
                    std::vector<int> match;
                    std::vector<float> sq;
                    detail::icp_match(prepared[j].coarse.cloud.positions, *prepared[i].coarse.tree,
                                      guess, r.coarse_distance, match, sq, params.threads);
                    const auto hits =
                        std::count_if(match.begin(), match.end(), [](int m) { return m >= 0; });
                    if (match.empty() ||
                        static_cast<double>(hits) <
                            0.5 * params.min_overlap * static_cast<double>(match.size()))
                        continue;
                    const Refined edge =
                        point_to_plane(src.cloud, dst, guess, r.fine_distance, params);
                    if (!edge.valid || edge.fitness < params.min_overlap) continue;
                    // The matched source points at the edge's pose give its information matrix.
                    detail::icp_match(src.cloud.positions, *dst.tree, edge.T, r.fine_distance,
                                      match, sq, params.threads);
                    std::vector<Eigen::Vector3f> matched;
                    for (std::size_t s = 0; s < match.size(); ++s)
                        if (match[s] >= 0) matched.push_back(src.cloud.positions[s]);
                    PoseGraphEdge e;
                    e.target = static_cast<int>(i);
                    e.source = static_cast<int>(j);
                    e.T_target_source = edge.T;
                    e.information = information_from_points(matched);
                    graph.edges.push_back(e);
                    fitness.push_back(edge.fitness);
                }
            }
            const std::vector<char> certain = spanning_tree(n, graph.edges, fitness);
            for (std::size_t e = 0; e < graph.edges.size(); ++e)
                graph.edges[e].uncertain = certain[e] == 0;
            result.graph_result = optimize_pose_graph(graph, gp);
            result.poses = result.graph_result.poses;
            result.graph = std::move(graph);
        }
        // Overlap of every edge at the final poses.
        for (const PoseGraphEdge& e : result.graph.edges) {
            std::vector<int> match;
            std::vector<float> sq;
            const Level& src = prepared[static_cast<std::size_t>(e.source)].fine;
            const Level& dst = prepared[static_cast<std::size_t>(e.target)].fine;
            const Isometry3d T = result.poses[static_cast<std::size_t>(e.target)].inverse() *
                                 result.poses[static_cast<std::size_t>(e.source)];
            detail::icp_match(src.cloud.positions, *dst.tree, T, r.fine_distance, match, sq,
                              params.threads);
            const auto hits =
                std::count_if(match.begin(), match.end(), [](int m) { return m >= 0; });
            result.edge_fitness.push_back(match.empty() ? 0.0
                                                        : static_cast<double>(hits) /
                                                              static_cast<double>(match.size()));
        }
    }
    report(params, 1.0, "done");
    return result;
}

PointCloud fuse_frames(std::span<const PointCloud> frames, std::span<const Isometry3d> poses,
                       float voxel_size) {
    if (frames.size() != poses.size())
        throw InvalidArgument("fuse_frames: " + std::to_string(frames.size()) + " frames but " +
                              std::to_string(poses.size()) + " poses");
    if (!std::isfinite(voxel_size) || voxel_size < 0.0f)
        throw InvalidArgument("fuse_frames: voxel_size must be finite and >= 0, got " +
                              std::to_string(voxel_size));
    const bool normals = std::all_of(frames.begin(), frames.end(),
                                     [](const PointCloud& f) { return f.has_normals(); });
    const bool colors = std::all_of(frames.begin(), frames.end(),
                                    [](const PointCloud& f) { return f.has_colors(); });
    PointCloud fused;
    for (std::size_t k = 0; k < frames.size(); ++k) {
        const Eigen::Matrix3f R = poses[k].linear().cast<float>();
        const Eigen::Vector3f t = poses[k].translation().cast<float>();
        const PointCloud& f = frames[k];
        for (std::size_t i = 0; i < f.size(); ++i) {
            if (!is_finite(f.positions[i])) continue;
            fused.positions.push_back(R * f.positions[i] + t);
            if (normals) fused.normals.push_back(R * f.normals[i]);
            if (colors) fused.colors.push_back(f.colors[i]);
        }
    }
    fused.width = static_cast<uint32_t>(fused.positions.size());
    fused.height = 1;
    if (voxel_size > 0.0f && !fused.empty())
        return voxel_grid(fused, {.leaf_size = Eigen::Vector3f::Constant(voxel_size)});
    return fused;
}

}  // namespace pointkit
