// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Clustered Viewpoint Feature Histograms (A. Aldoma, N. Blodow, D. Gossow, S. Gedikli,
/// R. B. Rusu, M. Vincze, G. Bradski, "CAD-Model Recognition and 6DOF Pose Estimation Using 3D
/// Cues", ICCV Workshops 2011) and OUR-CVFH (A. Aldoma, F. Tombari, R. B. Rusu, M. Vincze,
/// "OUR-CVFH - Oriented, Unique and Repeatable Clustered Viewpoint Feature Histogram for Object
/// Recognition and 6DOF Pose Estimation", DAGM 2012). Match pcl::CVFHEstimation and
/// pcl::OURCVFHEstimation.

#include <cstddef>
#include <span>
#include <vector>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/types.hpp"
#include "pointkit/features/vfh.hpp"

namespace pointkit {

/// Parameters of compute_cvfh (defaults are PCL's, for a cloud down-sampled at 5 mm).
struct CvfhParams {
    /// Points whose curvature (cloud.curvatures) exceeds this are left out of the smooth
    /// regions (PCL's setCurvatureThreshold).
    float curvature_threshold = 0.03f;
    /// Region growing: neighbours closer than this [m] (PCL's setClusterTolerance) ...
    float cluster_tolerance = 0.015f;
    /// ... whose normals differ by less than this [rad] join a region (PCL's
    /// setEPSAngleThreshold).
    float eps_angle = 0.125f;
    /// Regions with fewer points are dropped; fewer low-curvature points than this give no
    /// regions at all (PCL's setMinPoints).
    int min_points = 50;
    /// Radius [m] of the normals recomputed on the low-curvature points for region growing
    /// (PCL's setRadiusNormals).
    float normal_radius = 0.015f;
    /// Scale bins by the number of points (VfhParams::normalize_bins). Off by default: the
    /// scale-dependent CVFH of the paper (PCL's setNormalizeBins(false)).
    bool normalize_bins = false;
    int threads = 0;  ///< 0 = default (see set_default_threads); results never depend on it
};

/// What compute_cvfh found: one 308-bin descriptor (name `vfh`, as PCL's VFHSignature308) per
/// smooth region, with the region's centroid, mean normal and points.
struct CvfhResult {
    Descriptors descriptors;                 ///< one row per region
    std::vector<Eigen::Vector3f> centroids;  ///< per row [m] (PCL's getCentroidClusters)
    std::vector<Eigen::Vector3f> normals;    ///< per row, unit (getCentroidNormalClusters)
    std::vector<Indices> regions;            ///< per row, indices into the cloud (ascending)
    std::size_t invalid = 0;                 ///< NaN rows (see compute_cvfh)
};

/// CVFH of the cluster `indices` of `cloud` (all points when empty); needs normals and
/// curvatures (compute_normals gives both).
///
/// As pcl::CVFHEstimation: the points with curvature <= curvature_threshold get new normals
/// (radius normal_radius among themselves, facing the origin) and are grown into regions:
/// neighbours within cluster_tolerance join when acos(n_a . n_b) < eps_angle (the connected
/// components of that graph), regions of at least min_points are kept, in the order of their
/// first point. Each region gives its centroid c_r and normalised mean normal n_r (of the new
/// normals), and its row is the VFH of the whole cluster about (c_r, n_r) with normalised
/// distances and the size component (VfhParams with centroid, normal, normalize_distances and
/// size_component set). With no region, the single row is the VFH about the cluster's
/// centroid with the mean of its normals (regions[0] then holds every point).
/// The viewpoint is the origin (PCL's CVFH ignores its setViewPoint).
///
/// Only points with finite position and normal take part; fewer than 2 give one NaN row.
/// Results are identical for any thread count.
/// @throws InvalidArgument when the cloud lacks normals or curvatures, an index is out of
///         range, or a parameter is out of range (tolerance, radius and eps_angle finite and
///         > 0, min_points >= 1).
[[nodiscard]] CvfhResult compute_cvfh(const PointCloud& cloud, const CvfhParams& params = {},
                                      std::span<const int> indices = {});

/// Parameters of compute_our_cvfh (PCL's defaults).
struct OurCvfhParams {
    CvfhParams cvfh;  ///< region extraction (same meaning and defaults as CVFH)
    /// A region keeps only the points whose new normal is within eps_angle * refine_clusters
    /// of the region's mean normal (PCL's setRefineClusters; <= 0 means 1).
    float refine_clusters = 1.0f;
    /// When the two in-plane axes are about equally hard to disambiguate (ratio of their
    /// disambiguation factors above this), both are kept (PCL's setAxisRatio) ...
    float axis_ratio = 0.8f;
    /// ... and, if both factors exceed this, both signs of each too (PCL's setMinAxisValue).
    float min_axis_value = 0.925f;
};

/// What compute_our_cvfh found: one descriptor per semi-global reference frame (a region gives
/// 1, 2 or 4 of them).
struct OurCvfhResult {
    Descriptors descriptors;  ///< one row per frame (name `vfh`)
    /// Per row: the frame, mapping the cloud into it (PCL's getTransforms). As PCL, its axes are
    /// (x, x cross z, z), so its rotation part is a reflection (determinant -1).
    std::vector<Eigen::Matrix4f> transforms;
    std::vector<bool> valid_transforms;      ///< false for the VFH fallback row
    std::vector<Eigen::Vector3f> centroids;  ///< per region [m]
    std::vector<Eigen::Vector3f> normals;    ///< per region, unit
    std::vector<Indices> regions;            ///< per region (refined), indices into the cloud
    std::vector<int> region_axes;            ///< frames per region (PCL's getClusterAxes)
    std::size_t invalid = 0;
};

/// OUR-CVFH of the cluster `indices` of `cloud` (all points when empty), as
/// pcl::OURCVFHEstimation: CVFH's regions, refined (see refine_clusters); per region the VFH
/// about (c_r, n_r) (bins normalised by count only when cvfh.normalize_bins; no size
/// component), and per region the semi-global unique reference frames (SGURF) of the paper's
/// section 3: the weighted scatter of the region's points about c_r (weights max distance -
/// distance) after PCL's rotation of the view towards the z axis, its singular vectors
/// disambiguated by the sign of the projections of all points, z along n_r. For each frame the
/// cluster is transformed into it and an 8 x 13 shape distribution (octants with soft 1 cm
/// boundaries, 13 distance bins to the farthest point) replaces bins 135 to 238 of the region's
/// VFH — overwriting the size histogram and the first 59 viewpoint bins, exactly as PCL.
/// With no region, one VFH row about the centroid (valid_transforms false).
/// @throws InvalidArgument as compute_cvfh.
[[nodiscard]] OurCvfhResult compute_our_cvfh(const PointCloud& cloud,
                                             const OurCvfhParams& params = {},
                                             std::span<const int> indices = {});

}  // namespace pointkit
