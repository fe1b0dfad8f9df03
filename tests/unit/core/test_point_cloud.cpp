// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include "pointkit/core/descriptors.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/mesh.hpp"
#include "pointkit/core/point_cloud.hpp"

namespace pk = pointkit;

namespace {
pk::PointCloud make_cloud() {
    pk::PointCloud c;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    c.positions = {{0, 0, 0}, {1, 2, 3}, {nan, nan, nan}, {-1, 5, 0.5f}};
    c.intensities = {1, 2, 3, 4};
    c.extra_fields.push_back({"range", pk::ScalarType::kFloat32, 2, {1, 2, 3, 4, 5, 6, 7, 8}});
    c.width = 4;
    c.height = 1;
    return c;
}
}  // namespace

TEST(PointCloud, CountsNaNAndBoundsIgnoreIt) {
    const auto c = make_cloud();
    EXPECT_EQ(c.count_invalid(), 1u);
    EXPECT_FALSE(c.is_dense());
    const auto b = pk::compute_bounds(c);
    EXPECT_EQ(b.min, Eigen::Vector3f(-1, 0, 0));
    EXPECT_EQ(b.max, Eigen::Vector3f(1, 5, 3));
    EXPECT_EQ(pk::finite_indices(c), (pk::Indices{0, 1, 3}));
}

TEST(PointCloud, EmptyBoundsAreEmpty) {
    pk::PointCloud c;
    EXPECT_TRUE(pk::compute_bounds(c).empty());
}

TEST(PointCloud, SelectCarriesEveryAttribute) {
    const auto c = make_cloud();
    const auto s = pk::select(c, {3, 0});
    ASSERT_EQ(s.size(), 2u);
    EXPECT_EQ(s.positions[0], Eigen::Vector3f(-1, 5, 0.5f));
    EXPECT_EQ(s.intensities, (std::vector<float>{4, 1}));
    ASSERT_EQ(s.extra_fields.size(), 1u);
    EXPECT_EQ(s.extra_fields[0].values, (std::vector<double>{7, 8, 1, 2}));
    EXPECT_NO_THROW(s.validate());
    EXPECT_THROW((void)pk::select(c, {4}), pk::InvalidArgument);
}

TEST(PointCloud, ValidateNamesTheBrokenAttribute) {
    auto c = make_cloud();
    c.normals.resize(2);
    try {
        c.validate();
        FAIL() << "validate accepted mismatched normals";
    } catch (const pk::InvalidArgument& e) {
        EXPECT_NE(std::string(e.what()).find("normals"), std::string::npos);
    }
}

TEST(PointCloud, OrganizedRequiresMatchingSize) {
    auto c = make_cloud();
    EXPECT_THROW(c.set_organized(3, 2), pk::InvalidArgument);
    c.set_organized(2, 2);
    EXPECT_TRUE(c.is_organized());
    EXPECT_EQ(c.at(1, 1), Eigen::Vector3f(-1, 5, 0.5f));
    c.resize(6);
    EXPECT_FALSE(c.is_organized());
    EXPECT_EQ(c.intensities.size(), 6u);
    EXPECT_FALSE(pk::is_finite(c.positions[5]));
}

TEST(Mesh, ValidateRejectsOutOfRangeTriangles) {
    pk::Mesh m;
    m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    m.triangles = {{0, 1, 2}};
    EXPECT_NO_THROW(m.validate());
    m.triangles.push_back({0, 1, 3});
    EXPECT_THROW(m.validate(), pk::InvalidArgument);
}

TEST(Descriptors, InvalidRowsAreNaNAndCounted) {
    pk::Descriptors d("fpfh", 33, 4);
    EXPECT_EQ(d.rows(), 4u);
    d.set_invalid(2);
    EXPECT_FALSE(d.is_valid(2));
    EXPECT_TRUE(d.is_valid(1));
    EXPECT_EQ(d.count_invalid(), 1u);
    EXPECT_EQ(d.matrix().rows(), 4);
    EXPECT_EQ(d.matrix().cols(), 33);
}
