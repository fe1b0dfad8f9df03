// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// The local recognition pipeline of A. Aldoma et al., "Point Cloud Library: Three-Dimensional
/// Object Recognition and 6 DoF Pose Estimation", IEEE RAM 2012 (section "Local pipeline"), with
/// the parameters of PCL's correspondence-grouping tutorial as defaults:
///
///   normals (k nearest) -> uniform-sampling key points -> SHOT descriptors at the key points ->
///   each scene descriptor matched to its nearest model descriptor (squared distance below a
///   threshold) -> correspondence grouping (Hough 3D voting with BOARD frames, or geometric
///   consistency) -> RANSAC pose per group (Horn/SVD on 3-point samples) -> ICP refinement
///   against the scene -> global hypothesis verification -> detections.
///
/// Models are prepared once (prepare_local_model) and reused for any number of scenes.

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "pointkit/core/descriptors.hpp"
#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/progress.hpp"
#include "pointkit/core/types.hpp"
#include "pointkit/keypoints/iss.hpp"
#include "pointkit/recognition/correspondence_grouping.hpp"
#include "pointkit/recognition/descriptor_matcher.hpp"
#include "pointkit/recognition/hypothesis_verification.hpp"
#include "pointkit/surface/organized_fast_mesh.hpp"

namespace pointkit {

/// How correspondences are grouped into hypotheses.
enum class GroupingMethod : uint8_t {
    kHough3d,              ///< group_hough_3d with BOARD frames (the tutorial's default)
    kGeometricConsistency  ///< group_geometric_consistency
};

/// The local descriptor computed at the key points (Aldoma et al., IEEE RAM 2012 compare these
/// in their local pipeline).
enum class LocalDescriptor : uint8_t {
    kShot,       ///< compute_shot (352 values), the default
    kFpfh,       ///< compute_fpfh (33)
    kUsc,        ///< compute_usc (1960)
    k3dsc,       ///< compute_3dsc (1980; random x axes with PCL's seed)
    kSpinImage,  ///< compute_spin_image (153)
    /// compute_rops (135) on a mesh of the cloud: organized_fast_mesh (LocalPipelineParams::
    /// rops_mesh) for an organized cloud (a depth image: Kinect frames, the training views),
    /// else greedy_triangulation with a search radius of descriptor_radius / 4.
    kRops
};

/// How the key points of models and scenes are chosen (the paper offers both).
enum class LocalKeypoints : uint8_t {
    /// uniform_keypoints with the key point radius as voxel (the paper's 15 mm; the default)
    kUniform,
    /// detect_iss_keypoints (ISS 3D): non-maximum suppression within the key point radius,
    /// the scatter matrix within LocalPipelineParams::iss_salient_ratio times it
    kIss
};

/// Short names: "uniform", "iss" (the CLI's).
[[nodiscard]] std::string_view to_string(LocalKeypoints keypoints);
/// The key point method named `name`. @throws InvalidArgument for another name.
[[nodiscard]] LocalKeypoints local_keypoints_from_string(std::string_view name);

/// Short names: "shot", "fpfh", "usc", "3dsc", "spin", "rops" (the CLI's).
[[nodiscard]] std::string_view to_string(LocalDescriptor descriptor);
/// The descriptor named `name` (as to_string). @throws InvalidArgument for another name.
[[nodiscard]] LocalDescriptor local_descriptor_from_string(std::string_view name);

/// Parameters of the local pipeline. Defaults: PCL's correspondence-grouping tutorial
/// (model_ss 0.01, scene_ss 0.03, rf_rad 0.015, descr_rad 0.02, cg_size 0.01, cg_thresh 5).
struct LocalPipelineParams {
    int normal_k = 10;                    ///< normals from the k nearest points (tutorial: 10)
    float model_keypoint_radius = 0.01f;  ///< uniform-sampling voxel of the model key points [m]
    float scene_keypoint_radius = 0.03f;  ///< uniform-sampling voxel of the scene key points [m]
    float descriptor_radius = 0.02f;      ///< SHOT support radius [m]
    float match_threshold = 0.25f;        ///< max squared SHOT distance of a correspondence
    GroupingMethod grouping = GroupingMethod::kHough3d;
    float lrf_radius = 0.015f;  ///< BOARD frame radius for Hough voting [m]
    Hough3dParams hough = {.bin_size = 0.01f, .threshold = 5.0};
    /// Geometric consistency (the tutorial's cg_size / cg_thresh: 0.01 m, 5).
    GeometricConsistencyParams consistency = {.consensus_size = 0.01f, .threshold = 5};
    /// ICP refinement of every hypothesis (point-to-point, model points to scene points); 0
    /// iterations = off.
    int icp_iterations = 30;
    float icp_max_distance = 0.01f;  ///< ICP correspondence distance [m]
    /// Resolution of the model and scene clouds used by ICP and verification (uniform sampling)
    /// [m]; 0 = use the full clouds.
    float verification_resolution = 0.005f;
    /// At most this many hypotheses per scene go on to ICP and verification: the ones with the
    /// largest consensus sets (the group's RANSAC inliers, known before ICP), every hypothesis
    /// tied with the last one kept as well, so the kept set (and every result) does not depend
    /// on the order or the thread count. The others are dropped unrefined
    /// (LocalPipelineResult::dropped_hypotheses, consensus_cut). 0 = no cap (the default).
    /// Each hypothesis is refined independently of the others, so without verification the
    /// kept detections are exactly those of an uncapped run with a consensus set of at least
    /// consensus_cut; verification compares hypotheses, so with it the cap can change which
    /// ones it accepts.
    int max_hypotheses = 0;
    bool verify = true;  ///< run hypothesis verification (off: every hypothesis is a detection)
    HypothesisVerificationParams verification = {};
    int threads = 0;                             ///< 0 = default (see set_default_threads)
    const ProgressCallback* progress = nullptr;  ///< per stage; may cancel (throws Cancelled)
    /// How scene descriptors find their nearest model descriptor (exact GEMM by default; FAISS
    /// flat or HNSW when built with FAISS). `matching.threads` is ignored (threads above).
    DescriptorMatchParams matching = {};
    /// The descriptor at the key points; descriptor_radius is its support radius. Other
    /// descriptors than SHOT have other distance scales: match_threshold (a squared distance
    /// for SHOT's unit vectors) should then be +infinity (the paper's nearest neighbour without
    /// threshold) or scaled. Model libraries store SHOT only.
    LocalDescriptor descriptor = LocalDescriptor::kShot;
    /// RoPS only: the triangulation of organized clouds (PCL's defaults: a 12.5° shadow angle
    /// cuts the depth jumps at object borders; no edge-length limit).
    OrganizedFastMeshParams rops_mesh = {};
    /// Key point method of models and scenes. With kIss, model_keypoint_radius and
    /// scene_keypoint_radius are ISS's non-maximum radii (key points at least that far apart,
    /// as the uniform voxel spaces them) and salient_radius = iss_salient_ratio times them.
    LocalKeypoints keypoints = LocalKeypoints::kUniform;
    /// kIss: salient radius / non-maximum radius (PCL's usual 6 : 4 resolutions); > 0.
    float iss_salient_ratio = 1.5f;
    /// kIss: ISS's thresholds (gamma_21, gamma_32, min_neighbors; border removal off by
    /// default); its radii, threads and progress are set by the pipeline.
    IssParams iss = {};
};

/// A model prepared for the local pipeline (its cloud, key points, descriptors and frames).
struct LocalModel {
    std::string name;
    PointCloud cloud;   ///< the model with normals (model coordinates)
    Indices keypoints;  ///< indices into cloud
    std::vector<Eigen::Vector3f> keypoint_positions;
    Descriptors descriptors;              ///< params.descriptor, one row per key point
    std::vector<Eigen::Matrix3f> frames;  ///< BOARD frames, one per key point (Hough only)
    PointCloud verification_cloud;        ///< down-sampled cloud for ICP and verification
};

/// Normals, key points, SHOT and BOARD frames of `model` with the pipeline's parameters.
/// @throws InvalidArgument for a bad parameter or an empty model.
[[nodiscard]] LocalModel prepare_local_model(const PointCloud& model, std::string name,
                                             const LocalPipelineParams& params = {});

/// One recognised object instance.
struct Detection {
    int model = -1;  ///< index into the models given
    std::string model_name;
    Isometry3f T_scene_model = Isometry3f::Identity();  ///< maps model coordinates into the scene
    double score = 0.0;       ///< hypothesis verification's cost decrease (larger is better)
    int inliers = 0;          ///< visible model points with a scene point within the threshold
    int visible = 0;          ///< visible model points (verification cloud)
    int correspondences = 0;  ///< the group's RANSAC inliers
    double icp_rmse = 0.0;    ///< ICP inlier RMSE [m] (0 when ICP is off)
};

/// A pose hypothesis before verification (kept for inspection).
struct LocalHypothesis {
    int model = -1;
    CorrespondenceGroup group;
    Isometry3f T_scene_model = Isometry3f::Identity();  ///< after ICP
    HypothesisScore verdict;
};

/// Everything the pipeline found.
struct LocalPipelineResult {
    std::vector<Detection> detections;        ///< accepted hypotheses, best score first
    std::vector<LocalHypothesis> hypotheses;  ///< those kept (max_hypotheses), in grouping order
    /// Hypotheses dropped unrefined by max_hypotheses (0 when it did not apply); the grouping
    /// formed hypotheses.size() + dropped_hypotheses.
    std::size_t dropped_hypotheses = 0;
    /// With dropped_hypotheses > 0: the smallest consensus set kept (every hypothesis with at
    /// least this many is kept, every dropped one has fewer); else 0.
    int consensus_cut = 0;
    std::size_t scene_keypoints = 0;
    std::vector<std::size_t> correspondences;  ///< per model
};

/// Recognises `models` in `scene` (any cloud; NaN points allowed, e.g. an organized Kinect
/// frame; the sensor at scene.sensor_origin). Results are identical for any thread count.
/// @throws InvalidArgument for a bad parameter, or models prepared with another descriptor
///         radius (different descriptor dimension).
[[nodiscard]] LocalPipelineResult recognize_local(const PointCloud& scene,
                                                  std::span<const LocalModel> models,
                                                  const LocalPipelineParams& params = {});

}  // namespace pointkit
