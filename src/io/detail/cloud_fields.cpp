// SPDX-License-Identifier: BSD-3-Clause
#include "io/detail/cloud_fields.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace pointkit::io_detail {

namespace {
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
}

uint8_t channel_from_scalar(const Scalar& v) {
    double d = v.as_double();
    if (v.type == ScalarType::kFloat32 || v.type == ScalarType::kFloat64) d = std::round(d * 255.0);
    if (!(d > 0.0)) return 0;
    if (d >= 255.0) return 255;
    return static_cast<uint8_t>(d);
}

CloudAssembler::CloudAssembler(std::size_t points, const std::vector<FieldSlot>& slots,
                               std::vector<ExtraField> extras) {
    cloud_.positions.assign(points, Eigen::Vector3f::Constant(kNaN));
    for (const auto& s : slots) {
        switch (s.role) {
            case Role::kNx:
            case Role::kNy:
            case Role::kNz:
                if (cloud_.normals.empty())
                    cloud_.normals.assign(points, Eigen::Vector3f::Constant(kNaN));
                break;
            case Role::kCurvature:
                cloud_.curvatures.assign(points, kNaN);
                break;
            case Role::kIntensity:
                cloud_.intensities.assign(points, 0.0f);
                break;
            case Role::kLabel:
                cloud_.labels.assign(points, 0u);
                break;
            case Role::kRgb:
                has_rgb_ = true;
                packed_.assign(points, 0u);
                break;
            case Role::kRed:
            case Role::kGreen:
            case Role::kBlue:
            case Role::kAlpha:
                if (!has_channels_) {
                    has_channels_ = true;
                    cloud_.colors.assign(points, Color{0, 0, 0, 255});
                }
                break;
            default:
                break;
        }
    }
    for (auto& e : extras) e.values.assign(points * static_cast<std::size_t>(e.count), 0.0);
    cloud_.extra_fields = std::move(extras);
    cloud_.width = static_cast<uint32_t>(points);
    cloud_.height = 1;
}

void CloudAssembler::set(const FieldSlot& slot, std::size_t i, int comp, const Scalar& v) {
    switch (slot.role) {
        case Role::kSkip:
            return;
        case Role::kX:
            cloud_.positions[i].x() = v.as_float();
            return;
        case Role::kY:
            cloud_.positions[i].y() = v.as_float();
            return;
        case Role::kZ:
            cloud_.positions[i].z() = v.as_float();
            return;
        case Role::kNx:
            cloud_.normals[i].x() = v.as_float();
            return;
        case Role::kNy:
            cloud_.normals[i].y() = v.as_float();
            return;
        case Role::kNz:
            cloud_.normals[i].z() = v.as_float();
            return;
        case Role::kCurvature:
            cloud_.curvatures[i] = v.as_float();
            return;
        case Role::kIntensity:
            cloud_.intensities[i] = v.as_float();
            return;
        case Role::kLabel:
            cloud_.labels[i] = v.as_u32_value();
            return;
        case Role::kRgb:
            packed_[i] = v.as_u32_bits();
            return;
        case Role::kRed:
            cloud_.colors[i].r = channel_from_scalar(v);
            return;
        case Role::kGreen:
            cloud_.colors[i].g = channel_from_scalar(v);
            return;
        case Role::kBlue:
            cloud_.colors[i].b = channel_from_scalar(v);
            return;
        case Role::kAlpha:
            cloud_.colors[i].a = channel_from_scalar(v);
            return;
        case Role::kExtra: {
            auto& e = cloud_.extra_fields[static_cast<std::size_t>(slot.extra)];
            e.values[i * static_cast<std::size_t>(e.count) +
                     static_cast<std::size_t>(slot.offset + comp)] = v.as_double();
            return;
        }
    }
}

PointCloud CloudAssembler::take() {
    if (has_rgb_ && !has_channels_) {
        cloud_.colors.resize(packed_.size());
        std::transform(packed_.begin(), packed_.end(), cloud_.colors.begin(), unpack_color);
    }
    packed_.clear();
    return std::move(cloud_);
}

Scalar get_value(const PointCloud& c, const FieldSlot& slot, std::size_t i, int comp) {
    const ScalarType t = slot.type;
    switch (slot.role) {
        case Role::kSkip:
            return Scalar{t, 0};
        case Role::kX:
            return Scalar::from_float(t, c.positions[i].x());
        case Role::kY:
            return Scalar::from_float(t, c.positions[i].y());
        case Role::kZ:
            return Scalar::from_float(t, c.positions[i].z());
        case Role::kNx:
            return Scalar::from_float(t, c.normals[i].x());
        case Role::kNy:
            return Scalar::from_float(t, c.normals[i].y());
        case Role::kNz:
            return Scalar::from_float(t, c.normals[i].z());
        case Role::kCurvature:
            return Scalar::from_float(t, c.curvatures[i]);
        case Role::kIntensity:
            return Scalar::from_float(t, c.intensities[i]);
        case Role::kLabel:
            return Scalar::from_u32(t, c.labels[i]);
        case Role::kRgb:
            return Scalar::from_u32(t, pack_color(c.colors[i]));
        case Role::kRed:
            return Scalar::from_double(t, c.colors[i].r);
        case Role::kGreen:
            return Scalar::from_double(t, c.colors[i].g);
        case Role::kBlue:
            return Scalar::from_double(t, c.colors[i].b);
        case Role::kAlpha:
            return Scalar::from_double(t, c.colors[i].a);
        case Role::kExtra: {
            const auto& e = c.extra_fields[static_cast<std::size_t>(slot.extra)];
            return Scalar::from_double(t, e.values[i * static_cast<std::size_t>(e.count) +
                                                   static_cast<std::size_t>(slot.offset + comp)]);
        }
    }
    return Scalar{t, 0};
}

}  // namespace pointkit::io_detail
