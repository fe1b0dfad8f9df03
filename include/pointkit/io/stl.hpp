// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// STL meshes, ascii and binary. A file is binary when its size is exactly 84 + 50 * (triangle
/// count in bytes 80-83), even if it starts with "solid" (many exporters write that); otherwise
/// it must be ascii. Bit-identical vertices are merged on read so the mesh is indexed; facet
/// normals are ignored on read and recomputed on write. STL has no vertex attributes.

#include <filesystem>
#include <string>
#include <string_view>

#include "pointkit/core/mesh.hpp"

namespace pointkit {

/// Reads an STL file.
[[nodiscard]] Mesh read_stl(const std::filesystem::path& path);
/// Same from memory; `name` is used in error messages.
[[nodiscard]] Mesh read_stl_from_memory(std::string_view bytes, std::string_view name = "<memory>");
/// Writes an STL file, binary or ascii (validates first; atomic).
void write_stl(const std::filesystem::path& path, const Mesh& mesh, bool binary = true);
/// The bytes write_stl() would write.
[[nodiscard]] std::string write_stl_to_memory(const Mesh& mesh, bool binary = true);

}  // namespace pointkit
