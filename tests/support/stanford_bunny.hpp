// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The Stanford bunny range scans (shared data stanford-bunny-scans/) and their ground-truth poses
// from bun.conf, for the registration tests.

#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "bunny_conf.hpp"
#include "test_data.hpp"

namespace pointkit::testing {

inline constexpr const char* kBunnyScanDir = "stanford-bunny-scans";

/// Parses the shared bun.conf.
inline std::vector<BunnyScanPose> read_bunny_conf() {
    return parse_bunny_conf(data_path(std::string(kBunnyScanDir) + "/bun.conf"));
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
