// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Wavefront OBJ meshes: `v x y z [r g b]` (colours in [0, 1]), `vn`, and `f` with `v`, `v/vt`,
/// `v//vn` or `v/vt/vn` references (1-based, negative = relative to the end); polygons are
/// fan-triangulated. A vertex's normal is the `vn` of the last face corner that names it.
/// Texture coordinates, groups, materials, lines and points are ignored.

#include <filesystem>
#include <string>
#include <string_view>

#include "pointkit/core/mesh.hpp"

namespace pointkit {

/// Reads an OBJ file.
[[nodiscard]] Mesh read_obj(const std::filesystem::path& path);
/// Same from memory; `name` is used in error messages.
[[nodiscard]] Mesh read_obj_from_memory(std::string_view bytes, std::string_view name = "<memory>");
/// Writes an OBJ file (one `vn` per vertex when the mesh has normals; validates first; atomic).
void write_obj(const std::filesystem::path& path, const Mesh& mesh);
/// The bytes write_obj() would write.
[[nodiscard]] std::string write_obj_to_memory(const Mesh& mesh);

}  // namespace pointkit
