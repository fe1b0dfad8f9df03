// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Subdivided icosahedra: the view sphere's camera layout and a closed test surface.

#include "pointkit/core/mesh.hpp"

namespace pointkit {

/// A regular icosahedron subdivided `level` times (each triangle split into four at its edge
/// midpoints, new vertices pushed onto the sphere): 20 * 4^level triangles and
/// 10 * 4^level + 2 vertices, all at distance `radius` from `center`, counter-clockwise seen from
/// outside, with outward unit vertex normals. Level 0 is the icosahedron itself.
/// @throws InvalidArgument for level outside [0, 10] or radius not finite and > 0.
[[nodiscard]] Mesh make_icosphere(int level, float radius = 1.0f,
                                  const Eigen::Vector3f& center = Eigen::Vector3f::Zero());

}  // namespace pointkit
