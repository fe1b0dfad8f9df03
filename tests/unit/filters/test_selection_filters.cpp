// SPDX-License-Identifier: BSD-3-Clause
// Pass-through, crop boxes, NaN removal and organized <-> unorganized conversions.

#include <cmath>
#include <limits>
#include <numbers>

#include <gtest/gtest.h>

#include "pointkit/core/error.hpp"
#include "pointkit/filters/crop_box.hpp"
#include "pointkit/filters/pass_through.hpp"
#include "pointkit/filters/remove_nan.hpp"

namespace pointkit {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

PointCloud line_cloud() {
    // x = 0, 1, ..., 9 along the x axis, point 4 NaN; intensity = 10 * x.
    PointCloud c;
    for (int i = 0; i < 10; ++i) {
        c.positions.emplace_back(static_cast<float>(i), 0.0f, 0.0f);
        c.intensities.push_back(10.0f * static_cast<float>(i));
    }
    c.positions[4] = Eigen::Vector3f::Constant(kNaN);
    c.extra_fields.push_back({"ring", ScalarType::kUint16, 1, {0, 1, 2, 3, 4, 5, 6, 7, 8, 9}});
    c.width = 10;
    return c;
}

TEST(PassThrough, LimitsInclusiveAndNaNNeverKept) {
    const PointCloud c = line_cloud();
    EXPECT_EQ(pass_through(c, {.field = "x", .min = 2.0f, .max = 5.0f}), (Indices{2, 3, 5}));
    EXPECT_EQ(pass_through(c, {.field = "x", .min = 2.0f, .max = 5.0f, .negative = true}),
              (Indices{0, 1, 6, 7, 8, 9}));
    EXPECT_EQ(pass_through(c, {.field = "intensity", .min = 65.0f, .max = 80.0f}), (Indices{7, 8}));
    EXPECT_EQ(pass_through(c, {.field = "ring", .min = 8.0f}), (Indices{8, 9}));
    EXPECT_EQ(pass_through(c, {.field = "y", .min = 0.0f, .max = 0.0f}).size(), 9u);
}

TEST(PassThrough, Errors) {
    const PointCloud c = line_cloud();
    EXPECT_THROW((void)pass_through(c, {.field = "curvature"}), InvalidArgument);
    EXPECT_THROW((void)pass_through(c, {.field = "nope"}), InvalidArgument);
    EXPECT_THROW((void)pass_through(c, {.min = 2.0f, .max = 1.0f}), InvalidArgument);
    EXPECT_TRUE(pass_through(PointCloud{}, {}).empty());
}

TEST(CropBox, AxisAlignedAndNegative) {
    const PointCloud c = line_cloud();
    const CropBoxParams p{.min = {1.0f, -1.0f, -1.0f}, .max = {3.0f, 1.0f, 1.0f}};
    EXPECT_EQ(crop_box(c, p), (Indices{1, 2, 3}));
    CropBoxParams n = p;
    n.negative = true;
    EXPECT_EQ(crop_box(c, n), (Indices{0, 5, 6, 7, 8, 9}));
    EXPECT_THROW((void)crop_box(c, {.min = {2, 0, 0}, .max = {1, 1, 1}}), InvalidArgument);
}

TEST(CropBox, TranslationRotationAndTransformAsPcl) {
    const PointCloud c = line_cloud();
    // A box of x in [-0.5, 0.5] translated to x = 6: keeps point 6.
    EXPECT_EQ(crop_box(c, {.min = {-0.5f, -1, -1}, .max = {0.5f, 1, 1}, .translation = {6, 0, 0}}),
              (Indices{6}));
    // Yaw 90 degrees: the box's long x edge now runs along cloud y, so only the point at the
    // translation stays.
    const CropBoxParams yaw{.min = {-5, -0.5f, -1},
                            .max = {5, 0.5f, 1},
                            .translation = {6, 0, 0},
                            .rotation = {0, 0, std::numbers::pi_v<float> / 2}};
    EXPECT_EQ(crop_box(c, yaw), (Indices{6}));
    // Transform applied first: shifting the cloud by -3 in x moves points 3..5 into [0, 2].
    CropBoxParams t{.min = {0, -1, -1}, .max = {2, 1, 1}};
    t.transform = Eigen::Translation3f(-3.0f, 0.0f, 0.0f);
    EXPECT_EQ(crop_box(c, t), (Indices{3, 5}));
}

TEST(CropBox, OrientedBoxRotated) {
    // Points on a 45-degree diagonal and off it; a thin box along the diagonal keeps the first.
    PointCloud c;
    for (int i = -3; i <= 3; ++i) {
        c.positions.emplace_back(static_cast<float>(i), static_cast<float>(i), 0.0f);
        c.positions.emplace_back(static_cast<float>(i), static_cast<float>(-i) + 0.5f, 0.0f);
    }
    c.width = static_cast<uint32_t>(c.size());
    const OrientedBoxParams box{
        .center = Eigen::Vector3f::Zero(),
        .size = {10.0f, 0.2f, 0.2f},
        .rotation = rotation_from_rpy({0, 0, std::numbers::pi_v<float> / 4})};
    const Indices kept = crop_oriented_box(c, box);
    EXPECT_EQ(kept, (Indices{0, 2, 4, 6, 8, 10, 12}));
    OrientedBoxParams neg = box;
    neg.negative = true;
    EXPECT_EQ(crop_oriented_box(c, neg).size(), 7u);
    // The same crop through PCL's parametrisation (translation + rpy).
    const CropBoxParams pcl_style{.min = {-5, -0.1f, -0.1f},
                                  .max = {5, 0.1f, 0.1f},
                                  .rotation = {0, 0, std::numbers::pi_v<float> / 4}};
    EXPECT_EQ(crop_box(c, pcl_style), kept);
    EXPECT_THROW((void)crop_oriented_box(c, {.size = {1, 0, 1}}), InvalidArgument);
}

TEST(CropBox, RpyConventionIsZYX) {
    const Eigen::Vector3f rpy(0.1f, 0.2f, 0.3f);
    const Eigen::Matrix3f R = rotation_from_rpy(rpy).toRotationMatrix();
    const Eigen::Matrix3f expect = (Eigen::AngleAxisf(0.3f, Eigen::Vector3f::UnitZ()) *
                                    Eigen::AngleAxisf(0.2f, Eigen::Vector3f::UnitY()) *
                                    Eigen::AngleAxisf(0.1f, Eigen::Vector3f::UnitX()))
                                       .toRotationMatrix();
    EXPECT_TRUE(R.isApprox(expect, 1e-6f));
}

TEST(RemoveNan, IndexMapAndRoundTripThroughOrganized) {
    PointCloud c;
    for (int i = 0; i < 6; ++i) {
        c.positions.emplace_back(static_cast<float>(i), 1.0f, 2.0f);
        c.colors.push_back({static_cast<uint8_t>(i), 0, 0, 255});
    }
    c.positions[1] = Eigen::Vector3f::Constant(kNaN);
    c.positions[4].y() = kNaN;
    c.width = 6;
    c.set_organized(3, 2);
    const RemoveNanResult r = remove_nan(c);
    EXPECT_EQ(r.index_map, (Indices{0, 2, 3, 5}));
    EXPECT_EQ(r.cloud.size(), 4u);
    EXPECT_FALSE(r.cloud.is_organized());
    EXPECT_EQ(r.cloud.colors[2].r, 3);
    const PointCloud back = to_organized(r.cloud, 3, 2, r.index_map);
    EXPECT_TRUE(back.is_organized());
    EXPECT_EQ(back.width, 3u);
    EXPECT_EQ(back.positions[5], c.positions[5]);
    EXPECT_FALSE(is_finite(back.positions[1]));
    EXPECT_FALSE(is_finite(back.positions[4]));
    EXPECT_EQ(back.colors[3].r, 3);
    EXPECT_NO_THROW(back.validate());
    const PointCloud flat = to_unorganized(c);
    EXPECT_EQ(flat.height, 1u);
    EXPECT_EQ(flat.width, 6u);
    EXPECT_THROW((void)to_organized(r.cloud, 2, 2, {0, 1, 2, 4}), InvalidArgument);
    EXPECT_THROW((void)to_organized(r.cloud, 3, 2, {0, 1, 1, 2}), InvalidArgument);
    EXPECT_THROW((void)to_organized(r.cloud, 3, 2, {0, 1}), InvalidArgument);
}

TEST(RemoveNan, EmptyAndAllNaN) {
    EXPECT_TRUE(remove_nan(PointCloud{}).cloud.empty());
    PointCloud c;
    c.positions.assign(4, Eigen::Vector3f::Constant(kNaN));
    c.width = 4;
    const RemoveNanResult r = remove_nan(c);
    EXPECT_TRUE(r.cloud.empty());
    EXPECT_TRUE(r.index_map.empty());
}

}  // namespace
}  // namespace pointkit
