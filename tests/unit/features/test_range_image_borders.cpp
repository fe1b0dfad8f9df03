// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/features/range_image.hpp"
#include "pointkit/features/range_image_borders.hpp"

namespace pk = pointkit;

namespace {

/// A square plate (side 0.4 m) 1 m in front of the sensor and a wall 2 m away, both dense.
pk::PointCloud plate_before_wall() {
    pk::PointCloud cloud;
    for (int i = 0; i <= 400; ++i)
        for (int j = 0; j <= 400; ++j)
            cloud.positions.emplace_back(-0.2f + 0.001f * j, -0.2f + 0.001f * i, 1.0f);
    for (int i = 0; i <= 600; ++i)
        for (int j = 0; j <= 600; ++j)
            cloud.positions.emplace_back(-0.9f + 0.003f * j, -0.9f + 0.003f * i, 2.0f);
    cloud.width = static_cast<uint32_t>(cloud.size());
    return cloud;
}

pk::RangeImage plate_image() {
    const float res = pk::range_image_deg2rad(0.25f);
    return pk::create_range_image(plate_before_wall(), pk::Isometry3f::Identity(),
                                  {.angular_resolution_x = res, .angular_resolution_y = res});
}

TEST(RangeImageBorders, PlateBeforeWallHasObstacleAndShadowBordersAtTheEdges) {
    const pk::RangeImage image = plate_image();
    const pk::RangeImageBorders b = pk::extract_range_image_borders(image);
    ASSERT_EQ(b.traits.size(), image.size());
    EXPECT_GT(b.obstacle_borders, 100u);
    EXPECT_GT(b.shadow_borders, 100u);
    // Every obstacle border is on the plate (range ~1 m) near its edge; every shadow border on
    // the wall (range ~2 m).
    for (int y = 0; y < image.height(); ++y) {
        for (int x = 0; x < image.width(); ++x) {
            const std::size_t i = image.index(x, y);
            if (b.has(i, pk::kObstacleBorder)) {
                ASSERT_TRUE(image.is_valid(x, y));
                EXPECT_LT(image.range(x, y), 1.05f);
                const Eigen::Vector3f& p = image.point(x, y);
                EXPECT_GT(std::max(std::abs(p.x()), std::abs(p.y())), 0.19f);
                // Its direction points out of the plate, in the plate's plane.
                const Eigen::Vector3f& d = b.border_directions[i];
                if (!std::isnan(d.x())) {
                    EXPECT_NEAR(d.norm(), 1.0f, 1e-5f);
                    EXPECT_LT(std::abs(d.z()), 0.2f);
                    EXPECT_GT(d.head<2>().dot(p.head<2>()), 0.0f);
                }
            }
            if (b.has(i, pk::kShadowBorder)) {
                EXPECT_GT(image.range(x, y), 1.9f);
            }
        }
    }
    // Directional flags: the plate's left edge is a left obstacle border.
    int x = 0;
    int y = 0;
    float r = 0.0f;
    image.project(Eigen::Vector3f(-0.2f, 0.0f, 1.0f), x, y, r);
    bool found_left = false;
    for (int dx = -2; dx <= 2; ++dx)
        found_left = found_left || b.has(image.index(x + dx, y), pk::kObstacleBorderLeft);
    EXPECT_TRUE(found_left);
    // Flat interior: no surface change.
    image.project(Eigen::Vector3f(0.0f, 0.0f, 1.0f), x, y, r);
    EXPECT_LT(b.surface_change_scores[image.index(x, y)], 0.05f);
}

TEST(RangeImageBorders, FlatWallHasNoBorders) {
    pk::PointCloud wall;
    for (int i = 0; i <= 300; ++i)
        for (int j = 0; j <= 300; ++j)
            wall.positions.emplace_back(-0.6f + 0.004f * j, -0.6f + 0.004f * i, 2.0f);
    wall.width = static_cast<uint32_t>(wall.size());
    const pk::RangeImage image = pk::create_range_image(wall, pk::Isometry3f::Identity(), {});
    const pk::RangeImageBorders b = pk::extract_range_image_borders(image);
    EXPECT_EQ(b.obstacle_borders, 0u);
    EXPECT_EQ(b.shadow_borders, 0u);
    EXPECT_EQ(b.veil_points, 0u);
}

TEST(RangeImageBorders, IdenticalForOneAndTwoThreads) {
    const pk::RangeImage image = plate_image();
    const pk::RangeImageBorders one = pk::extract_range_image_borders(image, {.threads = 1});
    const pk::RangeImageBorders two = pk::extract_range_image_borders(image, {.threads = 2});
    EXPECT_EQ(one.traits, two.traits);
    EXPECT_EQ(one.surface_change_scores, two.surface_change_scores);
    ASSERT_EQ(one.border_directions.size(), two.border_directions.size());
    for (std::size_t i = 0; i < one.border_directions.size(); ++i) {
        const bool a = std::isnan(one.border_directions[i].x());
        EXPECT_EQ(a, std::isnan(two.border_directions[i].x()));
        if (!a) {
            EXPECT_TRUE(one.border_directions[i] == two.border_directions[i]);
        }
    }
}

TEST(RangeImageBorders, EmptyImageAndWithoutSurfaceChanges) {
    const pk::RangeImageBorders empty = pk::extract_range_image_borders(pk::RangeImage{});
    EXPECT_TRUE(empty.traits.empty());
    const pk::RangeImage image = plate_image();
    const pk::RangeImageBorders b =
        pk::extract_range_image_borders(image, {.surface_changes = false});
    EXPECT_EQ(b.traits, pk::extract_range_image_borders(image).traits);
    EXPECT_TRUE(b.surface_change_scores.empty());
}

TEST(RangeImageBorders, RejectsBadParameters) {
    const pk::RangeImage image = plate_image();
    EXPECT_THROW((void)pk::extract_range_image_borders(image, {.pixel_radius_borders = 0}),
                 pk::InvalidArgument);
    EXPECT_THROW((void)pk::extract_range_image_borders(image, {.pixel_radius_plane_extraction = 0}),
                 pk::InvalidArgument);
    EXPECT_THROW((void)pk::extract_range_image_borders(image, {.minimum_border_probability = 1.5f}),
                 pk::InvalidArgument);
}

}  // namespace
