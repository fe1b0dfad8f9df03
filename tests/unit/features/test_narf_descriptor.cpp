// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/features/narf_descriptor.hpp"
#include "pointkit/features/range_image.hpp"

namespace pk = pointkit;

namespace {

/// A wall at 2 m with a square plate (0.3 m) 0.5 m in front of it.
pk::PointCloud plate_scene(float plate_z) {
    pk::PointCloud cloud;
    for (int i = 0; i <= 600; ++i)
        for (int j = 0; j <= 600; ++j)
            cloud.positions.emplace_back(-0.9f + 0.003f * j, -0.9f + 0.003f * i, 2.0f);
    for (int i = 0; i <= 300; ++i)
        for (int j = 0; j <= 300; ++j)
            cloud.positions.emplace_back(-0.15f + 0.001f * j, -0.15f + 0.001f * i, plate_z);
    cloud.width = static_cast<uint32_t>(cloud.size());
    return cloud;
}

pk::RangeImage image_of(const pk::PointCloud& cloud) {
    const float res = pk::range_image_deg2rad(0.25f);
    return pk::create_range_image(cloud, pk::Isometry3f::Identity(),
                                  {.angular_resolution_x = res, .angular_resolution_y = res});
}

int pixel_of(const pk::RangeImage& image, const Eigen::Vector3f& p) {
    int x = 0;
    int y = 0;
    float r = 0.0f;
    image.project(p, x, y, r);
    return static_cast<int>(image.index(x, y));
}

TEST(NarfDescriptor, FlatSurfaceIsZeroAndBorderIsNot) {
    const pk::RangeImage image = image_of(plate_scene(1.5f));
    const std::vector<int> q{pixel_of(image, {0.0f, 0.0f, 1.5f}),
                             pixel_of(image, {0.14f, 0.0f, 1.5f})};
    const pk::NarfDescriptorResult r =
        pk::compute_narf_descriptors(image, {.support_size = 0.2f}, q);
    ASSERT_EQ(r.descriptors.rows(), 2u);
    EXPECT_EQ(r.descriptors.name, "narf");
    EXPECT_EQ(r.descriptors.dim, pk::kNarfDescriptorSize);
    EXPECT_EQ(r.invalid, 0u);
    EXPECT_EQ(r.query, (std::vector<int>{0, 1}));
    // Centre of the plate: the whole 0.2 m patch is flat.
    for (float v : r.descriptors.row(0)) EXPECT_NEAR(v, 0.0f, 1e-3f);
    // Near the edge: beams that leave the plate see the background.
    float strongest = 0.0f;
    for (float v : r.descriptors.row(1)) {
        EXPECT_GE(v, -0.5f);
        EXPECT_LE(v, 0.5f);
        strongest = std::max(strongest, std::abs(v));
    }
    EXPECT_GT(strongest, 0.1f);
    // The pose is at the point, its z axis along the plate normal (+z, away from the sensor).
    EXPECT_NEAR(r.poses[0][0], 0.0f, 0.01f);
    EXPECT_NEAR(r.poses[0][2], 1.5f, 0.01f);
}

TEST(NarfDescriptor, RotationInvarianceAndAllRotations) {
    const pk::RangeImage image = image_of(plate_scene(1.5f));
    const std::vector<int> q{pixel_of(image, {0.13f, 0.13f, 1.5f})};
    const auto fixed =
        pk::compute_narf_descriptors(image, {.support_size = 0.2f, .rotation_invariant = false}, q);
    const auto best = pk::compute_narf_descriptors(image, {.support_size = 0.2f}, q);
    const auto all =
        pk::compute_narf_descriptors(image, {.support_size = 0.2f, .all_rotations = true}, q);
    ASSERT_EQ(fixed.descriptors.rows(), 1u);
    ASSERT_EQ(best.descriptors.rows(), 1u);
    ASSERT_GE(all.descriptors.rows(), 1u);
    for (std::size_t d = 0; d < 36; ++d)
        EXPECT_EQ(best.descriptors.row(0)[d], all.descriptors.row(0)[d]);
    for (int qi : all.query) EXPECT_EQ(qi, 0);
}

TEST(NarfDescriptor, InvalidPixelGivesNanRowAndAllPixelsMode) {
    const pk::RangeImage image = image_of(plate_scene(1.5f));
    int invalid_pixel = -1;
    for (std::size_t i = 0; i < image.size(); ++i)
        if (!std::isfinite(image.ranges()[i])) {
            invalid_pixel = static_cast<int>(i);
            break;
        }
    ASSERT_GE(invalid_pixel, 0);
    const std::vector<int> q{invalid_pixel};
    const auto r = pk::compute_narf_descriptors(image, {.support_size = 0.2f}, q);
    ASSERT_EQ(r.descriptors.rows(), 1u);
    EXPECT_FALSE(r.descriptors.is_valid(0));
    EXPECT_EQ(r.invalid, 1u);
    const auto none =
        pk::compute_narf_descriptors(image, {.support_size = 0.2f, .all_rotations = true}, q);
    EXPECT_EQ(none.descriptors.rows(), 0u);
}

TEST(NarfDescriptor, IdenticalForOneAndTwoThreads) {
    const pk::RangeImage image = image_of(plate_scene(1.5f));
    std::vector<int> q;
    for (std::size_t i = 0; i < image.size(); i += 37)
        if (std::isfinite(image.ranges()[i])) q.push_back(static_cast<int>(i));
    const auto one = pk::compute_narf_descriptors(image, {.support_size = 0.2f, .threads = 1}, q);
    const auto two = pk::compute_narf_descriptors(image, {.support_size = 0.2f, .threads = 2}, q);
    ASSERT_EQ(one.descriptors.data.size(), two.descriptors.data.size());
    for (std::size_t i = 0; i < one.descriptors.data.size(); ++i) {
        const float a = one.descriptors.data[i];
        const float b = two.descriptors.data[i];
        EXPECT_TRUE(a == b || (std::isnan(a) && std::isnan(b)));
    }
}

TEST(NarfDescriptor, RejectsBadParameters) {
    const pk::RangeImage image = image_of(plate_scene(1.5f));
    EXPECT_THROW((void)pk::compute_narf_descriptors(image, {}), pk::InvalidArgument);
    const std::vector<int> q{static_cast<int>(image.size())};
    EXPECT_THROW((void)pk::compute_narf_descriptors(image, {.support_size = 0.1f}, q),
                 pk::InvalidArgument);
}

}  // namespace
