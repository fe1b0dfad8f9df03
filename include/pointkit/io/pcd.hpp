// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// PCD (Point Cloud Data, PCL's format) v0.7, also older v0.5/v0.6 headers without VIEWPOINT.
///
/// Field mapping on read: `x y z` → positions, `normal_x normal_y normal_z` → normals,
/// `curvature`, `intensity`, `label` → their attributes, `rgb` (F4 or U4) and `rgba` (U4) →
/// colors (PCL's packing 0xAARRGGBB, alpha kept), `_` padding dropped, anything else (or a known
/// name with COUNT != 1) → PointCloud::extra_fields with its type and count. Missing x/y/z are NaN.
/// On write colors become `rgb` F4 with the same bit pattern (as pcl::PointXYZRGB) in binary and
/// binary_compressed; in ascii `rgb` is declared U4 and written as its uint32 bit pattern, as PCL
/// 1.13's own writer does (its ascii reader parses F fields as float text, which cannot carry the
/// colours whose pattern is a NaN). An ascii F4 `rgb` holding a plain integer is read as those
/// bits. ASCII values use the shortest representation that round-trips (`nan` for NaN).
///
/// binary_compressed (PCL's layout): after the header, uint32 compressed size, uint32 uncompressed
/// size (little endian), then LZF data that decompresses to the fields one after the other
/// (field-major: all points' values of field 0, then field 1, ...).

#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>

#include "pointkit/io/point_cloud_io.hpp"

namespace pointkit {

/// A parsed PCD header.
struct PcdHeader {
    std::string version;            ///< as written, e.g. "0.7" or ".5"
    std::vector<FieldInfo> fields;  ///< as stored, `_` included
    uint32_t width = 0;
    uint32_t height = 1;
    std::size_t points = 0;
    Eigen::Vector3f sensor_origin = Eigen::Vector3f::Zero();
    Eigen::Quaternionf sensor_orientation = Eigen::Quaternionf::Identity();
    PcdEncoding encoding = PcdEncoding::kAscii;
    std::size_t data_offset = 0;  ///< byte offset of the first data byte
};

/// Parses the header at the start of `bytes`. `name` prefixes error messages (ParseError).
[[nodiscard]] PcdHeader parse_pcd_header(std::string_view bytes, std::string_view name);

/// Reads a PCD file (any encoding).
[[nodiscard]] PointCloud read_pcd(const std::filesystem::path& path);

/// Parses PCD bytes from memory; `name` is used in error messages.
[[nodiscard]] PointCloud read_pcd_from_memory(std::string_view bytes,
                                              std::string_view name = "<memory>");

/// Writes `cloud` as PCD (validates first; atomic).
void write_pcd(const std::filesystem::path& path, const PointCloud& cloud,
               PcdEncoding encoding = PcdEncoding::kBinary);

/// The bytes write_pcd() would write.
[[nodiscard]] std::string write_pcd_to_memory(const PointCloud& cloud,
                                              PcdEncoding encoding = PcdEncoding::kBinary);

/// Descriptors from PCD bytes (rule: see read_descriptors()).
[[nodiscard]] Descriptors read_pcd_descriptors_from_memory(std::string_view bytes,
                                                           std::string_view name = "<memory>");

/// The bytes write_descriptors() would write.
[[nodiscard]] std::string write_pcd_descriptors_to_memory(
    const Descriptors& d, PcdEncoding encoding = PcdEncoding::kBinary);

}  // namespace pointkit
