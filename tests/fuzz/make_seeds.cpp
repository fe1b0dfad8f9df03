// SPDX-License-Identifier: BSD-3-Clause
// Writes a small seed corpus for the fuzzers from generated clouds and meshes:
// <dir>/pcd, <dir>/ply, <dir>/mesh, and model libraries in <dir>/pkdb. No shared data needed.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <string>

#include "pointkit/io/obj.hpp"
#include "pointkit/io/off.hpp"
#include "pointkit/io/pcd.hpp"
#include "pointkit/io/ply.hpp"
#include "pointkit/io/stl.hpp"
#include "pointkit/recognition/model_library.hpp"

namespace pk = pointkit;

namespace {

void put(const std::filesystem::path& p, const std::string& bytes) {
    std::ofstream(p, std::ios::binary) << bytes;
}

pk::PointCloud make_cloud(std::size_t n, bool full) {
    pk::PointCloud c;
    for (std::size_t i = 0; i < n; ++i) {
        const float t = static_cast<float>(i);
        c.positions.emplace_back(std::sin(t), std::cos(t), t * 0.01f);
        if (!full) continue;
        c.normals.emplace_back(0.0f, 0.0f, 1.0f);
        c.colors.push_back(pk::Color{static_cast<uint8_t>(i), 2, 3, 255});
        c.intensities.push_back(t);
        c.labels.push_back(static_cast<uint32_t>(i));
    }
    if (full) {
        c.positions[1] = Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
        c.extra_fields.push_back(
            {"range", pk::ScalarType::kUint16, 2, std::vector<double>(2 * n, 7.0)});
        c.extra_fields.push_back({"d", pk::ScalarType::kFloat64, 1, std::vector<double>(n, 0.5)});
    }
    c.width = static_cast<uint32_t>(n);
    return c;
}

/// Model libraries: empty, and one small cloud model (a few key points) with a global set.
void write_library_seeds(const std::filesystem::path& dir) {
    const auto save = [&](const pk::ModelLibrary& lib, const char* name) {
        const auto b = lib.bytes();
        put(dir / name, std::string(reinterpret_cast<const char*>(b.data()), b.size()));
    };
    save(pk::ModelLibrary{}, "empty.pkdb");
    pk::PointCloud c;
    for (int i = 0; i < 20; ++i) {
        for (int j = 0; j < 20; ++j) {
            const float x = 0.004f * static_cast<float>(i);
            const float y = 0.004f * static_cast<float>(j);
            c.positions.emplace_back(x, y, 0.02f * std::sin(40.0f * x) * std::cos(30.0f * y));
        }
    }
    c.width = static_cast<uint32_t>(c.size());
    pk::LocalTrainingParams tp;
    tp.pipeline.model_keypoint_radius = 0.03f;
    tp.pipeline.descriptor_radius = 0.03f;
    pk::ModelLibraryBuilder b(tp);
    b.add_cloud(c, "patch", "patch.pcd");
    pk::Descriptors vfh("vfh", 8, 2);
    vfh.data.assign(vfh.data.size(), 0.5f);
    b.set_global_descriptors(0, "vfh", vfh);
    save(b.build(), "patch.pkdb");
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 2) {
        std::cerr << "usage: make_seeds <corpus dir>\n";
        return 2;
    }
    const std::filesystem::path root = argv[1];
    for (const char* d : {"pcd", "ply", "mesh", "pkdb"})
        std::filesystem::create_directories(root / d);
    int k = 0;
    for (bool full : {false, true}) {
        const auto c = make_cloud(full ? 8 : 4, full);
        for (auto e : {pk::PcdEncoding::kAscii, pk::PcdEncoding::kBinary,
                       pk::PcdEncoding::kBinaryCompressed})
            put(root / "pcd" / ("seed" + std::to_string(k++) + ".pcd"),
                pk::write_pcd_to_memory(c, e));
        for (auto e : {pk::PlyEncoding::kAscii, pk::PlyEncoding::kBinaryLittleEndian,
                       pk::PlyEncoding::kBinaryBigEndian})
            put(root / "ply" / ("seed" + std::to_string(k++) + ".ply"),
                pk::write_ply_to_memory(c, e));
    }
    pk::Descriptors d("fpfh", 33, 2);
    put(root / "pcd" / "fpfh.pcd", pk::write_pcd_descriptors_to_memory(d, pk::PcdEncoding::kAscii));
    pk::Mesh m;
    m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    m.triangles = {{0, 1, 2}, {0, 1, 3}, {1, 2, 3}};
    for (auto e : {pk::PlyEncoding::kAscii, pk::PlyEncoding::kBinaryLittleEndian,
                   pk::PlyEncoding::kBinaryBigEndian})
        put(root / "ply" / ("mesh" + std::to_string(k++) + ".ply"),
            pk::write_ply_mesh_to_memory(m, e));
    put(root / "mesh" / "m.off", pk::write_off_to_memory(m));
    put(root / "mesh" / "m.obj", pk::write_obj_to_memory(m) + "f 1/1/1 -1//1 2 3\nvn 0 0 1\n");
    put(root / "mesh" / "m.stl", pk::write_stl_to_memory(m, true));
    put(root / "mesh" / "ma.stl", pk::write_stl_to_memory(m, false));
    m.colors.assign(4, pk::Color{1, 2, 3, 4});
    m.normals.assign(4, Eigen::Vector3f(0, 0, 1));
    put(root / "mesh" / "cn.off", pk::write_off_to_memory(m));
    put(root / "mesh" / "cn.obj", pk::write_obj_to_memory(m));
    write_library_seeds(root / "pkdb");
    return 0;
}
