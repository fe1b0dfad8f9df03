// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Triangle mesh.

#include <vector>

#include "pointkit/core/types.hpp"

namespace pointkit {

/// An indexed triangle mesh. Triangles are counter-clockwise seen from outside (right-hand rule
/// gives the outward normal). Optional per-vertex attributes are empty or vertices.size() long.
struct Mesh {
    std::vector<Eigen::Vector3f> vertices;  ///< [m]
    std::vector<Eigen::Vector3f> normals;   ///< per vertex
    std::vector<Color> colors;              ///< per vertex
    std::vector<Eigen::Vector3i> triangles;

    [[nodiscard]] std::size_t num_vertices() const { return vertices.size(); }
    [[nodiscard]] std::size_t num_triangles() const { return triangles.size(); }
    [[nodiscard]] bool empty() const { return triangles.empty(); }

    /// Throws InvalidArgument when an attribute has the wrong length or a triangle index is out
    /// of range.
    void validate() const;
};

}  // namespace pointkit
