// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Tabletop object segmentation, the front end of the global recognition pipeline of Aldoma et
/// al., "Point Cloud Library: Three-Dimensional Object Recognition and 6 DoF Pose Estimation",
/// IEEE RAM 2012 (and Rusu et al., "Close-range Scene Segmentation and Reconstruction of 3D Point
/// Cloud Maps for Mobile Manipulation in Domestic Environments", IROS 2009): the dominant plane
/// by RANSAC (pcl::SACSegmentation with optimizeCoefficients), the points above it whose
/// projection falls inside the 2-D convex hull of the plane inliers (pcl::ConvexHull +
/// pcl::ExtractPolygonalPrismData), then Euclidean clusters of those
/// (pcl::EuclideanClusterExtraction).

#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <vector>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/progress.hpp"
#include "pointkit/segmentation/sample_consensus.hpp"

namespace pointkit {

/// Parameters of segment_tabletop. The defaults separate the mug of PCL's
/// table_scene_mug_stereo_textured.pcd (a stereo scan, about 1 m away) from its table.
struct TabletopParams {
    float plane_threshold = 0.01f;     ///< RANSAC inlier distance of the table plane [m]
    int plane_max_iterations = 1000;   ///< RANSAC hypotheses at most
    double plane_probability = 0.99;   ///< RANSAC early-stop probability
    uint64_t seed = 0;                 ///< RANSAC seed
    float min_height = 0.01f;          ///< object points are at least this far above the plane [m]
    float max_height = 0.5f;           ///< ... and at most this far [m]
    float cluster_tolerance = 0.015f;  ///< Euclidean clustering distance [m]
    int min_cluster_size = 100;        ///< smaller clusters are dropped
    int max_cluster_size = std::numeric_limits<int>::max();  ///< larger ones too
    /// "Above" is the side of the plane this point is on [m]; default: the cloud's
    /// sensor_origin (the camera looks down at the table).
    std::optional<Eigen::Vector3f> viewpoint = std::nullopt;
    int threads = 0;                             ///< 0 = default; results never depend on it
    const ProgressCallback* progress = nullptr;  ///< optional; may cancel (throws Cancelled)
};

/// What segment_tabletop found. All indices are into the input cloud.
struct TabletopResult {
    bool success = false;  ///< a plane was found (false: see plane.stop; nothing else filled)
    /// The table: plane.coefficients (a, b, c, d) oriented so that the viewpoint is on the
    /// positive side (a x + b y + c z + d > 0 above the table), plane.inliers its points.
    SacResult plane;
    Indices hull;                   ///< plane inliers on the 2-D convex hull, counter-clockwise
    Indices object_points;          ///< points above the plane and inside the hull (ascending)
    std::vector<Indices> clusters;  ///< Euclidean clusters of object_points, largest first
};

/// Segments the objects standing on the dominant plane of `cloud`. Non-finite points are
/// ignored. Results are identical for any thread count.
/// @throws InvalidArgument for bad parameters (named, with the value) or a cloud without
///         finite points.
[[nodiscard]] TabletopResult segment_tabletop(const PointCloud& cloud,
                                              const TabletopParams& params = {});

/// Convex hull of 2-D points by Andrew's monotone chain (Andrew, "Another efficient algorithm
/// for convex hulls in two dimensions", IPL 1979): positions in `points` of the hull vertices,
/// counter-clockwise, starting from the lowest-x (then lowest-y) point, without collinear
/// vertices. Fewer than 3 distinct points give the distinct ones.
[[nodiscard]] std::vector<int> convex_hull_2d(std::span<const Eigen::Vector2d> points);

}  // namespace pointkit
