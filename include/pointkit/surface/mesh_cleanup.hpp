// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Basic mesh processing: removal of degenerate triangles, unreferenced vertices and small
/// connected components, consistent orientation, splitting of non-manifold vertices and
/// area-weighted vertex normals. Every function returns a new mesh (vertex attributes follow
/// their vertices) and keeps the order of what it keeps, so results are deterministic.

#include <cstddef>

#include "pointkit/core/mesh.hpp"

namespace pointkit {

/// Options of remove_degenerate_triangles().
struct DegenerateTriangleParams {
    double min_area = 0.0;          ///< triangles with area <= this are removed [m^2]
    bool remove_duplicates = true;  ///< also remove triangles with the same vertex set as an
                                    ///< earlier one (whatever their orientation)
};

/// Removes triangles with a repeated vertex index, area <= `min_area`, and (optionally)
/// duplicates. Vertices are kept (see remove_unreferenced_vertices()).
/// `removed` (optional) receives the number of triangles removed.
[[nodiscard]] Mesh remove_degenerate_triangles(const Mesh& mesh,
                                               const DegenerateTriangleParams& params = {},
                                               std::size_t* removed = nullptr);

/// Drops vertices no triangle uses and renumbers the triangles.
[[nodiscard]] Mesh remove_unreferenced_vertices(const Mesh& mesh);

/// Options of remove_small_components().
struct SmallComponentParams {
    std::size_t min_triangles = 0;  ///< components with fewer triangles are removed
    /// Components whose area is below this fraction of the largest component's area are removed.
    double min_area_fraction = 0.0;
    bool keep_largest_only = false;  ///< keep only the component with the most triangles
};

/// Removes connected components (triangles sharing vertices) that are too small, then the
/// vertices they leave unreferenced. `removed` (optional) receives the number of components
/// removed.
[[nodiscard]] Mesh remove_small_components(const Mesh& mesh, const SmallComponentParams& params,
                                           std::size_t* removed = nullptr);

/// What orient_consistently() did.
struct OrientationResult {
    Mesh mesh;
    std::size_t flipped = 0;  ///< triangles whose vertex order was reversed
    bool orientable = true;   ///< false when some edge could not be made consistent
                              ///< (Moebius-like component or non-manifold edges)
};

/// Makes the triangles of every edge-connected component traverse their shared edges in
/// opposite directions (breadth-first from the component's first triangle, across edges with
/// exactly two triangles), then flips each closed component whose signed volume is negative so
/// that its normals point outward. Open components keep the orientation of the majority of
/// their original triangles.
[[nodiscard]] OrientationResult orient_consistently(const Mesh& mesh);

/// Duplicates every vertex whose triangles form more than one fan (a "bow tie"), one copy per
/// fan, so that each vertex is manifold. Needs an edge-manifold mesh (other edges are treated
/// as boundaries). `split` (optional) receives the number of vertices added.
[[nodiscard]] Mesh split_non_manifold_vertices(const Mesh& mesh, std::size_t* split = nullptr);

/// Area-weighted vertex normals (sum of the incident triangles' cross products, normalised);
/// vertices without a non-degenerate triangle get (0, 0, 0). Returns `mesh` with `normals` set.
[[nodiscard]] Mesh with_vertex_normals(const Mesh& mesh);

}  // namespace pointkit
