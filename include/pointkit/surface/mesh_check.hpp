// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Topological and geometric checks of a triangle mesh: is it edge-manifold, closed (watertight),
/// consistently oriented; its connected components, Euler characteristic and genus, signed
/// volume and area. Used to verify every mesh the surface module produces, and by
/// `pointkit mesh-check`.

#include <cstddef>
#include <vector>

#include "pointkit/core/mesh.hpp"

namespace pointkit {

/// One connected component (triangles that share vertices).
struct MeshComponentInfo {
    std::size_t triangles = 0;
    std::size_t vertices = 0;        ///< referenced vertices
    std::size_t edges = 0;           ///< undirected edges
    std::size_t boundary_edges = 0;  ///< edges of exactly one triangle
    std::size_t boundary_loops = 0;  ///< connected groups of boundary edges
    long euler_characteristic = 0;   ///< V - E + F
    /// (2 - chi - boundary_loops) / 2 for an edge-manifold, oriented component; -1 otherwise.
    long genus = -1;
    bool closed = false;  ///< every edge has exactly two triangles
    double volume = 0.0;  ///< signed volume [m^3] (meaningful when closed; > 0 when outward)
    double area = 0.0;    ///< [m^2]
};

/// What check_mesh() found.
struct MeshCheckResult {
    std::size_t vertices = 0;
    std::size_t triangles = 0;
    std::size_t unreferenced_vertices = 0;  ///< vertices no triangle uses
    std::size_t degenerate_triangles = 0;   ///< repeated vertex index or zero area
    std::size_t duplicate_triangles = 0;    ///< same three vertices as an earlier triangle
    std::size_t edges = 0;                  ///< undirected edges
    std::size_t boundary_edges = 0;         ///< edges of one triangle
    std::size_t non_manifold_edges = 0;     ///< edges of three or more triangles
    std::size_t inconsistent_edges = 0;     ///< two-triangle edges traversed the same way by both
    std::size_t non_manifold_vertices = 0;  ///< vertices whose triangles form several fans
    std::size_t boundary_loops = 0;
    bool edge_manifold = false;     ///< no edge has more than two triangles
    bool vertex_manifold = false;   ///< every vertex's triangles form one fan
    bool closed = false;            ///< no boundary edge (and edge-manifold)
    bool oriented = false;          ///< every two-triangle edge is traversed in opposite ways
    bool watertight = false;        ///< edge- and vertex-manifold, closed, oriented, no degenerates
    long euler_characteristic = 0;  ///< V - E + F over referenced vertices
    long genus = -1;                ///< sum of the components' genera (-1 if any is undefined)
    double volume = 0.0;            ///< signed volume [m^3], sum over components
    double area = 0.0;              ///< [m^2]
    std::vector<MeshComponentInfo> components;  ///< largest first (by triangles)
};

/// Checks `mesh` (which must be valid: Mesh::validate()). Linear in the size after one sort of
/// the edges. Volumes and areas are accumulated in double; the volume is the divergence-theorem
/// sum over triangles (exact for a closed mesh, origin-dependent otherwise).
/// @throws InvalidArgument when a triangle index is out of range.
[[nodiscard]] MeshCheckResult check_mesh(const Mesh& mesh);

}  // namespace pointkit
