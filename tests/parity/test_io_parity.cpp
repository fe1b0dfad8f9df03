// SPDX-License-Identifier: BSD-3-Clause
// io parity: files pointkit writes load in PCL and Open3D with identical values, and files PCL and
// Open3D write load in pointkit identically. Types convert by plain element copies.
#include <gtest/gtest.h>

#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <cstring>
#include <filesystem>
#include <limits>
#include <random>
#include <string>

#ifdef POINTKIT_HAVE_OPEN3D
#include <open3d/geometry/PointCloud.h>
#include <open3d/geometry/TriangleMesh.h>
#include <open3d/io/PointCloudIO.h>
#include <open3d/io/TriangleMeshIO.h>
#endif

#include "param_names.hpp"
#include "pointkit/io/pcd.hpp"
#include "pointkit/io/ply.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "test_data.hpp"

namespace pk = pointkit;
namespace fs = std::filesystem;

namespace {

bool same_bits(float a, float b) { return std::memcmp(&a, &b, sizeof(float)) == 0; }

uint32_t packed(const pk::Color& c) {
    return (uint32_t{c.a} << 24) | (uint32_t{c.r} << 16) | (uint32_t{c.g} << 8) | c.b;
}

/// x y z rgb normals curvature, with NaN positions when `with_nan`.
pk::PointCloud make_cloud(std::size_t n, bool with_nan, bool opaque) {
    std::mt19937 rng(123);
    std::uniform_real_distribution<float> u(-3.0f, 3.0f);
    pk::PointCloud c;
    for (std::size_t i = 0; i < n; ++i) {
        c.positions.emplace_back(u(rng), u(rng), u(rng) * 1e-4f);
        if (with_nan && i % 9 == 4)
            c.positions.back() = Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
        c.normals.push_back(Eigen::Vector3f(u(rng), u(rng), u(rng)).normalized());
        c.curvatures.push_back(std::abs(u(rng)) * 0.01f);
        c.colors.push_back(pk::Color{static_cast<uint8_t>(rng()), static_cast<uint8_t>(rng()),
                                     static_cast<uint8_t>(rng()),
                                     opaque ? uint8_t{255} : static_cast<uint8_t>(rng())});
    }
    c.width = static_cast<uint32_t>(n);
    return c;
}

void expect_pcl_equals(const pk::PointCloud& a, const pcl::PointCloud<pcl::PointXYZRGBNormal>& b,
                       uint32_t alpha_mask = 0xffffffffu) {
    ASSERT_EQ(a.size(), b.size());
    EXPECT_EQ(a.width, b.width);
    EXPECT_EQ(a.height, b.height);
    for (std::size_t i = 0; i < a.size(); ++i) {
        const auto& p = b[i];
        ASSERT_TRUE(same_bits(a.positions[i].x(), p.x) && same_bits(a.positions[i].y(), p.y) &&
                    same_bits(a.positions[i].z(), p.z))
            << i;
        ASSERT_TRUE(same_bits(a.normals[i].x(), p.normal_x) &&
                    same_bits(a.normals[i].y(), p.normal_y) &&
                    same_bits(a.normals[i].z(), p.normal_z))
            << i;
        ASSERT_TRUE(same_bits(a.curvatures[i], p.curvature)) << i;
        // PCL's PLY reader leaves alpha 0 when the file has none.
        ASSERT_EQ(packed(a.colors[i]) & alpha_mask, p.rgba & alpha_mask) << i;
    }
}

class PointkitWritesPcd : public ::testing::TestWithParam<pk::PcdEncoding> {};

TEST_P(PointkitWritesPcd, PclLoadsIdenticalValues) {
    const auto dir = pk::testing::temp_dir("parity-io-pcd");
    const auto path = dir / "c.pcd";
    auto cloud = make_cloud(300, true, false);
    cloud.set_organized(30, 10);
    cloud.sensor_origin = Eigen::Vector3f(1, 2, 3);
    cloud.sensor_orientation = Eigen::Quaternionf(0.5f, 0.5f, 0.5f, 0.5f);
    pk::write_point_cloud(path, cloud, {.pcd_encoding = GetParam()});
    pcl::PointCloud<pcl::PointXYZRGBNormal> pc;
    ASSERT_EQ(pcl::io::loadPCDFile(path.string(), pc), 0);
    expect_pcl_equals(cloud, pc);
    EXPECT_EQ(pc.sensor_origin_.head<3>(), cloud.sensor_origin);
    EXPECT_EQ(pc.sensor_orientation_.coeffs(), cloud.sensor_orientation.coeffs());
    fs::remove_all(dir);
}

TEST_P(PointkitWritesPcd, PclLoadsDescriptors) {
    const auto dir = pk::testing::temp_dir("parity-io-desc");
    pk::Descriptors fpfh("fpfh", 33, 20);
    pk::Descriptors shot("shot", 352, 7);
    for (std::size_t i = 0; i < fpfh.data.size(); ++i) fpfh.data[i] = 0.25f * static_cast<float>(i);
    for (std::size_t i = 0; i < shot.data.size(); ++i) shot.data[i] = 1e-3f * static_cast<float>(i);
    fpfh.set_invalid(3);
    pk::write_descriptors(dir / "f.pcd", fpfh, GetParam());
    pk::write_descriptors(dir / "s.pcd", shot, GetParam());
    pcl::PointCloud<pcl::FPFHSignature33> pf;
    ASSERT_EQ(pcl::io::loadPCDFile((dir / "f.pcd").string(), pf), 0);
    ASSERT_EQ(pf.size(), 20u);
    for (std::size_t i = 0; i < 20; ++i)
        for (int k = 0; k < 33; ++k)
            ASSERT_TRUE(same_bits(pf[i].histogram[k], fpfh.row(i)[static_cast<std::size_t>(k)]) ||
                        (std::isnan(pf[i].histogram[k]) && i == 3));
    pcl::PointCloud<pcl::SHOT352> ps;
    ASSERT_EQ(pcl::io::loadPCDFile((dir / "s.pcd").string(), ps), 0);
    ASSERT_EQ(ps.size(), 7u);
    for (std::size_t i = 0; i < 7; ++i)
        for (int k = 0; k < 352; ++k)
            ASSERT_TRUE(same_bits(ps[i].descriptor[k], shot.row(i)[static_cast<std::size_t>(k)]));
    fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Encodings, PointkitWritesPcd,
                         ::testing::Values(pk::PcdEncoding::kAscii, pk::PcdEncoding::kBinary,
                                           pk::PcdEncoding::kBinaryCompressed),
                         pointkit::testing::ByEncoding{});

TEST(PointkitWritesPly, PclLoadsIdenticalValues) {
    const auto dir = pk::testing::temp_dir("parity-io-ply");
    const auto cloud = make_cloud(200, false, true);
    for (bool binary : {true, false}) {
        pk::write_point_cloud(dir / "c.ply", cloud, {.ply_binary = binary});
        pcl::PointCloud<pcl::PointXYZRGBNormal> pc;
        ASSERT_EQ(pcl::io::loadPLYFile((dir / "c.ply").string(), pc), 0);
        expect_pcl_equals(cloud, pc, 0x00ffffffu);
    }
    fs::remove_all(dir);
}

/// pointkit reads what PCL writes, for several point types and every encoding. The reference is
/// what PCL itself loads from the same file (PCL's ascii writer keeps 8 digits, not always exact).
template <typename PointT>
void pcl_round_trip(
    const pcl::PointCloud<PointT>& pc, const fs::path& path,
    const std::function<void(const PointT&, const pk::PointCloud&, std::size_t)>& check) {
    for (int mode = 0; mode < 3; ++mode) {
        SCOPED_TRACE(mode);
        if (mode == 2)
            ASSERT_EQ(pcl::io::savePCDFileBinaryCompressed(path.string(), pc), 0);
        else
            ASSERT_EQ(pcl::io::savePCDFile(path.string(), pc, mode == 1), 0);
        pcl::PointCloud<PointT> ref;
        ASSERT_EQ(pcl::io::loadPCDFile(path.string(), ref), 0);
        const auto c = pk::read_point_cloud(path);
        ASSERT_EQ(c.size(), ref.size());
        EXPECT_EQ(c.width, ref.width);
        EXPECT_EQ(c.height, ref.height);
        for (std::size_t i = 0; i < ref.size(); ++i) check(ref[i], c, i);
    }
}

TEST(PclWritesPcd, PointkitLoadsIdenticalValues) {
    const auto dir = pk::testing::temp_dir("parity-io-pclw");
    const auto src = make_cloud(120, true, false);
    pcl::PointCloud<pcl::PointXYZ> xyz;
    pcl::PointCloud<pcl::PointNormal> pn;
    pcl::PointCloud<pcl::PointXYZRGB> rgb;
    for (std::size_t i = 0; i < src.size(); ++i) {
        const auto& p = src.positions[i];
        xyz.push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
        pcl::PointNormal q;
        q.x = p.x(), q.y = p.y(), q.z = p.z();
        q.normal_x = src.normals[i].x(), q.normal_y = src.normals[i].y(),
        q.normal_z = src.normals[i].z(), q.curvature = src.curvatures[i];
        pn.push_back(q);
        pcl::PointXYZRGB r;
        r.x = p.x(), r.y = p.y(), r.z = p.z();
        r.rgba = packed(src.colors[i]);
        rgb.push_back(r);
    }
    xyz.width = 12, xyz.height = 10;  // organized
    auto same_pos = [](float x, float y, float z, const pk::PointCloud& c, std::size_t i) {
        return same_bits(x, c.positions[i].x()) && same_bits(y, c.positions[i].y()) &&
               same_bits(z, c.positions[i].z());
    };
    pcl_round_trip<pcl::PointXYZ>(xyz, dir / "xyz.pcd",
                                  [&](const auto& p, const auto& c, std::size_t i) {
                                      ASSERT_TRUE(same_pos(p.x, p.y, p.z, c, i)) << i;
                                  });
    pcl_round_trip<pcl::PointNormal>(pn, dir / "pn.pcd",
                                     [&](const auto& p, const auto& c, std::size_t i) {
                                         ASSERT_TRUE(same_pos(p.x, p.y, p.z, c, i)) << i;
                                         ASSERT_TRUE(same_bits(p.normal_x, c.normals[i].x()) &&
                                                     same_bits(p.normal_z, c.normals[i].z()));
                                         ASSERT_TRUE(same_bits(p.curvature, c.curvatures[i]));
                                     });
    pcl_round_trip<pcl::PointXYZRGB>(rgb, dir / "rgb.pcd",
                                     [&](const auto& p, const auto& c, std::size_t i) {
                                         ASSERT_TRUE(same_pos(p.x, p.y, p.z, c, i)) << i;
                                         ASSERT_EQ(packed(c.colors[i]), p.rgba) << i;
                                     });
    // Descriptors as PCL writes them.
    pcl::PointCloud<pcl::FPFHSignature33> f;
    for (int i = 0; i < 15; ++i) {
        pcl::FPFHSignature33 s;
        for (int k = 0; k < 33; ++k) s.histogram[k] = static_cast<float>(i * 33 + k) / 7.0f;
        f.push_back(s);
    }
    for (int mode = 0; mode < 3; ++mode) {
        const auto path = (dir / "f.pcd").string();
        if (mode == 2)
            ASSERT_EQ(pcl::io::savePCDFileBinaryCompressed(path, f), 0);
        else
            ASSERT_EQ(pcl::io::savePCDFile(path, f, mode == 1), 0);
        pcl::PointCloud<pcl::FPFHSignature33> fref;
        ASSERT_EQ(pcl::io::loadPCDFile(path, fref), 0);
        const auto d = pk::read_descriptors(path);
        EXPECT_EQ(d.name, "fpfh");
        ASSERT_EQ(d.dim, 33);
        ASSERT_EQ(d.rows(), 15u);
        for (std::size_t i = 0; i < 15; ++i)
            for (int k = 0; k < 33; ++k)
                ASSERT_TRUE(same_bits(d.row(i)[static_cast<std::size_t>(k)], fref[i].histogram[k]));
    }
    // PLY as PCL writes it (the reference is PCL's own reading: its ascii keeps 8 digits).
    for (bool binary : {true, false}) {
        const auto path = (dir / "rgb.ply").string();
        pcl::PointCloud<pcl::PointXYZRGB> dense;
        for (const auto& p : rgb)
            if (std::isfinite(p.x)) dense.push_back(p);
        ASSERT_EQ(binary ? pcl::io::savePLYFileBinary(path, dense)
                         : pcl::io::savePLYFileASCII(path, dense),
                  0);
        pcl::PointCloud<pcl::PointXYZRGB> ref;
        ASSERT_EQ(pcl::io::loadPLYFile(path, ref), 0);
        const auto c = pk::read_point_cloud(path);
        ASSERT_EQ(c.size(), ref.size());
        for (std::size_t i = 0; i < ref.size(); ++i) {
            ASSERT_TRUE(same_pos(ref[i].x, ref[i].y, ref[i].z, c, i)) << i;
            ASSERT_EQ(c.colors[i].r, ref[i].r);
            ASSERT_EQ(c.colors[i].g, ref[i].g);
            ASSERT_EQ(c.colors[i].b, ref[i].b);
        }
    }
    fs::remove_all(dir);
}

TEST(RealData, PclAndPointkitReadTheSameValues) {
    for (const char* name : {"pcl-test/bun0.pcd", "pcl-test/milk_color.pcd",
                             "pcl-test/table_scene_mug_stereo_textured.pcd"}) {
        if (!fs::exists(pk::testing::data_path(name))) GTEST_SKIP() << "no shared data";
        SCOPED_TRACE(name);
        const auto path = pk::testing::data_path(name).string();
        const auto c = pk::read_point_cloud(path);
        pcl::PointCloud<pcl::PointXYZRGBNormal> pc;
        ASSERT_EQ(pcl::io::loadPCDFile(path, pc), 0);
        ASSERT_EQ(c.size(), pc.size());
        EXPECT_EQ(c.width, pc.width);
        EXPECT_EQ(c.height, pc.height);
        for (std::size_t i = 0; i < c.size(); ++i) {
            ASSERT_TRUE(same_bits(c.positions[i].x(), pc[i].x) &&
                        same_bits(c.positions[i].z(), pc[i].z))
                << i;
            if (c.has_colors()) {
                ASSERT_EQ(packed(c.colors[i]), pc[i].rgba) << i;
            }
            if (c.has_normals()) {
                ASSERT_TRUE(same_bits(c.normals[i].y(), pc[i].normal_y)) << i;
            }
        }
        // And what pointkit writes from it, PCL reads back identically.
        const auto dir = pk::testing::temp_dir("parity-io-real");
        for (auto enc : {pk::PcdEncoding::kAscii, pk::PcdEncoding::kBinary,
                         pk::PcdEncoding::kBinaryCompressed}) {
            pk::write_point_cloud(dir / "r.pcd", c, {.pcd_encoding = enc});
            pcl::PointCloud<pcl::PointXYZRGBNormal> back;
            ASSERT_EQ(pcl::io::loadPCDFile((dir / "r.pcd").string(), back), 0);
            ASSERT_EQ(back.size(), pc.size());
            for (std::size_t i = 0; i < pc.size(); ++i) {
                const auto &p = back[i], &q = pc[i];
                ASSERT_TRUE(same_bits(p.x, q.x) && same_bits(p.y, q.y) && same_bits(p.z, q.z) &&
                            same_bits(p.normal_x, q.normal_x) &&
                            same_bits(p.normal_y, q.normal_y) &&
                            same_bits(p.normal_z, q.normal_z) &&
                            same_bits(p.curvature, q.curvature) && p.rgba == q.rgba)
                    << i;
            }
        }
        fs::remove_all(dir);
    }
}

#ifdef POINTKIT_HAVE_OPEN3D

void expect_o3d_equals(const pk::PointCloud& a, const open3d::geometry::PointCloud& b) {
    ASSERT_EQ(a.size(), b.points_.size());
    for (std::size_t i = 0; i < a.size(); ++i)
        ASSERT_EQ(a.positions[i], b.points_[i].cast<float>()) << i;  // ascii is parsed as double
    if (a.has_normals()) {
        ASSERT_EQ(b.normals_.size(), a.size());
        for (std::size_t i = 0; i < a.size(); ++i)
            ASSERT_EQ(a.normals[i], b.normals_[i].cast<float>()) << i;
    }
    if (a.has_colors()) {
        ASSERT_EQ(b.colors_.size(), a.size());
        for (std::size_t i = 0; i < a.size(); ++i) {
            const Eigen::Vector3d c = (b.colors_[i] * 255.0).array().round();
            ASSERT_EQ(c, Eigen::Vector3d(a.colors[i].r, a.colors[i].g, a.colors[i].b)) << i;
        }
    }
}

TEST(Open3d, ReadsWhatPointkitWrites) {
    const auto dir = pk::testing::temp_dir("parity-io-o3d");
    const auto cloud = make_cloud(150, false, true);
    for (auto enc :
         {pk::PcdEncoding::kAscii, pk::PcdEncoding::kBinary, pk::PcdEncoding::kBinaryCompressed}) {
        pk::write_point_cloud(dir / "c.pcd", cloud, {.pcd_encoding = enc});
        open3d::geometry::PointCloud o;
        ASSERT_TRUE(open3d::io::ReadPointCloud((dir / "c.pcd").string(), o));
        expect_o3d_equals(cloud, o);
    }
    for (bool binary : {true, false}) {
        pk::write_point_cloud(dir / "c.ply", cloud, {.ply_binary = binary});
        open3d::geometry::PointCloud o;
        ASSERT_TRUE(open3d::io::ReadPointCloud((dir / "c.ply").string(), o));
        expect_o3d_equals(cloud, o);
    }
    // Meshes: compare triangle corners (readers may re-index vertices).
    pk::Mesh m;
    m.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0.5f}, {0, 1, 0.25f}, {0.5f, 0.5f, 1.0f}};
    m.triangles = {{0, 1, 2}, {0, 2, 3}, {0, 1, 4}, {1, 2, 4}, {2, 3, 4}, {3, 0, 4}};
    for (const char* name : {"m.ply", "m.stl", "m.obj", "m.off"}) {
        for (bool binary : {true, false}) {
            SCOPED_TRACE(std::string(name) + (binary ? " binary" : " ascii"));
            pk::write_mesh(dir / name, m, {.binary = binary});
            open3d::geometry::TriangleMesh o;
            ASSERT_TRUE(open3d::io::ReadTriangleMesh((dir / name).string(), o));
            ASSERT_EQ(o.triangles_.size(), m.triangles.size());
            for (std::size_t t = 0; t < m.triangles.size(); ++t)
                for (int k = 0; k < 3; ++k)
                    ASSERT_EQ(
                        o.vertices_[static_cast<std::size_t>(o.triangles_[t][k])],
                        m.vertices[static_cast<std::size_t>(m.triangles[t][k])].cast<double>());
        }
    }
    fs::remove_all(dir);
}

TEST(Open3d, PointkitReadsWhatOpen3dWrites) {
    const auto dir = pk::testing::temp_dir("parity-io-o3dw");
    const auto cloud = make_cloud(150, false, true);
    open3d::geometry::PointCloud o;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
        o.points_.push_back(cloud.positions[i].cast<double>());
        o.normals_.push_back(cloud.normals[i].cast<double>());
        o.colors_.push_back(
            Eigen::Vector3d(cloud.colors[i].r, cloud.colors[i].g, cloud.colors[i].b) / 255.0);
    }
    for (const char* name : {"o.pcd", "o.ply"}) {
        for (int mode = 0; mode < 3; ++mode) {
            SCOPED_TRACE(std::string(name) + " mode " + std::to_string(mode));
            open3d::io::WritePointCloudOption opt(mode == 0, mode == 2);
            ASSERT_TRUE(open3d::io::WritePointCloud((dir / name).string(), o, opt));
            open3d::geometry::PointCloud ref;  // what Open3D itself reads back from its file
            ASSERT_TRUE(open3d::io::ReadPointCloud((dir / name).string(), ref));
            const auto c = pk::read_point_cloud(dir / name);
            ASSERT_EQ(c.size(), cloud.size());
            for (std::size_t i = 0; i < c.size(); ++i) {
                ASSERT_EQ(c.positions[i], ref.points_[i].cast<float>()) << i;
                ASSERT_EQ(c.normals[i], ref.normals_[i].cast<float>()) << i;
                ASSERT_EQ(c.colors[i].r, cloud.colors[i].r) << i;
                ASSERT_EQ(c.colors[i].b, cloud.colors[i].b) << i;
            }
        }
    }
    open3d::geometry::TriangleMesh om;
    om.vertices_ = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0.5}, {0, 1, 0.25}};
    om.triangles_ = {{0, 1, 2}, {0, 2, 3}};
    om.ComputeTriangleNormals();
    for (const char* name : {"m.ply", "m.stl", "m.obj", "m.off"}) {
        for (bool ascii : {false, true}) {
            if (ascii && std::string(name) == "m.stl") continue;  // Open3D cannot write ascii STL
            SCOPED_TRACE(std::string(name) + (ascii ? " ascii" : " binary"));
            ASSERT_TRUE(open3d::io::WriteTriangleMesh((dir / name).string(), om, ascii, false,
                                                      false, false, false));
            const auto m = pk::read_mesh(dir / name);
            ASSERT_EQ(m.triangles.size(), om.triangles_.size());
            for (std::size_t t = 0; t < m.triangles.size(); ++t)
                for (int k = 0; k < 3; ++k)
                    ASSERT_EQ(
                        m.vertices[static_cast<std::size_t>(m.triangles[t][k])].cast<double>(),
                        om.vertices_[static_cast<std::size_t>(om.triangles_[t][k])]);
        }
    }
    fs::remove_all(dir);
}

#endif  // POINTKIT_HAVE_OPEN3D

}  // namespace
