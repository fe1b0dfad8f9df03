// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Hole filling: every boundary loop of an edge-manifold, consistently oriented mesh with at most
/// `max_boundary_edges` edges is closed by ear clipping in 3-D (no new vertices), the best ear
/// first: the one with the smallest opening angle among the convex ears with respect to the
/// hole's mean plane, never creating an edge the mesh already has. A loop that cannot be closed
/// that way is left open and counted.

#include <cstddef>
#include <limits>

#include "pointkit/core/mesh.hpp"

namespace pointkit {

/// Options of fill_holes().
struct HoleFillingParams {
    /// Loops with more boundary edges are left open (default: fill every hole).
    std::size_t max_boundary_edges = std::numeric_limits<std::size_t>::max();
};

/// What fill_holes() did.
struct HoleFillingResult {
    Mesh mesh;                        ///< input triangles followed by the new ones
    std::size_t holes_found = 0;      ///< boundary loops
    std::size_t holes_filled = 0;     ///< loops closed
    std::size_t holes_too_large = 0;  ///< loops left open because of max_boundary_edges
    std::size_t holes_failed = 0;     ///< loops left (partly) open: no valid ear
    std::size_t triangles_added = 0;
};

/// Fills the holes of `mesh`. Loops are traced by rotating around each boundary vertex through
/// its triangles, so loops that touch at a vertex are separate loops. The new triangles follow
/// the orientation of the triangles around the hole.
/// @throws InvalidArgument when the mesh is invalid (Mesh::validate()).
[[nodiscard]] HoleFillingResult fill_holes(const Mesh& mesh, const HoleFillingParams& params = {});

}  // namespace pointkit
