// SPDX-License-Identifier: BSD-3-Clause
// pointkit::compute_fpfh / compute_pfh against pcl::FPFHEstimation(OMP) / pcl::PFHEstimation on
// bun0.pcd with its stored (PCL-computed) normals: relative L1 <= 1e-3 for >= 99% of rows and
// NaN in the same rows (PCL's all-zero rows of isolated points are NaN in pointkit by design).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <pcl/features/fpfh.h>
#include <pcl/features/fpfh_omp.h>
#include <pcl/features/pfh.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>

#include "descriptor_parity.hpp"
#include "pointkit/features/fpfh.hpp"
#include "pointkit/features/pfh.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "test_data.hpp"

namespace pk = pointkit;

namespace {

constexpr double kMaxRelativeL1 = 1e-3;
constexpr double kMinAgreeing = 0.99;

struct Bunny {
    pcl::PointCloud<pcl::PointXYZ>::Ptr xyz{new pcl::PointCloud<pcl::PointXYZ>};
    pcl::PointCloud<pcl::Normal>::Ptr normals{new pcl::PointCloud<pcl::Normal>};
    pk::PointCloud cloud;
};

Bunny load_bunny() {
    Bunny b;
    const std::string path = pk::testing::data_path("pcl-test/bun0.pcd").string();
    EXPECT_EQ(pcl::io::loadPCDFile(path, *b.xyz), 0);
    EXPECT_EQ(pcl::io::loadPCDFile(path, *b.normals), 0);
    // Element-by-element copy so both libraries see the same floats.
    for (std::size_t i = 0; i < b.xyz->size(); ++i) {
        const auto& p = (*b.xyz)[i];
        const auto& n = (*b.normals)[i];
        b.cloud.positions.emplace_back(p.x, p.y, p.z);
        b.cloud.normals.emplace_back(n.normal_x, n.normal_y, n.normal_z);
    }
    b.cloud.width = static_cast<uint32_t>(b.cloud.positions.size());
    b.cloud.height = 1;
    return b;
}

bool all_zero(const float* h, int dim) {
    for (int d = 0; d < dim; ++d)
        if (h[d] != 0.0f) return false;
    return true;
}

/// Compares row by row; returns the fraction of finite row pairs within kMaxRelativeL1.
template <typename Signature>
void compare(const pcl::PointCloud<Signature>& ref, const pk::DescriptorResult& got, int dim,
             const std::string& label) {
    ASSERT_EQ(ref.size(), got.descriptors.rows());
    std::size_t compared = 0;
    std::size_t agreeing = 0;
    std::size_t nan_mismatch = 0;
    std::size_t isolated = 0;
    double worst = 0.0;
    for (std::size_t i = 0; i < ref.size(); ++i) {
        const float* h = ref[i].histogram;
        const bool ref_nan = !std::isfinite(h[0]);
        const bool ref_isolated = !ref_nan && all_zero(h, dim);
        const bool got_nan = !got.descriptors.is_valid(i);
        if (ref_isolated && got_nan) {
            ++isolated;
            continue;
        }
        if (ref_nan != got_nan) {
            ++nan_mismatch;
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
        worst = std::max(worst, rel);
        ++compared;
        if (rel <= kMaxRelativeL1) ++agreeing;
    }
    const double fraction =
        compared > 0 ? static_cast<double>(agreeing) / static_cast<double>(compared) : 1.0;
    std::printf(
        "%s: %zu rows, %zu compared, %zu within 1e-3 (%.4f), worst rel L1 %.3g, "
        "%zu NaN mismatches, %zu isolated (PCL zeros, pointkit NaN)\n",
        label.c_str(), ref.size(), compared, agreeing, fraction, worst, nan_mismatch, isolated);
    EXPECT_EQ(nan_mismatch, 0u) << label;
    EXPECT_GE(fraction, kMinAgreeing) << label;
}

class FpfhParity : public ::testing::TestWithParam<float> {};

TEST_P(FpfhParity, FpfhMatchesPcl) {
    POINTKIT_REQUIRE_DATA("pcl-test/bun0.pcd");
    const float radius = GetParam();
    Bunny b = load_bunny();
    pcl::search::KdTree<pcl::PointXYZ>::Ptr search(new pcl::search::KdTree<pcl::PointXYZ>);
    pcl::FPFHEstimationOMP<pcl::PointXYZ, pcl::Normal, pcl::FPFHSignature33> fpfh;
    fpfh.setNumberOfThreads(1);
    fpfh.setInputCloud(b.xyz);
    fpfh.setInputNormals(b.normals);
    fpfh.setSearchMethod(search);
    fpfh.setRadiusSearch(radius);
    pcl::PointCloud<pcl::FPFHSignature33> ref;
    fpfh.compute(ref);

    const pk::KdTree tree(b.cloud);
    const pk::DescriptorResult got = pk::compute_fpfh(b.cloud, tree, {.radius = radius});
    EXPECT_EQ(got.descriptors.name, "fpfh");
    compare(ref, got, pk::kFpfhSize, "FPFH r=" + std::to_string(radius));

    // Key points with the full cloud as surface (PCL's indices path, SPFH only where needed).
    auto keys = std::make_shared<pcl::Indices>();
    for (int i = 0; i < static_cast<int>(b.xyz->size()); i += 7) keys->push_back(i);
    pcl::FPFHEstimation<pcl::PointXYZ, pcl::Normal, pcl::FPFHSignature33> fpfh_keys;
    fpfh_keys.setInputCloud(b.xyz);
    fpfh_keys.setInputNormals(b.normals);
    fpfh_keys.setIndices(keys);
    fpfh_keys.setSearchMethod(search);
    fpfh_keys.setRadiusSearch(radius);
    pcl::PointCloud<pcl::FPFHSignature33> ref_keys;
    fpfh_keys.compute(ref_keys);
    const pk::DescriptorResult got_keys =
        pk::compute_fpfh(b.cloud, tree, {.radius = radius}, *keys);
    compare(ref_keys, got_keys, pk::kFpfhSize, "FPFH keys r=" + std::to_string(radius));
}

TEST_P(FpfhParity, PfhMatchesPcl) {
    POINTKIT_REQUIRE_DATA("pcl-test/bun0.pcd");
    const float radius = GetParam();
    Bunny b = load_bunny();
    pcl::search::KdTree<pcl::PointXYZ>::Ptr search(new pcl::search::KdTree<pcl::PointXYZ>);
    pcl::PFHEstimation<pcl::PointXYZ, pcl::Normal, pcl::PFHSignature125> pfh;
    pfh.setInputCloud(b.xyz);
    pfh.setInputNormals(b.normals);
    pfh.setSearchMethod(search);
    pfh.setRadiusSearch(radius);
    pcl::PointCloud<pcl::PFHSignature125> ref;
    pfh.compute(ref);

    const pk::KdTree tree(b.cloud);
    const pk::DescriptorResult got = pk::compute_pfh(b.cloud, tree, {.radius = radius});
    EXPECT_EQ(got.descriptors.name, "pfh");
    compare(ref, got, pk::kPfhSize, "PFH r=" + std::to_string(radius));
}

/// pointkit's FPFH / PFH files load into PCL's signature types with the same numbers.
TEST(FpfhParityIo, WrittenDescriptorsLoadIntoPclTypes) {
    POINTKIT_REQUIRE_DATA("pcl-test/bun0.pcd");
    const Bunny b = load_bunny();
    const pk::KdTree tree(b.cloud);
    const auto fpfh = pk::compute_fpfh(b.cloud, tree, {.radius = 0.02f});
    const auto pfh = pk::compute_pfh(b.cloud, tree, {.radius = 0.02f});
    const auto dir = pk::testing::temp_dir("fpfh-parity");
    pk::write_descriptors(dir / "fpfh.pcd", fpfh.descriptors);
    pk::write_descriptors(dir / "pfh.pcd", pfh.descriptors);
    pcl::PointCloud<pcl::FPFHSignature33> f;
    pcl::PointCloud<pcl::PFHSignature125> h;
    ASSERT_EQ(pcl::io::loadPCDFile((dir / "fpfh.pcd").string(), f), 0);
    ASSERT_EQ(pcl::io::loadPCDFile((dir / "pfh.pcd").string(), h), 0);
    ASSERT_EQ(f.size(), fpfh.descriptors.rows());
    ASSERT_EQ(h.size(), pfh.descriptors.rows());
    for (std::size_t i = 0; i < f.size(); ++i) {
        for (int d = 0; d < pk::kFpfhSize; ++d)
            ASSERT_EQ(f[i].histogram[d], fpfh.descriptors.row(i)[static_cast<std::size_t>(d)]);
        for (int d = 0; d < pk::kPfhSize; ++d)
            ASSERT_EQ(h[i].histogram[d], pfh.descriptors.row(i)[static_cast<std::size_t>(d)]);
    }
    std::filesystem::remove_all(dir);
}

/// The all-points path evaluates each unordered pair once for both SPFHs (the reverse pair's
/// bins are the same, bit for bit, except on a tie of the source-point test, which is computed
/// apart); the key-point path evaluates every directed pair. On the milk model (13,704 points,
/// pointkit normals 10 mm) both must be bitwise equal, and equal PCL's FPFHEstimationOMP.
TEST(FpfhParityMilk, SymmetricPairsEqualDirectedPairsAndPcl) {
    POINTKIT_REQUIRE_DATA("pcl-test/milk.pcd");
    const pk::parity::Input in = pk::parity::load_milk();
    const pk::KdTree tree(in.cloud);
    constexpr float kRadius = 0.02f;
    const auto all = pk::compute_fpfh(in.cloud, tree, {.radius = kRadius, .threads = 2});
    std::vector<int> every(in.cloud.size());
    for (std::size_t i = 0; i < every.size(); ++i) every[i] = static_cast<int>(i);
    const auto directed = pk::compute_fpfh(in.cloud, tree, {.radius = kRadius}, every);
    ASSERT_EQ(all.descriptors.data.size(), directed.descriptors.data.size());
    std::size_t differing = 0;
    for (std::size_t i = 0; i < all.descriptors.data.size(); ++i) {
        const float a = all.descriptors.data[i];
        const float b = directed.descriptors.data[i];
        differing += (a == b || (std::isnan(a) && std::isnan(b))) ? 0 : 1;
    }
    EXPECT_EQ(differing, 0u);

    pcl::FPFHEstimationOMP<pcl::PointXYZ, pcl::Normal, pcl::FPFHSignature33> fpfh;
    fpfh.setNumberOfThreads(2);
    fpfh.setInputCloud(in.xyz);
    fpfh.setInputNormals(in.normals);
    fpfh.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
    fpfh.setRadiusSearch(kRadius);
    pcl::PointCloud<pcl::FPFHSignature33> ref;
    fpfh.compute(ref);
    compare(ref, all, pk::kFpfhSize, "FPFH milk model r=0.02");
}

INSTANTIATE_TEST_SUITE_P(Radii, FpfhParity, ::testing::Values(0.05f, 0.02f, 0.01f, 0.005f));

}  // namespace
