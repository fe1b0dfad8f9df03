// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/scanner/scan_pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <memory>
#include <numbers>

#include <fmt/core.h>

#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/core/transforms.hpp"
#include "pointkit/features/normals.hpp"
#include "pointkit/filters/crop_box.hpp"
#include "pointkit/filters/moving_least_squares.hpp"
#include "pointkit/filters/statistical_outlier_removal.hpp"
#include "pointkit/filters/voxel_grid.hpp"
#include "pointkit/registration/icp.hpp"
#include "pointkit/registration/sequence_registration.hpp"
#include "pointkit/search/kdtree.hpp"
#include "pointkit/surface/poisson.hpp"

namespace pointkit {

namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;
constexpr double kTwoPi = 2.0 * std::numbers::pi;

/// Reports `fraction` of `stage` through an optional callback.
void report(const ProgressCallback* progress, double fraction, std::string_view stage) {
    if (progress != nullptr) report_progress(*progress, fraction, stage);
}

class StageTimer {
  public:
    StageTimer(std::vector<ScanStageTime>& stages, std::string name)
        : stages_(stages),
          name_(std::move(name)),
          start_(std::chrono::steady_clock::now()),
          cpu_start_(std::clock()) {}
    ~StageTimer() {
        stages_.push_back(
            {name_,
             std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count(),
             static_cast<double>(std::clock() - cpu_start_) / CLOCKS_PER_SEC});
    }
    StageTimer(const StageTimer&) = delete;
    StageTimer& operator=(const StageTimer&) = delete;

  private:
    std::vector<ScanStageTime>& stages_;
    std::string name_;
    std::chrono::steady_clock::time_point start_;
    std::clock_t cpu_start_;
};

void check_positive(float v, const char* name) {
    if (!(v > 0.0f) || !std::isfinite(v))
        throw InvalidArgument(fmt::format("scan pipeline: {} {} must be finite and > 0", name, v));
}

void check_nonnegative(float v, const char* name) {
    if (!(v >= 0.0f) || !std::isfinite(v))
        throw InvalidArgument(fmt::format("scan pipeline: {} {} must be finite and >= 0", name, v));
}

/// The points of `cloud` whose normals are finite (the frame's usable samples).
PointCloud with_finite_normals(const PointCloud& cloud) {
    Indices keep;
    keep.reserve(cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i)
        if (is_finite(cloud.positions[i]) && is_finite(cloud.normals[i]))
            keep.push_back(static_cast<int>(i));
    return select(cloud, keep);
}

/// Source points of `source` with a target point within `distance` after `T_target_source`.
std::vector<Eigen::Vector3f> matched_points(const PointCloud& source, const KdTree& target_tree,
                                            const Isometry3d& T_target_source, float distance) {
    const Eigen::Isometry3f T = T_target_source.cast<float>();
    std::vector<Eigen::Vector3f> moved;
    moved.reserve(source.size());
    for (const auto& p : source.positions)
        if (is_finite(p)) moved.push_back(T * p);
    const NeighborhoodBatch nn = target_tree.knn_batch(moved, 1);
    std::vector<Eigen::Vector3f> matched;
    std::size_t k = 0;
    for (const auto& p : source.positions) {
        if (!is_finite(p)) continue;
        const auto d = nn.distances(k);
        if (!d.empty() && d[0] <= distance * distance) matched.push_back(p);
        ++k;
    }
    return matched;
}

Eigen::Vector3d centroid_of(const PointCloud& cloud) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    std::size_t n = 0;
    for (const auto& p : cloud.positions) {
        if (!is_finite(p)) continue;
        c += p.cast<double>();
        ++n;
    }
    return n > 0 ? Eigen::Vector3d(c / static_cast<double>(n)) : c;
}

/// Rotation [deg] of D and the displacement [m] it gives to `point`.
std::pair<double, double> discrepancy(const Isometry3d& D, const Eigen::Vector3d& point) {
    return {rotation_angle(D.linear()) * kRadToDeg, (D * point - point).norm()};
}

}  // namespace

void validate_scan_params(const ScanPipelineParams& p) {
    check_nonnegative(p.crop_radius, "crop_radius");
    if (!std::isfinite(p.crop_bottom) || !std::isfinite(p.crop_top) ||
        !(p.crop_top > p.crop_bottom))
        throw InvalidArgument(fmt::format(
            "scan pipeline: the crop box is empty: crop_top {} m must be above crop_bottom {} m",
            p.crop_top, p.crop_bottom));
    if (p.sor_k < 1)
        throw InvalidArgument(fmt::format("scan pipeline: sor_k {} must be >= 1", p.sor_k));
    if (!(p.sor_stddev > 0.0) || !std::isfinite(p.sor_stddev))
        throw InvalidArgument(
            fmt::format("scan pipeline: sor_stddev {} must be finite and > 0", p.sor_stddev));
    check_positive(p.voxel_size, "voxel_size");
    if (!(p.max_view_angle_deg > 0.0 && p.max_view_angle_deg <= 90.0))
        throw InvalidArgument(fmt::format("scan pipeline: max_view_angle_deg {} must be in (0, 90]",
                                          p.max_view_angle_deg));
    check_nonnegative(p.normal_radius, "normal_radius");
    check_positive(p.icp_distance, "icp_distance");
    if (!(p.uncertain_search_deg >= 0.0 && p.uncertain_search_deg <= 180.0) ||
        !(p.uncertain_search_step_deg > 0.0))
        throw InvalidArgument(
            fmt::format("scan pipeline: uncertain_search_deg {} must be in [0, 180] and "
                        "uncertain_search_step_deg {} > 0",
                        p.uncertain_search_deg, p.uncertain_search_step_deg));
    if (!(p.max_prior_correction_deg > 0.0) || !(p.max_prior_correction_m > 0.0))
        throw InvalidArgument(fmt::format(
            "scan pipeline: max_prior_correction_deg {} and max_prior_correction_m {} must be > 0",
            p.max_prior_correction_deg, p.max_prior_correction_m));
    if (p.icp_iterations < 1)
        throw InvalidArgument(
            fmt::format("scan pipeline: icp_iterations {} must be >= 1", p.icp_iterations));
    check_positive(p.fused_voxel_size, "fused_voxel_size");
    if (p.fused_sor_k < 1)
        throw InvalidArgument(
            fmt::format("scan pipeline: fused_sor_k {} must be >= 1", p.fused_sor_k));
    if (!(p.fused_sor_stddev > 0.0) || !std::isfinite(p.fused_sor_stddev))
        throw InvalidArgument(fmt::format(
            "scan pipeline: fused_sor_stddev {} must be finite and > 0", p.fused_sor_stddev));
    check_nonnegative(p.mls_radius, "mls_radius");
    if (p.poisson_depth < 1 || p.poisson_depth > 10)
        throw InvalidArgument(
            fmt::format("scan pipeline: poisson_depth {} must be in [1, 10]", p.poisson_depth));
    check_nonnegative(p.poisson_point_weight, "poisson_point_weight");
    if (!(p.trim_quantile >= 0.0f && p.trim_quantile < 1.0f))
        throw InvalidArgument(
            fmt::format("scan pipeline: trim_quantile {} must be in [0, 1)", p.trim_quantile));
    if (p.threads < 0)
        throw InvalidArgument(fmt::format("scan pipeline: threads {} must be >= 0", p.threads));
}

Eigen::Isometry3f table_frame_from_axis(const AxisCalibration& axis) {
    const Eigen::Vector3f y = axis.direction.normalized();
    Eigen::Vector3f z = Eigen::Vector3f::UnitZ() - y.z() * y;  // camera view direction, flattened
    if (!(z.norm() > 1e-3f) || !y.allFinite() || !axis.origin.allFinite())
        throw InvalidArgument(
            "scan pipeline: the turntable axis must be finite and not along the "
            "camera's viewing direction");
    z.normalize();
    const Eigen::Vector3f x = y.cross(z);
    Eigen::Matrix3f R_camera_table;
    R_camera_table << x, y, z;
    Eigen::Isometry3f T_camera_table = Eigen::Isometry3f::Identity();
    T_camera_table.linear() = R_camera_table;
    T_camera_table.translation() = axis.origin;
    return T_camera_table.inverse();
}

Isometry3d turntable_prior_pose(const AxisCalibration& axis, double first_radians, double radians) {
    // p_first = M(first - angle) p_frame, with M the object motion of a turn (turntable_motion).
    return turntable_motion(axis, first_radians - radians).cast<double>();
}

PointCloud preprocess_scan_frame(const PointCloud& frame, const AxisCalibration& axis,
                                 const ScanPipelineParams& params, ScanFrameReport* report) {
    validate_scan_params(params);
    ScanFrameReport local;
    ScanFrameReport& r = report != nullptr ? *report : local;
    r.points_in = frame.size() - frame.count_invalid();

    const Eigen::Isometry3f T_camera_table = table_frame_from_axis(axis).inverse();
    const float half = params.crop_radius > 0.0f ? params.crop_radius : axis.table_radius;
    check_positive(half, "crop_radius (or the calibrated table radius)");
    OrientedBoxParams box;
    box.center =
        T_camera_table * Eigen::Vector3f(0.0f, (params.crop_bottom + params.crop_top) / 2, 0.0f);
    box.size = Eigen::Vector3f(2 * half, params.crop_top - params.crop_bottom, 2 * half);
    box.rotation = Eigen::Quaternionf(T_camera_table.linear());
    PointCloud cropped = select(frame, crop_oriented_box(frame, box));
    cropped.width = static_cast<uint32_t>(cropped.size());
    cropped.height = 1;
    r.after_crop = cropped.size();

    PointCloud cleaned;
    if (static_cast<int>(cropped.size()) > params.sor_k) {
        const OutlierResult sor = statistical_outlier_removal(
            cropped,
            {.k = params.sor_k, .stddev_mul = params.sor_stddev, .threads = params.threads});
        cleaned = select(cropped, sor.kept);
    }
    r.after_sor = cleaned.size();
    if (cleaned.empty()) {
        r.after_voxel = 0;
        return cleaned;
    }
    PointCloud voxels = voxel_grid(
        cleaned,
        {.leaf_size = Eigen::Vector3f::Constant(params.voxel_size), .threads = params.threads});
    const float radius =
        params.normal_radius > 0.0f ? params.normal_radius : 6.0f * params.voxel_size;
    const KdTree tree(voxels);
    const NormalResult n = compute_normals(
        voxels, tree,
        {.radius = radius, .viewpoint = Eigen::Vector3f::Zero(), .threads = params.threads});
    voxels.normals = n.normals;
    voxels.curvatures = n.curvatures;
    if (params.max_view_angle_deg < 90.0) {
        const auto min_cos = static_cast<float>(std::cos(params.max_view_angle_deg / kRadToDeg));
        for (std::size_t i = 0; i < voxels.size(); ++i) {
            const Eigen::Vector3f& p = voxels.positions[i];
            const float len = p.norm();
            if (len > 0.0f && voxels.normals[i].dot(-p / len) < min_cos)
                voxels.normals[i] = Eigen::Vector3f::Constant(std::nanf(""));
        }
    }
    PointCloud out = with_finite_normals(voxels);
    out.width = static_cast<uint32_t>(out.size());
    out.height = 1;
    r.after_voxel = out.size();
    return out;
}

void register_scan_frames(std::span<const PointCloud> frames, std::span<const double> angles,
                          const AxisCalibration& axis, const ScanPipelineParams& params,
                          ScanPipelineResult& result, const ProgressCallback* progress,
                          std::span<const uint8_t> angle_uncertain) {
    validate_scan_params(params);
    const std::size_t n = frames.size();
    if (n == 0 || angles.size() != n)
        throw InvalidArgument(fmt::format(
            "scan pipeline: {} frames and {} angles (need the same number, at least one)", n,
            angles.size()));
    if (!angle_uncertain.empty() && angle_uncertain.size() != n)
        throw InvalidArgument(fmt::format(
            "scan pipeline: {} frames and {} angle-uncertain flags (need one per frame)", n,
            angle_uncertain.size()));
    const auto uncertain = [&](int i) {
        return !angle_uncertain.empty() && angle_uncertain[static_cast<std::size_t>(i)] != 0;
    };
    result.frames.resize(n);
    result.prior_poses.assign(n, Isometry3d::Identity());
    for (std::size_t i = 0; i < n; ++i)
        result.prior_poses[i] = turntable_prior_pose(axis, angles[0], angles[i]);
    result.odometry_poses = result.prior_poses;
    result.frames[0].icp_converged = true;

    IcpParams icp_params{.method = IcpMethod::kPointToPlane,
                         .max_correspondence_distance = params.icp_distance,
                         .criteria = {.max_iterations = params.icp_iterations,
                                      .translation_threshold = 1e-5,
                                      .rotation_threshold = 1e-5},
                         .threads = 1,
                         .record_history = false};
    if (params.icp_normal_rejection)
        icp_params.rejectors.emplace_back(RejectByNormalCompatibility{});
    // The frames' trees, built once (frame i is the target of frame i + 1 and of the closing edge).
    std::vector<std::unique_ptr<KdTree>> trees(n);
    parallel_for(0, static_cast<int64_t>(n),
                 [&](int64_t i) {
                     trees[static_cast<std::size_t>(i)] =
                         std::make_unique<KdTree>(frames[static_cast<std::size_t>(i)]);
                 },
                 {.threads = params.threads, .grain = 1});

    // A full turn: the step after the last frame comes back to the first.
    const double span = n > 1 ? angles[n - 1] - angles[0] : 0.0;
    const double step = n > 1 ? span / static_cast<double>(n - 1) : 0.0;
    const bool full_turn = n > 2 && std::abs(std::abs(span + step) - kTwoPi) < std::abs(step) / 2;
    result.loop.full_turn = full_turn;

    // Edges: (i - 1, i) for every frame, and the closing edge (last, first) of a full turn. Each
    // ICP starts from the prior step, so they are independent: one edge per thread.
    struct Edge {
        int target, source;
        Isometry3d T;
    };
    std::vector<Edge> edges;
    for (std::size_t i = 1; i < n; ++i)
        edges.push_back({static_cast<int>(i - 1), static_cast<int>(i), Isometry3d::Identity()});
    if (full_turn && params.loop_closure) edges.push_back({static_cast<int>(n - 1), 0, {}});
    std::vector<ScanFrameReport> edge_reports(edges.size());
    // ICP sources: the frames on a coarser grid (the targets keep every point and normal).
    std::vector<PointCloud> sources(n);
    parallel_for(
        0, static_cast<int64_t>(n),
        [&](int64_t i) {
            const PointCloud& f = frames[static_cast<std::size_t>(i)];
            sources[static_cast<std::size_t>(i)] =
                params.icp_voxel_size > 0.0f && !f.empty()
                    ? voxel_grid(f, {.leaf_size = Eigen::Vector3f::Constant(params.icp_voxel_size),
                                     .threads = 1})
                    : f;
        },
        {.threads = params.threads, .grain = 1});
    const auto refine = [&](int target, int source, const Isometry3d& T_init,
                            ScanFrameReport* rep) -> Isometry3d {
        if (!params.refine || frames[target].size() < 3 || sources[source].size() < 3)
            return T_init;
        const IcpResult r =
            icp(sources[source], frames[target], *trees[target], icp_params, T_init);
        const Eigen::Vector3d c = centroid_of(frames[source]);
        const double moved = (r.T_target_source * c - T_init * c).norm();
        const double turned =
            rotation_angle((T_init.inverse() * r.T_target_source).linear()) * kRadToDeg;
        const bool rejected =
            turned > params.max_prior_correction_deg || moved > params.max_prior_correction_m;
        rep->icp_converged = r.converged;
        rep->icp_iterations = r.iterations;
        rep->icp_fitness = r.fitness;
        rep->icp_rmse = r.inlier_rmse;
        rep->prior_correction_deg = turned;
        rep->prior_correction_m = moved;
        rep->icp_rejected = rejected;
        return rejected ? T_init : r.T_target_source;
    };
    // The wide search of an edge between a frame of certain and one of uncertain angle (the
    // frames after a drop share one unknown offset, so the steps between them are the commanded
    // ones and keep the usual prior): seeds at offsets of the
    // source's angle (0, +s, -s, +2s, ...), each refined by a coarse ICP (a wide basin). The
    // result most seeds converge to wins (within 0.5 deg and 5 mm of each other; ties: more source
    // points matched within icp_distance, then the seed nearest the prior). Matched points alone
    // mislead: on a body of revolution a slid and tilted pose can match more.
    IcpParams coarse_params = icp_params;
    coarse_params.max_correspondence_distance = 4.0f * params.icp_distance;
    const double search_deg = params.uncertain_search_deg > 0.0 ? params.uncertain_search_deg
                                                                : std::abs(step) * kRadToDeg;
    const auto search = [&](int target, int source, ScanFrameReport* rep) -> Isometry3d {
        const Isometry3d T_first_target = result.prior_poses[static_cast<std::size_t>(target)];
        const auto seed = [&](double offset_deg) {
            return T_first_target.inverse() *
                   turntable_prior_pose(
                       axis, angles[0],
                       angles[static_cast<std::size_t>(source)] + offset_deg / kRadToDeg);
        };
        const int steps =
            static_cast<int>(std::floor(search_deg / params.uncertain_search_step_deg));
        std::vector<double> offsets;
        std::vector<Isometry3d> found;
        std::vector<std::size_t> matched;
        // ICP's search structure over the target, built once for every seed.
        const IcpTarget icp_target(frames[target], *trees[target]);
        for (int k = 0; k <= 2 * steps; ++k) {
            const int j = (k + 1) / 2;
            offsets.push_back((k % 2 == 1 ? 1.0 : -1.0) * j * params.uncertain_search_step_deg);
            Isometry3d T = seed(offsets.back());
            if (frames[target].size() >= 3 && sources[source].size() >= 3)
                T = icp(sources[source], icp_target, coarse_params, T).T_target_source;
            found.push_back(T);
            matched.push_back(
                matched_points(sources[source], *trees[target], T, params.icp_distance).size());
        }
        const Eigen::Vector3d c = centroid_of(frames[source]);
        std::size_t best = 0, best_votes = 0;
        for (std::size_t a = 0; a < found.size(); ++a) {
            std::size_t votes = 0;
            for (std::size_t b = 0; b < found.size(); ++b) {
                const double turned =
                    rotation_angle((found[a].inverse() * found[b]).linear()) * kRadToDeg;
                const double moved = (found[a] * c - found[b] * c).norm();
                votes += turned < 0.5 && moved < 0.005 ? 1 : 0;
            }
            if (votes > best_votes || (votes == best_votes && matched[a] > matched[best])) {
                best = a;
                best_votes = votes;
            }
        }
        // Report the result as an offset of the source's angle [deg]: the signed turn about the
        // axis from the prior, signed like a seed's offset.
        const Eigen::Vector3d dir = axis.direction.cast<double>();
        const auto about_axis = [&](const Isometry3d& T) {
            const Eigen::AngleAxisd aa((seed(0.0).inverse() * T).linear());
            return aa.angle() * (aa.axis().dot(dir) >= 0.0 ? 1.0 : -1.0) * kRadToDeg;
        };
        rep->angle_searched = true;
        rep->angle_search_deg = about_axis(found[best]) * (about_axis(seed(1.0)) >= 0.0 ? 1 : -1);
        return found[best];
    };
    parallel_for(
        0, static_cast<int64_t>(edges.size()),
        [&](int64_t k) {
            Edge& e = edges[static_cast<std::size_t>(k)];
            ScanFrameReport* rep = &edge_reports[static_cast<std::size_t>(k)];
            const Isometry3d prior =
                params.refine && uncertain(e.target) != uncertain(e.source)
                    ? search(e.target, e.source, rep)
                    : result.prior_poses[static_cast<std::size_t>(e.target)].inverse() *
                          result.prior_poses[static_cast<std::size_t>(e.source)];
            e.T = refine(e.target, e.source, prior, rep);
        },
        {.threads = params.threads, .grain = 1, .progress = progress, .stage = "registration"});
    for (std::size_t i = 1; i < n; ++i) {
        result.frames[i] = edge_reports[i - 1];
        result.odometry_poses[i] = result.odometry_poses[i - 1] * edges[i - 1].T;
    }
    result.poses = result.odometry_poses;
    if (!full_turn || !params.loop_closure) {
        report(progress, 1.0, "registration");
        return;
    }

    const Isometry3d T_close = edges.back().T;
    const Eigen::Vector3d centroid = centroid_of(frames[0]);
    std::tie(result.loop.odometry_rotation_deg, result.loop.odometry_translation_m) =
        discrepancy(result.odometry_poses[n - 1] * T_close, centroid);

    PoseGraph graph;
    graph.poses = result.odometry_poses;
    for (const auto& e : edges) {
        PoseGraphEdge g;
        g.target = e.target;
        g.source = e.source;
        g.T_target_source = e.T;
        const auto matched =
            matched_points(frames[e.source], *trees[e.target], e.T, params.icp_distance);
        g.information = information_from_points(matched);
        if (matched.size() < 3) g.information = Matrix6d::Identity();
        graph.edges.push_back(g);
    }
    PoseGraphParams pg;
    pg.max_correspondence_distance = params.icp_distance;
    result.loop.graph = optimize_pose_graph(graph, pg);
    result.poses = result.loop.graph.poses;
    // Re-anchor on the first frame (the gauge is fixed there already; keep it exact).
    const Isometry3d anchor = result.poses[0].inverse();
    for (auto& T : result.poses) T = anchor * T;
    std::tie(result.loop.closed_rotation_deg, result.loop.closed_translation_m) =
        discrepancy(result.poses[0].inverse() * result.poses[n - 1] * T_close, centroid);
    report(progress, 1.0, "registration");
}

PointCloud fuse_scan_frames(std::span<const PointCloud> frames, std::span<const Isometry3d> poses,
                            const Eigen::Isometry3f& T_table_first,
                            const ScanPipelineParams& params, ScanPipelineResult* result,
                            const ProgressCallback* progress) {
    validate_scan_params(params);
    std::vector<Isometry3d> to_table(poses.begin(), poses.end());
    for (auto& T : to_table) T = T_table_first.cast<double>() * T;
    report(progress, 0.0, "fusion");
    PointCloud fused = fuse_frames(frames, to_table, params.fused_voxel_size);
    if (result != nullptr) result->fused_points = fused.size();
    if (static_cast<int>(fused.size()) <= params.fused_sor_k) return fused;
    report(progress, 0.2, "fusion");
    const KdTree tree(fused);
    const OutlierResult sor = statistical_outlier_removal(fused, tree,
                                                          {.k = params.fused_sor_k,
                                                           .stddev_mul = params.fused_sor_stddev,
                                                           .threads = params.threads});
    PointCloud clean = select(fused, sor.kept);
    clean.width = static_cast<uint32_t>(clean.size());
    clean.height = 1;
    if (result != nullptr) result->fused_sor_kept = clean.size();
    report(progress, 0.4, "fusion");
    if (params.mls_radius <= 0.0f) return clean;
    const KdTree clean_tree(clean);
    const MlsResult mls = moving_least_squares(
        clean, clean_tree,
        {.radius = params.mls_radius, .compute_normals = true, .threads = params.threads});
    // MLS normals carry the PCA sign: orient each like the (outward, sensor-facing) normal of the
    // point it came from.
    PointCloud smooth = mls.cloud;
    for (std::size_t i = 0; i < smooth.size(); ++i) {
        const Eigen::Vector3f& ref = clean.normals[static_cast<std::size_t>(mls.source_indices[i])];
        if (smooth.normals[i].dot(ref) < 0.0f) smooth.normals[i] = -smooth.normals[i];
    }
    PointCloud out = with_finite_normals(smooth);
    out.width = static_cast<uint32_t>(out.size());
    out.height = 1;
    report(progress, 1.0, "fusion");
    return out;
}

ScanPipelineResult process_scan(std::span<const PointCloud> frames, std::span<const double> angles,
                                const AxisCalibration& axis, const ScanPipelineParams& params,
                                const ProgressCallback* progress,
                                std::span<const uint8_t> angle_uncertain) {
    validate_scan_params(params);
    if (frames.empty() || angles.size() != frames.size())
        throw InvalidArgument(fmt::format(
            "scan pipeline: {} frames and {} angles (need the same number, at least one)",
            frames.size(), angles.size()));
    ScanPipelineResult result;
    result.T_table_first = table_frame_from_axis(axis);

    std::vector<PointCloud> prepared(frames.size());
    result.frames.resize(frames.size());
    {
        StageTimer t(result.stages, "preprocess");
        // One frame per thread (each stage inside single-threaded): better use of the cores than
        // parallel loops over a frame's few thousand points. Same result for any thread count.
        ScanPipelineParams inner = params;
        inner.threads = 1;
        parallel_for(
            0, static_cast<int64_t>(frames.size()),
            [&](int64_t i) {
                const auto k = static_cast<std::size_t>(i);
                prepared[k] = preprocess_scan_frame(frames[k], axis, inner, &result.frames[k]);
            },
            {.threads = params.threads, .grain = 1, .progress = progress, .stage = "preprocess"});
        if (prepared[0].empty())
            throw InvalidArgument(fmt::format(
                "scan pipeline: no point of the first frame ({} points) is left inside the "
                "crop box (radius {} m, {} to {} m above the table): check the box and the axis",
                result.frames[0].points_in,
                params.crop_radius > 0.0f ? params.crop_radius : axis.table_radius,
                params.crop_bottom, params.crop_top));
    }
    {
        std::vector<ScanFrameReport> counts = result.frames;
        StageTimer t(result.stages, "registration");
        register_scan_frames(prepared, angles, axis, params, result, progress, angle_uncertain);
        for (std::size_t i = 0; i < counts.size(); ++i) {
            result.frames[i].points_in = counts[i].points_in;
            result.frames[i].after_crop = counts[i].after_crop;
            result.frames[i].after_sor = counts[i].after_sor;
            result.frames[i].after_voxel = counts[i].after_voxel;
        }
    }
    {
        StageTimer t(result.stages, "fusion");
        result.fused = fuse_scan_frames(prepared, result.poses, result.T_table_first, params,
                                        &result, progress);
    }
    {
        StageTimer t(result.stages, "poisson");
        PoissonParams pp;
        pp.depth = params.poisson_depth;
        pp.point_weight = params.poisson_point_weight;
        pp.trim_quantile = params.trim_quantile;
        pp.threads = params.threads;
        pp.progress = progress;
        PoissonResult pr = reconstruct_poisson(result.fused, pp);
        result.mesh = std::move(pr.mesh);
        result.poisson_trimmed = pr.trimmed_triangles;
        result.poisson_holes_filled = pr.holes_filled;
        result.check = check_mesh(result.mesh);
    }
    return result;
}

}  // namespace pointkit
