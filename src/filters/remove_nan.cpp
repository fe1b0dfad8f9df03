// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/filters/remove_nan.hpp"

#include <limits>
#include <string>
#include <vector>

#include "pointkit/core/error.hpp"

namespace pointkit {

RemoveNanResult remove_nan(const PointCloud& cloud) {
    cloud.validate();
    RemoveNanResult result;
    result.index_map = finite_indices(cloud);
    result.cloud = select(cloud, result.index_map);
    return result;
}

PointCloud to_unorganized(const PointCloud& cloud) {
    cloud.validate();
    PointCloud out = cloud;
    out.width = static_cast<uint32_t>(out.size());
    out.height = 1;
    return out;
}

PointCloud to_organized(const PointCloud& points, uint32_t width, uint32_t height,
                        const Indices& index_map) {
    points.validate();
    const std::size_t slots = static_cast<std::size_t>(width) * height;
    if (slots == 0) {
        throw InvalidArgument("to_organized: image size " + std::to_string(width) + " x " +
                              std::to_string(height) + " is empty");
    }
    if (index_map.size() != points.size()) {
        throw InvalidArgument("to_organized: index_map has " + std::to_string(index_map.size()) +
                              " entries for " + std::to_string(points.size()) + " points");
    }
    std::vector<bool> used(slots, false);
    for (int s : index_map) {
        if (s < 0 || static_cast<std::size_t>(s) >= slots) {
            throw InvalidArgument("to_organized: index " + std::to_string(s) + " outside the " +
                                  std::to_string(width) + " x " + std::to_string(height) +
                                  " image");
        }
        if (used[static_cast<std::size_t>(s)]) {
            throw InvalidArgument("to_organized: index " + std::to_string(s) +
                                  " appears twice in index_map");
        }
        used[static_cast<std::size_t>(s)] = true;
    }
    constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
    PointCloud out;
    out.positions.assign(slots, Eigen::Vector3f::Constant(kNaN));
    if (points.has_normals()) out.normals.assign(slots, Eigen::Vector3f::Constant(kNaN));
    if (points.has_colors()) out.colors.assign(slots, Color{0, 0, 0, 255});
    if (points.has_intensities()) out.intensities.assign(slots, 0.0f);
    if (points.has_curvatures()) out.curvatures.assign(slots, kNaN);
    if (points.has_labels()) out.labels.assign(slots, 0u);
    for (const auto& f : points.extra_fields)
        out.extra_fields.push_back(
            {f.name, f.type, f.count,
             std::vector<double>(slots * static_cast<std::size_t>(f.count))});
    for (std::size_t j = 0; j < points.size(); ++j) {
        const auto s = static_cast<std::size_t>(index_map[j]);
        out.positions[s] = points.positions[j];
        if (points.has_normals()) out.normals[s] = points.normals[j];
        if (points.has_colors()) out.colors[s] = points.colors[j];
        if (points.has_intensities()) out.intensities[s] = points.intensities[j];
        if (points.has_curvatures()) out.curvatures[s] = points.curvatures[j];
        if (points.has_labels()) out.labels[s] = points.labels[j];
        for (std::size_t f = 0; f < points.extra_fields.size(); ++f) {
            const auto c = static_cast<std::size_t>(points.extra_fields[f].count);
            for (std::size_t k = 0; k < c; ++k)
                out.extra_fields[f].values[s * c + k] = points.extra_fields[f].values[j * c + k];
        }
    }
    out.width = width;
    out.height = height;
    out.sensor_origin = points.sensor_origin;
    out.sensor_orientation = points.sensor_orientation;
    return out;
}

}  // namespace pointkit
