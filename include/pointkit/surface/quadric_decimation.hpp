// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Quadric error metric decimation (M. Garland, P. S. Heckbert, "Surface Simplification Using
/// Quadric Error Metrics", SIGGRAPH 1997): edges are collapsed cheapest first, the cost of an
/// edge being the sum of squared distances of its optimal contraction point to the planes of
/// the triangles around both ends (area-weighted quadrics, as Open3D's
/// SimplifyQuadricDecimation), with planes perpendicular to boundary edges added so that
/// boundaries stay in place. Unlike Open3D, collapses that would make the mesh non-manifold
/// (link condition) or flip a triangle around either end are refused, so an edge-manifold input
/// stays edge-manifold and a watertight one stays watertight.

#include <cstddef>
#include <limits>

#include "pointkit/core/mesh.hpp"
#include "pointkit/core/progress.hpp"

namespace pointkit {

/// Parameters of decimate_quadric().
struct QuadricDecimationParams {
    /// Stop when the mesh has at most this many triangles (Open3D
    /// target_number_of_triangles). 0 = use `target_ratio`. A collapse removes two triangles
    /// (one on a boundary), so the result may be one below the target, as in Open3D.
    std::size_t target_triangles = 0;
    /// Target as a fraction of the input's triangles, in (0, 1]; used when target_triangles is 0.
    double target_ratio = 0.0;
    /// Collapses costing more than this squared distance [m²·m² of area weight] are not made
    /// (Open3D maximum_error); infinity = no limit.
    double max_error = std::numeric_limits<double>::infinity();
    /// Weight of the boundary-edge planes relative to the triangle planes (Open3D
    /// boundary_weight; >= 0; larger keeps boundaries more rigidly).
    double boundary_weight = 1.0;
    const ProgressCallback* progress = nullptr;  ///< optional; may cancel (throws Cancelled)
};

/// What decimate_quadric() did.
struct QuadricDecimationResult {
    /// The decimated mesh: surviving vertices in input order (moved), triangles in input order.
    /// Vertex normals, when the input had them, are recomputed (area-weighted); colours are
    /// those of the surviving vertex.
    Mesh mesh;
    std::size_t collapses = 0;
    std::size_t refused_topology = 0;  ///< collapses refused by the link condition
    std::size_t refused_flip = 0;      ///< collapses refused because a triangle would flip
    double max_cost = 0.0;             ///< cost of the most expensive collapse made
    /// Whether the mesh reached `target_triangles` (false when no valid collapse was left or
    /// `max_error` stopped it).
    bool reached_target = false;
};

/// Decimates `mesh` (which must be valid: Mesh::validate()) to the target triangle count. The
/// collapses are sequential and ties are broken by vertex index, so the result is
/// deterministic. An empty mesh, or a target at or above the triangle count, returns the mesh
/// unchanged (less unreferenced vertices: none are removed).
/// @throws InvalidArgument when neither target is set, a parameter is out of range or the mesh
///         is invalid (naming the value).
[[nodiscard]] QuadricDecimationResult decimate_quadric(const Mesh& mesh,
                                                       const QuadricDecimationParams& params);

}  // namespace pointkit
