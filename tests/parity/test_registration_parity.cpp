// SPDX-License-Identifier: BSD-3-Clause
// pointkit's rigid estimators against pcl::registration::TransformationEstimationSVD and
// TransformationEstimationPointToPlaneLLS on random correspondences (exact and noisy): every
// matrix entry within 1e-5. ICP (point-to-point and point-to-plane) against
// pcl::IterativeClosestPoint / IterativeClosestPointWithNormals on bun01 -> bun02 from several
// starts, same criteria: final poses within 1e-3 rad and 0.1 mm. Set PK_DEBUG=1 to print the
// per-iteration history.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include <pcl/features/normal_3d.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/transformation_estimation_point_to_plane_lls.h>
#include <pcl/registration/transformation_estimation_svd.h>

#include "pointkit/core/transforms.hpp"
#include "pointkit/registration/icp.hpp"
#include "pointkit/registration/transformation_estimation.hpp"
#include "test_data.hpp"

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

struct BunnyPair {
    pcl::PointCloud<pcl::PointNormal>::Ptr source{new pcl::PointCloud<pcl::PointNormal>};
    pcl::PointCloud<pcl::PointNormal>::Ptr target{new pcl::PointCloud<pcl::PointNormal>};
    pk::PointCloud pk_source, pk_target;
};

/// bun01 (source) and bun02 (target) with PCL normals (k = 10, viewpoint at the origin) copied
/// element by element into pointkit clouds, so both libraries see the same floats.
BunnyPair load_bunny_pair() {
    BunnyPair b;
    for (auto [file, cloud, pk_cloud] :
         {std::tuple{"pcl-test/bun01.pcd", b.source, &b.pk_source},
          std::tuple{"pcl-test/bun02.pcd", b.target, &b.pk_target}}) {
        pcl::PointCloud<pcl::PointXYZ>::Ptr xyz(new pcl::PointCloud<pcl::PointXYZ>);
        EXPECT_EQ(pcl::io::loadPCDFile(pk::testing::data_path(file).string(), *xyz), 0);
        pcl::NormalEstimation<pcl::PointXYZ, pcl::PointNormal> ne;
        ne.setInputCloud(xyz);
        ne.setKSearch(10);
        ne.compute(*cloud);
        for (std::size_t i = 0; i < xyz->size(); ++i) {
            auto& p = (*cloud)[i];
            p.x = (*xyz)[i].x;
            p.y = (*xyz)[i].y;
            p.z = (*xyz)[i].z;
            pk_cloud->positions.emplace_back(p.x, p.y, p.z);
            pk_cloud->normals.emplace_back(p.normal_x, p.normal_y, p.normal_z);
        }
        pk_cloud->width = static_cast<uint32_t>(pk_cloud->size());
    }
    return b;
}

constexpr double kMaxPoseAngle = 1e-3;        // [rad]
constexpr double kMaxPoseTranslation = 1e-4;  // [m]

TEST(RegistrationParity, IcpMatchesPclOnBunnyScans) {
    POINTKIT_REQUIRE_DATA("pcl-test/bun01.pcd");
    POINTKIT_REQUIRE_DATA("pcl-test/bun02.pcd");
    const BunnyPair b = load_bunny_pair();
    const pk::KdTree tree(b.pk_target);
    // Point-to-plane on these 200-point scans falls into a 2-cycle (both libraries) at 1 cm and
    // more, so the final pose depends on the phase of the cycle; at 5 mm it converges.
    const auto max_distance_of = [](pk::IcpMethod m) {
        return m == pk::IcpMethod::kPointToPoint ? 0.01f : 0.005f;
    };
    constexpr int kIterations = 100;
    constexpr double kTranslationEps = 1e-8;  // [m]
    constexpr double kRotationEps = 1e-8;     // [rad]
    constexpr double kRelativeMse = 1e-6;
    std::mt19937 rng(11);
    int rows = 0;
    int within = 0;
    double worst_angle = 0.0;
    double worst_translation = 0.0;
    for (pk::IcpMethod method : {pk::IcpMethod::kPointToPoint, pk::IcpMethod::kPointToPlane}) {
        const float kMaxDistance = max_distance_of(method);
        for (int start = 0; start < 6; ++start) {
            const pk::Isometry3d T_init =
                start == 0 ? pk::Isometry3d::Identity() : random_pose(rng, 0.05, 0.005);
            Eigen::Matrix4f pcl_pose = Eigen::Matrix4f::Identity();
            pcl::PointCloud<pcl::PointNormal> aligned;
            const Eigen::Matrix4f guess = T_init.matrix().cast<float>();
            if (method == pk::IcpMethod::kPointToPoint) {
                pcl::IterativeClosestPoint<pcl::PointNormal, pcl::PointNormal> reg;
                reg.setInputSource(b.source);
                reg.setInputTarget(b.target);
                reg.setMaxCorrespondenceDistance(kMaxDistance);
                reg.setMaximumIterations(kIterations);
                reg.setTransformationEpsilon(kTranslationEps * kTranslationEps);
                reg.setTransformationRotationEpsilon(std::cos(kRotationEps));
                reg.setEuclideanFitnessEpsilon(kRelativeMse);
                reg.align(aligned, guess);
                pcl_pose = reg.getFinalTransformation();
            } else {
                pcl::IterativeClosestPointWithNormals<pcl::PointNormal, pcl::PointNormal> reg;
                reg.setInputSource(b.source);
                reg.setInputTarget(b.target);
                reg.setMaxCorrespondenceDistance(kMaxDistance);
                reg.setMaximumIterations(kIterations);
                reg.setTransformationEpsilon(kTranslationEps * kTranslationEps);
                reg.setTransformationRotationEpsilon(std::cos(kRotationEps));
                reg.setEuclideanFitnessEpsilon(kRelativeMse);
                reg.align(aligned, guess);
                pcl_pose = reg.getFinalTransformation();
            }
            const pk::IcpResult r = pk::icp(b.pk_source, b.pk_target, tree,
                                            {.method = method,
                                             .max_correspondence_distance = kMaxDistance,
                                             .criteria = {.max_iterations = kIterations,
                                                          .translation_threshold = kTranslationEps,
                                                          .rotation_threshold = kRotationEps,
                                                          .relative_mse = kRelativeMse}},
                                            T_init);
            pk::Isometry3d expected;
            expected.matrix() = pcl_pose.cast<double>();
            const pk::PoseDifference d = pk::pose_difference(r.T_target_source, expected);
            std::printf(
                "[parity] icp %s start %d: %d iterations (%s), dangle %.2e rad, dt %.2e m\n",
                std::string(pk::to_string(method)).c_str(), start, r.iterations,
                std::string(pk::to_string(r.stop)).c_str(), d.angle, d.translation);
            if (std::getenv("PK_DEBUG"))
                for (const auto& h : r.history)
                    std::printf("  corr %d mse %.6e step %.3e m %.3e rad\n", h.correspondences,
                                h.mse, h.step_translation, h.step_rotation);
            ++rows;
            if (d.angle <= kMaxPoseAngle && d.translation <= kMaxPoseTranslation) ++within;
            worst_angle = std::max(worst_angle, d.angle);
            worst_translation = std::max(worst_translation, d.translation);
        }
    }
    std::printf("[parity] icp: %d/%d starts within %.0e rad / %.0e m; worst %.2e rad, %.2e m\n",
                within, rows, kMaxPoseAngle, kMaxPoseTranslation, worst_angle, worst_translation);
    EXPECT_EQ(within, rows);
}

}  // namespace
