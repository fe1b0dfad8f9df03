// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Range-image options shared by `pointkit range-image`, `pointkit keypoints narf` and
// `pointkit features narf`: the cloud is projected into a spherical range image from the cloud's
// viewpoint (PCD VIEWPOINT) or --viewpoint, then the NARF stages run on the image.

#include <cmath>
#include <string>
#include <vector>

#include <fmt/core.h>
#include <CLI/CLI.hpp>

#include "cli_common.hpp"
#include "pointkit/features/range_image.hpp"

namespace pointkit::cli {

struct RangeImageOptions {
    float resolution_deg = 0.5f;  ///< angular resolution [deg/pixel]
    std::string fov = "360,180";  ///< field of view "W,H" [deg]
    std::string frame = "camera";
    float noise_level = 0.0f;
    float min_range = 0.0f;
    int border_size = 1;
    std::string viewpoint;  ///< "x,y,z,qw,qx,qy,qz"; empty = the cloud's VIEWPOINT
};

inline void add_range_image_options(CLI::App* sub, RangeImageOptions& o) {
    sub->add_option("--resolution", o.resolution_deg,
                    "Angular resolution [deg/pixel] (default 0.5)")
        ->check(CLI::PositiveNumber);
    sub->add_option("--fov", o.fov, "Field of view W,H [deg] (default 360,180)");
    sub->add_option("--frame", o.frame, "camera (z forward, y down) | laser (x forward, z up)")
        ->check(CLI::IsMember({"camera", "laser"}));
    sub->add_option("--noise-level", o.noise_level, "Z-buffer averaging distance [m] (default 0)")
        ->check(CLI::NonNegativeNumber);
    sub->add_option("--min-range", o.min_range, "Ignore points nearer than this [m] (default 0)")
        ->check(CLI::NonNegativeNumber);
    sub->add_option("--border", o.border_size, "Unobserved margin [pixels] (default 1)")
        ->check(CLI::NonNegativeNumber);
    sub->add_option("--viewpoint", o.viewpoint,
                    "Sensor pose x,y,z,qw,qx,qy,qz (default: the cloud's VIEWPOINT)");
}

/// The range image of `cloud` as the options say; `description` gets a one-line summary.
inline RangeImage make_range_image(const PointCloud& cloud, const RangeImageOptions& o, int threads,
                                   std::string& description) {
    Isometry3f pose = cloud_sensor_pose(cloud);
    if (!o.viewpoint.empty()) {
        const std::vector<float> v = parse_floats(o.viewpoint, "--viewpoint");
        if (v.size() != 7)
            throw CLI::ValidationError("--viewpoint",
                                       "expected x,y,z,qw,qx,qy,qz, got '" + o.viewpoint + "'");
        Eigen::Quaternionf q(v[3], v[4], v[5], v[6]);
        if (!(q.norm() > 0.0f)) throw CLI::ValidationError("--viewpoint", "the quaternion is zero");
        pose = Isometry3f::Identity();
        pose.linear() = q.normalized().toRotationMatrix();
        pose.translation() = Eigen::Vector3f(v[0], v[1], v[2]);
    }
    const std::vector<float> fov = parse_floats(o.fov, "--fov");
    if (fov.size() != 2)
        throw CLI::ValidationError("--fov", "expected W,H in degrees, got '" + o.fov + "'");
    const float res = range_image_deg2rad(o.resolution_deg);
    RangeImage image = create_range_image(
        cloud, pose,
        {.angular_resolution_x = res,
         .angular_resolution_y = res,
         .max_angle_width = range_image_deg2rad(fov[0]),
         .max_angle_height = range_image_deg2rad(fov[1]),
         .frame = o.frame == "laser" ? RangeImageFrame::kLaser : RangeImageFrame::kCamera,
         .noise_level = o.noise_level,
         .min_range = o.min_range,
         .border_size = o.border_size,
         .threads = threads});
    std::size_t valid = 0;
    for (float r : image.ranges()) valid += std::isfinite(r) ? 1 : 0;
    description = fmt::format("range image {} x {} at {} deg ({} valid pixels)", image.width(),
                              image.height(), o.resolution_deg, valid);
    return image;
}

}  // namespace pointkit::cli
