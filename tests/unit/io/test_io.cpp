// SPDX-License-Identifier: BSD-3-Clause
// Round trips of generated clouds, meshes and descriptors through every format and encoding,
// atomic writes, header inspection and hand-written files in dialects other writers produce.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "io_test_util.hpp"
#include "param_names.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/io/atomic_file.hpp"
#include "pointkit/io/obj.hpp"
#include "pointkit/io/off.hpp"
#include "pointkit/io/pcd.hpp"
#include "pointkit/io/ply.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/io/stl.hpp"
#include "test_data.hpp"

namespace pk = pointkit;
namespace fs = std::filesystem;
using pk::testing::expect_same_cloud;
using pk::testing::expect_same_mesh;

namespace {

void write_text(const fs::path& p, const std::string& s) {
    std::ofstream out(p, std::ios::binary);
    out << s;
}

std::string slurp(const fs::path& p) {
    std::ifstream in(p, std::ios::binary | std::ios::ate);
    std::string s(static_cast<std::size_t>(in.tellg()), '\0');
    in.seekg(0);
    in.read(s.data(), static_cast<std::streamsize>(s.size()));
    return s;
}

class PcdRoundTrip : public ::testing::TestWithParam<pk::PcdEncoding> {};

TEST_P(PcdRoundTrip, FullCloudIsBitIdentical) {
    const auto cloud = pk::testing::make_full_cloud(203, 7);
    const auto bytes = pk::write_pcd_to_memory(cloud, GetParam());
    expect_same_cloud(cloud, pk::read_pcd_from_memory(bytes));
}

TEST_P(PcdRoundTrip, OrganizedCloudKeepsImageLayout) {
    const auto cloud = pk::testing::make_full_cloud(48, 11, /*organized=*/true);
    ASSERT_EQ(cloud.height, 4u);
    const auto back = pk::read_pcd_from_memory(pk::write_pcd_to_memory(cloud, GetParam()));
    expect_same_cloud(cloud, back);
    EXPECT_TRUE(back.is_organized());
}

TEST_P(PcdRoundTrip, PositionsOnlyAndEmpty) {
    pk::PointCloud c;
    c.positions = {{1.5f, -2.25f, 1e-7f}, {3.4028235e38f, -0.0f, 1.17549435e-38f}};
    c.width = 2;
    expect_same_cloud(c, pk::read_pcd_from_memory(pk::write_pcd_to_memory(c, GetParam())));
    pk::PointCloud empty;
    expect_same_cloud(empty, pk::read_pcd_from_memory(pk::write_pcd_to_memory(empty, GetParam())));
}

TEST_P(PcdRoundTrip, ThroughFileDispatcher) {
    const auto dir = pk::testing::temp_dir("pcd-rt");
    const auto path = dir / "Cloud.PCD";
    const auto cloud = pk::testing::make_full_cloud(50, 3);
    pk::write_point_cloud(path, cloud, {.pcd_encoding = GetParam()});
    expect_same_cloud(cloud, pk::read_point_cloud(path));
    fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Encodings, PcdRoundTrip,
                         ::testing::Values(pk::PcdEncoding::kAscii, pk::PcdEncoding::kBinary,
                                           pk::PcdEncoding::kBinaryCompressed),
                         pointkit::testing::ByEncoding{});

class PlyRoundTrip : public ::testing::TestWithParam<pk::PlyEncoding> {};

TEST_P(PlyRoundTrip, FullCloudIsBitIdentical) {
    const auto cloud = pk::testing::make_full_cloud(203, 5);
    const auto back = pk::read_ply_from_memory(pk::write_ply_to_memory(cloud, GetParam()));
    // PLY keeps no image layout or sensor pose, and stores 64-bit integers as double.
    expect_same_cloud(cloud, back, {.layout = false, .extra_types = false});
    EXPECT_EQ(back.find_extra("i32")->type, pk::ScalarType::kInt32);
    EXPECT_EQ(back.find_extra("u8")->count, 2);
}

TEST_P(PlyRoundTrip, MeshIsIdentical) {
    const auto mesh = pk::testing::make_mesh();
    expect_same_mesh(mesh,
                     pk::read_ply_mesh_from_memory(pk::write_ply_mesh_to_memory(mesh, GetParam())));
}

TEST_P(PlyRoundTrip, SkipsOtherElementsAndLists) {
    // A Stanford-scan-like file: vertices, then a range_grid element with lists, then faces.
    pk::PointCloud c;
    c.positions = {{1, 2, 3}, {4, 5, 6}, {7, 8, 9}, {0.5f, 0.25f, 0.125f}};
    c.width = 4;
    auto bytes = pk::write_ply_to_memory(c, GetParam());
    const auto end = bytes.find("end_header\n");
    std::string header = bytes.substr(0, end);
    const std::string body = bytes.substr(end + 11);
    const bool ascii = GetParam() == pk::PlyEncoding::kAscii;
    const bool be = GetParam() == pk::PlyEncoding::kBinaryBigEndian;
    header = "ply\ncomment hand-made\nobj_info num_cols 2\n" + header.substr(4);
    header += "element range_grid 3\nproperty list uchar int vertex_indices\n";
    header += "element face 2\nproperty uchar flags\nproperty list uchar int vertex_indices\n";
    std::string grid, faces;
    auto put_int = [&](std::string& s, int v) {
        if (ascii) {
            s += std::to_string(v) + " ";
            return;
        }
        unsigned char b[4];
        std::memcpy(b, &v, 4);
        if (be) std::swap(b[0], b[3]), std::swap(b[1], b[2]);
        s.append(reinterpret_cast<char*>(b), 4);
    };
    auto put_u8 = [&](std::string& s, int v) {
        if (ascii)
            s += std::to_string(v) + " ";
        else
            s += static_cast<char>(v);
    };
    put_u8(grid, 1), put_int(grid, 0), put_u8(grid, 0), put_u8(grid, 2), put_int(grid, 1),
        put_int(grid, 2);
    put_u8(faces, 9), put_u8(faces, 3), put_int(faces, 0), put_int(faces, 1), put_int(faces, 2);
    put_u8(faces, 9), put_u8(faces, 4), put_int(faces, 0), put_int(faces, 1), put_int(faces, 2),
        put_int(faces, 3);
    const std::string file = header + "end_header\n" + body + grid + faces;
    expect_same_cloud(c, pk::read_ply_from_memory(file), {.layout = false});
    const auto mesh = pk::read_ply_mesh_from_memory(file);
    ASSERT_EQ(mesh.triangles.size(), 3u);  // a triangle and a fanned quad
    EXPECT_EQ(mesh.triangles[2], Eigen::Vector3i(0, 2, 3));
}

INSTANTIATE_TEST_SUITE_P(Encodings, PlyRoundTrip,
                         ::testing::Values(pk::PlyEncoding::kAscii,
                                           pk::PlyEncoding::kBinaryLittleEndian,
                                           pk::PlyEncoding::kBinaryBigEndian),
                         pointkit::testing::ByEncoding{});

TEST(MeshRoundTrip, OffKeepsNormalsAndColours) {
    for (bool attributes : {false, true}) {
        const auto mesh = pk::testing::make_mesh(attributes);
        expect_same_mesh(mesh, pk::read_off_from_memory(pk::write_off_to_memory(mesh)));
    }
}

TEST(MeshRoundTrip, ObjKeepsNormalsAndColours) {
    for (bool attributes : {false, true}) {
        const auto mesh = pk::testing::make_mesh(attributes);
        expect_same_mesh(mesh, pk::read_obj_from_memory(pk::write_obj_to_memory(mesh)));
    }
}

TEST(MeshRoundTrip, StlAsciiAndBinaryMergeVertices) {
    const auto mesh = pk::testing::make_mesh(false);
    for (bool binary : {true, false}) {
        const auto back = pk::read_stl_from_memory(pk::write_stl_to_memory(mesh, binary));
        pk::testing::expect_same_geometry(mesh, back);
    }
}

TEST(MeshRoundTrip, AllFormatsThroughDispatcher) {
    const auto dir = pk::testing::temp_dir("mesh-rt");
    const auto mesh = pk::testing::make_mesh();
    for (const char* name : {"m.ply", "m.off", "m.obj", "m.stl"}) {
        for (bool binary : {true, false}) {
            pk::write_mesh(dir / name, mesh, {.binary = binary});
            const auto back = pk::read_mesh(dir / name);
            if (std::string(name) == "m.stl")
                pk::testing::expect_same_geometry(mesh, back);
            else
                expect_same_mesh(mesh, back);
        }
    }
    fs::remove_all(dir);
}

TEST(Stl, BinaryStartingWithSolidIsBinary) {
    auto bytes = pk::write_stl_to_memory(pk::testing::make_mesh(false), true);
    bytes.replace(0, 5, "solid");
    const auto back = pk::read_stl_from_memory(bytes);
    EXPECT_EQ(back.triangles.size(), 9u);
    EXPECT_EQ(back.vertices.size(), 7u);
}

TEST(Obj, FaceFormsNegativeIndicesAndPolygons) {
    const std::string obj =
        "# test\nmtllib x.mtl\no thing\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 1\n"
        "vn 0 0 1\nvn 0 0 -1\ng group\nusemtl m\ns off\n"
        "f 1/1/1 2/2/1 3/1/1 4/2/1\n"  // quad, v/vt/vn
        "f -4//2 -2//2 -1//2\n"        // negative, v//vn
        "f 1/1 2/2 3/1\nf 1 3 4\n";    // v/vt and v
    const auto m = pk::read_obj_from_memory(obj);
    ASSERT_EQ(m.vertices.size(), 4u);
    ASSERT_EQ(m.triangles.size(), 5u);
    EXPECT_EQ(m.triangles[0], Eigen::Vector3i(0, 1, 2));
    EXPECT_EQ(m.triangles[1], Eigen::Vector3i(0, 2, 3));
    EXPECT_EQ(m.triangles[2], Eigen::Vector3i(0, 2, 3));
    ASSERT_EQ(m.normals.size(), 4u);
    EXPECT_EQ(m.normals[0], Eigen::Vector3f(0, 0, -1));  // the last corner naming vertex 1 wins
    EXPECT_EQ(m.normals[1], Eigen::Vector3f(0, 0, 1));
    EXPECT_THROW((void)pk::read_obj_from_memory("v 0 0 0\nf 1 2 3\n"), pk::ParseError);
}

TEST(Off, VariantsAndComments) {
    const std::string coff =
        "COFF\n# comment\n4 2 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0\n1 1 0 0 0 255 128\n"
        "0 1 0 1.0 0.5 0.0\n4 0 1 2 3\n3 0 2 3 255 0 0\n";
    const auto m = pk::read_off_from_memory(coff);
    ASSERT_EQ(m.triangles.size(), 3u);
    ASSERT_EQ(m.colors.size(), 4u);
    EXPECT_EQ(m.colors[0], (pk::Color{255, 0, 0, 255}));
    EXPECT_EQ(m.colors[2], (pk::Color{0, 0, 255, 128}));
    EXPECT_EQ(m.colors[3], (pk::Color{255, 128, 0, 255}));
    const auto n = pk::read_off_from_memory("NOFF 1 0 0\n1 2 3 0 0 1\n");
    ASSERT_EQ(n.normals.size(), 1u);
    EXPECT_EQ(n.normals[0], Eigen::Vector3f(0, 0, 1));
}

TEST(Pcd, OldHeadersPaddingAndFloatRgb) {
    // v0.5 header without VIEWPOINT, `_` padding of COUNT 4, rgb as PCL wrote it before 1.7
    // (a float's text) and as PCL writes it now (the uint32 bit pattern).
    const std::string pcd =
        "# .PCD v.5 - Point Cloud Data file format\nVERSION .5\nFIELDS x y z _ rgb\n"
        "SIZE 4 4 4 1 4\nTYPE F F F U F\nCOUNT 1 1 1 4 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\n"
        "DATA ascii\n1 2 3 0 0 128 63 4278255360\n-1 nan 0.5 1 2 3 4 9.18340948e-41\n";
    const auto c = pk::read_pcd_from_memory(pcd);
    ASSERT_EQ(c.size(), 2u);
    EXPECT_TRUE(c.extra_fields.empty());
    EXPECT_EQ(c.colors[0], (pk::Color{0, 255, 0, 255}));
    EXPECT_EQ(c.colors[1], (pk::Color{0, 255, 255, 0}));  // 0x0000FFFF as a denormal float
    EXPECT_TRUE(std::isnan(c.positions[1].y()));
    const auto info = pk::read_pcd_from_memory(pcd);
    (void)info;
}

TEST(Pcd, RgbaU4AndKnownNameWithCountIsExtra) {
    pk::PointCloud c;
    c.positions = {{1, 2, 3}};
    c.colors = {pk::Color{10, 20, 30, 40}};
    c.extra_fields.push_back({"normal_x", pk::ScalarType::kFloat32, 2, {1.0, 2.0}});
    c.width = 1;
    // normal_x with COUNT 2 is not a normal component: it stays an extra field.
    const auto back = pk::read_pcd_from_memory(pk::write_pcd_to_memory(c, pk::PcdEncoding::kAscii));
    expect_same_cloud(c, back);
    const std::string rgba =
        "VERSION 0.7\nFIELDS x y z rgba\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\n"
        "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n0 0 0 4278190335\n";
    EXPECT_EQ(pk::read_pcd_from_memory(rgba).colors[0], (pk::Color{0, 0, 255, 255}));
}

TEST(Inspect, ReportsFieldsAsStored) {
    const auto dir = pk::testing::temp_dir("inspect");
    write_text(dir / "a.pcd",
               "VERSION .7\nFIELDS x y z _ fpfh\nSIZE 4 4 4 1 4\nTYPE F F F U F\nCOUNT 1 1 1 4 33\n"
               "WIDTH 640\nHEIGHT 480\nVIEWPOINT 1 2 3 0 1 0 0\nPOINTS 307200\nDATA binary\n");
    const auto info = pk::inspect_cloud_file(dir / "a.pcd");
    EXPECT_EQ(info.format, "pcd");
    EXPECT_EQ(info.encoding, "binary");
    ASSERT_EQ(info.fields.size(), 5u);
    EXPECT_EQ(info.fields[3].name, "_");
    EXPECT_EQ(info.fields[3].type, pk::ScalarType::kUint8);
    EXPECT_EQ(info.fields[3].count, 4);
    EXPECT_EQ(info.fields[4].count, 33);
    EXPECT_EQ(info.points, 307200u);
    EXPECT_EQ(info.width, 640u);
    EXPECT_EQ(info.height, 480u);
    EXPECT_EQ(info.sensor_origin, Eigen::Vector3f(1, 2, 3));
    EXPECT_EQ(info.sensor_orientation.coeffs(), Eigen::Quaternionf(0, 1, 0, 0).coeffs());
    pk::write_point_cloud(dir / "b.ply", pk::testing::make_full_cloud(10, 1),
                          {.ply_binary = false});
    const auto pinfo = pk::inspect_cloud_file(dir / "b.ply");
    EXPECT_EQ(pinfo.format, "ply");
    EXPECT_EQ(pinfo.encoding, "ascii");
    EXPECT_EQ(pinfo.points, 10u);
    EXPECT_EQ(pinfo.fields[0].name, "x");
    fs::remove_all(dir);
}

TEST(Descriptors, PclLayoutsRoundTrip) {
    std::vector<std::pair<std::string, int>> cases;
    for (const auto& l : pk::descriptor_layouts()) cases.emplace_back(l.name, l.dim ? l.dim : 17);
    cases.emplace_back("my_desc", 5);
    for (const auto& [name, dim] : cases) {
        SCOPED_TRACE(name);
        const pk::DescriptorLayout* layout = pk::find_descriptor_layout(name);
        pk::Descriptors d(name, dim, 9);
        for (std::size_t i = 0; i < d.data.size(); ++i) d.data[i] = static_cast<float>(i) * 0.37f;
        d.set_invalid(4);
        for (auto enc : {pk::PcdEncoding::kAscii, pk::PcdEncoding::kBinary,
                         pk::PcdEncoding::kBinaryCompressed}) {
            const auto bytes = pk::write_pcd_descriptors_to_memory(d, enc);
            const auto h = pk::parse_pcd_header(bytes, "d");
            if (layout != nullptr) {
                ASSERT_EQ(h.fields.size(), layout->fields.size() + (layout->frame ? 1u : 0u));
                for (std::size_t f = 0; f < layout->fields.size(); ++f) {
                    EXPECT_EQ(h.fields[f].name, layout->fields[f].name);
                    EXPECT_EQ(h.fields[f].count,
                              layout->fields[f].count ? layout->fields[f].count : dim);
                }
                if (layout->frame) {
                    EXPECT_EQ(h.fields.back().name, "rf");
                    EXPECT_EQ(h.fields.back().count, 9);
                }
            } else {
                ASSERT_EQ(h.fields.size(), 1u);
                EXPECT_EQ(h.fields[0].name, name);
                EXPECT_EQ(h.fields[0].count, dim);
            }
            const auto back = pk::read_pcd_descriptors_from_memory(bytes);
            EXPECT_EQ(back.name, name);
            ASSERT_EQ(back.dim, dim);
            ASSERT_EQ(back.rows(), 9u);
            EXPECT_EQ(back.count_invalid(), 1u);
            for (std::size_t i = 0; i < d.data.size(); ++i)
                ASSERT_TRUE(pk::testing::same_bits(d.data[i], back.data[i]) ||
                            (std::isnan(d.data[i]) && std::isnan(back.data[i])));
            // Without frames, `rf` is written as zeros and read back as such.
            if (layout != nullptr && layout->frame) {
                ASSERT_TRUE(back.has_frames());
                for (float v : back.frames) ASSERT_EQ(v, 0.0f);
            } else {
                EXPECT_TRUE(back.frames.empty());
            }
        }
    }
    EXPECT_THROW((void)pk::write_pcd_descriptors_to_memory(pk::Descriptors("fpfh", 32, 1)),
                 pk::InvalidArgument);
    EXPECT_THROW((void)pk::write_pcd_descriptors_to_memory(pk::Descriptors("shot_color", 352, 1)),
                 pk::InvalidArgument);
    EXPECT_THROW((void)pk::write_pcd_descriptors_to_memory(pk::Descriptors("rsd", 3, 1)),
                 pk::InvalidArgument);
}

TEST(Descriptors, FramesRoundTrip) {
    for (const char* name : {"shot", "shot_color", "3dsc", "usc", "my_desc"}) {
        SCOPED_TRACE(name);
        const pk::DescriptorLayout* layout = pk::find_descriptor_layout(name);
        pk::Descriptors d(name, layout ? layout->dim : 7, 5);
        for (std::size_t i = 0; i < d.data.size(); ++i) d.data[i] = static_cast<float>(i) * 0.5f;
        d.frames.resize(5 * 9);
        for (std::size_t i = 0; i < d.frames.size(); ++i)
            d.frames[i] = static_cast<float>(i) * 0.125f - 1.0f;
        d.frames[2 * 9 + 4] = std::numeric_limits<float>::quiet_NaN();
        for (auto enc : {pk::PcdEncoding::kAscii, pk::PcdEncoding::kBinary,
                         pk::PcdEncoding::kBinaryCompressed}) {
            const auto back =
                pk::read_pcd_descriptors_from_memory(pk::write_pcd_descriptors_to_memory(d, enc));
            EXPECT_EQ(back.name, name);
            ASSERT_TRUE(back.has_frames());
            for (std::size_t i = 0; i < d.frames.size(); ++i)
                ASSERT_TRUE(pk::testing::same_bits(d.frames[i], back.frames[i]) ||
                            (std::isnan(d.frames[i]) && std::isnan(back.frames[i])))
                    << i;
            for (std::size_t i = 0; i < d.data.size(); ++i) ASSERT_EQ(d.data[i], back.data[i]);
        }
    }
    pk::Descriptors fpfh("fpfh", 33, 2);
    fpfh.frames.resize(18);
    EXPECT_THROW((void)pk::write_pcd_descriptors_to_memory(fpfh), pk::InvalidArgument);
    pk::Descriptors shot("shot", 352, 2);
    shot.frames.resize(10);
    EXPECT_THROW((void)pk::write_pcd_descriptors_to_memory(shot), pk::InvalidArgument);
}

TEST(Descriptors, RsdIsTwoScalarFields) {
    pk::Descriptors d("rsd", 2, 3);
    d.data = {0.1f, 0.2f, 0.3f, 0.4f, 0.5f, 0.6f};
    const auto bytes = pk::write_pcd_descriptors_to_memory(d, pk::PcdEncoding::kAscii);
    EXPECT_NE(bytes.find("FIELDS r_min r_max\n"), std::string::npos);
    EXPECT_NE(bytes.find("0.3 0.4\n"), std::string::npos);
    const auto back = pk::read_pcd_descriptors_from_memory(bytes);
    EXPECT_EQ(back.name, "rsd");
    EXPECT_EQ(back.data, d.data);
}

TEST(Descriptors, RopsIsPclHistogramAndOldLayoutStillReads) {
    pk::Descriptors d("rops", 135, 2);
    for (std::size_t i = 0; i < d.data.size(); ++i) d.data[i] = static_cast<float>(i) * 0.25f;
    const auto bytes = pk::write_pcd_descriptors_to_memory(d, pk::PcdEncoding::kAscii);
    EXPECT_NE(bytes.find("FIELDS histogram\n"), std::string::npos);
    EXPECT_NE(bytes.find("COUNT 135\n"), std::string::npos);
    EXPECT_EQ(pk::read_pcd_descriptors_from_memory(bytes).name, "rops");
    // Files written before the layout followed PCL's (`rops[135]`) read back the same.
    std::string old =
        "# .PCD v0.7\nVERSION 0.7\nFIELDS rops\nSIZE 4\nTYPE F\nCOUNT 135\nWIDTH 2\n"
        "HEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n";
    for (std::size_t r = 0; r < 2; ++r) {
        for (std::size_t k = 0; k < 135; ++k) {
            old += std::to_string(d.data[r * 135 + k]);  // exact: multiples of 1/4
            old += k + 1 < 135 ? ' ' : '\n';
        }
    }
    const auto back = pk::read_pcd_descriptors_from_memory(old);
    EXPECT_EQ(back.name, "rops");
    ASSERT_EQ(back.dim, 135);
    EXPECT_EQ(back.data, d.data);
}

TEST(AtomicWrite, FailedWriteLeavesOldFileAndNoTemporaries) {
    const auto dir = pk::testing::temp_dir("atomic");
    const auto path = dir / "cloud.pcd";
    const auto good = pk::testing::make_full_cloud(20, 2);
    pk::write_point_cloud(path, good);
    const std::string before = slurp(path);
    auto bad = good;
    bad.normals.pop_back();  // validate() throws before anything is written
    for (const char* name : {"cloud.pcd"}) {
        EXPECT_THROW(pk::write_point_cloud(dir / name, bad), pk::InvalidArgument);
    }
    pk::Mesh bad_mesh = pk::testing::make_mesh();
    bad_mesh.triangles.push_back({0, 1, 99});
    write_text(dir / "m.obj", "keep");
    EXPECT_THROW(pk::write_mesh(dir / "m.obj", bad_mesh), pk::InvalidArgument);
    EXPECT_EQ(slurp(dir / "m.obj"), "keep");
    EXPECT_EQ(slurp(path), before);
    // A writer destroyed without commit removes its temporary file.
    {
        pk::AtomicFileWriter w(path);
        w.write("partial");
        EXPECT_TRUE(fs::exists(w.temp_path()));
    }
    EXPECT_EQ(slurp(path), before);
    std::size_t files = 0;
    for (const auto& e : fs::directory_iterator(dir)) {
        ++files;
        EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << e.path();
    }
    EXPECT_EQ(files, 2u);
    EXPECT_THROW(pk::write_point_cloud(dir / "no" / "such" / "dir.pcd", good), pk::IoError);
    fs::remove_all(dir);
}

TEST(Errors, MissingFileAndUnknownExtension) {
    EXPECT_THROW((void)pk::read_point_cloud("/nonexistent/x.pcd"), pk::IoError);
    EXPECT_THROW((void)pk::read_mesh("/nonexistent/x.stl"), pk::IoError);
    EXPECT_THROW((void)pk::read_point_cloud("x.xyz"), pk::InvalidArgument);
    try {
        (void)pk::read_point_cloud("/nonexistent/x.pcd");
    } catch (const pk::IoError& e) {
        EXPECT_NE(std::string(e.what()).find("x.pcd"), std::string::npos);
    }
}

}  // namespace
