// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/filters/pass_through.hpp"

#include <cmath>
#include <functional>

#include <fmt/core.h>

#include "pointkit/core/error.hpp"

namespace pointkit {

namespace {

std::string available_fields(const PointCloud& cloud) {
    std::string s = "x, y, z";
    if (cloud.has_normals()) s += ", normal_x, normal_y, normal_z";
    if (cloud.has_intensities()) s += ", intensity";
    if (cloud.has_curvatures()) s += ", curvature";
    if (cloud.has_labels()) s += ", label";
    for (const auto& f : cloud.extra_fields)
        if (f.count == 1) s += ", " + f.name;
    return s;
}

// The field's value of point i, as double (exact for float and all 32-bit types).
std::function<double(std::size_t)> field_getter(const PointCloud& cloud, const std::string& name) {
    const auto coord = [&](const std::vector<Eigen::Vector3f>& v, int a) {
        return std::function<double(std::size_t)>(
            [&v, a](std::size_t i) { return static_cast<double>(v[i][a]); });
    };
    if (name == "x") return coord(cloud.positions, 0);
    if (name == "y") return coord(cloud.positions, 1);
    if (name == "z") return coord(cloud.positions, 2);
    if (cloud.has_normals()) {
        if (name == "normal_x") return coord(cloud.normals, 0);
        if (name == "normal_y") return coord(cloud.normals, 1);
        if (name == "normal_z") return coord(cloud.normals, 2);
    }
    if (name == "intensity" && cloud.has_intensities())
        return [&cloud](std::size_t i) { return static_cast<double>(cloud.intensities[i]); };
    if (name == "curvature" && cloud.has_curvatures())
        return [&cloud](std::size_t i) { return static_cast<double>(cloud.curvatures[i]); };
    if (name == "label" && cloud.has_labels())
        return [&cloud](std::size_t i) { return static_cast<double>(cloud.labels[i]); };
    for (const auto& f : cloud.extra_fields) {
        if (f.name != name) continue;
        if (f.count != 1) {
            throw InvalidArgument(fmt::format(
                "pass_through: field '{}' has {} values per point; only scalar fields can be "
                "filtered",
                name, f.count));
        }
        return [&f](std::size_t i) { return f.values[i]; };
    }
    throw InvalidArgument(fmt::format("pass_through: field '{}' not in the cloud (fields: {})",
                                      name, available_fields(cloud)));
}

}  // namespace

Indices pass_through(const PointCloud& cloud, const PassThroughParams& params) {
    if (std::isnan(params.min) || std::isnan(params.max) || params.min > params.max) {
        throw InvalidArgument(
            fmt::format("pass_through: limits min {:g}, max {:g} must satisfy "
                        "min <= max",
                        params.min, params.max));
    }
    cloud.validate();
    const auto value = field_getter(cloud, params.field);
    const auto lo = static_cast<double>(params.min);
    const auto hi = static_cast<double>(params.max);
    Indices kept;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
        if (!is_finite(cloud.positions[i])) continue;
        const double v = value(i);
        if (!std::isfinite(v)) continue;
        const bool inside = v >= lo && v <= hi;
        if (inside != params.negative) kept.push_back(static_cast<int>(i));
    }
    return kept;
}

}  // namespace pointkit
