// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/core/point_cloud.hpp"

#include <string>
#include <type_traits>

#include "pointkit/core/error.hpp"

namespace pointkit {

std::size_t scalar_size(ScalarType type) {
    switch (type) {
        case ScalarType::kInt8:
        case ScalarType::kUint8:
            return 1;
        case ScalarType::kInt16:
        case ScalarType::kUint16:
            return 2;
        case ScalarType::kInt32:
        case ScalarType::kUint32:
        case ScalarType::kFloat32:
            return 4;
        case ScalarType::kInt64:
        case ScalarType::kUint64:
        case ScalarType::kFloat64:
            return 8;
    }
    return 0;
}

namespace {
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

template <typename T>
void resize_if_present(std::vector<T>& v, std::size_t n, const std::type_identity_t<T>& fill) {
    if (!v.empty()) v.resize(n, fill);
}
}  // namespace

void PointCloud::resize(std::size_t n) {
    positions.resize(n, Eigen::Vector3f::Constant(kNaN));
    resize_if_present(normals, n, Eigen::Vector3f::Constant(kNaN));
    resize_if_present(colors, n, Color{});
    resize_if_present(intensities, n, 0.0f);
    resize_if_present(curvatures, n, kNaN);
    resize_if_present(labels, n, 0u);
    for (auto& f : extra_fields) f.values.resize(n * static_cast<std::size_t>(f.count), 0.0);
    width = static_cast<uint32_t>(n);
    height = 1;
}

void PointCloud::set_organized(uint32_t image_width, uint32_t image_height) {
    if (static_cast<std::size_t>(image_width) * image_height != size()) {
        throw InvalidArgument("set_organized: " + std::to_string(image_width) + " x " +
                              std::to_string(image_height) + " does not match " +
                              std::to_string(size()) + " points");
    }
    width = image_width;
    height = image_height;
}

std::size_t PointCloud::count_invalid() const {
    std::size_t n = 0;
    for (const auto& p : positions) n += is_finite(p) ? 0 : 1;
    return n;
}

const ExtraField* PointCloud::find_extra(const std::string& name) const {
    for (const auto& f : extra_fields)
        if (f.name == name) return &f;
    return nullptr;
}

void PointCloud::validate() const {
    const std::size_t n = size();
    auto check = [n](std::size_t got, const char* what) {
        if (got != 0 && got != n) {
            throw InvalidArgument(std::string("point cloud: attribute '") + what + "' has " +
                                  std::to_string(got) + " entries for " + std::to_string(n) +
                                  " points");
        }
    };
    check(normals.size(), "normals");
    check(colors.size(), "colors");
    check(intensities.size(), "intensities");
    check(curvatures.size(), "curvatures");
    check(labels.size(), "labels");
    for (const auto& f : extra_fields) {
        if (f.count < 1 || f.values.size() != n * static_cast<std::size_t>(f.count)) {
            throw InvalidArgument("point cloud: extra field '" + f.name + "' has " +
                                  std::to_string(f.values.size()) + " values for " +
                                  std::to_string(n) + " points x count " + std::to_string(f.count));
        }
    }
    if (static_cast<std::size_t>(width) * height != n) {
        throw InvalidArgument("point cloud: width x height = " + std::to_string(width) + " x " +
                              std::to_string(height) + " but it has " + std::to_string(n) +
                              " points");
    }
}

PointCloud select(const PointCloud& cloud, const Indices& indices) {
    PointCloud out;
    const std::size_t m = indices.size();
    const auto n = static_cast<int>(cloud.size());
    for (int i : indices) {
        if (i < 0 || i >= n) {
            throw InvalidArgument("select: index " + std::to_string(i) + " out of range for " +
                                  std::to_string(n) + " points");
        }
    }
    auto gather = [&](const auto& src, auto& dst) {
        if (src.empty()) return;
        dst.resize(m);
        for (std::size_t k = 0; k < m; ++k) dst[k] = src[static_cast<std::size_t>(indices[k])];
    };
    gather(cloud.positions, out.positions);
    gather(cloud.normals, out.normals);
    gather(cloud.colors, out.colors);
    gather(cloud.intensities, out.intensities);
    gather(cloud.curvatures, out.curvatures);
    gather(cloud.labels, out.labels);
    for (const auto& f : cloud.extra_fields) {
        ExtraField g{f.name, f.type, f.count, {}};
        const auto c = static_cast<std::size_t>(f.count);
        g.values.resize(m * c);
        for (std::size_t k = 0; k < m; ++k)
            for (std::size_t j = 0; j < c; ++j)
                g.values[k * c + j] = f.values[static_cast<std::size_t>(indices[k]) * c + j];
        out.extra_fields.push_back(std::move(g));
    }
    out.width = static_cast<uint32_t>(m);
    out.height = 1;
    out.sensor_origin = cloud.sensor_origin;
    out.sensor_orientation = cloud.sensor_orientation;
    return out;
}

Indices finite_indices(const PointCloud& cloud) {
    Indices out;
    out.reserve(cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i)
        if (is_finite(cloud.positions[i])) out.push_back(static_cast<int>(i));
    return out;
}

Bounds compute_bounds(const PointCloud& cloud) {
    Bounds b;
    for (const auto& p : cloud.positions) {
        if (!is_finite(p)) continue;
        b.min = b.min.cwiseMin(p);
        b.max = b.max.cwiseMax(p);
    }
    return b;
}

}  // namespace pointkit
