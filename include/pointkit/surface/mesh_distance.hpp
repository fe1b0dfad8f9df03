// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Quality metrics: Chamfer and Hausdorff distances between a mesh and a cloud, two meshes or two
/// point sets. A mesh is represented by its vertices plus, when `sample_spacing` > 0, points
/// sampled on every triangle on a barycentric lattice of about that spacing (deterministic), so
/// distances to a mesh approach point-to-surface distances as the spacing shrinks. Each
/// direction's nearest neighbours come from a k-d tree over the other set.

#include <cstddef>
#include <span>
#include <vector>

#include "pointkit/core/mesh.hpp"
#include "pointkit/core/point_cloud.hpp"

namespace pointkit {

/// Options of the distance functions.
struct MeshDistanceParams {
    double sample_spacing = 0.0;  ///< [m]; 0 = a mesh is its vertices only
    int threads = 0;              ///< 0 = default; never changes the result
};

/// Distances from every point of one set to the nearest point of the other.
struct DistanceStats {
    std::size_t count = 0;  ///< finite points measured
    double mean = 0.0;      ///< [m]
    double rms = 0.0;       ///< [m]
    double max = 0.0;       ///< [m] (the one-sided Hausdorff distance)
};

/// Both directions and their combinations.
struct ChamferResult {
    DistanceStats a_to_b;
    DistanceStats b_to_a;
    double chamfer = 0.0;    ///< (a_to_b.mean + b_to_a.mean) / 2 [m]
    double hausdorff = 0.0;  ///< max(a_to_b.max, b_to_a.max) [m]
};

/// One-sided distances from each finite point of `from` to its nearest finite point of `to`.
/// An empty `to` gives count 0.
[[nodiscard]] DistanceStats nearest_distances(std::span<const Eigen::Vector3f> from,
                                              std::span<const Eigen::Vector3f> to, int threads = 0);

/// The points standing for `mesh` (vertices, then lattice samples; see the file comment).
[[nodiscard]] std::vector<Eigen::Vector3f> mesh_sample_points(const Mesh& mesh,
                                                              double sample_spacing);

/// Mesh (a) against cloud (b).
[[nodiscard]] ChamferResult chamfer_distance(const Mesh& mesh, const PointCloud& cloud,
                                             const MeshDistanceParams& params = {});
/// Mesh against reference mesh.
[[nodiscard]] ChamferResult chamfer_distance(const Mesh& a, const Mesh& b,
                                             const MeshDistanceParams& params = {});
/// Cloud against cloud.
[[nodiscard]] ChamferResult chamfer_distance(const PointCloud& a, const PointCloud& b,
                                             const MeshDistanceParams& params = {});

}  // namespace pointkit
