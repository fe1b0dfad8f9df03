// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Reading and writing clouds, meshes and descriptors by file extension (case-insensitive).
///
/// Clouds: `.pcd` (v0.5-v0.7, ascii / binary / binary_compressed) and `.ply` (ascii, binary LE/BE).
/// Meshes: `.ply`, `.off`, `.obj`, `.stl`. Every writer is atomic (temporary file + rename, see
/// atomic_file.hpp): on error the target is untouched. Readers throw IoError when a file cannot be
/// opened or read and ParseError (one line naming the file and the problem) when its contents are
/// malformed; they never allocate more than a small multiple of the file size.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "pointkit/core/descriptors.hpp"
#include "pointkit/core/mesh.hpp"
#include "pointkit/core/point_cloud.hpp"

namespace pointkit {

/// PCD `DATA` encodings.
enum class PcdEncoding { kAscii, kBinary, kBinaryCompressed };

/// Options of write_point_cloud().
struct CloudWriteOptions {
    PcdEncoding pcd_encoding = PcdEncoding::kBinary;  ///< used for .pcd
    bool ply_binary = true;  ///< .ply: binary_little_endian when true, ascii when false
};

/// Reads a point cloud from a `.pcd` or `.ply` file (chosen by extension, case-insensitive).
/// A PLY file gives its `vertex` element (faces are ignored). Throws IoError / ParseError.
[[nodiscard]] PointCloud read_point_cloud(const std::filesystem::path& path);

/// Writes `cloud` as `.pcd` or `.ply` (by extension). Validates the cloud first (InvalidArgument)
/// and writes atomically.
void write_point_cloud(const std::filesystem::path& path, const PointCloud& cloud,
                       const CloudWriteOptions& options = {});

/// Reads a triangle mesh from `.ply`, `.off`, `.obj` or `.stl` (polygons are fan-triangulated).
[[nodiscard]] Mesh read_mesh(const std::filesystem::path& path);

/// Options of write_mesh().
struct MeshWriteOptions {
    bool binary = true;  ///< PLY and STL: binary (little endian) when true; OFF and OBJ are text
};

/// Writes `mesh` as `.ply`, `.off`, `.obj` or `.stl` (by extension), atomically. Validates first.
void write_mesh(const std::filesystem::path& path, const Mesh& mesh,
                const MeshWriteOptions& options = {});

/// One field of a cloud file as stored (PCD FIELDS/TYPE/SIZE/COUNT, or a PLY vertex property).
struct FieldInfo {
    std::string name;
    ScalarType type;
    int count;  ///< PCD COUNT; 1 for PLY properties
};

/// What a cloud file's header says, without reading its data.
struct CloudFileInfo {
    std::string format;    ///< "pcd" or "ply"
    std::string encoding;  ///< as written in the file: "ascii", "binary", "binary_compressed",
                           ///< "binary_little_endian", "binary_big_endian"
    std::vector<FieldInfo> fields;  ///< exactly as stored, padding `_` fields included
    std::size_t points;
    uint32_t width;                         ///< PLY: number of vertices
    uint32_t height;                        ///< PLY: 1
    Eigen::Vector3f sensor_origin;          ///< PCD VIEWPOINT translation (zero for PLY)
    Eigen::Quaternionf sensor_orientation;  ///< PCD VIEWPOINT rotation (identity for PLY)
};

/// Parses only the header of a `.pcd` or `.ply` file.
[[nodiscard]] CloudFileInfo inspect_cloud_file(const std::filesystem::path& path);

/// Reads descriptors from a PCD file such as PCL writes for pcl::FPFHSignature33, SHOT352,
/// PFHSignature125, VFHSignature308 or Histogram<N>.
///
/// Rule: the descriptor is the field with the largest COUNT (the first one on a tie), so SHOT352's
/// `shot` (352) wins over its `rf` (9) and a cloud's `x y z` never win over a histogram. The
/// result's name is that field's name and dim its count; one row per point; values converted to
/// float. Padding fields (`_`) are never chosen; a file without any other field throws ParseError.
[[nodiscard]] Descriptors read_descriptors(const std::filesystem::path& path);

/// Writes descriptors as a PCD file with PCL's layout for the descriptor name, so that
/// pcl::io::loadPCDFile<T> accepts it: "fpfh" (dim 33) → FPFHSignature33 `fpfh[33]`;
/// "pfh" (125) → PFHSignature125; "vfh" (308) → VFHSignature308; "shot" (352) → SHOT352,
/// `shot[352]` followed by `rf[9]` (written as zeros: Descriptors carry no frame);
/// "histogram" → Histogram<dim>. Any other name gives one float field of that name and
/// count dim. Throws InvalidArgument for a PCL name with the wrong dim or an empty name / dim < 1.
void write_descriptors(const std::filesystem::path& path, const Descriptors& d,
                       PcdEncoding encoding = PcdEncoding::kBinary);

}  // namespace pointkit
