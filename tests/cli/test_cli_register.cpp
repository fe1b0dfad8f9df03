// SPDX-License-Identifier: BSD-3-Clause
// pointkit register.

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>

#include <nlohmann/json.hpp>

#include "cli_run.hpp"
#include "pointkit/core/transforms.hpp"
#include "pointkit/io/point_cloud_io.hpp"

namespace pointkit {
namespace {

using testing::run_cli;
using testing::scratch;

/// A bumpy blob (no symmetry) and a copy moved by a small known motion.
struct Pair {
    std::filesystem::path source, target;
    Isometry3d T_target_source;
};

Pair write_pair(const std::string& tag) {
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    PointCloud target;
    for (int i = 0; i < 3000; ++i) {
        const double theta = std::acos(2.0 * u(rng) - 1.0);
        const double phi = 2.0 * M_PI * u(rng);
        const double r = 0.1 * (1.0 + 0.25 * std::sin(3.0 * theta) * std::cos(2.0 * phi) +
                                0.1 * std::cos(5.0 * phi));
        target.positions.emplace_back(static_cast<float>(r * std::sin(theta) * std::cos(phi)),
                                      static_cast<float>(0.8 * r * std::sin(theta) * std::sin(phi)),
                                      static_cast<float>(1.2 * r * std::cos(theta)));
    }
    target.width = static_cast<uint32_t>(target.size());
    Pair p;
    p.T_target_source = Isometry3d::Identity();
    p.T_target_source.linear() =
        Eigen::AngleAxisd(0.08, Eigen::Vector3d(1, 2, -1).normalized()).toRotationMatrix();
    p.T_target_source.translation() = Eigen::Vector3d(0.01, -0.005, 0.004);
    p.source = scratch() / (tag + "_source.pcd");
    p.target = scratch() / (tag + "_target.pcd");
    write_point_cloud(p.target, target);
    write_point_cloud(p.source, transform_cloud(target, p.T_target_source.inverse().cast<float>()));
    return p;
}

Isometry3d from_json(const nlohmann::json& m) {
    Isometry3d T;
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) T(r, c) = m[r][c].get<double>();
    return T;
}

TEST(CliRegister, PointToPointAndPlaneRecoverTheMotion) {
    const Pair p = write_pair("reg");
    for (const char* method : {"point-to-point", "point-to-plane", "gicp"}) {
        const auto out = scratch() / "aligned.pcd";
        const auto r =
            run_cli("register '" + p.source.string() + "' '" + p.target.string() + "' -o '" +
                    out.string() + "' --method " + method + " --max-iterations 100 --json");
        ASSERT_EQ(r.code, 0) << r.err;
        const auto j = nlohmann::json::parse(r.out);
        EXPECT_TRUE(j["converged"].get<bool>()) << method;
        EXPECT_GT(j["fitness"].get<double>(), 0.99);
        EXPECT_LT(j["inlier_rmse"].get<double>(), 1e-4);
        EXPECT_FALSE(j["stop"].get<std::string>().empty());
        const PoseDifference d =
            pose_difference(from_json(j["T_target_source"]), p.T_target_source);
        EXPECT_LT(d.angle, 1e-4) << method;
        EXPECT_LT(d.translation, 1e-4) << method;
        EXPECT_EQ(read_point_cloud(out).size(), 3000u);
    }
}

TEST(CliRegister, TextReportInitAndTransformOut) {
    const Pair p = write_pair("reg2");
    const auto init = scratch() / "init.txt";
    {
        std::ofstream f(init);
        const Eigen::Matrix4d m = p.T_target_source.matrix();
        for (int r = 0; r < 4; ++r)
            f << m(r, 0) << " " << m(r, 1) << " " << m(r, 2) << " " << m(r, 3) << "\n";
    }
    const auto tout = scratch() / "T.txt";
    const auto r = run_cli("register '" + p.source.string() + "' '" + p.target.string() +
                           "' --init '" + init.string() + "' --transform-out '" + tout.string() +
                           "' --two-stage --max-distance 0.05");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("T_target_source"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("fitness"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("stopped by"), std::string::npos) << r.out;
    std::ifstream f(tout);
    Eigen::Matrix4d m;
    for (int i = 0; i < 16; ++i) f >> m(i / 4, i % 4);
    EXPECT_LT((m - p.T_target_source.matrix()).cwiseAbs().maxCoeff(), 1e-4);
}

TEST(CliRegister, BadInputExitsTwoWithOneLine) {
    const Pair p = write_pair("reg3");
    const auto bad = scratch() / "bad_init.txt";
    {
        std::ofstream f(bad);
        f << "1 0 0\n";
    }
    const auto r = run_cli("register '" + p.source.string() + "' '" + p.target.string() +
                           "' --init '" + bad.string() + "' --json");
    EXPECT_EQ(r.code, 2);
    EXPECT_EQ(testing::count_lines(r.err), 1) << r.err;
    const auto m = run_cli("register '" + p.source.string() + "' '" + p.target.string() +
                           "' --method bogus --json");
    EXPECT_EQ(m.code, 2);
    const auto none = run_cli("register '" + p.source.string() + "' '" + p.target.string() + "'");
    EXPECT_EQ(none.code, 2);
}

}  // namespace
}  // namespace pointkit
