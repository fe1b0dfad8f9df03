// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// OFF (Geomview Object File Format) meshes: `OFF`, `COFF` (vertex colours, 0-255 integers or
/// 0-1 floats), `NOFF` (vertex normals) and `CNOFF`/`NCOFF` (normals then colours, Geomview's
/// order). Per-face colours and extra tokens are ignored; polygons are fan-triangulated.
/// Written as text (OFF, COFF, NOFF or CNOFF depending on the attributes present).

#include <filesystem>
#include <string>
#include <string_view>

#include "pointkit/core/mesh.hpp"

namespace pointkit {

/// Reads an OFF file.
[[nodiscard]] Mesh read_off(const std::filesystem::path& path);
/// Same from memory; `name` is used in error messages.
[[nodiscard]] Mesh read_off_from_memory(std::string_view bytes, std::string_view name = "<memory>");
/// Writes an OFF file (validates first; atomic).
void write_off(const std::filesystem::path& path, const Mesh& mesh);
/// The bytes write_off() would write.
[[nodiscard]] std::string write_off_to_memory(const Mesh& mesh);

}  // namespace pointkit
