// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The Stanford bunny range scans (shared data stanford-bunny-scans/) and their ground-truth poses
// from bun.conf, for the registration tests.

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "test_data.hpp"

namespace pointkit::testing {

inline constexpr const char* kBunnyScanDir = "stanford-bunny-scans";

/// One `bmesh` line of bun.conf: the scan's file and T_common_scan.
struct BunnyScanPose {
    std::string file;
    Eigen::Isometry3d T_common_scan = Eigen::Isometry3d::Identity();
};

/// Parses bun.conf. Convention (see the data README): the rotation is the quaternion with qw
/// negated, and p_common = R p_scan + t.
inline std::vector<BunnyScanPose> read_bunny_conf() {
    std::ifstream in(data_path(std::string(kBunnyScanDir) + "/bun.conf"));
    std::vector<BunnyScanPose> out;
    std::string line;
    while (std::getline(in, line)) {
        std::istringstream s(line);
        std::string tag;
        s >> tag;
        if (tag != "bmesh") continue;
        BunnyScanPose p;
        double tx = 0, ty = 0, tz = 0, qx = 0, qy = 0, qz = 0, qw = 1;
        s >> p.file >> tx >> ty >> tz >> qx >> qy >> qz >> qw;
        p.T_common_scan.linear() =
            Eigen::Quaterniond(-qw, qx, qy, qz).normalized().toRotationMatrix();
        p.T_common_scan.translation() = Eigen::Vector3d(tx, ty, tz);
        out.push_back(p);
    }
    return out;
}

/// The ten scans in the order of a capture session: the turntable ring, then the other views.
inline const std::vector<std::string>& bunny_scan_order() {
    static const std::vector<std::string> order{
        "bun000.ply", "bun045.ply", "bun090.ply",   "bun180.ply", "bun270.ply",
        "bun315.ply", "chin.ply",   "ear_back.ply", "top2.ply",   "top3.ply"};
    return order;
}

/// Ground truth of `file` relative to bun000: T_bun000_scan.
inline Eigen::Isometry3d bunny_pose_relative_to_bun000(const std::vector<BunnyScanPose>& conf,
                                                       const std::string& file) {
    Eigen::Isometry3d T0 = Eigen::Isometry3d::Identity();
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    for (const auto& p : conf) {
        if (p.file == "bun000.ply") T0 = p.T_common_scan;
        if (p.file == file) T = p.T_common_scan;
    }
    return T0.inverse() * T;
}

}  // namespace pointkit::testing
