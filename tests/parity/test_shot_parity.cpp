// SPDX-License-Identifier: BSD-3-Clause
// pointkit's SHOT LRF, SHOT and colour SHOT against pcl::SHOTLocalReferenceFrameEstimation,
// pcl::SHOTEstimationOMP and pcl::SHOTColorEstimationOMP: bun0.pcd with its stored normals and
// the milk model with colours (normals computed once, given to both). Relative L1 <= 1e-3 for
// >= 99% of rows, NaN in the same rows; every other row is explained: its frame differs from
// PCL's by a sign flip (a near-tie of the sign votes), and with PCL's frames passed in pointkit
// matches PCL on every row.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <pcl/console/print.h>
#include <pcl/features/board.h>
#include <pcl/features/shot_lrf.h>
#include <pcl/features/shot_omp.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>

#include "pointkit/features/local_reference_frame.hpp"
#include "pointkit/features/normals.hpp"
#include "pointkit/features/shot.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "test_data.hpp"

namespace pk = pointkit;

namespace {

constexpr double kMaxRelativeL1 = 1e-3;
constexpr double kMinAgreeing = 0.99;

struct Oracle {
    pcl::PointCloud<pcl::PointXYZRGBA>::Ptr xyz{new pcl::PointCloud<pcl::PointXYZRGBA>};
    pcl::PointCloud<pcl::Normal>::Ptr normals{new pcl::PointCloud<pcl::Normal>};
    pk::PointCloud cloud;
};

Oracle load_bunny() {
    pcl::console::setVerbosityLevel(pcl::console::L_ERROR);  // one warning per invalid point
    Oracle o;
    const std::string path = pk::testing::data_path("pcl-test/bun0.pcd").string();
    pcl::PointCloud<pcl::PointXYZ> xyz;
    EXPECT_EQ(pcl::io::loadPCDFile(path, xyz), 0);
    EXPECT_EQ(pcl::io::loadPCDFile(path, *o.normals), 0);
    for (std::size_t i = 0; i < xyz.size(); ++i) {
        pcl::PointXYZRGBA p;
        p.x = xyz[i].x;
        p.y = xyz[i].y;
        p.z = xyz[i].z;
        p.rgba = 0xff808080u;
        o.xyz->push_back(p);
        const auto& n = (*o.normals)[i];
        o.cloud.positions.emplace_back(p.x, p.y, p.z);
        o.cloud.normals.emplace_back(n.normal_x, n.normal_y, n.normal_z);
    }
    o.cloud.width = static_cast<uint32_t>(o.cloud.positions.size());
    return o;
}

/// The milk model with its colours; normals (radius 10 mm) computed by pointkit, copied to PCL.
Oracle load_milk() {
    Oracle o;
    const auto path = pk::testing::data_path("pcl-test/milk_color.pcd");
    o.cloud = pk::with_normals(pk::read_point_cloud(path), {.radius = 0.01f});
    for (std::size_t i = 0; i < o.cloud.size(); ++i) {
        pcl::PointXYZRGBA p;
        p.x = o.cloud.positions[i].x();
        p.y = o.cloud.positions[i].y();
        p.z = o.cloud.positions[i].z();
        const pk::Color& c = o.cloud.colors[i];
        p.r = c.r;
        p.g = c.g;
        p.b = c.b;
        p.a = c.a;
        o.xyz->push_back(p);
        pcl::Normal n;
        n.normal_x = o.cloud.normals[i].x();
        n.normal_y = o.cloud.normals[i].y();
        n.normal_z = o.cloud.normals[i].z();
        o.normals->push_back(n);
    }
    return o;
}

struct Comparison {
    std::size_t compared = 0, agreeing = 0, nan_mismatch = 0;
    double worst = 0.0;
    std::vector<std::size_t> disagreeing;
};

template <typename Signature>
Comparison compare(const pcl::PointCloud<Signature>& ref, const pk::DescriptorResult& got, int dim,
                   const std::string& label) {
    Comparison c;
    EXPECT_EQ(ref.size(), got.descriptors.rows());
    for (std::size_t i = 0; i < ref.size(); ++i) {
        const float* h = ref[i].descriptor;
        const bool ref_nan = !std::isfinite(h[0]);
        const bool got_nan = !got.descriptors.is_valid(i);
        if (ref_nan != got_nan) {
            ++c.nan_mismatch;
            continue;
        }
        if (ref_nan) continue;
        const auto row = got.descriptors.row(i);
        double diff = 0.0;
        double norm = 0.0;
        for (int d = 0; d < dim; ++d) {
            diff += std::fabs(static_cast<double>(row[static_cast<std::size_t>(d)]) - h[d]);
            norm += std::fabs(static_cast<double>(h[d]));
        }
        const double rel = norm > 0.0 ? diff / norm : diff;
        ++c.compared;
        if (rel <= kMaxRelativeL1) {
            ++c.agreeing;
            c.worst = std::max(c.worst, rel);
        } else {
            c.disagreeing.push_back(i);
        }
    }
    std::printf(
        "%s: %zu rows, %zu compared, %zu within 1e-3 (%.4f), worst agreeing rel L1 %.3g, "
        "%zu NaN mismatches, %zu beyond tolerance\n",
        label.c_str(), ref.size(), c.compared, c.agreeing,
        c.compared ? static_cast<double>(c.agreeing) / static_cast<double>(c.compared) : 1.0,
        c.worst, c.nan_mismatch, c.disagreeing.size());
    EXPECT_EQ(c.nan_mismatch, 0u) << label;
    EXPECT_GE(static_cast<double>(c.agreeing), kMinAgreeing * static_cast<double>(c.compared))
        << label;
    return c;
}

template <typename Signature>
std::vector<Eigen::Matrix3f> frames_of(const pcl::PointCloud<Signature>& ref) {
    std::vector<Eigen::Matrix3f> out;
    for (const auto& s : ref) {
        Eigen::Matrix3f f;
        for (int a = 0; a < 3; ++a)
            for (int b = 0; b < 3; ++b) f(a, b) = s.rf[3 * a + b];
        out.push_back(f);
    }
    return out;
}

/// Each disagreeing row has a frame that differs from PCL's (axes flipped).
template <typename Signature>
void expect_frame_flips(const pcl::PointCloud<Signature>& ref, const pk::DescriptorResult& got,
                        const std::vector<std::size_t>& rows) {
    for (const std::size_t i : rows) {
        const auto f = got.descriptors.frame(i);
        double dot_x = 0.0;
        double dot_z = 0.0;
        for (int k = 0; k < 3; ++k) {
            dot_x += static_cast<double>(f[static_cast<std::size_t>(k)]) * ref[i].rf[k];
            dot_z += static_cast<double>(f[static_cast<std::size_t>(6 + k)]) * ref[i].rf[6 + k];
        }
        EXPECT_TRUE(dot_x < 0.0 || dot_z < 0.0 || std::min(dot_x, dot_z) < 0.999)
            << "row " << i << " differs from PCL with the same frame";
    }
}

class ShotLrfParity : public ::testing::TestWithParam<float> {};

TEST_P(ShotLrfParity, FramesMatchPcl) {
    POINTKIT_REQUIRE_DATA("pcl-test/bun0.pcd");
    const float radius = GetParam();
    Oracle o = load_bunny();
    pcl::SHOTLocalReferenceFrameEstimation<pcl::PointXYZRGBA, pcl::ReferenceFrame> est;
    est.setInputCloud(o.xyz);
    est.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZRGBA>>());
    est.setRadiusSearch(radius);
    pcl::PointCloud<pcl::ReferenceFrame> ref;
    est.compute(ref);
    const pk::KdTree tree(o.cloud);
    const pk::LrfResult got = pk::compute_shot_lrf(o.cloud, tree, {.radius = radius});
    ASSERT_EQ(got.frames.size(), ref.size());
    std::size_t valid = 0, same = 0, nan_mismatch = 0;
    double worst = 0.0;
    for (std::size_t i = 0; i < ref.size(); ++i) {
        const bool ref_nan = !std::isfinite(ref[i].x_axis[0]);
        const bool got_nan = !std::isfinite(got.frames[i](0, 0));
        if (ref_nan != got_nan) ++nan_mismatch;
        if (ref_nan || got_nan) continue;
        ++valid;
        double err = 0.0;
        for (int k = 0; k < 3; ++k) {
            err = std::max(err,
                           static_cast<double>(std::abs(got.frames[i](0, k) - ref[i].x_axis[k])));
            err = std::max(err,
                           static_cast<double>(std::abs(got.frames[i](1, k) - ref[i].y_axis[k])));
            err = std::max(err,
                           static_cast<double>(std::abs(got.frames[i](2, k) - ref[i].z_axis[k])));
        }
        if (err <= 1e-4) {
            ++same;
            worst = std::max(worst, err);
        }
    }
    std::printf(
        "SHOT LRF r=%g: %zu valid, %zu within 1e-4 (%.4f), worst %.3g, %zu NaN "
        "mismatches, %zu invalid\n",
        static_cast<double>(radius), valid, same,
        static_cast<double>(same) / static_cast<double>(valid), worst, nan_mismatch, got.invalid);
    EXPECT_EQ(nan_mismatch, 0u);
    EXPECT_GE(static_cast<double>(same), kMinAgreeing * static_cast<double>(valid));
}

INSTANTIATE_TEST_SUITE_P(Radii, ShotLrfParity, ::testing::Values(0.05f, 0.02f, 0.01f));

class BoardLrfParity : public ::testing::TestWithParam<float> {};

TEST_P(BoardLrfParity, FramesMatchPcl) {
    POINTKIT_REQUIRE_DATA("pcl-test/bun0.pcd");
    const float radius = GetParam();
    Oracle o = load_bunny();
    pcl::BOARDLocalReferenceFrameEstimation<pcl::PointXYZRGBA, pcl::Normal, pcl::ReferenceFrame>
        est;
    est.setInputCloud(o.xyz);
    est.setInputNormals(o.normals);
    est.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZRGBA>>());
    est.setRadiusSearch(radius);
    // pointkit's tangent radius 0 means `radius`; PCL's would mean a zero margin (see the docs).
    est.setTangentRadius(radius);
    pcl::PointCloud<pcl::ReferenceFrame> ref;
    est.compute(ref);
    const pk::KdTree tree(o.cloud);
    const pk::LrfResult got = pk::compute_board_lrf(o.cloud, tree, {.radius = radius});
    ASSERT_EQ(got.frames.size(), ref.size());
    std::size_t valid = 0, same = 0, nan_mismatch = 0;
    double worst = 0.0;
    for (std::size_t i = 0; i < ref.size(); ++i) {
        const bool ref_nan = !std::isfinite(ref[i].x_axis[0]);
        const bool got_nan = !std::isfinite(got.frames[i](0, 0));
        if (ref_nan != got_nan) ++nan_mismatch;
        if (ref_nan || got_nan) continue;
        ++valid;
        double err = 0.0;
        for (int k = 0; k < 3; ++k) {
            err = std::max(err,
                           static_cast<double>(std::abs(got.frames[i](0, k) - ref[i].x_axis[k])));
            err = std::max(err,
                           static_cast<double>(std::abs(got.frames[i](1, k) - ref[i].y_axis[k])));
            err = std::max(err,
                           static_cast<double>(std::abs(got.frames[i](2, k) - ref[i].z_axis[k])));
        }
        if (err <= 1e-4) {
            ++same;
            worst = std::max(worst, err);
        }
    }
    std::printf(
        "BOARD LRF r=%g: %zu valid, %zu within 1e-4 (%.4f), worst %.3g, %zu NaN "
        "mismatches, %zu invalid\n",
        static_cast<double>(radius), valid, same,
        static_cast<double>(same) / static_cast<double>(valid), worst, nan_mismatch, got.invalid);
    EXPECT_EQ(nan_mismatch, 0u);
    EXPECT_GE(static_cast<double>(same), kMinAgreeing * static_cast<double>(valid));
}

INSTANTIATE_TEST_SUITE_P(Radii, BoardLrfParity, ::testing::Values(0.05f, 0.02f, 0.01f));

class ShotParity : public ::testing::TestWithParam<float> {};

TEST_P(ShotParity, ShotMatchesPcl) {
    POINTKIT_REQUIRE_DATA("pcl-test/bun0.pcd");
    const float radius = GetParam();
    Oracle o = load_bunny();
    pcl::SHOTEstimationOMP<pcl::PointXYZRGBA, pcl::Normal, pcl::SHOT352> est(1);
    est.setInputCloud(o.xyz);
    est.setInputNormals(o.normals);
    est.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZRGBA>>());
    est.setRadiusSearch(radius);
    pcl::PointCloud<pcl::SHOT352> ref;
    est.compute(ref);
    const pk::KdTree tree(o.cloud);
    const pk::DescriptorResult got = pk::compute_shot(o.cloud, tree, {.radius = radius});
    EXPECT_EQ(got.descriptors.name, "shot");
    const Comparison c = compare(ref, got, pk::kShotSize, "SHOT r=" + std::to_string(radius));
    expect_frame_flips(ref, got, c.disagreeing);
    // With PCL's frames every row matches.
    const auto with_pcl_frames =
        pk::compute_shot(o.cloud, tree, {.radius = radius}, {}, frames_of(ref));
    const Comparison all = compare(ref, with_pcl_frames, pk::kShotSize, "SHOT with PCL's frames");
    EXPECT_TRUE(all.disagreeing.empty());

    // Key points: every 7th point, the whole cloud as surface.
    std::vector<int> keys;
    pcl::IndicesPtr pkeys(new pcl::Indices);
    for (int i = 0; i < static_cast<int>(o.cloud.size()); i += 7) {
        keys.push_back(i);
        pkeys->push_back(i);
    }
    est.setIndices(pkeys);
    pcl::PointCloud<pcl::SHOT352> ref_keys;
    est.compute(ref_keys);
    const auto got_keys = pk::compute_shot(o.cloud, tree, {.radius = radius}, keys);
    compare(ref_keys, got_keys, pk::kShotSize, "SHOT key points");
}

INSTANTIATE_TEST_SUITE_P(Radii, ShotParity, ::testing::Values(0.05f, 0.03f, 0.015f));

TEST(ShotColorParity, MilkModelMatchesPcl) {
    POINTKIT_REQUIRE_DATA("pcl-test/milk_color.pcd");
    constexpr float kRadius = 0.02f;
    Oracle o = load_milk();
    std::vector<int> keys;
    pcl::IndicesPtr pkeys(new pcl::Indices);
    for (int i = 0; i < static_cast<int>(o.cloud.size()); i += 10) {
        keys.push_back(i);
        pkeys->push_back(i);
    }
    pcl::SHOTColorEstimationOMP<pcl::PointXYZRGBA, pcl::Normal, pcl::SHOT1344> est(2);
    est.setInputCloud(o.xyz);
    est.setInputNormals(o.normals);
    est.setIndices(pkeys);
    est.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZRGBA>>());
    est.setRadiusSearch(kRadius);
    pcl::PointCloud<pcl::SHOT1344> ref;
    est.compute(ref);
    const pk::KdTree tree(o.cloud);
    const auto got = pk::compute_shot_color(o.cloud, tree, {.radius = kRadius}, keys);
    EXPECT_EQ(got.descriptors.name, "shot_color");
    const Comparison c = compare(ref, got, pk::kShotColorSize, "SHOT colour milk");
    expect_frame_flips(ref, got, c.disagreeing);
    const auto with_pcl_frames =
        pk::compute_shot_color(o.cloud, tree, {.radius = kRadius}, keys, frames_of(ref));
    const Comparison all =
        compare(ref, with_pcl_frames, pk::kShotColorSize, "SHOT colour with PCL's frames");
    EXPECT_TRUE(all.disagreeing.empty());

    // Written as SHOT1344, PCL reads it back with the frames.
    const auto dir = pk::testing::temp_dir("parity-shot");
    pk::write_descriptors(dir / "c.pcd", got.descriptors);
    pcl::PointCloud<pcl::SHOT1344> back;
    ASSERT_EQ(pcl::io::loadPCDFile((dir / "c.pcd").string(), back), 0);
    ASSERT_EQ(back.size(), keys.size());
    for (std::size_t i = 0; i < back.size(); ++i)
        for (int k = 0; k < 9; ++k)
            ASSERT_TRUE(back[i].rf[k] == got.descriptors.frame(i)[static_cast<std::size_t>(k)] ||
                        std::isnan(back[i].rf[k]));
    std::filesystem::remove_all(dir);
}

}  // namespace
