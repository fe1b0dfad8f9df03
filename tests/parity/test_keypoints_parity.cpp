// SPDX-License-Identifier: BSD-3-Clause
// pointkit's uniform-sampling, ISS 3D and Harris 3D key points against pcl::UniformSampling,
// pcl::ISSKeypoint3D and pcl::HarrisKeypoint3D on bun0.pcd (with its stored normals) and the
// milk model of the correspondence-grouping tutorial: the same key-point index sets (overlap
// printed; required >= 99%, uniform sampling exactly), and for Harris the same refined corners.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <pcl/features/normal_3d.h>
#include <pcl/filters/uniform_sampling.h>
#include <pcl/io/pcd_io.h>
#include <pcl/keypoints/harris_3d.h>
#include <pcl/keypoints/iss_3d.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>

#include "param_names.hpp"
#include "pointkit/features/normals.hpp"
#include "pointkit/keypoints/harris_3d.hpp"
#include "pointkit/keypoints/iss.hpp"
#include "pointkit/keypoints/uniform_keypoints.hpp"
#include "test_data.hpp"
#ifdef POINTKIT_HAVE_CLI
#include "cli_run.hpp"
#endif
#include <pcl/point_types.h>
#include "pointkit/features/fpfh.hpp"
#include "pointkit/io/point_cloud_io.hpp"

namespace pk = pointkit;

namespace {

constexpr double kMinOverlap = 0.99;
constexpr const char* kBunny = "pcl-test/bun0.pcd";
constexpr const char* kMilk = "pcl-tutorials/correspondence_grouping/milk.pcd";

struct Input {
    pcl::PointCloud<pcl::PointXYZ>::Ptr xyz{new pcl::PointCloud<pcl::PointXYZ>};
    pcl::PointCloud<pcl::Normal>::Ptr normals{new pcl::PointCloud<pcl::Normal>};
    pk::PointCloud cloud;  // the same floats; normals as stored (bun0) or PCA-computed (milk)
};

/// Loads `rel`; normals: the file's when it has them, else pointkit's PCA over `normal_radius`
/// (then copied to PCL, so both detectors see the same normals).
Input load(const std::string& rel, float normal_radius) {
    Input in;
    const std::string path = pk::testing::data_path(rel).string();
    EXPECT_EQ(pcl::io::loadPCDFile(path, *in.xyz), 0);
    for (const auto& p : *in.xyz) in.cloud.positions.emplace_back(p.x, p.y, p.z);
    in.cloud.width = static_cast<uint32_t>(in.cloud.positions.size());
    in.cloud.height = 1;
    pcl::PCLPointCloud2 blob;
    pcl::io::loadPCDFile(path, blob);
    const bool has_normals = std::any_of(blob.fields.begin(), blob.fields.end(),
                                         [](const auto& f) { return f.name == "normal_x"; });
    if (has_normals) {
        EXPECT_EQ(pcl::io::loadPCDFile(path, *in.normals), 0);
        for (const auto& n : *in.normals) {
            in.cloud.normals.emplace_back(n.normal_x, n.normal_y, n.normal_z);
            in.cloud.curvatures.push_back(n.curvature);
        }
    } else {
        in.cloud = pk::with_normals(in.cloud, {.radius = normal_radius});
        in.normals->resize(in.cloud.size());
        for (std::size_t i = 0; i < in.cloud.size(); ++i) {
            (*in.normals)[i].normal_x = in.cloud.normals[i].x();
            (*in.normals)[i].normal_y = in.cloud.normals[i].y();
            (*in.normals)[i].normal_z = in.cloud.normals[i].z();
            (*in.normals)[i].curvature = in.cloud.curvatures[i];
        }
    }
    return in;
}

/// |A and B| / max(|A|, |B|) of two index sets; prints both sizes and the overlap.
double overlap(pcl::Indices ref, pk::Indices got, const std::string& label) {
    std::sort(ref.begin(), ref.end());
    std::vector<int> common;
    std::set_intersection(ref.begin(), ref.end(), got.begin(), got.end(),
                          std::back_inserter(common));
    const std::size_t denom = std::max(ref.size(), got.size());
    const double o =
        denom == 0 ? 1.0 : static_cast<double>(common.size()) / static_cast<double>(denom);
    std::printf("%s: PCL %zu, pointkit %zu, common %zu, overlap %.2f%%\n", label.c_str(),
                ref.size(), got.size(), common.size(), 100.0 * o);
    return o;
}

TEST(KeypointsParity, UniformSamplingMatchesPcl) {
    POINTKIT_REQUIRE_DATA(kMilk);
    const Input in = load(kMilk, 0.01f);
    for (const float leaf : {0.015f, 0.01f, 0.005f}) {
        pcl::UniformSampling<pcl::PointXYZ> us;
        us.setInputCloud(in.xyz);
        us.setRadiusSearch(leaf);
        pcl::PointCloud<pcl::PointXYZ> out;
        us.filter(out);
        pcl::Indices ref;
        // UniformSampling keeps input points; recover their indices from the removed set.
        pcl::UniformSampling<pcl::PointXYZ> us2(true);
        us2.setInputCloud(in.xyz);
        us2.setRadiusSearch(leaf);
        us2.filter(out);
        std::vector<char> removed(in.xyz->size(), 0);
        for (const int r : *us2.getRemovedIndices()) removed[static_cast<std::size_t>(r)] = 1;
        for (std::size_t i = 0; i < removed.size(); ++i)
            if (removed[i] == 0) ref.push_back(static_cast<int>(i));
        ASSERT_EQ(ref.size(), out.size());
        const pk::Indices got = pk::uniform_keypoints(in.cloud, {.radius = leaf});
        EXPECT_EQ(overlap(ref, got, "uniform milk " + std::to_string(leaf)), 1.0);
        EXPECT_EQ(pcl::Indices(got.begin(), got.end()), ref);
    }
}

struct IssCase {
    const char* file;
    float salient;
    float non_max;
    float border;
};

class IssParity : public ::testing::TestWithParam<IssCase> {};

TEST_P(IssParity, SameKeyPoints) {
    const IssCase c = GetParam();
    POINTKIT_REQUIRE_DATA(c.file);
    const Input in = load(c.file, 0.01f);
    pcl::ISSKeypoint3D<pcl::PointXYZ, pcl::PointXYZ, pcl::Normal> iss;
    iss.setInputCloud(in.xyz);
    iss.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
    iss.setSalientRadius(c.salient);
    iss.setNonMaxRadius(c.non_max);
    iss.setThreshold21(0.975);
    iss.setThreshold32(0.975);
    iss.setMinNeighbors(5);
    iss.setNumberOfThreads(1);
    if (c.border > 0.0f) {
        iss.setBorderRadius(c.border);
        iss.setNormals(in.normals);
    }
    pcl::PointCloud<pcl::PointXYZ> keys;
    iss.compute(keys);
    const pcl::Indices ref = iss.getKeypointsIndices()->indices;

    const pk::KdTree tree(in.cloud);
    const pk::KeypointResult got = pk::detect_iss_keypoints(
        in.cloud, tree,
        {.salient_radius = c.salient, .non_max_radius = c.non_max, .border_radius = c.border});
    EXPECT_FALSE(got.indices.empty());
    const double o = overlap(ref, got.indices,
                             std::string("ISS ") + c.file + " s=" + std::to_string(c.salient) +
                                 " b=" + std::to_string(c.border));
    EXPECT_GE(o, kMinOverlap);
}

INSTANTIATE_TEST_SUITE_P(Inputs, IssParity,
                         ::testing::Values(IssCase{kBunny, 0.03f, 0.02f, 0.0f},
                                           IssCase{kBunny, 0.02f, 0.015f, 0.015f},
                                           IssCase{kMilk, 0.012f, 0.008f, 0.0f},
                                           IssCase{kMilk, 0.012f, 0.008f, 0.008f}),
                         pointkit::testing::ByFile{});

struct HarrisCase {
    const char* file;
    float radius;
    pcl::HarrisKeypoint3D<pcl::PointXYZ, pcl::PointXYZI, pcl::Normal>::ResponseMethod pcl_method;
    pk::HarrisResponse method;
    float threshold;
};

class HarrisParity : public ::testing::TestWithParam<HarrisCase> {};

TEST_P(HarrisParity, SameKeyPointsAndCorners) {
    const HarrisCase c = GetParam();
    POINTKIT_REQUIRE_DATA(c.file);
    const Input in = load(c.file, c.radius);
    pcl::HarrisKeypoint3D<pcl::PointXYZ, pcl::PointXYZI, pcl::Normal> harris(c.pcl_method, c.radius,
                                                                             c.threshold);
    harris.setInputCloud(in.xyz);
    harris.setNormals(in.normals);
    harris.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
    harris.setNumberOfThreads(1);
    harris.setRefine(true);
    pcl::PointCloud<pcl::PointXYZI> keys;
    harris.compute(keys);
    const pcl::Indices ref = harris.getKeypointsIndices()->indices;

    const pk::KdTree tree(in.cloud);
    const pk::KeypointResult got = pk::detect_harris_keypoints(
        in.cloud, tree, {.radius = c.radius, .method = c.method, .threshold = c.threshold});
    EXPECT_FALSE(got.indices.empty());
    const std::string label = std::string("Harris ") + c.file + " method " +
                              std::to_string(static_cast<int>(c.method)) +
                              " r=" + std::to_string(c.radius);
    EXPECT_GE(overlap(ref, got.indices, label), kMinOverlap);
    // Refined corners of the common key points, and responses.
    std::size_t compared = 0;
    std::size_t close = 0;
    float worst = 0.0f;
    for (std::size_t k = 0; k < ref.size(); ++k) {
        const auto it = std::lower_bound(got.indices.begin(), got.indices.end(), ref[k]);
        if (it == got.indices.end() || *it != ref[k]) continue;
        const auto slot = static_cast<std::size_t>(it - got.indices.begin());
        const Eigen::Vector3f p(keys[k].x, keys[k].y, keys[k].z);
        const float d = (p - got.positions[slot]).norm();
        worst = std::max(worst, d);
        ++compared;
        if (d <= 1e-5f) ++close;
        EXPECT_NEAR(keys[k].intensity, got.responses[slot],
                    1e-4f * std::max(1.0f, std::fabs(keys[k].intensity)));
    }
    std::printf("%s: %zu corners compared, %zu within 1e-5 m, worst %.3g m\n", label.c_str(),
                compared, close, static_cast<double>(worst));
    EXPECT_GE(static_cast<double>(close), kMinOverlap * static_cast<double>(compared));
}

using PclHarris = pcl::HarrisKeypoint3D<pcl::PointXYZ, pcl::PointXYZI, pcl::Normal>;
INSTANTIATE_TEST_SUITE_P(
    Inputs, HarrisParity,
    ::testing::Values(
        HarrisCase{kBunny, 0.02f, PclHarris::HARRIS, pk::HarrisResponse::kHarris, 0.0f},
        HarrisCase{kBunny, 0.02f, PclHarris::NOBLE, pk::HarrisResponse::kNoble, 0.0f},
        HarrisCase{kBunny, 0.02f, PclHarris::LOWE, pk::HarrisResponse::kLowe, 0.0f},
        HarrisCase{kBunny, 0.02f, PclHarris::TOMASI, pk::HarrisResponse::kTomasi, 0.0f},
        HarrisCase{kBunny, 0.02f, PclHarris::CURVATURE, pk::HarrisResponse::kCurvature, 0.0f},
        HarrisCase{kMilk, 0.01f, PclHarris::HARRIS, pk::HarrisResponse::kHarris, 0.0f},
        HarrisCase{kMilk, 0.01f, PclHarris::NOBLE, pk::HarrisResponse::kNoble, 1e-4f},
        HarrisCase{kMilk, 0.01f, PclHarris::TOMASI, pk::HarrisResponse::kTomasi, 0.0f},
        HarrisCase{kMilk, 0.01f, PclHarris::CURVATURE, pk::HarrisResponse::kCurvature, 0.0f}),
    pointkit::testing::ByFile{});

#ifdef POINTKIT_HAVE_CLI
/// What `pointkit keypoints` and `pointkit features` write loads into PCL's point and signature
/// types, with the numbers the library computes.
TEST(KeypointsParityCli, OutputsLoadIntoPclTypes) {
    POINTKIT_REQUIRE_DATA(kMilk);
    const std::string in = pk::testing::data_path(kMilk).string();
    const auto dir = pk::testing::temp_dir("keypoints-cli-parity");
    const std::string keys = (dir / "keys.pcd").string();
    const std::string harris = (dir / "harris.pcd").string();
    const std::string fpfh = (dir / "fpfh.pcd").string();
    ASSERT_EQ(
        pk::testing::run_cli("keypoints uniform '" + in + "' -o '" + keys + "' -r 0.015").code, 0);
    ASSERT_EQ(
        pk::testing::run_cli("keypoints harris '" + in + "' -o '" + harris + "' -r 0.01").code, 0);
    const auto run =
        pk::testing::run_cli("features fpfh '" + in + "' -o '" + fpfh +
                             "' -r 0.03 --normal-radius 0.01 --keypoints uniform:0.015");
    ASSERT_EQ(run.code, 0) << run.err;

    pcl::PointCloud<pcl::PointXYZ> k;
    ASSERT_EQ(pcl::io::loadPCDFile(keys, k), 0);
    pcl::PointCloud<pcl::PointXYZI> h;
    ASSERT_EQ(pcl::io::loadPCDFile(harris, h), 0);
    pcl::PointCloud<pcl::FPFHSignature33> f;
    ASSERT_EQ(pcl::io::loadPCDFile(fpfh, f), 0);

    pk::PointCloud cloud = pk::read_point_cloud(in);
    const pk::Indices ref_keys = pk::uniform_keypoints(cloud, {.radius = 0.015f});
    ASSERT_EQ(k.size(), ref_keys.size());
    for (std::size_t i = 0; i < k.size(); ++i) {
        const auto& p = cloud.positions[static_cast<std::size_t>(ref_keys[i])];
        EXPECT_EQ(k[i].x, p.x());
        EXPECT_EQ(k[i].z, p.z());
    }
    EXPECT_GT(h.size(), 0u);
    cloud = pk::with_normals(cloud, {.radius = 0.01f});
    const pk::KdTree tree(cloud);
    const pk::DescriptorResult d = pk::compute_fpfh(cloud, tree, {.radius = 0.03f}, ref_keys);
    ASSERT_EQ(f.size(), d.descriptors.rows());
    for (std::size_t i = 0; i < f.size(); ++i)
        for (int b = 0; b < pk::kFpfhSize; ++b)
            ASSERT_EQ(f[i].histogram[b], d.descriptors.row(i)[static_cast<std::size_t>(b)]) << i;
    std::filesystem::remove_all(dir);
}
#endif

}  // namespace
