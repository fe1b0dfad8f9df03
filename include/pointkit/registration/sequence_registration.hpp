// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Multi-view registration of a frame sequence: incremental registration (each frame onto the
/// growing model or onto the previous frame, by feature-based global alignment and/or a motion
/// prior, refined by point-to-plane ICP), then loop closure over the whole sequence by pose-graph
/// optimisation (Lu, Milios 1997; Choi, Zhou, Koltun, CVPR 2015 — the pipeline of Open3D's
/// multi-way registration, with PCL's SampleConsensusPrerejective as the global aligner).

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/progress.hpp"
#include "pointkit/core/types.hpp"
#include "pointkit/registration/pose_graph.hpp"
#include "pointkit/registration/sample_consensus_prerejective.hpp"

namespace pointkit {

/// What each new frame is registered onto.
enum class SequenceTarget : uint8_t {
    kModel,     ///< the fused model of all frames registered so far (robust to large steps)
    kPrevious,  ///< the previous frame only (odometry)
};

/// The pose change between consecutive frames, T_previous_current, for a turntable that turns
/// by `angle` [rad] (right-handed) about the axis through `point` with direction `axis`, both in
/// the frame of the sensor (which is fixed): the object's points in frame k map into frame k-1 by
/// the inverse turn, so T_previous_current = rotation by -angle about that axis.
[[nodiscard]] Isometry3d turntable_step(const Eigen::Vector3d& axis, const Eigen::Vector3d& point,
                                        double angle);

/// Parameters of register_sequence. Distances default to multiples of `voxel_size`, as the
/// Open3D tutorials (normals 2×, features 5×, global inlier distance 1.5×).
struct SequenceRegistrationParams {
    /// Resolution of the global alignment [m]: frames are voxel-downsampled to it for normals,
    /// FPFH and RANSAC.
    float voxel_size = 0.003f;
    /// Resolution of the fine ICP and loop-closure edges [m] (0 = the frames' own points).
    float fine_voxel_size = 0.001f;
    float normal_radius = 0.0f;   ///< [m]; 0 = 2 × voxel_size (the fine clouds use 2 × fine)
    float feature_radius = 0.0f;  ///< FPFH radius [m]; 0 = 5 × voxel_size
    /// Normals face this point in each frame's own coordinates [m]; default: each frame's
    /// sensor_origin.
    std::optional<Eigen::Vector3f> viewpoint = std::nullopt;
    SequenceTarget target = SequenceTarget::kModel;
    /// Feature-based global alignment (no initial guess) of every frame. With a prior as well,
    /// both starts are refined and the one with the higher fine fitness is kept.
    bool global_alignment = true;
    /// Constant motion between consecutive frames, T_previous_current (e.g. turntable_step()).
    /// Without it and without global alignment, each frame starts at the previous frame's pose.
    std::optional<Isometry3d> motion_prior = std::nullopt;
    /// Global-alignment settings; max_correspondence_distance 0 = 1.5 × voxel_size.
    PrerejectiveParams global = {.max_correspondence_distance = 0.0f,
                                 .max_iterations = 20000,
                                 .correspondence_randomness = 3,
                                 .similarity_threshold = 0.9f,
                                 .inlier_fraction = 0.25f};
    /// ICP inlier distance on the coarse clouds [m]; 0 = 2 × voxel_size.
    float coarse_icp_distance = 0.0f;
    /// ICP inlier distance on the fine clouds (and of loop-closure edges) [m]; 0 = 2 ×
    /// fine_voxel_size (or 2 mm when fine_voxel_size is 0).
    float fine_icp_distance = 0.0f;
    int icp_iterations = 60;  ///< per ICP stage
    /// Loop closure: every pair of frames (at most `loop_closure_span` apart in the sequence; 0 =
    /// any) whose fine overlap at the incremental poses reaches `min_overlap` becomes a pose-graph
    /// edge, and the graph is optimised with the first frame fixed.
    bool loop_closure = true;
    int loop_closure_span = 0;
    float min_overlap = 0.3f;  ///< fraction of the source frame's fine points with a match
    /// Rounds of (pairwise edges at the current poses + pose-graph optimisation).
    int loop_closure_rounds = 1;
    PoseGraphParams pose_graph = {};  ///< its max_correspondence_distance is set from the above
    int threads = 0;                  ///< 0 = default; results never depend on it
    const ProgressCallback* progress = nullptr;  ///< optional; may cancel (throws Cancelled)
};

/// How one frame was placed by the incremental pass.
struct FrameRegistration {
    bool registered = false;  ///< false: no start reached min_overlap (pose = previous frame's)
    std::string method;       ///< "first", "global", "prior", "previous"
    double fitness = 0.0;     ///< fine ICP inlier fraction onto its target
    double rmse = 0.0;        ///< fine ICP inlier RMSE [m]
    bool global_converged = false;  ///< the global aligner found a hypothesis
    float global_fitness = 0.0f;    ///< its inlier fraction
};

/// The result: poses of every frame in the first frame's coordinates (T_first_frame; the first
/// is the identity), what each stage did, and the pose graph that closed the loop.
struct SequenceRegistrationResult {
    std::vector<Isometry3d> poses;          ///< final T_first_frame
    std::vector<Isometry3d> initial_poses;  ///< after the incremental pass
    std::vector<FrameRegistration> frames;
    PoseGraph graph;               ///< the last loop-closure graph (edges and start)
    PoseGraphResult graph_result;  ///< its optimisation
    /// Fine overlap of every loop-closure edge at the final poses (same order as graph.edges).
    std::vector<double> edge_fitness;
    bool all_registered = false;  ///< every frame reached min_overlap in the incremental pass
};

/// Registers `frames` (each in its own sensor coordinates) into the first frame's coordinates.
/// Frames may contain NaN points (ignored). Deterministic and independent of the thread count.
/// @throws InvalidArgument for a bad parameter (named with its value) or fewer than 1 frame;
///         a frame with too few finite points to register is reported as not registered.
[[nodiscard]] SequenceRegistrationResult register_sequence(
    std::span<const PointCloud> frames, const SequenceRegistrationParams& params = {});

/// The frames moved by `poses` (T_first_frame) and concatenated (positions, normals and colours
/// when every frame has them), then voxel-downsampled when `voxel_size` > 0.
/// @throws InvalidArgument when the sizes differ or voxel_size is negative.
[[nodiscard]] PointCloud fuse_frames(std::span<const PointCloud> frames,
                                     std::span<const Isometry3d> poses, float voxel_size = 0.0f);

}  // namespace pointkit
