// SPDX-License-Identifier: BSD-3-Clause
#include <gtest/gtest.h>

#include "mesh_fixtures.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/surface/mesh_distance.hpp"

namespace pointkit {
namespace {

TEST(MeshDistance, ShiftedCopyIsAtTheShiftAndSelfIsZero) {
    const Mesh m = testing::icosphere(3, 0.1f);
    PointCloud c;
    c.positions = m.vertices;
    c.width = static_cast<uint32_t>(c.size());
    const ChamferResult self = chamfer_distance(m, c);
    EXPECT_EQ(self.chamfer, 0.0);
    EXPECT_EQ(self.hausdorff, 0.0);
    EXPECT_EQ(self.a_to_b.count, m.vertices.size());

    Mesh shifted = m;
    for (auto& v : shifted.vertices) v += Eigen::Vector3f(0.0f, 0.0f, 0.001f);
    const ChamferResult r = chamfer_distance(shifted, m);
    EXPECT_NEAR(r.a_to_b.mean, 0.001, 1e-6);
    EXPECT_NEAR(r.b_to_a.max, 0.001, 1e-6);
    EXPECT_NEAR(r.hausdorff, 0.001, 1e-6);
}

TEST(MeshDistance, SamplingApproachesPointToSurfaceDistance) {
    // A cloud 1 mm above the faces' centres of a 1 m cube: distance to the vertices is large,
    // to the sampled surface close to 1 mm.
    const Mesh m = testing::cube(1.0f);
    PointCloud c;
    c.positions = {{0.5f, 0.5f, 1.001f}, {0.5f, 0.5f, -0.001f}};
    c.width = 2;
    const ChamferResult coarse = chamfer_distance(m, c);
    EXPECT_GT(coarse.b_to_a.mean, 0.5);
    const ChamferResult fine = chamfer_distance(m, c, {.sample_spacing = 0.01});
    EXPECT_LT(fine.b_to_a.mean, 0.011);
    EXPECT_GT(mesh_sample_points(m, 0.01).size(), 100000u);
    EXPECT_THROW((void)chamfer_distance(m, c, {.sample_spacing = -1.0}), InvalidArgument);
}

TEST(MeshDistance, NonFiniteAndEmptySets) {
    PointCloud a, b;
    a.positions = {{0, 0, 0}, {std::numeric_limits<float>::quiet_NaN(), 0, 0}};
    a.width = 2;
    const ChamferResult r = chamfer_distance(a, b);
    EXPECT_EQ(r.a_to_b.count, 0u);
    b.positions = {{3, 4, 0}};
    b.width = 1;
    const ChamferResult s = chamfer_distance(a, b);
    EXPECT_EQ(s.a_to_b.count, 1u);
    EXPECT_DOUBLE_EQ(s.a_to_b.mean, 5.0);
    EXPECT_DOUBLE_EQ(s.chamfer, 5.0);
}

}  // namespace
}  // namespace pointkit
