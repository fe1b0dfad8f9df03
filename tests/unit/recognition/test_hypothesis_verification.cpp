// SPDX-License-Identifier: BSD-3-Clause
// Hypothesis verification on a synthetic scene: a box standing on a plane, seen from the origin.
// The true pose is accepted; a pose floating in free space, a duplicate of the true one and a
// pose that leaves most of the box unexplained are rejected.
#include <gtest/gtest.h>

#include <limits>
#include <vector>

#include <Eigen/Geometry>

#include "pointkit/core/error.hpp"
#include "pointkit/recognition/hypothesis_verification.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pk = pointkit;

namespace {

/// A cube of edge 0.1 m centred at the origin, 4 mm grid on its faces, outward normals.
pk::PointCloud make_box() {
    pk::PointCloud box;
    constexpr int kSteps = 25;  // 4 mm
    constexpr float h = 0.05f;
    for (int axis = 0; axis < 3; ++axis) {
        for (const float side : {-1.0f, 1.0f}) {
            for (int i = 0; i <= kSteps; ++i) {
                for (int j = 0; j <= kSteps; ++j) {
                    Eigen::Vector3f p;
                    p[axis] = side * h;
                    p[(axis + 1) % 3] = -h + 2.0f * h * static_cast<float>(i) / kSteps;
                    p[(axis + 2) % 3] = -h + 2.0f * h * static_cast<float>(j) / kSteps;
                    Eigen::Vector3f n = Eigen::Vector3f::Zero();
                    n[axis] = side;
                    box.positions.push_back(p);
                    box.normals.push_back(n);
                }
            }
        }
    }
    box.width = static_cast<uint32_t>(box.size());
    return box;
}

struct Scene {
    pk::PointCloud cloud;
    Eigen::Isometry3f T_scene_box = Eigen::Isometry3f::Identity();
};

/// The box's faces that face the sensor at the origin, at z = 1 m, and a floor (a plane facing
/// the sensor) behind it.
Scene make_scene(const pk::PointCloud& box) {
    Scene s;
    s.T_scene_box.linear() =
        Eigen::AngleAxisf(0.5f, Eigen::Vector3f(0.3f, 1.0f, 0.2f).normalized()).toRotationMatrix();
    s.T_scene_box.translation() = Eigen::Vector3f(0.05f, -0.02f, 1.0f);
    for (std::size_t i = 0; i < box.size(); ++i) {
        const Eigen::Vector3f p = s.T_scene_box * box.positions[i];
        const Eigen::Vector3f n = s.T_scene_box.linear() * box.normals[i];
        if (n.dot(-p) <= 0.0f) continue;
        s.cloud.positions.push_back(p);
        s.cloud.normals.push_back(n);
    }
    for (int i = -100; i <= 100; ++i) {
        for (int j = -100; j <= 100; ++j) {
            s.cloud.positions.emplace_back(0.004f * static_cast<float>(i),
                                           0.004f * static_cast<float>(j), 1.3f);
            s.cloud.normals.emplace_back(0.0f, 0.0f, -1.0f);
        }
    }
    s.cloud.positions.emplace_back(
        Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN()));
    s.cloud.normals.emplace_back(
        Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN()));
    s.cloud.width = static_cast<uint32_t>(s.cloud.size());
    return s;
}

}  // namespace

TEST(HypothesisVerification, AcceptsTheTruePoseOnly) {
    const pk::PointCloud box = make_box();
    const Scene s = make_scene(box);
    const pk::KdTree tree(s.cloud);
    Eigen::Isometry3f floating = s.T_scene_box;
    floating.translation() += Eigen::Vector3f(0.25f, 0.0f, -0.3f);  // in free space
    Eigen::Isometry3f shifted = s.T_scene_box;
    shifted.translation() += Eigen::Vector3f(0.06f, 0.0f, 0.0f);  // half off the box
    const std::vector<pk::Hypothesis> hyps = {
        {&box, floating}, {&box, s.T_scene_box}, {&box, s.T_scene_box}, {&box, shifted}};
    const auto v = pk::verify_hypotheses(s.cloud, tree, hyps);
    ASSERT_EQ(v.size(), 4u);
    EXPECT_FALSE(v[0].accepted);
    EXPECT_EQ(v[0].inliers, 0);
    EXPECT_TRUE(v[1].accepted);
    EXPECT_EQ(v[1].outliers, 0);
    EXPECT_GT(v[1].inliers, 1000);
    EXPECT_GT(v[1].score, 1000.0);
    EXPECT_FALSE(v[2].accepted);  // a duplicate explains nothing new
    EXPECT_FALSE(v[3].accepted);
    EXPECT_GT(v[3].outliers, 0);
}

TEST(HypothesisVerification, SameForAnyThreadCountAndEmpty) {
    const pk::PointCloud box = make_box();
    const Scene s = make_scene(box);
    const pk::KdTree tree(s.cloud);
    const std::vector<pk::Hypothesis> hyps = {{&box, s.T_scene_box},
                                              {&box, Eigen::Isometry3f::Identity()}};
    const auto a = pk::verify_hypotheses(s.cloud, tree, hyps, {.threads = 1});
    const auto b = pk::verify_hypotheses(s.cloud, tree, hyps, {.threads = 2});
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
        EXPECT_EQ(a[i].accepted, b[i].accepted);
        EXPECT_EQ(a[i].inliers, b[i].inliers);
        EXPECT_EQ(a[i].explained, b[i].explained);
        EXPECT_EQ(a[i].score, b[i].score);
    }
    EXPECT_TRUE(pk::verify_hypotheses(s.cloud, tree, {}).empty());
}

TEST(HypothesisVerification, InvalidInput) {
    const pk::PointCloud box = make_box();
    const Scene s = make_scene(box);
    const pk::KdTree tree(s.cloud);
    const std::vector<pk::Hypothesis> null_model = {{nullptr, Eigen::Isometry3f::Identity()}};
    EXPECT_THROW((void)pk::verify_hypotheses(s.cloud, tree, null_model), pk::InvalidArgument);
    const std::vector<pk::Hypothesis> ok = {{&box, s.T_scene_box}};
    EXPECT_THROW((void)pk::verify_hypotheses(s.cloud, tree, ok, {.inlier_threshold = 0.0f}),
                 pk::InvalidArgument);
    pk::PointCloud no_normals = s.cloud;
    no_normals.normals.clear();
    EXPECT_THROW((void)pk::verify_hypotheses(no_normals, tree, ok), pk::InvalidArgument);
    const pk::KdTree other(box);
    EXPECT_THROW((void)pk::verify_hypotheses(s.cloud, other, ok), pk::InvalidArgument);
}
