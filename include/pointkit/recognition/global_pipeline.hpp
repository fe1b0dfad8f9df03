// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// The global recognition pipeline of A. Aldoma et al., "Point Cloud Library: Three-Dimensional
/// Object Recognition and 6 DoF Pose Estimation", IEEE RAM 2012 (section "Global pipeline"),
/// with the matching and roll alignment of PCL's 3d_rec_framework (GlobalNNCVFHRecognizer,
/// GlobalNNCRHRecognizer) and the camera-roll histogram of Aldoma et al., "CAD-Model Recognition
/// and 6DOF Pose Estimation Using 3D Cues", ICCV Workshops 2011:
///
///   training: views of each mesh rendered on a view sphere -> per view: voxel grid, normals,
///   global descriptor row(s), a CRH and a centroid per row; the views fused into the model.
///
///   recognition: dominant plane removal + Euclidean clustering (segment_tabletop) -> per
///   cluster: voxel grid, normals, global descriptor row(s) -> the N nearest training rows (L1)
///   -> CRH roll alignment of each (6-DoF pose from the 5-DoF match) -> ICP of the cluster onto
///   the model -> re-ranking by the number of cluster points with a model point within 5 mm.

#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "pointkit/core/descriptors.hpp"
#include "pointkit/core/mesh.hpp"
#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/progress.hpp"
#include "pointkit/core/types.hpp"
#include "pointkit/features/crh.hpp"
#include "pointkit/features/cvfh.hpp"
#include "pointkit/features/esf.hpp"
#include "pointkit/features/grsd.hpp"
#include "pointkit/render/view_sphere.hpp"
#include "pointkit/segmentation/tabletop.hpp"

namespace pointkit {

/// The global descriptors the pipeline can use (the paper's Table 1, without GFPFH, which
/// needs per-point surface labels).
enum class GlobalDescriptor : uint8_t {
    kVfh,       ///< compute_vfh, one row (the paper's VFH: default VfhParams)
    kCvfh,      ///< compute_cvfh, one row per smooth region
    kOurCvfh,   ///< compute_our_cvfh, one row per semi-global reference frame
    kEsf,       ///< compute_esf, one row (no normals needed)
    kGrsd,      ///< compute_grsd, one row
    kGlobalPfh  ///< compute_global_pfh over the down-sampled cluster, one row
};

/// Short names: "vfh", "cvfh", "ourcvfh", "esf", "grsd", "gpfh" (the CLI's).
[[nodiscard]] std::string_view to_string(GlobalDescriptor descriptor);
/// The descriptor named `name` (as to_string). @throws InvalidArgument for another name.
[[nodiscard]] GlobalDescriptor global_descriptor_from_string(std::string_view name);
/// Every descriptor, in enum order.
[[nodiscard]] std::span<const GlobalDescriptor> all_global_descriptors();

/// How a view or a cluster is described (training and recognition must use the same values).
/// Defaults: the paper's protocol (5 mm voxel grid, normals within 2 cm) and each descriptor's
/// PCL defaults.
struct GlobalDescriptionParams {
    float resolution = 0.005f;    ///< voxel grid leaf applied first [m]; 0 = no down-sampling
    float normal_radius = 0.02f;  ///< PCA normals radius [m], facing the camera
    CvfhParams cvfh = {};         ///< CVFH regions
    OurCvfhParams our_cvfh = {};  ///< OUR-CVFH regions and frames
    EsfParams esf = {};           ///< ESF sampling (fixed seed: deterministic)
    GrsdParams grsd = {};         ///< GRSD voxel width
};

/// One descriptor of one view or cluster: its rows, with a CRH and a centroid per row (the
/// centroid the row's VFH was computed about: the cluster's for one-row descriptors, the
/// region's for CVFH and OUR-CVFH), all in the camera frame.
struct GlobalSignature {
    GlobalDescriptor descriptor = GlobalDescriptor::kVfh;
    Descriptors rows;                        ///< one row per region / frame (NaN when invalid)
    Descriptors crh;                         ///< kCrhSize values per row (name `crh`)
    std::vector<Eigen::Vector3f> centroids;  ///< per row [m], camera frame
};

/// A processed cloud (voxel grid + normals, camera frame) and its signatures.
struct GlobalDescription {
    PointCloud cloud;  ///< down-sampled, with normals and curvatures, camera at the origin
    std::vector<GlobalSignature> signatures;  ///< in the order asked for
};

/// Describes `cloud` (a view or a cluster in its camera's frame, camera at the origin) with each
/// of `descriptors`: voxel grid, normals (radius, facing the origin), then per descriptor its
/// rows, a CRH per row about the row's centroid, and the centroids. Non-finite points are
/// ignored. Identical for any thread count.
/// @throws InvalidArgument for a bad parameter (named) or a cloud without finite points.
[[nodiscard]] GlobalDescription describe_global(const PointCloud& cloud,
                                                std::span<const GlobalDescriptor> descriptors,
                                                const GlobalDescriptionParams& params = {},
                                                int threads = 0);

/// One training view: plain data that a model library can store.
struct GlobalTrainingView {
    std::string model;  ///< the model's name
    /// The view camera's pose in the model (mesh) frame: p_model = T_model_view * p_view.
    Isometry3f T_model_view = Isometry3f::Identity();
    PointCloud cloud;  ///< the processed view (voxel grid + normals), view camera frame
    std::vector<GlobalSignature> signatures;  ///< one per trained descriptor
    /// The signature of `descriptor`, or nullptr when the view was not trained with it.
    [[nodiscard]] const GlobalSignature* find(GlobalDescriptor descriptor) const;
};

/// A model trained for the global pipeline.
struct GlobalModel {
    std::string name;
    std::vector<GlobalTrainingView> views;
    /// The views fused in the model frame (voxel grid at GlobalTrainingParams::model_resolution,
    /// with normals): the ICP target and the re-ranking reference.
    PointCloud cloud;
};

/// Parameters of train_global_models.
struct GlobalTrainingParams {
    /// Training cameras (PCL's defaults: 80 views of 150 x 150 pixels, 57 deg, at the distance
    /// where the bounding sphere fits). Views are rendered noise-free unless views.sensor is set.
    ViewSphereParams views = {};
    /// Descriptors computed per view (any subset; recognition uses one of them).
    std::vector<GlobalDescriptor> descriptors = {GlobalDescriptor::kVfh};
    GlobalDescriptionParams description = {};
    /// Views with fewer points after down-sampling are dropped (too little surface).
    int min_view_points = 50;
    float model_resolution = 0.003f;             ///< voxel leaf of the fused model cloud [m]; > 0
    int threads = 0;                             ///< 0 = default; results never depend on it
    const ProgressCallback* progress = nullptr;  ///< per view; may cancel (throws Cancelled)
};

/// Renders `mesh` (metres) from every camera of params.views and describes each view
/// (describe_global with params.descriptors) in its camera frame, keeping T_model_view; the
/// processed views, mapped into the mesh frame, are fused into GlobalModel::cloud. Views are
/// independent: identical for any thread count.
/// @throws InvalidArgument for a bad parameter (see render_view_sphere), an empty descriptor
///         list, or when no view keeps min_view_points points (a model that renders empty).
[[nodiscard]] GlobalModel train_global_models(const Mesh& mesh, const std::string& name,
                                              const GlobalTrainingParams& params = {});

/// Parameters of recognize_global. Defaults: the paper's (N nearest views, CRH with PCL's
/// CRHAlignment defaults, ICP, 5 mm re-ranking) and segment_tabletop's.
struct GlobalPipelineParams {
    GlobalDescriptor descriptor = GlobalDescriptor::kVfh;  ///< the models must hold it
    int nn = 10;  ///< training rows kept per cluster (N nearest, pooled over the cluster's rows)
    GlobalDescriptionParams description = {};  ///< must equal the training's
    TabletopParams segmentation = {};          ///< plane removal and clustering
    CrhAlignmentParams crh = {};               ///< roll hypotheses per match
    /// ICP of each hypothesis (cluster onto the fused model, point to point): a coarse pass with
    /// icp_max_distance then a fine pass with 2 * inlier_threshold, icp_iterations each;
    /// 0 = no ICP.
    int icp_iterations = 30;
    float icp_max_distance = 0.02f;  ///< coarse ICP correspondence distance [m]
    /// Re-ranking: a cluster point is an inlier when the placed model has a point within this
    /// [m] (the paper's 5 mm).
    float inlier_threshold = 0.005f;
    /// A cluster's best hypothesis is a detection when at least this fraction of the cluster's
    /// (down-sampled) points are inliers; 0 = every cluster with a hypothesis gives one.
    float min_score = 0.5f;
    int threads = 0;                             ///< 0 = default; results never depend on it
    const ProgressCallback* progress = nullptr;  ///< per stage; may cancel (throws Cancelled)
    /// A cluster's best hypothesis is a detection only when at least this fraction of the
    /// placed model's points facing the sensor have a cluster point within inlier_threshold
    /// (GlobalDetection::coverage): a small fragment that fits some model surface well (high
    /// score) covers little of the model's visible side (at most 12 % on the rendered tabletop
    /// sets, correct detections 32 % or more; see docs/recognition.md). 0 = off.
    float min_coverage = 0.2f;
};

/// One pose hypothesis of a cluster, after ICP.
struct GlobalDetection {
    int model = -1;  ///< index into the models given
    std::string model_name;
    int view = -1;     ///< the matched training view (index into the model's views)
    int view_row = 0;  ///< the matched row of that view's signature
    int cluster = -1;  ///< index into GlobalPipelineResult::clusters
    int rank = 0;      ///< 0 = best of its cluster (by inliers, then descriptor distance)
    Isometry3f T_scene_model = Isometry3f::Identity();  ///< maps model coordinates into the scene
    double score = 0.0;                                 ///< inliers / cluster points (down-sampled)
    int inliers = 0;  ///< cluster points with a model point within inlier_threshold
    double descriptor_distance = 0.0;  ///< L1 between the cluster's and the view's rows
    float roll_deg = 0.0f;             ///< the CRH roll used (CrhRoll::angle_deg)
    double icp_rmse = 0.0;             ///< RMSE of the ICP inliers [m] (0 without ICP)
    /// Rank 0 only (NaN for the others): the fraction of the placed model's points (the fused
    /// cloud) whose normal faces the sensor that have a cluster point within inlier_threshold.
    /// Self-occluded parts facing the sensor count as not covered.
    double coverage = std::numeric_limits<double>::quiet_NaN();
};

/// One segmented cluster and its ranked hypotheses.
struct GlobalCluster {
    Indices indices;                                     ///< points of the scene
    Eigen::Vector3f centroid = Eigen::Vector3f::Zero();  ///< scene frame [m]
    std::size_t points = 0;                              ///< after down-sampling
    std::vector<GlobalDetection> hypotheses;             ///< best first (rank order)
};

/// What recognize_global found.
struct GlobalPipelineResult {
    bool plane_found = false;                         ///< segment_tabletop found a dominant plane
    Eigen::Vector4f plane = Eigen::Vector4f::Zero();  ///< its coefficients (scene frame)
    std::vector<GlobalCluster> clusters;              ///< largest first
    std::vector<GlobalDetection> detections;          ///< rank-0 hypotheses >= min_score
};

/// Recognises `models` in `scene` (any cloud with its sensor at scene.sensor_origin /
/// sensor_orientation; NaN points allowed, e.g. an organized Kinect frame). Descriptors are
/// computed in the sensor's frame (VFH's viewpoint component and the CRH depend on it);
/// poses are returned in the scene frame. For one-row descriptors the N nearest views are
/// taken; for CVFH / OUR-CVFH each cluster row's N nearest training rows are pooled, sorted by
/// distance and de-duplicated (PCL's GlobalNNCVFHRecognizer), and the first N kept. Each
/// match gives up to crh.max_peaks roll hypotheses (align_crh about the two rows' centroids):
/// T_sensor_model = T_input_target * T_model_view^-1. Results are identical for any thread
/// count.
/// @throws InvalidArgument for a bad parameter, a scene without finite points, no models, or
///         a model trained without params.descriptor.
[[nodiscard]] GlobalPipelineResult recognize_global(const PointCloud& scene,
                                                    std::span<const GlobalModel> models,
                                                    const GlobalPipelineParams& params = {});

/// L1 distance between two descriptor rows of equal length (NaN rows give +infinity).
[[nodiscard]] double global_l1_distance(std::span<const float> a, std::span<const float> b);

}  // namespace pointkit
