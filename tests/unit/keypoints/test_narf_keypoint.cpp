// SPDX-License-Identifier: BSD-3-Clause
// NARF key points: a cube in front of a wall (key points at its corners, none on flat faces),
// equality across thread counts, sparse vs complete interest images, degenerate inputs and
// parameter checks.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/features/range_image.hpp"
#include "pointkit/keypoints/narf_keypoint.hpp"

namespace pk = pointkit;

namespace {

/// A 0.3 m cube, rotated so that three faces are visible, 1.2 m in front of the sensor, on a
/// wall 2 m away.
pk::PointCloud cube_scene() {
    pk::PointCloud cloud;
    const Eigen::Matrix3f R = (Eigen::AngleAxisf(0.6f, Eigen::Vector3f::UnitY()) *
                               Eigen::AngleAxisf(0.5f, Eigen::Vector3f::UnitX()))
                                  .toRotationMatrix();
    const Eigen::Vector3f centre(0.0f, 0.0f, 1.2f);
    constexpr int kN = 150;
    for (int face = 0; face < 6; ++face) {
        const int axis = face / 2;
        const float sign = face % 2 == 0 ? -1.0f : 1.0f;
        for (int i = 0; i <= kN; ++i) {
            for (int j = 0; j <= kN; ++j) {
                Eigen::Vector3f p;
                p[axis] = sign * 0.15f;
                p[(axis + 1) % 3] = -0.15f + 0.3f * static_cast<float>(i) / kN;
                p[(axis + 2) % 3] = -0.15f + 0.3f * static_cast<float>(j) / kN;
                cloud.positions.push_back(centre + R * p);
            }
        }
    }
    for (int i = 0; i <= 500; ++i)
        for (int j = 0; j <= 500; ++j)
            cloud.positions.emplace_back(-1.0f + 0.004f * j, -1.0f + 0.004f * i, 2.0f);
    cloud.width = static_cast<uint32_t>(cloud.size());
    return cloud;
}

const pk::RangeImage& cube_image() {
    static const pk::RangeImage image = [] {
        const float res = pk::range_image_deg2rad(0.3f);
        return pk::create_range_image(
            cube_scene(), pk::Isometry3f::Identity(),
            {.angular_resolution_x = res, .angular_resolution_y = res, .border_size = 1});
    }();
    return image;
}

TEST(NarfKeypoint, CubeCornersAreKeypointsFlatAreasAreNot) {
    const pk::RangeImage& image = cube_image();
    const pk::NarfKeypointResult r = pk::detect_narf_keypoints(image, {.support_size = 0.15f});
    ASSERT_FALSE(r.indices.empty());
    EXPECT_TRUE(std::is_sorted(r.indices.begin(), r.indices.end()));
    ASSERT_EQ(r.positions.size(), r.indices.size());
    ASSERT_EQ(r.responses.size(), r.indices.size());
    EXPECT_GE(r.candidates, r.indices.size());
    for (std::size_t k = 0; k < r.indices.size(); ++k) {
        const Eigen::Vector3f& p = r.positions[k];
        EXPECT_GE(r.responses[k], 0.45f);
        // Key points are on the cube (its points are within 0.26 m of the centre), near an
        // edge or corner, not on the flat wall far from the cube.
        EXPECT_LT((p - Eigen::Vector3f(0.0f, 0.0f, 1.2f)).norm(), 0.3f) << p.transpose();
    }
    // Key points are at least 0.25 * support apart.
    for (std::size_t a = 0; a < r.positions.size(); ++a)
        for (std::size_t b = a + 1; b < r.positions.size(); ++b)
            EXPECT_GE((r.positions[a] - r.positions[b]).norm(), 0.25f * 0.15f - 1e-6f);
    ASSERT_EQ(r.interest_image.size(), image.size());
}

TEST(NarfKeypoint, CompleteInterestImageIsIdenticalForOneAndTwoThreads) {
    const pk::RangeImage& image = cube_image();
    const pk::NarfKeypointResult one = pk::detect_narf_keypoints(
        image, {.support_size = 0.15f, .sparse_interest_image = false, .threads = 1});
    const pk::NarfKeypointResult two = pk::detect_narf_keypoints(
        image, {.support_size = 0.15f, .sparse_interest_image = false, .threads = 2});
    EXPECT_EQ(one.interest_image, two.interest_image);
    EXPECT_EQ(one.indices, two.indices);
    const pk::NarfKeypointResult sparse_one =
        pk::detect_narf_keypoints(image, {.support_size = 0.15f, .threads = 1});
    const pk::NarfKeypointResult sparse_two =
        pk::detect_narf_keypoints(image, {.support_size = 0.15f, .threads = 2});
    EXPECT_EQ(sparse_one.interest_image, sparse_two.interest_image);
    EXPECT_EQ(sparse_one.indices, sparse_two.indices);
}

TEST(NarfKeypoint, SparseAndCompleteFindMostlyTheSameKeypoints) {
    const pk::RangeImage& image = cube_image();
    const auto sparse = pk::detect_narf_keypoints(image, {.support_size = 0.15f});
    const auto complete =
        pk::detect_narf_keypoints(image, {.support_size = 0.15f, .sparse_interest_image = false});
    std::size_t common = 0;
    for (int i : sparse.indices)
        common += std::binary_search(complete.indices.begin(), complete.indices.end(), i);
    EXPECT_GE(2 * common, sparse.indices.size());
}

TEST(NarfKeypoint, MaxKeypointsKeepsTheStrongest) {
    const pk::RangeImage& image = cube_image();
    const auto all = pk::detect_narf_keypoints(image, {.support_size = 0.15f});
    const auto two = pk::detect_narf_keypoints(image, {.support_size = 0.15f, .max_keypoints = 2});
    ASSERT_GE(all.indices.size(), 2u);
    EXPECT_EQ(two.indices.size(), 2u);
    std::vector<float> r = all.responses;
    std::sort(r.rbegin(), r.rend());
    for (float v : two.responses) EXPECT_GE(v, r[1] - 1e-6f);
}

TEST(NarfKeypoint, FlatWallAndEmptyImageHaveNone) {
    pk::PointCloud wall;
    for (int i = 0; i <= 300; ++i)
        for (int j = 0; j <= 300; ++j)
            wall.positions.emplace_back(-0.6f + 0.004f * j, -0.6f + 0.004f * i, 2.0f);
    wall.width = static_cast<uint32_t>(wall.size());
    const pk::RangeImage image = pk::create_range_image(wall, pk::Isometry3f::Identity(), {});
    EXPECT_TRUE(pk::detect_narf_keypoints(image, {.support_size = 0.2f}).indices.empty());
    EXPECT_TRUE(
        pk::detect_narf_keypoints(pk::RangeImage{}, {.support_size = 0.2f}).indices.empty());
}

TEST(NarfKeypoint, RejectsBadParameters) {
    const pk::RangeImage& image = cube_image();
    EXPECT_THROW((void)pk::detect_narf_keypoints(image, {}), pk::InvalidArgument);
    EXPECT_THROW((void)pk::detect_narf_keypoints(image, {.support_size = -1.0f}),
                 pk::InvalidArgument);
    EXPECT_THROW(
        (void)pk::detect_narf_keypoints(image, {.support_size = 0.1f, .max_keypoints = -1}),
        pk::InvalidArgument);
    EXPECT_THROW(
        (void)pk::detect_narf_keypoints(image, {.support_size = 0.1f, .min_interest_value = 2.0f}),
        pk::InvalidArgument);
}

}  // namespace
