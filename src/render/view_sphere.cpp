// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/render/view_sphere.hpp"

#include <cmath>
#include <vector>

#include <fmt/core.h>

#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/render/icosphere.hpp"

namespace pointkit {

namespace {

constexpr int kMaxViewLevel = 6;

void check_params(const ViewSphereParams& p) {
    if (p.level < 0 || p.level > kMaxViewLevel) {
        throw InvalidArgument(
            fmt::format("render_view_sphere: level {} must be in [0, {}]", p.level, kMaxViewLevel));
    }
    if (p.resolution == 0) throw InvalidArgument("render_view_sphere: resolution 0 must be > 0");
    if (!(p.view_angle > 0.0 && p.view_angle < std::numbers::pi)) {
        throw InvalidArgument(
            fmt::format("render_view_sphere: view_angle {} rad must be in (0, pi)", p.view_angle));
    }
    if (!(p.distance >= 0.0f) || !std::isfinite(p.distance)) {
        throw InvalidArgument(
            fmt::format("render_view_sphere: distance {} must be finite and >= 0", p.distance));
    }
    if (!(p.fit_margin >= 1.0f) || !std::isfinite(p.fit_margin)) {
        throw InvalidArgument(
            fmt::format("render_view_sphere: fit_margin {} must be finite and >= 1", p.fit_margin));
    }
}

}  // namespace

std::vector<Eigen::Vector3f> view_sphere_directions(int level, bool use_vertices) {
    if (level < 0 || level > kMaxViewLevel) {
        throw InvalidArgument(fmt::format("view_sphere_directions: level {} must be in [0, {}]",
                                          level, kMaxViewLevel));
    }
    const Mesh ico = make_icosphere(level);
    std::vector<Eigen::Vector3f> dirs;
    if (use_vertices) {
        for (const auto& v : ico.vertices) dirs.push_back(v.normalized());
        return dirs;
    }
    dirs.reserve(ico.triangles.size());
    for (const auto& t : ico.triangles) {
        const Eigen::Vector3d c = ico.vertices[static_cast<std::size_t>(t[0])].cast<double>() +
                                  ico.vertices[static_cast<std::size_t>(t[1])].cast<double>() +
                                  ico.vertices[static_cast<std::size_t>(t[2])].cast<double>();
        dirs.push_back(c.normalized().cast<float>());
    }
    return dirs;
}

ViewSphereResult render_view_sphere(const Mesh& mesh, const ViewSphereParams& params) {
    check_params(params);
    mesh.validate();
    if (params.sensor != nullptr) params.sensor->validate();
    // Area-weighted centroid of the triangle centres (PCL's centring) and the total area.
    std::vector<double> areas(mesh.triangles.size(), 0.0);
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    double total_area = 0.0;
    std::vector<uint8_t> used(mesh.vertices.size(), 0);
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
        const auto& tri = mesh.triangles[t];
        const Eigen::Vector3d a = mesh.vertices[static_cast<std::size_t>(tri[0])].cast<double>();
        const Eigen::Vector3d b = mesh.vertices[static_cast<std::size_t>(tri[1])].cast<double>();
        const Eigen::Vector3d c = mesh.vertices[static_cast<std::size_t>(tri[2])].cast<double>();
        const double area = 0.5 * (b - a).cross(c - a).norm();
        if (!std::isfinite(area)) continue;
        areas[t] = area;
        centroid += area * (a + b + c) / 3.0;
        total_area += area;
        for (int k = 0; k < 3; ++k) used[static_cast<std::size_t>(tri[k])] = 1;
    }
    if (!(total_area > 0.0)) {
        throw InvalidArgument(
            fmt::format("render_view_sphere: the mesh has no area to render ({} triangles)",
                        mesh.triangles.size()));
    }
    centroid /= total_area;
    double radius = 0.0;
    for (std::size_t i = 0; i < mesh.vertices.size(); ++i)
        if (used[i]) radius = std::max(radius, (mesh.vertices[i].cast<double>() - centroid).norm());

    ViewSphereResult result;
    result.center = centroid.cast<float>();
    result.bounding_radius = static_cast<float>(radius);
    result.camera =
        PinholeCamera::from_vertical_fov(params.resolution, params.resolution, params.view_angle);
    const double fit = radius / std::sin(params.view_angle / 2.0) * params.fit_margin;
    const double distance = params.distance > 0.0f ? params.distance : fit;
    if (!(distance > radius)) {
        throw InvalidArgument(fmt::format(
            "render_view_sphere: distance {} must exceed the bounding radius {} (the camera would "
            "be inside the model's bounding sphere)",
            distance, radius));
    }
    result.distance = static_cast<float>(distance);
    const std::vector<Eigen::Vector3f> dirs =
        view_sphere_directions(params.level, params.use_vertices);
    result.views.resize(dirs.size());

    RasterParams raster;
    raster.near_clip = static_cast<float>(std::max((distance - radius) * 0.5, distance * 1e-6));
    raster.far_clip = static_cast<float>(distance + 2.0 * radius);
    raster.culling = params.culling;
    raster.normals = params.normals || params.sensor != nullptr;
    raster.threads = 1;
    SensorModel sensor;
    if (params.sensor != nullptr) {
        sensor = *params.sensor;
        sensor.camera = result.camera;
    }
    parallel_for(
        0, static_cast<int64_t>(dirs.size()),
        [&](int64_t i) {
            const auto k = static_cast<std::size_t>(i);
            const Eigen::Vector3f eye =
                (centroid + distance * dirs[k].cast<double>()).cast<float>();
            RenderedView& view = result.views[k];
            view.T_model_view = look_at(eye, result.center);
            DepthImage image = render_depth(mesh, result.camera, view.T_model_view, raster);
            if (params.sensor != nullptr) {
                image =
                    simulate_sensor(image, sensor, params.seed + static_cast<uint64_t>(i), 1).image;
            }
            std::vector<uint8_t> hit(mesh.triangles.size(), 0);
            double visible = 0.0;
            for (const int32_t t : image.triangles) {
                if (t < 0 || hit[static_cast<std::size_t>(t)]) continue;
                hit[static_cast<std::size_t>(t)] = 1;
                visible += areas[static_cast<std::size_t>(t)];
            }
            view.visible_fraction = static_cast<float>(visible / total_area);
            view.cloud = depth_to_cloud(image, result.camera,
                                        {.organized = params.organized,
                                         .normals = params.normals,
                                         .triangle_labels = params.triangle_labels});
        },
        {.threads = params.threads,
         .grain = 1,
         .progress = params.progress,
         .stage = "render views"});
    return result;
}

}  // namespace pointkit
