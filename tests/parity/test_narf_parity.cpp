// SPDX-License-Identifier: BSD-3-Clause
// The NARF family against PCL 1.13 on the milk scene of PCL's correspondence-grouping tutorial
// (a 640 x 480 Kinect frame, 307,200 points with NaNs): range images (spherical and planar)
// pixel by pixel; border flags, border directions and surface-change scores; NARF key points; NARF
// descriptors (relative L1 <= 1e-3 for >= 99 % of key points).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <pcl/features/narf_descriptor.h>
#include <pcl/features/range_image_border_extractor.h>
#include <pcl/io/pcd_io.h>
#include <pcl/keypoints/narf_keypoint.h>
#include <pcl/point_types.h>
#include <pcl/range_image/range_image.h>
#include <pcl/range_image/range_image_planar.h>

#include "param_names.hpp"
#include "pointkit/features/narf_descriptor.hpp"
#include "pointkit/features/range_image.hpp"
#include "pointkit/features/range_image_borders.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/keypoints/narf_keypoint.hpp"
#include "test_data.hpp"

namespace pk = pointkit;

namespace {

constexpr const char* kScene =
    "pcl-tutorials/correspondence_grouping/milk_cartoon_all_small_clorox.pcd";

struct Scene {
    pcl::PointCloud<pcl::PointXYZ> pcl_cloud;
    pk::PointCloud cloud;
};

const Scene& scene() {
    static const Scene s = [] {
        Scene out;
        const std::string path = pk::testing::data_path(kScene).string();
        EXPECT_EQ(pcl::io::loadPCDFile(path, out.pcl_cloud), 0);
        // Element-by-element copy so both libraries see the same floats.
        for (const auto& p : out.pcl_cloud) out.cloud.positions.emplace_back(p.x, p.y, p.z);
        out.cloud.width = out.pcl_cloud.width;
        out.cloud.height = out.pcl_cloud.height;
        return out;
    }();
    return s;
}

Eigen::Affine3f to_pcl_pose(const pk::Isometry3f& pose) {
    Eigen::Affine3f a;
    a.matrix() = pose.matrix();
    return a;
}

/// Compares two range images pixel by pixel: same size and offsets, identical ranges (or both
/// the same infinity), 3D points within `point_tolerance` [m].
void compare_images(const pcl::RangeImage& ref, const pk::RangeImage& got, float point_tolerance,
                    const std::string& label) {
    ASSERT_EQ(static_cast<int>(ref.width), got.width()) << label;
    ASSERT_EQ(static_cast<int>(ref.height), got.height()) << label;
    EXPECT_EQ(ref.getImageOffsetX(), got.offset_x()) << label;
    EXPECT_EQ(ref.getImageOffsetY(), got.offset_y()) << label;
    std::size_t range_mismatch = 0;
    std::size_t point_mismatch = 0;
    std::size_t finite = 0;
    double worst_point = 0.0;
    for (int y = 0; y < got.height(); ++y) {
        for (int x = 0; x < got.width(); ++x) {
            const pcl::PointWithRange& r = ref.getPoint(x, y);
            const float gr = got.range(x, y);
            const bool same = (r.range == gr) || (std::isnan(r.range) && std::isnan(gr));
            if (!same && range_mismatch++ < 3)
                std::printf("  (%d, %d): PCL %.9g, pointkit %.9g\n", x, y, r.range, gr);
            if (!std::isfinite(r.range)) {
                if (std::isfinite(got.point(x, y).x()) != std::isfinite(r.x)) ++point_mismatch;
                continue;
            }
            ++finite;
            if (!std::isfinite(r.x)) {
                if (std::isfinite(got.point(x, y).x())) ++point_mismatch;
                continue;
            }
            const double d = (got.point(x, y) - Eigen::Vector3f(r.x, r.y, r.z)).norm();
            worst_point = std::max(worst_point, d);
            if (!(d <= point_tolerance)) ++point_mismatch;
        }
    }
    std::printf(
        "[%s] %d x %d, %zu finite pixels, range mismatches %zu, point mismatches %zu, "
        "worst point error %.3g m\n",
        label.c_str(), got.width(), got.height(), finite, range_mismatch, point_mismatch,
        worst_point);
    EXPECT_GT(finite, 0u) << label;
    EXPECT_EQ(range_mismatch, 0u) << label;
    EXPECT_EQ(point_mismatch, 0u) << label;
}

struct SphericalCase {
    const char* label;
    float resolution_deg;
    float width_deg;
    float height_deg;
    pcl::RangeImage::CoordinateFrame pcl_frame;
    pk::RangeImageFrame frame;
    float noise_level;
    float min_range;
    int border_size;
    int pose;  ///< 0: identity (the scene is behind the sensor), 1: the scene's, 2: perturbed
};

/// The scene's points have z in [-2.06, -0.5] (the Kinect looked along -z, y up): the camera
/// pose is a half turn about x, optionally tilted and moved a little.
pk::Isometry3f case_pose(bool perturbed) {
    pk::Isometry3f pose = pk::Isometry3f::Identity();
    pose.linear() =
        Eigen::AngleAxisf(static_cast<float>(M_PI), Eigen::Vector3f::UnitX()).toRotationMatrix();
    if (perturbed) {
        pose.linear() = pose.linear() * (Eigen::AngleAxisf(0.3f, Eigen::Vector3f::UnitY()) *
                                         Eigen::AngleAxisf(-0.2f, Eigen::Vector3f::UnitX()))
                                            .toRotationMatrix();
        pose.translation() = Eigen::Vector3f(0.05f, -0.02f, 0.1f);
    }
    return pose;
}

class RangeImageParity : public ::testing::TestWithParam<SphericalCase> {};

TEST_P(RangeImageParity, SphericalPixelsIdentical) {
    POINTKIT_REQUIRE_DATA(kScene);
    const SphericalCase& c = GetParam();
    const Scene& s = scene();
    const pk::Isometry3f pose = c.pose == 0 ? pk::Isometry3f::Identity() : case_pose(c.pose == 2);

    pcl::RangeImage ref;
    ref.createFromPointCloud(s.pcl_cloud, pcl::deg2rad(c.resolution_deg), pcl::deg2rad(c.width_deg),
                             pcl::deg2rad(c.height_deg), to_pcl_pose(pose), c.pcl_frame,
                             c.noise_level, c.min_range, c.border_size);
    const pk::RangeImage got =
        pk::create_range_image(s.cloud, pose,
                               {.angular_resolution_x = pk::range_image_deg2rad(c.resolution_deg),
                                .angular_resolution_y = pk::range_image_deg2rad(c.resolution_deg),
                                .max_angle_width = pk::range_image_deg2rad(c.width_deg),
                                .max_angle_height = pk::range_image_deg2rad(c.height_deg),
                                .frame = c.frame,
                                .noise_level = c.noise_level,
                                .min_range = c.min_range,
                                .border_size = c.border_size});
    // 3D points are recomputed from the same range and pixel with the same float expressions;
    // only libm's sin/cos could differ, so 1 um is generous.
    compare_images(ref, got, 1e-6f, c.label);
}

INSTANTIATE_TEST_SUITE_P(
    MilkScene, RangeImageParity,
    ::testing::Values(
        SphericalCase{"default_0.5deg", 0.5f, 360.0f, 180.0f, pcl::RangeImage::CAMERA_FRAME,
                      pk::RangeImageFrame::kCamera, 0.0f, 0.0f, 1, 1},
        SphericalCase{"fine_0.1deg_fov", 0.1f, 70.0f, 60.0f, pcl::RangeImage::CAMERA_FRAME,
                      pk::RangeImageFrame::kCamera, 0.0f, 0.0f, 0, 1},
        SphericalCase{"behind_the_sensor", 0.5f, 360.0f, 180.0f, pcl::RangeImage::CAMERA_FRAME,
                      pk::RangeImageFrame::kCamera, 0.0f, 0.0f, 0, 0},
        SphericalCase{"noise_minrange_border", 0.2f, 360.0f, 180.0f, pcl::RangeImage::CAMERA_FRAME,
                      pk::RangeImageFrame::kCamera, 0.01f, 0.6f, 3, 1},
        SphericalCase{"laser_rotated", 0.25f, 360.0f, 180.0f, pcl::RangeImage::LASER_FRAME,
                      pk::RangeImageFrame::kLaser, 0.0f, 0.0f, 1, 2},
        SphericalCase{"camera_rotated_native", 0.09f, 360.0f, 180.0f, pcl::RangeImage::CAMERA_FRAME,
                      pk::RangeImageFrame::kCamera, 0.005f, 0.0f, 0, 2}),
    pointkit::testing::ByLabel{});

TEST(RangeImageParity, UncroppedKeepsFullFieldOfView) {
    POINTKIT_REQUIRE_DATA(kScene);
    const Scene& s = scene();
    pcl::RangeImage ref;
    ref.createFromPointCloud(s.pcl_cloud, pcl::deg2rad(0.3f), pcl::deg2rad(80.0f),
                             pcl::deg2rad(60.0f), to_pcl_pose(case_pose(false)),
                             pcl::RangeImage::CAMERA_FRAME, 0.0f, 0.0f,
                             std::numeric_limits<int>::min());
    const pk::RangeImage got =
        pk::create_range_image(s.cloud, case_pose(false),
                               {.angular_resolution_x = pk::range_image_deg2rad(0.3f),
                                .angular_resolution_y = pk::range_image_deg2rad(0.3f),
                                .max_angle_width = pk::range_image_deg2rad(80.0f),
                                .max_angle_height = pk::range_image_deg2rad(60.0f),
                                .crop = false});
    compare_images(ref, got, 0.0f, "uncropped");
}

TEST(RangeImageParity, PlanarPixelsIdentical) {
    POINTKIT_REQUIRE_DATA(kScene);
    const Scene& s = scene();
    const pk::Isometry3f pose = case_pose(true);
    pcl::RangeImagePlanar ref;
    ref.createFromPointCloudWithFixedSize(s.pcl_cloud, 320, 240, 159.5f, 119.5f, 262.5f, 262.5f,
                                          to_pcl_pose(pose), pcl::RangeImage::CAMERA_FRAME, 0.002f,
                                          0.0f);
    const pk::RangeImage got = pk::create_planar_range_image(s.cloud, pose,
                                                             {.width = 320,
                                                              .height = 240,
                                                              .center_x = 159.5f,
                                                              .center_y = 119.5f,
                                                              .focal_length_x = 262.5f,
                                                              .focal_length_y = 262.5f,
                                                              .noise_level = 0.002f});
    compare_images(ref, got, 1e-6f, "planar");
}

TEST(RangeImageParity, DepthImageIdentical) {
    POINTKIT_REQUIRE_DATA(kScene);
    const Scene& s = scene();
    std::vector<float> depth;
    for (const auto& p : s.pcl_cloud) depth.push_back(std::isfinite(p.z) ? -p.z : 0.0f);
    for (float desired : {0.0f, pcl::deg2rad(0.3f)}) {
        pcl::RangeImagePlanar ref;
        ref.setDepthImage(depth.data(), 640, 480, 319.5f, 239.5f, 525.0f, 525.0f, desired);
        const pk::RangeImage got =
            pk::range_image_from_depth(depth, 640, 480, 319.5f, 239.5f, 525.0f, 525.0f, desired);
        compare_images(ref, got, 0.0f, desired == 0.0f ? "depth" : "depth_skip");
    }
}

/// A PCL range image and pointkit's, built from the same cloud with the same parameters.
struct ImagePair {
    pcl::RangeImage ref;
    pk::RangeImage got;
};

ImagePair make_images(float resolution_deg, int pose_kind) {
    const Scene& s = scene();
    const pk::Isometry3f pose = case_pose(pose_kind == 2);
    ImagePair out;
    out.ref.createFromPointCloud(s.pcl_cloud, pcl::deg2rad(resolution_deg), pcl::deg2rad(360.0f),
                                 pcl::deg2rad(180.0f), to_pcl_pose(pose),
                                 pcl::RangeImage::CAMERA_FRAME, 0.0f, 0.0f, 1);
    const float res = pk::range_image_deg2rad(resolution_deg);
    out.got = pk::create_range_image(
        s.cloud, pose,
        {.angular_resolution_x = res, .angular_resolution_y = res, .border_size = 1});
    return out;
}

class BorderParity : public ::testing::TestWithParam<std::pair<float, int>> {};

TEST_P(BorderParity, FlagsDirectionsAndSurfaceChanges) {
    POINTKIT_REQUIRE_DATA(kScene);
    const auto [resolution_deg, pose_kind] = GetParam();
    ImagePair images = make_images(resolution_deg, pose_kind);
    ASSERT_EQ(static_cast<int>(images.ref.width), images.got.width());
    ASSERT_EQ(static_cast<int>(images.ref.height), images.got.height());

    pcl::RangeImageBorderExtractor extractor(&images.ref);
    pcl::PointCloud<pcl::BorderDescription> ref_borders;
    extractor.compute(ref_borders);
    const float* ref_scores = extractor.getSurfaceChangeScores();
    const Eigen::Vector3f* ref_change_dirs = extractor.getSurfaceChangeDirections();
    Eigen::Vector3f** ref_dirs = extractor.getBorderDirections();

    const pk::RangeImageBorders got = pk::extract_range_image_borders(images.got);
    ASSERT_EQ(got.traits.size(), ref_borders.size());
    std::size_t trait_mismatch = 0;
    std::size_t obstacle = 0;
    std::size_t direction_mismatch = 0;
    std::size_t score_mismatch = 0;
    std::size_t scored = 0;
    double worst_direction = 0.0;
    double worst_score = 0.0;
    for (std::size_t i = 0; i < got.traits.size(); ++i) {
        const auto ref_traits = static_cast<uint16_t>(ref_borders[i].traits.to_ulong());
        if (ref_traits != got.traits[i]) ++trait_mismatch;
        if (ref_traits & pk::kObstacleBorder) ++obstacle;
        const bool ref_has_dir = ref_dirs[i] != nullptr;
        const bool got_has_dir = !std::isnan(got.border_directions[i].x());
        if (ref_has_dir != got_has_dir) {
            ++direction_mismatch;
        } else if (ref_has_dir) {
            const double d = (*ref_dirs[i] - got.border_directions[i]).norm();
            worst_direction = std::max(worst_direction, d);
            if (d > 1e-4) ++direction_mismatch;
        }
        if (ref_scores[i] > 0.0f) ++scored;
        const double ds = std::abs(ref_scores[i] - got.surface_change_scores[i]);
        worst_score = std::max(worst_score, ds);
        if (ds > 1e-4) ++score_mismatch;
        if (ref_scores[i] > 0.0f && ds <= 1e-4) {
            // Directions are defined up to sign for principal curvatures.
            const double dd =
                std::min((ref_change_dirs[i] - got.surface_change_directions[i]).norm(),
                         (ref_change_dirs[i] + got.surface_change_directions[i]).norm());
            if (dd > 1e-3) ++score_mismatch;
        }
    }
    std::printf(
        "[borders %.2f deg pose %d] %d x %d: %zu obstacle, %zu shadow, %zu veil pixels; "
        "trait mismatches %zu, direction mismatches %zu (worst %.3g), surface-change "
        "mismatches %zu of %zu scored (worst %.3g)\n",
        resolution_deg, pose_kind, images.got.width(), images.got.height(), obstacle,
        got.shadow_borders, got.veil_points, trait_mismatch, direction_mismatch, worst_direction,
        score_mismatch, scored, worst_score);
    EXPECT_GT(obstacle, 50u);
    EXPECT_EQ(obstacle, got.obstacle_borders);
    EXPECT_EQ(trait_mismatch, 0u);
    EXPECT_EQ(direction_mismatch, 0u);
    EXPECT_EQ(score_mismatch, 0u);
}

INSTANTIATE_TEST_SUITE_P(MilkScene, BorderParity,
                         ::testing::Values(std::make_pair(0.2f, 1), std::make_pair(0.1f, 1),
                                           std::make_pair(0.3f, 2)));

struct KeypointCase {
    const char* label;
    float resolution_deg;
    float support_size;
    bool sparse;
    bool straight_edges;
    bool nms;
};

class NarfKeypointParity : public ::testing::TestWithParam<KeypointCase> {};

TEST_P(NarfKeypointParity, SameKeypointsAndInterestImage) {
    POINTKIT_REQUIRE_DATA(kScene);
    const KeypointCase& k = GetParam();
    ImagePair images = make_images(k.resolution_deg, 1);

    pcl::RangeImageBorderExtractor extractor;
    pcl::NarfKeypoint detector(&extractor);
    detector.setRangeImage(&images.ref);
    detector.getParameters().support_size = k.support_size;
    detector.getParameters().calculate_sparse_interest_image = k.sparse;
    detector.getParameters().add_points_on_straight_edges = k.straight_edges;
    detector.getParameters().do_non_maximum_suppression = k.nms;
    pcl::PointCloud<int> ref_indices;
    detector.compute(ref_indices);
    const float* ref_interest = detector.getInterestImage();

    const pk::NarfKeypointParams params{.support_size = k.support_size,
                                        .add_points_on_straight_edges = k.straight_edges,
                                        .do_non_maximum_suppression = k.nms,
                                        .sparse_interest_image = k.sparse,
                                        .threads = 2};
    const pk::NarfKeypointResult got = pk::detect_narf_keypoints(images.got, params);
    // The sparse image's centres are evaluated in parallel: one thread must give the same.
    pk::NarfKeypointParams one_thread = params;
    one_thread.threads = 1;
    const pk::NarfKeypointResult got_one = pk::detect_narf_keypoints(images.got, one_thread);
    EXPECT_EQ(got_one.interest_image, got.interest_image) << k.label;
    EXPECT_EQ(got_one.indices, got.indices) << k.label;
    std::size_t interest_mismatch = 0;
    double worst = 0.0;
    for (std::size_t i = 0; i < got.interest_image.size(); ++i) {
        const double d = std::abs(ref_interest[i] - got.interest_image[i]);
        worst = std::max(worst, d);
        if (d > 1e-5) ++interest_mismatch;
    }
    std::vector<int> ref(ref_indices.begin(), ref_indices.end());
    std::size_t common = 0;
    for (int i : got.indices) common += std::binary_search(ref.begin(), ref.end(), i) ? 1 : 0;
    std::printf(
        "[%s] %d x %d: PCL %zu key points, pointkit %zu, common %zu; interest-image "
        "mismatches %zu (worst %.3g)\n",
        k.label, images.got.width(), images.got.height(), ref.size(), got.indices.size(), common,
        interest_mismatch, worst);
    EXPECT_GT(ref.size(), 5u) << k.label;
    EXPECT_EQ(got.indices, ref) << k.label;
    EXPECT_EQ(interest_mismatch, 0u) << k.label;
}

INSTANTIATE_TEST_SUITE_P(
    MilkScene, NarfKeypointParity,
    ::testing::Values(KeypointCase{"sparse_0.2deg_s0.1", 0.2f, 0.1f, true, false, true},
                      KeypointCase{"complete_0.2deg_s0.1", 0.2f, 0.1f, false, false, true},
                      KeypointCase{"sparse_0.1deg_s0.05", 0.1f, 0.05f, true, false, true},
                      KeypointCase{"sparse_0.5deg_s0.2_edges", 0.5f, 0.2f, true, true, true},
                      KeypointCase{"complete_0.3deg_s0.1_no_nms", 0.3f, 0.1f, false, false, false},
                      // A support large for the resolution: surface-change elements closer
                      // than the thinning's distance, so the thinning drops some.
                      KeypointCase{"sparse_0.3deg_s0.5", 0.3f, 0.5f, true, false, true}),
    pointkit::testing::ByLabel{});

struct DescriptorCase {
    const char* label;
    float resolution_deg;
    float keypoint_support;
    float support;
    bool rotation_invariant;
};

class NarfDescriptorParity : public ::testing::TestWithParam<DescriptorCase> {};

TEST_P(NarfDescriptorParity, DescriptorsAtKeypointsMatch) {
    POINTKIT_REQUIRE_DATA(kScene);
    const DescriptorCase& k = GetParam();
    ImagePair images = make_images(k.resolution_deg, 1);
    // Key points from pointkit (identical to PCL's, see above), plus a dense grid of valid
    // pixels so that the comparison covers many surface kinds.
    const pk::NarfKeypointResult keys =
        pk::detect_narf_keypoints(images.got, {.support_size = k.keypoint_support});
    std::vector<int> queries = keys.indices;
    for (std::size_t i = 0; i < images.got.size(); i += 97)
        if (std::isfinite(images.got.ranges()[i])) queries.push_back(static_cast<int>(i));

    pcl::NarfDescriptor narf(&images.ref, &queries);
    narf.getParameters().support_size = k.support;
    narf.getParameters().rotation_invariant = k.rotation_invariant;
    pcl::PointCloud<pcl::Narf36> ref;
    narf.compute(ref);

    const pk::NarfDescriptorResult got =
        pk::compute_narf_descriptors(images.got,
                                     {.support_size = k.support,
                                      .rotation_invariant = k.rotation_invariant,
                                      .all_rotations = true},
                                     queries);
    ASSERT_EQ(got.descriptors.rows(), ref.size()) << k.label;
    std::size_t agreeing = 0;
    std::size_t pose_mismatch = 0;
    double worst = 0.0;
    for (std::size_t i = 0; i < ref.size(); ++i) {
        double l1 = 0.0;
        double norm = 0.0;
        const auto row = got.descriptors.row(i);
        for (int d = 0; d < 36; ++d) {
            l1 += std::abs(static_cast<double>(row[d]) - ref[i].descriptor[d]);
            norm += std::abs(static_cast<double>(ref[i].descriptor[d]));
        }
        const double rel = norm > 0.0 ? l1 / norm : l1;
        worst = std::max(worst, rel);
        if (rel <= 1e-3) ++agreeing;
        const auto& p = got.poses[i];
        const float ref_pose[6] = {ref[i].x,    ref[i].y,     ref[i].z,
                                   ref[i].roll, ref[i].pitch, ref[i].yaw};
        for (int j = 0; j < 6; ++j)
            if (!(std::abs(p[j] - ref_pose[j]) <= 1e-4f)) {
                ++pose_mismatch;
                break;
            }
    }
    const double fraction = ref.empty() ? 0.0 : static_cast<double>(agreeing) / ref.size();
    std::printf(
        "[%s] %zu queries (%zu key points) -> %zu descriptors; within relative L1 1e-3: "
        "%.2f %% (worst %.3g); pose mismatches %zu\n",
        k.label, queries.size(), keys.indices.size(), ref.size(), 100.0 * fraction, worst,
        pose_mismatch);
    EXPECT_GT(ref.size(), 20u) << k.label;
    EXPECT_GE(fraction, 0.99) << k.label;
    EXPECT_EQ(pose_mismatch, 0u) << k.label;
}

INSTANTIATE_TEST_SUITE_P(
    MilkScene, NarfDescriptorParity,
    ::testing::Values(DescriptorCase{"rot_inv_0.2deg_s0.1", 0.2f, 0.1f, 0.1f, true},
                      DescriptorCase{"fixed_0.2deg_s0.1", 0.2f, 0.1f, 0.1f, false},
                      DescriptorCase{"rot_inv_0.1deg_s0.05", 0.1f, 0.05f, 0.05f, true}),
    pointkit::testing::ByLabel{});

}  // namespace
