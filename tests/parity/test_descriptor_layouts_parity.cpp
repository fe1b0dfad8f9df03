// SPDX-License-Identifier: BSD-3-Clause
// Every descriptor layout pointkit writes loads with pcl::io::loadPCDFile into the matching PCL
// point type with identical values (frames included), and files PCL writes for those types read
// back in pointkit with the right name, dim and frames.
#include <gtest/gtest.h>

#include <pcl/io/pcd_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <string>

#include "param_names.hpp"
#include "pointkit/io/pcd.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "test_data.hpp"

// PCL declares no field list for Histogram<N>; users register the sizes they need like this.
POINT_CLOUD_REGISTER_POINT_STRUCT(pcl::Histogram<153>, (float[153], histogram, histogram))
POINT_CLOUD_REGISTER_POINT_STRUCT(pcl::Histogram<32>, (float[32], histogram, histogram))
POINT_CLOUD_REGISTER_POINT_STRUCT(pcl::Histogram<90>, (float[90], histogram, histogram))
POINT_CLOUD_REGISTER_POINT_STRUCT(pcl::Histogram<135>, (float[135], histogram, histogram))

namespace pk = pointkit;
namespace fs = std::filesystem;

namespace {

bool same(float a, float b) {
    return std::memcmp(&a, &b, sizeof a) == 0 || (std::isnan(a) && std::isnan(b));
}

pk::Descriptors make(const std::string& name, int dim, bool frames) {
    pk::Descriptors d(name, dim, 6);
    for (std::size_t i = 0; i < d.data.size(); ++i)
        d.data[i] = static_cast<float>(i % 1000) * 0.01f - 2.0f;
    d.set_invalid(2);
    if (frames) {
        d.frames.resize(d.rows() * 9);
        for (std::size_t i = 0; i < d.frames.size(); ++i)
            d.frames[i] = static_cast<float>(i) * 0.03f - 0.7f;
    }
    return d;
}

// Accessors: the descriptor values and (when the type has one) the frame of a PCL point.
template <typename T>
const float* values(const T& p) {
    if constexpr (requires { p.histogram; })
        return p.histogram;
    else
        return p.descriptor;
}

class Layouts : public ::testing::TestWithParam<pk::PcdEncoding> {};

template <typename T>
void check_loads(const std::string& name, int dim, bool frames, pk::PcdEncoding enc) {
    SCOPED_TRACE(name);
    const auto dir = pk::testing::temp_dir("parity-layouts");
    const auto d = make(name, dim, frames);
    const auto path = dir / (name + ".pcd");
    pk::write_descriptors(path, d, enc);
    pcl::PointCloud<T> pc;
    ASSERT_EQ(pcl::io::loadPCDFile(path.string(), pc), 0);
    ASSERT_EQ(pc.size(), d.rows());
    for (std::size_t i = 0; i < pc.size(); ++i) {
        const float* v = values(pc[i]);
        for (int k = 0; k < dim; ++k)
            ASSERT_TRUE(same(v[k], d.row(i)[static_cast<std::size_t>(k)])) << i << " " << k;
        if constexpr (requires { pc[i].rf; }) {
            for (int k = 0; k < 9; ++k)
                ASSERT_TRUE(
                    same(pc[i].rf[k], frames ? d.frame(i)[static_cast<std::size_t>(k)] : 0.0f));
        }
    }
    // PCL's own file of that type reads back as the same descriptor.
    const auto pcl_path = (dir / (name + "_pcl.pcd")).string();
    ASSERT_EQ(pcl::io::savePCDFile(pcl_path, pc, enc != pk::PcdEncoding::kAscii), 0);
    // The reference is PCL's own reading of its file (its ascii writer keeps 8 digits).
    pcl::PointCloud<T> ref;
    ASSERT_EQ(pcl::io::loadPCDFile(pcl_path, ref), 0);
    const auto back = pk::read_descriptors(pcl_path);
    EXPECT_EQ(back.name, name);
    ASSERT_EQ(back.dim, dim);
    ASSERT_EQ(back.rows(), d.rows());
    ASSERT_EQ(back.has_frames(), (requires(const T& p) { p.rf; }));
    for (std::size_t i = 0; i < ref.size(); ++i) {
        for (int k = 0; k < dim; ++k)
            ASSERT_TRUE(same(back.row(i)[static_cast<std::size_t>(k)], values(ref[i])[k]));
        if constexpr (requires { ref[i].rf; }) {
            ASSERT_TRUE(back.has_frames());
            for (int k = 0; k < 9; ++k)
                ASSERT_TRUE(same(back.frame(i)[static_cast<std::size_t>(k)], ref[i].rf[k]));
        }
    }
    fs::remove_all(dir);
}

TEST_P(Layouts, EachLoadsIntoItsPclType) {
    const auto enc = GetParam();
    check_loads<pcl::FPFHSignature33>("fpfh", 33, false, enc);
    check_loads<pcl::PFHSignature125>("pfh", 125, false, enc);
    check_loads<pcl::PFHRGBSignature250>("pfhrgb", 250, false, enc);
    check_loads<pcl::VFHSignature308>("vfh", 308, false, enc);
    check_loads<pcl::SHOT352>("shot", 352, true, enc);
    check_loads<pcl::SHOT352>("shot", 352, false, enc);
    check_loads<pcl::SHOT1344>("shot_color", 1344, true, enc);
    check_loads<pcl::ShapeContext1980>("3dsc", 1980, true, enc);
    check_loads<pcl::UniqueShapeContext1960>("usc", 1960, true, enc);
    check_loads<pcl::ESFSignature640>("esf", 640, false, enc);
    check_loads<pcl::GFPFHSignature16>("gfpfh", 16, false, enc);
    check_loads<pcl::GRSDSignature21>("grsd", 21, false, enc);
    check_loads<pcl::Narf36>("narf", 36, false, enc);
    check_loads<pcl::Histogram<153>>("spin_image", 153, false, enc);
    check_loads<pcl::Histogram<32>>("rift", 32, false, enc);
    check_loads<pcl::Histogram<90>>("crh", 90, false, enc);
    check_loads<pcl::Histogram<135>>("rops", 135, false, enc);
}

TEST_P(Layouts, IntensityGradientLoadsIntoPclType) {
    const auto dir = pk::testing::temp_dir("parity-layouts-gradient");
    const auto d = make("intensity_gradient", 3, false);
    pk::write_descriptors(dir / "g.pcd", d, GetParam());
    pcl::PointCloud<pcl::IntensityGradient> pc;
    ASSERT_EQ(pcl::io::loadPCDFile((dir / "g.pcd").string(), pc), 0);
    ASSERT_EQ(pc.size(), d.rows());
    for (std::size_t i = 0; i < pc.size(); ++i)
        for (int k = 0; k < 3; ++k)
            ASSERT_TRUE(same(pc[i].gradient[k], d.row(i)[static_cast<std::size_t>(k)]));
    const auto pcl_path = (dir / "g_pcl.pcd").string();
    ASSERT_EQ(pcl::io::savePCDFile(pcl_path, pc, GetParam() != pk::PcdEncoding::kAscii), 0);
    const auto back = pk::read_descriptors(pcl_path);
    EXPECT_EQ(back.name, "intensity_gradient");
    ASSERT_EQ(back.dim, 3);
    for (std::size_t i = 0; i < d.data.size(); ++i) ASSERT_TRUE(same(back.data[i], d.data[i]));
    fs::remove_all(dir);
}

TEST_P(Layouts, RsdLoadsIntoPrincipalRadii) {
    const auto dir = pk::testing::temp_dir("parity-layouts-rsd");
    const auto d = make("rsd", 2, false);
    pk::write_descriptors(dir / "rsd.pcd", d, GetParam());
    pcl::PointCloud<pcl::PrincipalRadiiRSD> pc;
    ASSERT_EQ(pcl::io::loadPCDFile((dir / "rsd.pcd").string(), pc), 0);
    ASSERT_EQ(pc.size(), d.rows());
    for (std::size_t i = 0; i < pc.size(); ++i) {
        ASSERT_TRUE(same(pc[i].r_min, d.row(i)[0]));
        ASSERT_TRUE(same(pc[i].r_max, d.row(i)[1]));
    }
    const auto pcl_path = (dir / "rsd_pcl.pcd").string();
    ASSERT_EQ(pcl::io::savePCDFile(pcl_path, pc, GetParam() != pk::PcdEncoding::kAscii), 0);
    const auto back = pk::read_descriptors(pcl_path);
    EXPECT_EQ(back.name, "rsd");
    ASSERT_EQ(back.dim, 2);
    for (std::size_t i = 0; i < d.data.size(); ++i) ASSERT_TRUE(same(back.data[i], d.data[i]));
    fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Encodings, Layouts,
                         ::testing::Values(pk::PcdEncoding::kAscii, pk::PcdEncoding::kBinary,
                                           pk::PcdEncoding::kBinaryCompressed),
                         pointkit::testing::ByEncoding{});

}  // namespace
