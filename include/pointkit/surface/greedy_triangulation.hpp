// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Greedy projection triangulation (Z. C. Marton, R. B. Rusu, M. Beetz, "On Fast Surface
/// Reconstruction Methods for Large and Noisy Datasets", ICRA 2009). The counterpart of
/// pcl::GreedyProjectionTriangulation: the same advancing-front state machine (free, fringe,
/// boundary and completed points; each fringe point's k nearest neighbours projected on its
/// tangent plane, pruned by distance, normal deviation and visibility across the front's edges,
/// then connected in angular order with the minimum/maximum angle rules), so the triangles are
/// PCL's. Differences (docs/surface.md): the neighbour lists are computed up front in parallel,
/// the triangles are ordered by the normals (PCL's consistent vertex ordering) and then made
/// consistent across shared edges, and points without a finite normal are skipped.

#include <cstddef>
#include <numbers>
#include <vector>

#include "pointkit/core/mesh.hpp"
#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/progress.hpp"

namespace pointkit {

/// Parameters of greedy_triangulation(). Names follow PCL's setters; angles in radians.
struct GreedyTriangulationParams {
    /// Neighbourhood search radius and maximum edge length [m] (PCL setSearchRadius; > 0).
    float search_radius = 0.025f;
    /// A neighbour is considered only within mu times the distance to the nearest neighbour
    /// (PCL setMu; > 0; 2.5-3 is typical), which adapts to the local density.
    float mu = 2.5f;
    int max_nearest_neighbors =
        100;  ///< neighbours searched per point (PCL setMaximumNearestNeighbors; >= 3)
    /// Neighbours whose normal deviates more than this from the point's are ignored
    /// (PCL setMaximumSurfaceAngle) [rad].
    float max_surface_angle = std::numbers::pi_v<float> / 4.0f;
    float min_angle =
        std::numbers::pi_v<float> / 18.0f;  ///< preferred minimum triangle angle [rad]
    float max_angle = 2.0f * std::numbers::pi_v<float> / 3.0f;  ///< maximum triangle angle [rad]
    /// True when the normals are consistently oriented (PCL setNormalConsistency); false treats
    /// n and -n alike when comparing normals.
    bool normal_consistency = false;
    /// Orders each triangle counter-clockwise about its first vertex's normal (PCL
    /// setConsistentVertexOrdering), then flips triangles so that every edge shared by two
    /// triangles is traversed in opposite directions (the majority orientation of each piece
    /// wins), removing the few triangles that cannot be made so and those beyond two on an
    /// edge: the mesh is edge-manifold and oriented. False keeps PCL's raw vertex order and
    /// every triangle.
    bool orient = true;
    int threads = 0;  ///< neighbour search only; 0 = default; never changes the result
    const ProgressCallback* progress = nullptr;  ///< optional; may cancel (throws Cancelled)
};

/// What happened to a point (PCL's GP3Type, getPointStates()).
enum class GreedyPointState : signed char {
    kNone = -1,      ///< skipped (non-finite), an isolated seed, or dropped between two gaps
    kFree = 0,       ///< never reached
    kFringe = 1,     ///< on the front when the algorithm stopped (does not happen)
    kBoundary = 2,   ///< on a boundary of the mesh
    kCompleted = 3,  ///< surrounded by triangles
};

/// What greedy_triangulation() produced.
struct GreedyTriangulationResult {
    /// Vertices: the usable points (finite position and normal) in cloud order, with their
    /// normals; `point_indices[v]` is vertex v's index in the cloud (identity for a clean cloud).
    Mesh mesh;
    std::vector<int> point_indices;
    std::vector<GreedyPointState> states;  ///< per vertex
    std::vector<int> parts;   ///< per vertex: connected part grown from one seed (PCL getPartIDs)
    std::size_t seeds = 0;    ///< parts started with a seed triangle
    std::size_t flipped = 0;  ///< triangles reversed by `orient` after normal ordering
    /// Triangles removed by `orient`: the third and later triangles of an edge (non-manifold
    /// edges), and those that could not be made consistent with a neighbour across a shared
    /// edge (where the front folded over itself); a handful per 100k.
    std::size_t removed_inconsistent = 0;
    /// Fringe points whose front neighbours were not among the k nearest (PCL's "Consider
    /// increasing nnn" warning): they became boundary points.
    std::size_t neighbor_overflows = 0;
};

/// Triangulates `cloud` (positions and normals; the normals should be unit length) greedily.
/// The triangulation is sequential; only the neighbour search is parallel, so the result is
/// identical for any thread count. An empty cloud or fewer than 3 usable points give an empty
/// mesh.
/// @throws InvalidArgument when the cloud has no normals or a parameter is out of range
///         (naming it and its value).
[[nodiscard]] GreedyTriangulationResult greedy_triangulation(
    const PointCloud& cloud, const GreedyTriangulationParams& params = {});

}  // namespace pointkit
