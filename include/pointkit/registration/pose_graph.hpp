// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Pose-graph optimisation on SE(3) for loop closure over a sequence of views (F. Lu, E. Milios,
/// "Globally consistent range scan alignment for environment mapping", Autonomous Robots 1997;
/// robust loop closures by the line process of S. Choi, Q.-Y. Zhou, V. Koltun, "Robust
/// Reconstruction of Indoor Scenes", CVPR 2015, §5). PCL's counterpart is pcl::registration::LUM
/// (and ELCH); the graph layout and the information-matrix convention follow Open3D's
/// pipelines::registration::PoseGraph, which the multi-way registration tutorials use.

#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "pointkit/core/progress.hpp"
#include "pointkit/core/types.hpp"

namespace pointkit {

/// 6x6 information matrix of an edge, in tangent order (rotation ω [rad], translation v [m]).
using Matrix6d = Eigen::Matrix<double, 6, 6>;

/// A relative-pose measurement between two nodes: T_target_source, the pose of node `source`'s
/// frame in node `target`'s frame — exactly what registering cloud `source` onto cloud `target`
/// returns. The residual is e = Log(T_target_source^-1 · T_world_target^-1 · T_world_source) in
/// the source frame, tangent order (ω, v).
struct PoseGraphEdge {
    int target = 0;  ///< node index
    int source = 1;  ///< node index (!= target)
    Isometry3d T_target_source = Isometry3d::Identity();
    /// Weight of the residual (symmetric positive semi-definite; (ω, v) order), e.g.
    /// information_from_correspondences(). Only its scale relative to the other edges matters,
    /// except for the line process of `uncertain` edges (see PoseGraphParams).
    Matrix6d information = Matrix6d::Identity();
    /// A loop closure that may be wrong: weighted by a line process and pruned when its weight
    /// falls below PoseGraphParams::edge_prune_threshold. Odometry edges are certain.
    bool uncertain = false;
};

/// Nodes (absolute poses, T_world_node) and relative-pose edges.
struct PoseGraph {
    std::vector<Isometry3d> poses;  ///< T_world_node, the initial guess of each node
    std::vector<PoseGraphEdge> edges;
};

/// Why the optimisation stopped.
enum class PoseGraphStop : uint8_t {
    kConverged,         ///< the step or the relative cost decrease fell below its tolerance
    kMaxIterations,     ///< reached max_iterations
    kNoEdges,           ///< nothing to optimise (no edges, or a single node)
    kDampingExhausted,  ///< Levenberg-Marquardt could not find a decreasing step
};

/// Name of a stop reason ("converged", "max-iterations", "no-edges", "damping-exhausted").
[[nodiscard]] std::string_view to_string(PoseGraphStop stop);

/// Parameters of optimize_pose_graph.
struct PoseGraphParams {
    int max_iterations = 100;  ///< Levenberg-Marquardt iterations per pass (>= 1)
    /// Stop when every component of the step is below this ([rad] and [m]).
    double step_tolerance = 1e-10;
    /// Stop when the cost decreases by less than this fraction in an accepted step.
    double relative_cost_tolerance = 1e-12;
    double initial_lambda = 1e-6;  ///< initial LM damping, relative to the mean diagonal of H
    int fixed_node = 0;            ///< this node keeps its pose (the gauge)
    /// Line-process weight μ of uncertain edges relative to the scale of the data: μ =
    /// preference * max_correspondence_distance^2 * (mean translational information of the
    /// edges), Choi et al. eq. (5) as Open3D's preference_loop_closure.
    double preference_loop_closure = 1.0;
    /// Inlier distance of the registrations that made the edges [m] (the μ scale above).
    double max_correspondence_distance = 0.01;
    /// Uncertain edges whose line-process weight ends below this are pruned, and the graph is
    /// re-optimised without them (Open3D's edge_prune_threshold).
    double edge_prune_threshold = 0.25;
    const ProgressCallback* progress = nullptr;  ///< optional; may cancel (throws Cancelled)
};

/// What optimize_pose_graph did.
struct PoseGraphResult {
    std::vector<Isometry3d> poses;  ///< optimised T_world_node, same order as the input
    bool converged = false;         ///< stop == kConverged (or kNoEdges)
    PoseGraphStop stop = PoseGraphStop::kMaxIterations;
    int iterations = 0;         ///< LM iterations over all passes
    double initial_cost = 0.0;  ///< Σ eᵀΩe at the initial poses (all edges, weight 1)
    double final_cost = 0.0;    ///< Σ l·eᵀΩe at the end (pruned edges excluded)
    /// Per edge: line-process weight in [0, 1] (1 for certain edges, 0 when pruned).
    std::vector<double> edge_weights;
    std::size_t pruned_edges = 0;  ///< uncertain edges removed
};

/// Optimises the node poses so that the relative poses agree with the edges, weighted by their
/// information, with `fixed_node` held at its initial pose.
///
/// Levenberg-Marquardt on the right-perturbation T ← T·Exp(δ) of every free node: the normal
/// equations (6 (n - 1) unknowns) are assembled sparse and solved by Eigen's SimplicialLDLT,
/// because a sequence graph is a chain plus a few loop closures, so its Hessian is block-banded
/// with a little fill and sparse Cholesky is O(n) where a dense solve would be O(n³). Uncertain
/// edges carry a line process l = (μ / (μ + eᵀΩe))² updated every iteration (a robust
/// Geman-McClure kernel); those with l < edge_prune_threshold after the first pass are removed and
/// the graph is optimised again, as Open3D's GlobalOptimization. A consistent graph (edges that
/// agree with some set of poses) is recovered exactly, up to floating-point.
/// @throws InvalidArgument for a bad parameter, an edge with a node index out of range or equal
///         ends, a non-finite pose/measurement/information, or an information matrix that is not
///         symmetric.
[[nodiscard]] PoseGraphResult optimize_pose_graph(const PoseGraph& graph,
                                                  const PoseGraphParams& params = {});

/// Information matrix of a registration from its correspondences, in the source frame and
/// (ω, v) order: Σ Gᵀ G with G = [-p^ | I] for every source point p that has a match (Open3D's
/// GetInformationMatrixFromPointClouds, expressed for this edge residual). Translational block =
/// the number of correspondences.
[[nodiscard]] Matrix6d information_from_points(std::span<const Eigen::Vector3f> source_points);

}  // namespace pointkit
