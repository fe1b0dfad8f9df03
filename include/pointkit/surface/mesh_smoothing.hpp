// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Mesh smoothing with the umbrella (uniform) Laplacian: every vertex moves toward the mean of
/// its edge neighbours, p <- p + lambda (mean(q) - p), all vertices at once per step (Jacobi).
/// Laplacian smoothing shrinks the mesh; Taubin's lambda|mu filter (G. Taubin, "A Signal
/// Processing Approach to Fair Surface Design", SIGGRAPH 1995) alternates a shrinking step
/// (lambda > 0) and an inflating one (mu < -lambda) and keeps the volume. Open3D counterparts:
/// TriangleMesh::FilterSmoothLaplacian and FilterSmoothTaubin (same defaults).

#include "pointkit/core/mesh.hpp"

namespace pointkit {

/// Options of smooth_laplacian() and smooth_taubin().
struct MeshSmoothingParams {
    int iterations = 10;        ///< steps (Taubin: lambda/mu pairs)
    float lambda = 0.5f;        ///< shrinking step, in (0, 1]
    float mu = -0.53f;          ///< Taubin's inflating step, < -lambda (unused by smooth_laplacian)
    bool fix_boundary = false;  ///< boundary vertices (on an edge of one triangle) do not move
    int threads = 0;            ///< 0 = default; never changes the result
};

/// Umbrella-Laplacian smoothing. Vertices without neighbours stay; normals, when present, are
/// recomputed (area-weighted). @throws InvalidArgument on an invalid mesh or parameter.
[[nodiscard]] Mesh smooth_laplacian(const Mesh& mesh, const MeshSmoothingParams& params = {});

/// Taubin lambda|mu smoothing (each iteration one lambda step then one mu step).
/// @throws InvalidArgument on an invalid mesh or parameter.
[[nodiscard]] Mesh smooth_taubin(const Mesh& mesh, const MeshSmoothingParams& params = {});

}  // namespace pointkit
