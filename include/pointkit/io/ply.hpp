// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// PLY (Stanford polygon format): ascii, binary_little_endian, binary_big_endian.
///
/// Vertex properties: `x y z` → positions; `nx ny nz` (or `normal_x ...`) → normals; `red green
/// blue [alpha]` (uchar, or float in [0, 1]) → colors; `intensity`, `curvature`, `label` → their
/// attributes; anything else → extra_fields (properties named `base_0 .. base_{k-1}` of one type
/// in a row become one extra field `base` of count k, which is how extra fields with count > 1
/// are written). The `face` element's list property `vertex_indices` (or `vertex_index`) gives
/// polygons, fan-triangulated. Other elements (e.g. `range_grid` in the Stanford scans),
/// comments and obj_info are skipped. PLY has no 64-bit integers: such extra fields are written
/// as double.

#include <filesystem>
#include <string>
#include <string_view>

#include "pointkit/io/point_cloud_io.hpp"

namespace pointkit {

/// PLY `format` line.
enum class PlyEncoding { kAscii, kBinaryLittleEndian, kBinaryBigEndian };

/// Reads the vertex element of a PLY file as a cloud.
[[nodiscard]] PointCloud read_ply(const std::filesystem::path& path);
/// Same from memory; `name` is used in error messages.
[[nodiscard]] PointCloud read_ply_from_memory(std::string_view bytes,
                                              std::string_view name = "<memory>");

/// Reads a PLY file as a mesh (vertices with normals/colors when present, triangles).
[[nodiscard]] Mesh read_ply_mesh(const std::filesystem::path& path);
/// Same from memory.
[[nodiscard]] Mesh read_ply_mesh_from_memory(std::string_view bytes,
                                             std::string_view name = "<memory>");

/// Header-only inspection of PLY bytes (the vertex element's properties).
[[nodiscard]] CloudFileInfo inspect_ply_from_memory(std::string_view bytes,
                                                    std::string_view name = "<memory>");

/// Writes a cloud as PLY (validates first; atomic).
void write_ply(const std::filesystem::path& path, const PointCloud& cloud,
               PlyEncoding encoding = PlyEncoding::kBinaryLittleEndian);
/// The bytes write_ply() would write.
[[nodiscard]] std::string write_ply_to_memory(
    const PointCloud& cloud, PlyEncoding encoding = PlyEncoding::kBinaryLittleEndian);

/// Writes a mesh as PLY: vertex x y z [nx ny nz] [red green blue alpha], face
/// `list uchar int vertex_indices` (validates first; atomic).
void write_ply_mesh(const std::filesystem::path& path, const Mesh& mesh,
                    PlyEncoding encoding = PlyEncoding::kBinaryLittleEndian);
/// The bytes write_ply_mesh() would write.
[[nodiscard]] std::string write_ply_mesh_to_memory(
    const Mesh& mesh, PlyEncoding encoding = PlyEncoding::kBinaryLittleEndian);

}  // namespace pointkit
