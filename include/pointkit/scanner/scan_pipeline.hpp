// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// The processing half of the turntable scanner: from the frames of a scan (camera coordinates,
/// one table angle each) and the calibrated axis to a watertight mesh. Each stage is a plain
/// function; process_scan() sequences them, times them and reports progress:
///
///   per frame: crop box about the axis -> statistical outlier removal -> voxel grid -> normals
///   registration: the table angle and the axis seed each frame's pose, point-to-plane ICP onto
///     the previous frame refines it (odometry); loop closure by a pose graph over the full turn
///   fusion: frames in the table frame -> voxel grid -> SOR -> MLS (normals) -> Poisson with
///     density trimming -> watertight mesh
///
/// The pipeline of a structured-light / depth turntable scanner as in FabScan (Engelmann, "FabScan:
/// Affordable 3D Laser Scanning of Physical Objects", RWTH 2011) and the multi-way registration of
/// Choi, Zhou, Koltun ("Robust Reconstruction of Indoor Scenes", CVPR 2015).

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "pointkit/core/mesh.hpp"
#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/progress.hpp"
#include "pointkit/core/types.hpp"
#include "pointkit/registration/pose_graph.hpp"
#include "pointkit/scanner/axis_calibration.hpp"
#include "pointkit/surface/mesh_check.hpp"

namespace pointkit {

/// Parameters of the scan pipeline. Lengths in metres; defaults are those of a person-sized
/// object seen by a Kinect v2 from about 2.5 m (the `make demo` scan).
struct ScanPipelineParams {
    /// Crop box in the table frame (origin at the table-top centre, +y along the axis): a square
    /// prism about the axis with half edge `crop_radius` (0 = the calibrated table radius), from
    /// `crop_bottom` above the table top (cuts the table off) to `crop_top`.
    float crop_radius = 0.0f;
    float crop_bottom = 0.005f;
    float crop_top = 2.5f;
    int sor_k = 50;              ///< statistical outlier removal per frame: neighbours
    double sor_stddev = 5.0;     ///< ... and threshold in standard deviations
    float voxel_size = 0.002f;   ///< per-frame voxel grid [m]
    float normal_radius = 0.0f;  ///< per-frame normals (facing the sensor); 0 = 6 x voxel_size
    /// Points seen at a grazing angle (normal more than this from the ray to the sensor [deg];
    /// 90 = keep all) are dropped: their depth is the noisiest (Kinect v2: sigma grows as
    /// theta^2 / (pi/2 - theta)^2) and, on the silhouette, they have no counterpart in the next
    /// frame and drag ICP back toward the previous pose.
    double max_view_angle_deg = 75.0;
    /// Registration: point-to-plane ICP of each frame onto the previous one, seeded by the table
    /// angles about the calibrated axis. false: the poses are the prior alone.
    bool refine = true;
    /// ICP correspondence distance [m]: about twice the depth noise. Larger lets silhouette
    /// points of one frame pair with the other's edge and bias the step (0.21 deg of loop
    /// error over 36 frames of man.off at 5 mm, 0.48 at 10 mm).
    float icp_distance = 0.005f;
    int icp_iterations = 30;
    bool icp_normal_rejection = true;  ///< reject pairs whose normals differ by more than 30 deg
    /// ICP sources are the frames on this coarser grid [m] (targets keep every point; 0 = off).
    float icp_voxel_size = 0.006f;
    /// A stepper-driven table turns by its commanded angle to a small fraction of a degree: an ICP
    /// result that changes the prior step by more than this rotation [deg] or moves the frame's
    /// centroid by more than `max_prior_correction_m` slid along a symmetry of the object (a
    /// body of revolution about the axis) and is rejected: the step stays the prior.
    double max_prior_correction_deg = 2.0;
    double max_prior_correction_m = 0.02;
    /// Loop closure: when the scan covers a full turn, a pose graph over the odometry edges
    /// (i, i + 1) and the closing edge (last, first), each weighted by the information of its
    /// matched points, optimised with frame 0 fixed.
    bool loop_closure = true;
    /// Fusion: the registered frames in the table frame, voxel grid, SOR, MLS.
    float fused_voxel_size = 0.003f;
    int fused_sor_k = 30;
    double fused_sor_stddev = 3.0;
    float mls_radius = 0.012f;  ///< MLS neighbourhood [m] (0 = no smoothing)
    /// Poisson reconstruction and density trimming (see reconstruct_poisson).
    int poisson_depth = 8;
    float poisson_point_weight = 4.0f;
    float trim_quantile = 0.01f;
    int threads = 0;  ///< 0 = default; results do not depend on it
    /// Frames whose table angle is uncertain (the table dropped during a move and may have
    /// turned part of the way: ScanFrameRecord::angle_uncertain) get a wider search on every
    /// edge that touches them: seeds every `uncertain_search_step_deg` over +/- this angle
    /// about the axis [deg] (0 = one commanded step), each refined by a coarse ICP (correspondences
    /// within 4 x icp_distance); the result matching most points within icp_distance (ties: the
    /// seed nearest the prior) seeds the usual ICP, whose prior guard then applies to it.
    double uncertain_search_deg = 0.0;
    double uncertain_search_step_deg = 2.0;
};

/// One pipeline stage's name, wall-clock and CPU time (on a shared machine the CPU time is the
/// steadier figure).
struct ScanStageTime {
    std::string name;
    double seconds = 0.0;      ///< wall-clock time [s]
    double cpu_seconds = 0.0;  ///< CPU time of the process over the stage, all threads [s]
};

/// What happened to one frame.
struct ScanFrameReport {
    std::size_t points_in = 0;    ///< finite points of the raw frame
    std::size_t after_crop = 0;   ///< inside the crop box
    std::size_t after_sor = 0;    ///< kept by SOR
    std::size_t after_voxel = 0;  ///< after the voxel grid (the registered points)
    bool icp_converged = false;   ///< ICP onto the previous frame converged (frame 0: true)
    int icp_iterations = 0;
    double icp_fitness = 0.0;           ///< inlier fraction at the final pose
    double icp_rmse = 0.0;              ///< inlier RMSE [m]
    double prior_correction_deg = 0.0;  ///< how far ICP moved the prior step: rotation [deg]
    double prior_correction_m = 0.0;    ///< ... and displacement of the frame's centroid [m]
    bool icp_rejected = false;      ///< the correction exceeded the limits: the prior step was kept
    bool angle_searched = false;    ///< the edge onto the previous frame had the wide search
    double angle_search_deg = 0.0;  ///< ... and the seed it chose: offset from the prior [deg]
};

/// Loop-closure figures: how far the chained odometry around the turn is from closing, before and
/// after the pose graph.
struct LoopClosureReport {
    bool full_turn = false;  ///< the frames cover 360 degrees (a closing edge exists)
    /// The last frame's odometry pose composed with its registration onto the first frame, against
    /// the identity (the first frame's pose): rotation [deg] and translation [m] (the motion of the
    /// point on the axis at mid-height). Zero when not a full turn.
    double odometry_rotation_deg = 0.0;
    double odometry_translation_m = 0.0;
    /// The same discrepancy of the closing edge at the optimised poses.
    double closed_rotation_deg = 0.0;
    double closed_translation_m = 0.0;
    PoseGraphResult graph;  ///< the optimisation
};

/// Everything process_scan produced.
struct ScanPipelineResult {
    Mesh mesh;              ///< watertight mesh in the table frame (y up, standing on y = 0)
    PointCloud fused;       ///< the smoothed fused cloud (with outward normals), table frame
    MeshCheckResult check;  ///< check_mesh(mesh)
    std::vector<Isometry3d> prior_poses;     ///< T_first_frame from the angles and the axis
    std::vector<Isometry3d> odometry_poses;  ///< after ICP, before loop closure
    std::vector<Isometry3d> poses;           ///< final T_first_frame
    Eigen::Isometry3f T_table_first = Eigen::Isometry3f::Identity();  ///< first camera -> table
    std::vector<ScanFrameReport> frames;
    LoopClosureReport loop;
    std::size_t fused_points = 0;     ///< after the fused voxel grid
    std::size_t fused_sor_kept = 0;   ///< after the fused SOR
    std::size_t poisson_trimmed = 0;  ///< triangles removed by density trimming
    std::size_t poisson_holes_filled = 0;
    std::vector<ScanStageTime> stages;  ///< per-stage wall-clock times, in order
};

/// The table frame from a calibrated axis and the camera: origin at the axis origin, +y along the
/// axis, +z the camera's viewing direction projected onto the table plane (so a camera in front
/// of the table looks along +z, as VirtualTurntableCamera's table frame). Returns T_table_camera.
/// @throws InvalidArgument when the camera looks along the axis (no horizontal direction).
[[nodiscard]] Eigen::Isometry3f table_frame_from_axis(const AxisCalibration& axis);

/// T_first_frame of a frame taken at table angle `radians`, when the first was taken at
/// `first_radians`: the inverse turn about the axis (turntable_motion).
[[nodiscard]] Isometry3d turntable_prior_pose(const AxisCalibration& axis, double first_radians,
                                              double radians);

/// Stage 1, one frame: crop box about the axis, SOR, voxel grid, normals facing the sensor at the
/// camera origin. `report` (optional) receives the point counts.
/// @throws InvalidArgument for bad parameters.
[[nodiscard]] PointCloud preprocess_scan_frame(const PointCloud& frame, const AxisCalibration& axis,
                                               const ScanPipelineParams& params,
                                               ScanFrameReport* report = nullptr);

/// Stage 2: poses (T_first_frame) of preprocessed frames taken at `angles` [rad], seeded by the
/// turntable prior, refined by ICP onto the previous frame and closed by a pose graph. Fills the
/// pose vectors, the frames' ICP figures and `loop` of `result`.
/// `angle_uncertain` (empty, or one flag per frame, non-zero = uncertain) selects the wide search
/// (ScanPipelineParams::uncertain_search_deg).
void register_scan_frames(std::span<const PointCloud> frames, std::span<const double> angles,
                          const AxisCalibration& axis, const ScanPipelineParams& params,
                          ScanPipelineResult& result, const ProgressCallback* progress = nullptr,
                          std::span<const uint8_t> angle_uncertain = {});

/// Stage 3: the frames moved by `poses` into the table frame (T_table_first), fused on a voxel
/// grid, cleaned by SOR and smoothed by MLS; normals oriented as the frames' (outward).
[[nodiscard]] PointCloud fuse_scan_frames(std::span<const PointCloud> frames,
                                          std::span<const Isometry3d> poses,
                                          const Eigen::Isometry3f& T_table_first,
                                          const ScanPipelineParams& params,
                                          ScanPipelineResult* result = nullptr,
                                          const ProgressCallback* progress = nullptr);

/// Checks `params` (and the axis): throws InvalidArgument naming the first bad parameter, e.g.
/// an empty crop box, before any work.
void validate_scan_params(const ScanPipelineParams& params);

/// The whole pipeline on raw frames (camera coordinates) taken at `angles` [rad] (same length);
/// `angle_uncertain` as register_scan_frames.
/// Progress stages: "preprocess", "registration", "fusion", "poisson".
/// @throws InvalidArgument for bad parameters, frames and angles of different lengths, no frame,
///         or a crop box that leaves no point of the first frame; Cancelled from `progress`.
[[nodiscard]] ScanPipelineResult process_scan(std::span<const PointCloud> frames,
                                              std::span<const double> angles,
                                              const AxisCalibration& axis,
                                              const ScanPipelineParams& params = {},
                                              const ProgressCallback* progress = nullptr,
                                              std::span<const uint8_t> angle_uncertain = {});

}  // namespace pointkit
