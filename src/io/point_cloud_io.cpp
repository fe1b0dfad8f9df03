// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/io/point_cloud_io.hpp"

#include <fstream>
#include <string>

#include "io/detail/common.hpp"
#include "pointkit/io/atomic_file.hpp"
#include "pointkit/io/obj.hpp"
#include "pointkit/io/off.hpp"
#include "pointkit/io/pcd.hpp"
#include "pointkit/io/ply.hpp"
#include "pointkit/io/stl.hpp"

namespace pointkit {

namespace {

[[noreturn]] void unsupported(const std::filesystem::path& path, const char* what,
                              const char* supported) {
    throw InvalidArgument(path.string() + ": unsupported " + what + " extension '" +
                          path.extension().string() + "' (supported: " + supported + ")");
}

// The first bytes of a file, enough for any sane header; the whole file when it is small.
std::string read_prefix(const std::filesystem::path& path, std::size_t limit) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return io_detail::read_file(path);  // throws the right IoError
    std::string data(limit, '\0');
    in.read(data.data(), static_cast<std::streamsize>(limit));
    data.resize(static_cast<std::size_t>(in.gcount()));
    return data;
}

}  // namespace

PointCloud read_point_cloud(const std::filesystem::path& path) {
    const std::string ext = io_detail::extension_of(path);
    if (ext == "pcd") return read_pcd(path);
    if (ext == "ply") return read_ply(path);
    unsupported(path, "point cloud", ".pcd, .ply");
}

void write_point_cloud(const std::filesystem::path& path, const PointCloud& cloud,
                       const CloudWriteOptions& options) {
    const std::string ext = io_detail::extension_of(path);
    if (ext == "pcd") return write_pcd(path, cloud, options.pcd_encoding);
    if (ext == "ply")
        return write_ply(
            path, cloud,
            options.ply_binary ? PlyEncoding::kBinaryLittleEndian : PlyEncoding::kAscii);
    unsupported(path, "point cloud", ".pcd, .ply");
}

Mesh read_mesh(const std::filesystem::path& path) {
    const std::string ext = io_detail::extension_of(path);
    if (ext == "ply") return read_ply_mesh(path);
    if (ext == "off") return read_off(path);
    if (ext == "obj") return read_obj(path);
    if (ext == "stl") return read_stl(path);
    unsupported(path, "mesh", ".ply, .off, .obj, .stl");
}

void write_mesh(const std::filesystem::path& path, const Mesh& mesh,
                const MeshWriteOptions& options) {
    const std::string ext = io_detail::extension_of(path);
    if (ext == "ply")
        return write_ply_mesh(
            path, mesh, options.binary ? PlyEncoding::kBinaryLittleEndian : PlyEncoding::kAscii);
    if (ext == "off") return write_off(path, mesh);
    if (ext == "obj") return write_obj(path, mesh);
    if (ext == "stl") return write_stl(path, mesh, options.binary);
    unsupported(path, "mesh", ".ply, .off, .obj, .stl");
}

CloudFileInfo inspect_cloud_file(const std::filesystem::path& path) {
    const std::string ext = io_detail::extension_of(path);
    if (ext != "pcd" && ext != "ply") unsupported(path, "point cloud", ".pcd, .ply");
    const std::string name = io_detail::display_name(path);
    constexpr std::size_t kHeaderPrefix = 1 << 20;
    std::string bytes = read_prefix(path, kHeaderPrefix);
    auto parse = [&](const std::string& b) {
        if (ext == "ply") return inspect_ply_from_memory(b, name);
        const PcdHeader h = parse_pcd_header(b, name);
        const char* enc = h.encoding == PcdEncoding::kAscii    ? "ascii"
                          : h.encoding == PcdEncoding::kBinary ? "binary"
                                                               : "binary_compressed";
        return CloudFileInfo{"pcd",   enc,      h.fields,        h.points,
                             h.width, h.height, h.sensor_origin, h.sensor_orientation};
    };
    if (bytes.size() < kHeaderPrefix) return parse(bytes);
    try {
        return parse(bytes);
    } catch (const ParseError&) {
        return parse(io_detail::read_file(path));  // a header longer than the prefix
    }
}

Descriptors read_descriptors(const std::filesystem::path& path) {
    return read_pcd_descriptors_from_memory(io_detail::read_file(path),
                                            io_detail::display_name(path));
}

void write_descriptors(const std::filesystem::path& path, const Descriptors& d,
                       PcdEncoding encoding) {
    write_file_atomically(path, write_pcd_descriptors_to_memory(d, encoding));
}

}  // namespace pointkit
