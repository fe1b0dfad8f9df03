// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/filters/crop_box.hpp"

#include <cmath>

#include <fmt/core.h>

#include "pointkit/core/error.hpp"

namespace pointkit {

namespace {

std::string vec_str(const Eigen::Vector3f& v) {
    return fmt::format("({:g}, {:g}, {:g})", v.x(), v.y(), v.z());
}

// y = M * p with PCL's SSE summation order (pcl::detail::Transformer<float>::se3):
// x*c0 + (y*c1 + (z*c2 + c3)).
Eigen::Vector3f pcl_transform(const Eigen::Matrix4f& m, const Eigen::Vector3f& p) {
    Eigen::Vector3f out;
    for (int r = 0; r < 3; ++r) {
        const float zc = p.z() * m(r, 2) + m(r, 3);
        const float yc = p.y() * m(r, 1) + zc;
        out[r] = p.x() * m(r, 0) + yc;
    }
    return out;
}

bool inside_box(const Eigen::Vector3f& q, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
    return !(q.x() < lo.x() || q.y() < lo.y() || q.z() < lo.z() || q.x() > hi.x() ||
             q.y() > hi.y() || q.z() > hi.z());
}

}  // namespace

Eigen::Quaternionf rotation_from_rpy(const Eigen::Vector3f& rpy) {
    return Eigen::Quaternionf(Eigen::AngleAxisf(rpy.z(), Eigen::Vector3f::UnitZ()) *
                              Eigen::AngleAxisf(rpy.y(), Eigen::Vector3f::UnitY()) *
                              Eigen::AngleAxisf(rpy.x(), Eigen::Vector3f::UnitX()));
}

Indices crop_box(const PointCloud& cloud, const CropBoxParams& params) {
    if (!params.min.allFinite() || !params.max.allFinite() || !params.translation.allFinite() ||
        !params.rotation.allFinite() || !params.transform.matrix().allFinite()) {
        throw InvalidArgument("crop_box: min " + vec_str(params.min) + ", max " +
                              vec_str(params.max) + ", translation " + vec_str(params.translation) +
                              ", rotation " + vec_str(params.rotation) +
                              " and transform must be finite");
    }
    if ((params.min.array() > params.max.array()).any()) {
        throw InvalidArgument("crop_box: min " + vec_str(params.min) + " exceeds max " +
                              vec_str(params.max) + " on some axis");
    }
    cloud.validate();
    // The steps of pcl::CropBox::applyFilter, skipped when they are identities as there.
    const bool use_transform = !params.transform.matrix().isIdentity();
    const bool use_translation = !params.translation.isZero(0.0f);
    Eigen::Matrix4f inverse_rotation = Eigen::Matrix4f::Identity();
    if (!params.rotation.isZero(0.0f)) {
        // pcl::getTransformation(0, 0, 0, roll, pitch, yaw) and its Affine3f inverse.
        const float A = std::cos(params.rotation.z()), B = std::sin(params.rotation.z());
        const float C = std::cos(params.rotation.y()), D = std::sin(params.rotation.y());
        const float E = std::cos(params.rotation.x()), F = std::sin(params.rotation.x());
        Eigen::Affine3f t = Eigen::Affine3f::Identity();
        t.matrix() << C * A, D * F * A - E * B, D * E * A + F * B, 0.0f,  //
            C * B, D * F * B + E * A, D * E * B - F * A, 0.0f,            //
            -D, C * F, C * E, 0.0f,                                       //
            0.0f, 0.0f, 0.0f, 1.0f;
        inverse_rotation = t.inverse().matrix();
    }
    const bool use_rotation = !inverse_rotation.isIdentity();
    const Eigen::Matrix4f transform = params.transform.matrix();
    Indices kept;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
        Eigen::Vector3f q = cloud.positions[i];
        if (!is_finite(q)) continue;
        if (use_transform) q = pcl_transform(transform, q);
        if (use_translation) q -= params.translation;
        if (use_rotation) q = pcl_transform(inverse_rotation, q);
        if (inside_box(q, params.min, params.max) != params.negative)
            kept.push_back(static_cast<int>(i));
    }
    return kept;
}

Indices crop_oriented_box(const PointCloud& cloud, const OrientedBoxParams& params) {
    if (!params.center.allFinite() || !params.size.allFinite() ||
        !params.rotation.coeffs().allFinite() || params.rotation.norm() == 0.0f) {
        throw InvalidArgument("crop_oriented_box: center " + vec_str(params.center) + ", size " +
                              vec_str(params.size) + " and rotation must be finite");
    }
    if ((params.size.array() <= 0.0f).any()) {
        throw InvalidArgument("crop_oriented_box: size " + vec_str(params.size) +
                              " must be > 0 on every axis");
    }
    cloud.validate();
    const Eigen::Matrix3f R_box_cloud = params.rotation.normalized().toRotationMatrix().transpose();
    const Eigen::Vector3f half = 0.5f * params.size;
    Indices kept;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
        const Eigen::Vector3f& p = cloud.positions[i];
        if (!is_finite(p)) continue;
        const Eigen::Vector3f q = R_box_cloud * (p - params.center);
        if (inside_box(q, -half, half) != params.negative) kept.push_back(static_cast<int>(i));
    }
    return kept;
}

}  // namespace pointkit
