// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/render/camera.hpp"

#include <cmath>
#include <numbers>
#include <string>

#include <fmt/core.h>

#include "pointkit/core/error.hpp"

namespace pointkit {

namespace {

void check_fov(double fov, const char* name) {
    if (!(fov > 0.0 && fov < std::numbers::pi)) {
        throw InvalidArgument(
            fmt::format("PinholeCamera: {} {} rad must be in (0, pi)", name, fov));
    }
}

void check_size(uint32_t width, uint32_t height) {
    if (width == 0 || height == 0) {
        throw InvalidArgument(
            fmt::format("PinholeCamera: image size {} x {} must be positive", width, height));
    }
}

}  // namespace

PinholeCamera PinholeCamera::from_fov(uint32_t width, uint32_t height, double horizontal_fov,
                                      double vertical_fov) {
    check_size(width, height);
    check_fov(horizontal_fov, "horizontal_fov");
    check_fov(vertical_fov, "vertical_fov");
    PinholeCamera c;
    c.width = width;
    c.height = height;
    c.fx = static_cast<double>(width) / (2.0 * std::tan(horizontal_fov / 2.0));
    c.fy = static_cast<double>(height) / (2.0 * std::tan(vertical_fov / 2.0));
    c.cx = (static_cast<double>(width) - 1.0) / 2.0;
    c.cy = (static_cast<double>(height) - 1.0) / 2.0;
    return c;
}

PinholeCamera PinholeCamera::from_vertical_fov(uint32_t width, uint32_t height,
                                               double vertical_fov) {
    check_size(width, height);
    check_fov(vertical_fov, "vertical_fov");
    PinholeCamera c = from_fov(width, height, vertical_fov, vertical_fov);
    c.fx = c.fy;
    return c;
}

double PinholeCamera::horizontal_fov() const {
    return 2.0 * std::atan(static_cast<double>(width) / (2.0 * fx));
}

double PinholeCamera::vertical_fov() const {
    return 2.0 * std::atan(static_cast<double>(height) / (2.0 * fy));
}

void PinholeCamera::validate() const {
    check_size(width, height);
    const auto positive = [](double x, const char* name) {
        if (!(std::isfinite(x) && x > 0.0))
            throw InvalidArgument(
                fmt::format("PinholeCamera: {} {} must be finite and > 0", name, x));
    };
    positive(fx, "fx");
    positive(fy, "fy");
    if (!std::isfinite(cx))
        throw InvalidArgument(fmt::format("PinholeCamera: cx {} must be finite", cx));
    if (!std::isfinite(cy))
        throw InvalidArgument(fmt::format("PinholeCamera: cy {} must be finite", cy));
}

Eigen::Isometry3f look_at(const Eigen::Vector3f& eye, const Eigen::Vector3f& target,
                          const Eigen::Vector3f& up) {
    const Eigen::Vector3d e = eye.cast<double>();
    const Eigen::Vector3d forward_raw = target.cast<double>() - e;
    if (!(forward_raw.norm() > 0.0) || !forward_raw.allFinite()) {
        throw InvalidArgument("look_at: eye and target must differ and be finite");
    }
    const Eigen::Vector3d z = forward_raw.normalized();
    Eigen::Vector3d u = up.cast<double>();
    Eigen::Vector3d ortho = u - u.dot(z) * z;
    if (!(ortho.norm() > 1e-9 * (u.norm() + 1.0))) {
        // Up parallel to the viewing direction: PCL's fallback, eye x UnitX.
        u = e.normalized().cross(Eigen::Vector3d::UnitX());
        if (!(u.norm() > 1e-9)) u = z.cross(Eigen::Vector3d::UnitX());
        if (!(u.norm() > 1e-9)) u = z.cross(Eigen::Vector3d::UnitY());
        ortho = u - u.dot(z) * z;
    }
    const Eigen::Vector3d y = -ortho.normalized();  // image y points down
    const Eigen::Vector3d x = y.cross(z);
    Eigen::Matrix3d R;
    R.col(0) = x;
    R.col(1) = y;
    R.col(2) = z;
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = R;
    T.translation() = e;
    return T.cast<float>();
}

}  // namespace pointkit
