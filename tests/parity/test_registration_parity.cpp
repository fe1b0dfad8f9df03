// SPDX-License-Identifier: BSD-3-Clause
// pointkit's rigid estimators against pcl::registration::TransformationEstimationSVD and
// TransformationEstimationPointToPlaneLLS on random correspondences (exact and noisy): every
// matrix entry within 1e-5.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include <pcl/point_types.h>
#include <pcl/registration/transformation_estimation_point_to_plane_lls.h>
#include <pcl/registration/transformation_estimation_svd.h>

#include "pointkit/registration/transformation_estimation.hpp"

namespace pk = pointkit;

namespace {

constexpr double kMaxEntryError = 1e-5;
constexpr int kTrials = 50;

pk::Isometry3d random_pose(std::mt19937& rng, double max_angle, double max_translation) {
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    Eigen::Vector3d axis(u(rng), u(rng), u(rng));
    axis.normalize();
    pk::Isometry3d T = pk::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(max_angle * std::abs(u(rng)), axis).toRotationMatrix();
    T.translation() = max_translation * Eigen::Vector3d(u(rng), u(rng), u(rng));
    return T;
}

TEST(RegistrationParity, SvdAndHornMatchPclTransformationEstimationSvd) {
    std::mt19937 rng(42);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    std::normal_distribution<float> noise(0.0f, 0.01f);
    double worst_svd = 0.0;
    double worst_horn = 0.0;
    for (int trial = 0; trial < kTrials; ++trial) {
        const bool noisy = trial % 2 == 1;
        const pk::Isometry3d T = random_pose(rng, 3.1, 2.0);
        const int n = 10 + trial * 7;
        pcl::PointCloud<pcl::PointXYZ> src, tgt;
        std::vector<Eigen::Vector3f> ps, pt;
        for (int i = 0; i < n; ++i) {
            const Eigen::Vector3f s(u(rng), u(rng), u(rng));
            Eigen::Vector3f t = (T * s.cast<double>()).cast<float>();
            if (noisy) t += Eigen::Vector3f(noise(rng), noise(rng), noise(rng));
            src.push_back(pcl::PointXYZ(s.x(), s.y(), s.z()));
            tgt.push_back(pcl::PointXYZ(t.x(), t.y(), t.z()));
            ps.push_back(s);
            pt.push_back(t);
        }
        pcl::registration::TransformationEstimationSVD<pcl::PointXYZ, pcl::PointXYZ, double> svd;
        Eigen::Matrix4d expected = Eigen::Matrix4d::Identity();
        svd.estimateRigidTransformation(src, tgt, expected);
        const auto a = pk::estimate_rigid_svd(ps, pt);
        const auto b = pk::estimate_rigid_horn(ps, pt);
        ASSERT_TRUE(a.valid() && b.valid());
        worst_svd =
            std::max(worst_svd, (a.T_target_source.matrix() - expected).cwiseAbs().maxCoeff());
        worst_horn =
            std::max(worst_horn, (b.T_target_source.matrix() - expected).cwiseAbs().maxCoeff());
        if (!noisy) {
            EXPECT_LT((a.T_target_source.matrix() - T.matrix()).cwiseAbs().maxCoeff(), 1e-5);
        }
    }
    std::printf("[parity] SVD max entry error vs PCL %.3g, Horn %.3g over %d trials\n", worst_svd,
                worst_horn, kTrials);
    EXPECT_LT(worst_svd, kMaxEntryError);
    EXPECT_LT(worst_horn, kMaxEntryError);
}

TEST(RegistrationParity, PointToPlaneMatchesPclLls) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    double worst = 0.0;
    for (int trial = 0; trial < kTrials; ++trial) {
        const pk::Isometry3d T = random_pose(rng, 0.1, 0.05);
        const int n = 20 + trial * 5;
        pcl::PointCloud<pcl::PointNormal> src, tgt;
        std::vector<Eigen::Vector3f> ps, pt, nt;
        pk::Correspondences corr;
        for (int i = 0; i < n; ++i) {
            const Eigen::Vector3f t(u(rng), u(rng), u(rng));
            const Eigen::Vector3f nrm = Eigen::Vector3f(u(rng), u(rng), u(rng)).normalized();
            const Eigen::Vector3f s = (T.inverse() * t.cast<double>()).cast<float>() +
                                      0.01f * Eigen::Vector3f(u(rng), u(rng), u(rng));
            pcl::PointNormal a, b;
            a.x = s.x();
            a.y = s.y();
            a.z = s.z();
            b.x = t.x();
            b.y = t.y();
            b.z = t.z();
            b.normal_x = nrm.x();
            b.normal_y = nrm.y();
            b.normal_z = nrm.z();
            src.push_back(a);
            tgt.push_back(b);
            ps.push_back(s);
            pt.push_back(t);
            nt.push_back(nrm);
            corr.push_back({i, i, 0.0f});
        }
        pcl::registration::TransformationEstimationPointToPlaneLLS<pcl::PointNormal,
                                                                   pcl::PointNormal, double>
            lls;
        Eigen::Matrix4d expected = Eigen::Matrix4d::Identity();
        lls.estimateRigidTransformation(src, tgt, expected);
        const auto est = pk::estimate_point_to_plane(ps, pt, nt, corr);
        ASSERT_TRUE(est.valid());
        worst = std::max(worst, (est.T_target_source.matrix() - expected).cwiseAbs().maxCoeff());
    }
    std::printf("[parity] point-to-plane LLS max entry error vs PCL %.3g over %d trials\n", worst,
                kTrials);
    EXPECT_LT(worst, kMaxEntryError);
}

}  // namespace
