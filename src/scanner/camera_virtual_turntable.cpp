// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/scanner/camera_virtual_turntable.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <fmt/core.h>

#include "pointkit/core/error.hpp"
#include "pointkit/render/camera.hpp"
#include "pointkit/render/rasterizer.hpp"

namespace pointkit {

namespace {

void append(Mesh& to, const Mesh& from) {
    const int base = static_cast<int>(to.vertices.size());
    to.vertices.insert(to.vertices.end(), from.vertices.begin(), from.vertices.end());
    for (const auto& t : from.triangles) to.triangles.emplace_back(t.array() + base);
}

/// A closed cylinder about +y: top cap at y = top, bottom at top - thickness.
Mesh table_disc(float radius, float thickness, int segments, float top) {
    Mesh m;
    const float bottom = top - thickness;
    m.vertices.emplace_back(0.0f, top, 0.0f);     // 0: top centre
    m.vertices.emplace_back(0.0f, bottom, 0.0f);  // 1: bottom centre
    for (int i = 0; i < segments; ++i) {
        const double a = 2.0 * std::numbers::pi * i / segments;
        const auto x = static_cast<float>(radius * std::cos(a));
        const auto z = static_cast<float>(radius * std::sin(a));
        m.vertices.emplace_back(x, top, z);     // 2 + 2i
        m.vertices.emplace_back(x, bottom, z);  // 3 + 2i
    }
    for (int i = 0; i < segments; ++i) {
        const int j = (i + 1) % segments;
        const int ti = 2 + 2 * i, bi = 3 + 2 * i, tj = 2 + 2 * j, bj = 3 + 2 * j;
        // Counter-clockwise seen from outside (angles grow from +x toward +z).
        m.triangles.emplace_back(0, tj, ti);   // top, normal +y
        m.triangles.emplace_back(1, bi, bj);   // bottom, normal -y
        m.triangles.emplace_back(ti, tj, bj);  // side, normal outward
        m.triangles.emplace_back(ti, bj, bi);
    }
    return m;
}

}  // namespace

VirtualTurntableCamera::VirtualTurntableCamera(const Mesh& object, VirtualTurntableParams params,
                                               std::string name)
    : params_(std::move(params)), name_(std::move(name)) {
    params_.sensor.validate();
    object.validate();
    if (object.empty())
        throw InvalidArgument(fmt::format("virtual turntable: {} has no triangles", name_));
    if (!(params_.mesh_up.norm() > 0.0f) || !params_.mesh_up.allFinite()) {
        throw InvalidArgument("virtual turntable: mesh_up must be a non-zero direction");
    }
    const auto check_nonneg = [](float v, const char* field) {
        if (!(v >= 0.0f) || !std::isfinite(v))
            throw InvalidArgument(
                fmt::format("virtual turntable: {} {} must be finite and >= 0", field, v));
    };
    check_nonneg(params_.object_height, "object_height");
    check_nonneg(params_.table_radius, "table_radius");
    check_nonneg(params_.table_thickness, "table_thickness");
    check_nonneg(params_.wall_distance, "wall_distance");
    if (params_.table_segments < 3) {
        throw InvalidArgument(fmt::format("virtual turntable: table_segments {} must be >= 3",
                                          params_.table_segments));
    }
    if (!(params_.fit_margin >= 1.0f)) {
        throw InvalidArgument(
            fmt::format("virtual turntable: fit_margin {} must be >= 1", params_.fit_margin));
    }
    if (!(params_.fps > 0.0))
        throw InvalidArgument(fmt::format("virtual turntable: fps {} must be > 0", params_.fps));

    // Stand the object up: mesh_up -> +y, scaled, base on y = 0, centred on the axis.
    const Eigen::Matrix3f R =
        Eigen::Quaternionf::FromTwoVectors(params_.mesh_up.normalized(), Eigen::Vector3f::UnitY())
            .toRotationMatrix();
    object_ = object;
    object_.normals.clear();
    Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity());
    Eigen::Vector3f hi = -lo;
    for (auto& v : object_.vertices) {
        v = R * v;
        if (!is_finite(v)) continue;
        lo = lo.cwiseMin(v);
        hi = hi.cwiseMax(v);
    }
    if (!(hi.y() > lo.y()))
        throw InvalidArgument(fmt::format("virtual turntable: {} has no height", name_));
    const float scale =
        params_.object_height > 0.0f ? params_.object_height / (hi.y() - lo.y()) : 1.0f;
    const Eigen::Vector3f base((lo.x() + hi.x()) / 2, lo.y(), (lo.z() + hi.z()) / 2);
    float reach = 0.0f;
    for (auto& v : object_.vertices) {
        v = scale * (v - base);
        if (is_finite(v)) reach = std::max(reach, std::hypot(v.x(), v.z()));
    }
    const float height = scale * (hi.y() - lo.y());
    table_radius_ =
        params_.table_radius > 0.0f ? params_.table_radius : std::max(0.1f, 1.25f * reach);

    // Camera pose.
    const PinholeCamera& cam = params_.sensor.camera;
    if (params_.T_table_camera) {
        T_table_camera_ = *params_.T_table_camera;
    } else {
        const float mid = height / 2.0f;
        const double half_v = cam.vertical_fov() / 2.0;
        const double half_h = cam.horizontal_fov() / 2.0;
        const double extent_v = (height + params_.table_thickness) / 2.0 * params_.fit_margin;
        const double extent_h = std::max(table_radius_, reach) * params_.fit_margin;
        double d =
            std::max(extent_v / std::tan(half_v), extent_h / std::tan(half_h)) + table_radius_;
        d = std::max(d, static_cast<double>(params_.sensor.min_range) + 2.0 * table_radius_ + 0.05);
        const Eigen::Vector3f eye(0.0f, mid + params_.camera_elevation, -static_cast<float>(d));
        T_table_camera_ = look_at(eye, Eigen::Vector3f(0.0f, mid, 0.0f));
    }

    // Static scene: the disc and a wall behind the axis, facing the camera.
    if (params_.table)
        append(scene_,
               table_disc(table_radius_, params_.table_thickness, params_.table_segments, 0.0f));
    if (params_.wall_distance > 0.0f) {
        Eigen::Vector3f f = T_table_camera_.linear().col(2);
        f.y() = 0.0f;
        f = f.norm() > 1e-6f ? f.normalized() : Eigen::Vector3f::UnitZ();
        const Eigen::Vector3f side = Eigen::Vector3f::UnitY().cross(f).normalized();
        const Eigen::Vector3f c = params_.wall_distance * f;
        const float half = 10.0f;
        Mesh wall;
        wall.vertices = {c - half * side + Eigen::Vector3f(0, -half, 0),
                         c + half * side + Eigen::Vector3f(0, -half, 0),
                         c + half * side + Eigen::Vector3f(0, half, 0),
                         c - half * side + Eigen::Vector3f(0, half, 0)};
        // Normal -f (toward the camera side).
        wall.triangles = {{0, 2, 1}, {0, 3, 2}};
        if (((wall.vertices[2] - wall.vertices[0]).cross(wall.vertices[1] - wall.vertices[0]))
                .dot(f) > 0.0f)
            wall.triangles = {{0, 1, 2}, {0, 2, 3}};
        append(scene_, wall);
    }

    // The object must be visible: its centre in front of the camera within range.
    const Eigen::Vector3f centre_cam =
        T_table_camera_.inverse() * Eigen::Vector3f(0.0f, height / 2.0f, 0.0f);
    if (!(centre_cam.z() > params_.sensor.min_range && centre_cam.z() < params_.sensor.max_range)) {
        throw InvalidArgument(fmt::format(
            "virtual turntable: the object's centre is at depth {:.3f} m from the camera, outside "
            "the {} range [{}, {}] m",
            centre_cam.z(), params_.sensor.name, params_.sensor.min_range,
            params_.sensor.max_range));
    }
}

Eigen::Isometry3f VirtualTurntableCamera::T_table_object(double angle) {
    Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
    T.linear() =
        Eigen::AngleAxisf(static_cast<float>(angle), Eigen::Vector3f::UnitY()).toRotationMatrix();
    return T;
}

CameraFrame VirtualTurntableCamera::capture(double angle) {
    if (!std::isfinite(angle))
        throw InvalidArgument("virtual turntable: the table angle must be finite");
    Mesh scene = scene_;
    Mesh turned = object_;
    const Eigen::Isometry3f T = T_table_object(angle);
    for (auto& v : turned.vertices) v = T * v;
    append(scene, turned);
    RasterParams raster;
    raster.near_clip = std::max(1e-3f, 0.5f * params_.sensor.min_range);
    raster.threads = params_.threads;
    const SensorResult r =
        capture_depth(scene, params_.sensor, T_table_camera_, params_.seed + index_, raster);
    CameraFrame frame;
    frame.cloud = depth_to_cloud(r.image, params_.sensor.camera, {.normals = false});
    frame.index = index_;
    frame.timestamp = static_cast<double>(index_) / params_.fps;
    frame.source = fmt::format("virtual {} at {:.2f} deg", name_, angle * 180.0 / std::numbers::pi);
    ++index_;
    return frame;
}

CameraFrame VirtualTurntableCamera::capture_empty_table() {
    constexpr uint64_t kEmptySeedOffset = 1000000;
    RasterParams raster;
    raster.near_clip = std::max(1e-3f, 0.5f * params_.sensor.min_range);
    raster.threads = params_.threads;
    const SensorResult r = capture_depth(scene_, params_.sensor, T_table_camera_,
                                         params_.seed + kEmptySeedOffset + empty_index_, raster);
    CameraFrame frame;
    frame.cloud = depth_to_cloud(r.image, params_.sensor.camera, {.normals = false});
    frame.index = empty_index_;
    frame.source = fmt::format("virtual empty table {}", empty_index_);
    ++empty_index_;
    return frame;
}

std::optional<CameraFrame> VirtualTurntableCamera::next_frame() {
    return capture(turntable_ != nullptr ? turntable_->angle() : 0.0);
}

std::string VirtualTurntableCamera::description() const {
    return fmt::format("virtual turntable: {} ({} triangles), {} sensor {} x {}", name_,
                       object_.triangles.size(), params_.sensor.name, params_.sensor.camera.width,
                       params_.sensor.camera.height);
}

Eigen::Vector3f VirtualTurntableCamera::axis_origin_camera() const {
    return T_table_camera_.inverse() * Eigen::Vector3f::Zero();
}

Eigen::Vector3f VirtualTurntableCamera::axis_direction_camera() const {
    return T_table_camera_.linear().transpose() * Eigen::Vector3f::UnitY();
}

}  // namespace pointkit
