// SPDX-License-Identifier: BSD-3-Clause
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "pointkit/core/error.hpp"
#include "pointkit/core/transforms.hpp"
#include "pointkit/registration/pose_graph.hpp"

namespace pointkit {
namespace {

Isometry3d make_pose(const Eigen::Vector3d& axis_angle, const Eigen::Vector3d& t) {
    Isometry3d T = Isometry3d::Identity();
    if (axis_angle.norm() > 0.0)
        T.linear() =
            Eigen::AngleAxisd(axis_angle.norm(), axis_angle.normalized()).toRotationMatrix();
    T.translation() = t;
    return T;
}

/// n views on a turntable: T_world_i = rotation by 2πi/n about a tilted axis, plus a wobble.
std::vector<Isometry3d> turntable_poses(int n) {
    std::vector<Isometry3d> poses;
    const Eigen::Vector3d axis = Eigen::Vector3d(0.1, 1.0, 0.05).normalized();
    for (int i = 0; i < n; ++i) {
        const double a = 2.0 * std::numbers::pi * i / n;
        poses.push_back(
            make_pose(a * axis, Eigen::Vector3d(0.3 * std::cos(a), 0.01 * i, 0.3 * std::sin(a))));
    }
    return poses;
}

Isometry3d perturb(const Isometry3d& T, std::mt19937& rng, double rot, double trans) {
    std::normal_distribution<double> g(0.0, 1.0);
    const Eigen::Vector3d w(rot * g(rng), rot * g(rng), rot * g(rng));
    const Eigen::Vector3d t(trans * g(rng), trans * g(rng), trans * g(rng));
    return T * make_pose(w, t);
}

PoseGraphEdge edge(int target, int source, const std::vector<Isometry3d>& truth,
                   bool uncertain = false) {
    PoseGraphEdge e;
    e.target = target;
    e.source = source;
    e.T_target_source =
        truth[static_cast<std::size_t>(target)].inverse() * truth[static_cast<std::size_t>(source)];
    e.uncertain = uncertain;
    return e;
}

/// Initial poses by chaining drifted odometry from node 0.
std::vector<Isometry3d> drifted_chain(const std::vector<Isometry3d>& truth, std::mt19937& rng) {
    std::vector<Isometry3d> poses{truth[0]};
    for (std::size_t i = 1; i < truth.size(); ++i) {
        const Isometry3d rel = truth[i - 1].inverse() * truth[i];
        poses.push_back(poses.back() * perturb(rel, rng, 0.02, 0.005));
    }
    return poses;
}

TEST(PoseGraph, ConsistentLoopWithDriftClosesExactly) {
    const int n = 12;
    const auto truth = turntable_poses(n);
    std::mt19937 rng(7);
    PoseGraph graph;
    graph.poses = drifted_chain(truth, rng);
    for (int i = 0; i + 1 < n; ++i) graph.edges.push_back(edge(i, i + 1, truth));
    graph.edges.push_back(edge(n - 1, 0, truth));  // loop closure
    // The drifted start is far from the truth at the end of the chain.
    EXPECT_GT(pose_difference(graph.poses.back(), truth.back()).angle, 0.02);

    const PoseGraphResult r = optimize_pose_graph(graph);
    EXPECT_TRUE(r.converged) << to_string(r.stop);
    EXPECT_GT(r.initial_cost, 1e-3);
    EXPECT_LT(r.final_cost, 1e-18);
    for (int i = 0; i < n; ++i) {
        const PoseDifference d = pose_difference(r.poses[static_cast<std::size_t>(i)],
                                                 truth[static_cast<std::size_t>(i)]);
        EXPECT_LT(d.angle, 1e-9) << "node " << i;
        EXPECT_LT(d.translation, 1e-9) << "node " << i;
    }
}

TEST(PoseGraph, FixedNodeKeepsItsPoseAndGaugeFollows) {
    const int n = 6;
    const auto truth = turntable_poses(n);
    std::mt19937 rng(3);
    PoseGraph graph;
    graph.poses = drifted_chain(truth, rng);
    for (int i = 0; i + 1 < n; ++i) graph.edges.push_back(edge(i, i + 1, truth));
    graph.edges.push_back(edge(0, n - 1, truth));
    PoseGraphParams params;
    params.fixed_node = 3;
    const PoseGraphResult r = optimize_pose_graph(graph, params);
    ASSERT_TRUE(r.converged);
    EXPECT_LT(pose_difference(r.poses[3], graph.poses[3]).angle, 1e-12);
    EXPECT_LT(pose_difference(r.poses[3], graph.poses[3]).translation, 1e-12);
    // All relative poses are the true ones.
    for (int i = 0; i < n; ++i) {
        const Isometry3d rel = r.poses[3].inverse() * r.poses[static_cast<std::size_t>(i)];
        const Isometry3d want = truth[3].inverse() * truth[static_cast<std::size_t>(i)];
        EXPECT_LT(pose_difference(rel, want).angle, 1e-9);
        EXPECT_LT(pose_difference(rel, want).translation, 1e-9);
    }
}

TEST(PoseGraph, BiasedOdometryIsSpreadByTheLoopClosure) {
    // Every odometry step has the same small rotation bias; the loop closure is exact and
    // strongly weighted, so the end-to-start error is closed and distributed along the chain.
    const int n = 8;
    const auto truth = turntable_poses(n);
    const Isometry3d bias = make_pose(Eigen::Vector3d(0.0, 0.01, 0.0), Eigen::Vector3d::Zero());
    PoseGraph graph;
    graph.poses.push_back(truth[0]);
    for (int i = 0; i + 1 < n; ++i) {
        PoseGraphEdge e = edge(i, i + 1, truth);
        e.T_target_source = e.T_target_source * bias;
        graph.edges.push_back(e);
        graph.poses.push_back(graph.poses.back() * e.T_target_source);
    }
    PoseGraphEdge loop = edge(n - 1, 0, truth);
    loop.information *= 1e6;
    graph.edges.push_back(loop);
    const PoseGraphResult r = optimize_pose_graph(graph);
    ASSERT_TRUE(r.converged);
    const Isometry3d closure = r.poses[n - 1].inverse() * r.poses[0];
    EXPECT_LT(pose_difference(closure, loop.T_target_source).angle, 1e-5);
    // The worst node error is far below the accumulated drift of the chain (7 * 0.01 rad).
    double worst = 0.0;
    for (int i = 0; i < n; ++i)
        worst = std::max(worst, pose_difference(r.poses[static_cast<std::size_t>(i)],
                                                truth[static_cast<std::size_t>(i)])
                                    .angle);
    const double drift = pose_difference(graph.poses[n - 1], truth[n - 1]).angle;
    EXPECT_GT(drift, 0.05);
    EXPECT_LT(worst, 0.5 * drift);
}

TEST(PoseGraph, WrongUncertainLoopClosureIsPruned) {
    const int n = 10;
    const auto truth = turntable_poses(n);
    std::mt19937 rng(11);
    PoseGraph graph;
    graph.poses = drifted_chain(truth, rng);
    const Matrix6d info = 1000.0 * Matrix6d::Identity();
    for (int i = 0; i + 1 < n; ++i) {
        graph.edges.push_back(edge(i, i + 1, truth));
        graph.edges.back().information = info;
    }
    for (int i = 0; i + 2 < n; i += 2) {
        graph.edges.push_back(edge(i, i + 2, truth, true));
        graph.edges.back().information = info;
    }
    // A loop closure that is off by 90 degrees.
    PoseGraphEdge wrong = edge(0, 5, truth, true);
    wrong.T_target_source = wrong.T_target_source *
                            make_pose(Eigen::Vector3d(0.0, 0.0, 1.57), Eigen::Vector3d(0.05, 0, 0));
    wrong.information = info;
    graph.edges.push_back(wrong);
    const PoseGraphResult r = optimize_pose_graph(graph, {.max_correspondence_distance = 0.01});
    ASSERT_TRUE(r.converged) << to_string(r.stop);
    EXPECT_EQ(r.pruned_edges, 1U);
    EXPECT_EQ(r.edge_weights.back(), 0.0);
    for (int i = 0; i < n; ++i) {
        const PoseDifference d = pose_difference(r.poses[static_cast<std::size_t>(i)],
                                                 truth[static_cast<std::size_t>(i)]);
        EXPECT_LT(d.angle, 1e-8) << "node " << i;
        EXPECT_LT(d.translation, 1e-8) << "node " << i;
    }
}

TEST(PoseGraph, NoEdgesOrOneNodeReturnsTheInput) {
    PoseGraph graph;
    graph.poses = turntable_poses(3);
    const PoseGraphResult r = optimize_pose_graph(graph);
    EXPECT_EQ(r.stop, PoseGraphStop::kNoEdges);
    EXPECT_TRUE(r.converged);
    ASSERT_EQ(r.poses.size(), 3U);
    EXPECT_TRUE(r.poses[2].isApprox(graph.poses[2]));
    const PoseGraphResult empty = optimize_pose_graph(PoseGraph{});
    EXPECT_TRUE(empty.poses.empty());
}

TEST(PoseGraph, RejectsBadInput) {
    PoseGraph graph;
    graph.poses = turntable_poses(3);
    graph.edges.push_back(edge(0, 1, graph.poses));
    EXPECT_THROW((void)optimize_pose_graph(graph, {.max_iterations = 0}), InvalidArgument);
    EXPECT_THROW((void)optimize_pose_graph(graph, {.fixed_node = 3}), InvalidArgument);
    PoseGraph bad = graph;
    bad.edges[0].source = 5;
    EXPECT_THROW((void)optimize_pose_graph(bad), InvalidArgument);
    bad = graph;
    bad.edges[0].source = 0;
    EXPECT_THROW((void)optimize_pose_graph(bad), InvalidArgument);
    bad = graph;
    bad.edges[0].information(0, 1) = 1.0;
    EXPECT_THROW((void)optimize_pose_graph(bad), InvalidArgument);
    bad = graph;
    bad.poses[1].translation().x() = std::nan("");
    EXPECT_THROW((void)optimize_pose_graph(bad), InvalidArgument);
    bad = graph;
    bad.edges[0].T_target_source.translation().y() = INFINITY;
    EXPECT_THROW((void)optimize_pose_graph(bad), InvalidArgument);
}

TEST(PoseGraph, InformationFromPointsMatchesTheResidualJacobian) {
    // Σ GᵀG for the residual r(δ) = Exp(δ) p − p ≈ [-p^ | I] δ, checked by finite differences.
    const std::vector<Eigen::Vector3f> pts{
        {0.1f, 0.2f, 0.3f}, {-0.2f, 0.05f, 0.4f}, {0.3f, -0.1f, 0.0f}, {NAN, 0.0f, 0.0f}};
    const Matrix6d info = information_from_points(pts);
    Matrix6d numeric = Matrix6d::Zero();
    for (int k = 0; k < 3; ++k) {
        const Eigen::Vector3d p = pts[static_cast<std::size_t>(k)].cast<double>();
        Eigen::Matrix<double, 3, 6> G;
        for (int j = 0; j < 6; ++j) {
            Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
            d(j) = 1e-7;
            const Isometry3d Tp = make_pose(d.head<3>(), d.tail<3>());
            const Isometry3d Tm = make_pose(-d.head<3>(), -d.tail<3>());
            G.col(j) = (Tp * p - Tm * p) / 2e-7;
        }
        numeric += G.transpose() * G;
    }
    EXPECT_LT((info - numeric).cwiseAbs().maxCoeff(), 1e-6);
    EXPECT_DOUBLE_EQ(info(5, 5), 3.0);
}

}  // namespace
}  // namespace pointkit
