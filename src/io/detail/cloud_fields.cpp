// SPDX-License-Identifier: BSD-3-Clause
#include "io/detail/cloud_fields.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>

namespace pointkit::io_detail {

namespace {
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

template <typename T>
T load_raw(const char* p) {
    T v;
    std::memcpy(&v, p, sizeof(T));
    return v;
}

template <typename T>
void store_raw(char* p, T v) {
    std::memcpy(p, &v, sizeof(T));
}

// File value of type T as Dest, exactly as Scalar::as_float (Dest = float) or Scalar::as_double
// (Dest = double) convert it: floats keep their bits, other types go through double.
template <typename Dest, typename T>
Dest convert(T v) {
    if constexpr (std::is_same_v<T, Dest>)
        return v;
    else
        return static_cast<Dest>(static_cast<double>(v));
}

// Calls put(i, value) for the n values of a column of file type `type`, converted to Dest; the
// type switch is outside the loop.
template <typename Dest, typename Put>
void convert_column(ScalarType type, const char* base, std::size_t stride, std::size_t n,
                    Put&& put) {
    auto run = [&](auto tag) {
        using T = decltype(tag);
        for (std::size_t i = 0; i < n; ++i) put(i, convert<Dest>(load_raw<T>(base + i * stride)));
    };
    switch (type) {
        case ScalarType::kInt8:
            return run(int8_t{});
        case ScalarType::kUint8:
            return run(uint8_t{});
        case ScalarType::kInt16:
            return run(int16_t{});
        case ScalarType::kUint16:
            return run(uint16_t{});
        case ScalarType::kInt32:
            return run(int32_t{});
        case ScalarType::kUint32:
            return run(uint32_t{});
        case ScalarType::kInt64:
            return run(int64_t{});
        case ScalarType::kUint64:
            return run(uint64_t{});
        case ScalarType::kFloat32:
            return run(float{});
        case ScalarType::kFloat64:
            return run(double{});
    }
}

bool is_32_bit(ScalarType t) {
    return t == ScalarType::kInt32 || t == ScalarType::kUint32 || t == ScalarType::kFloat32;
}
}  // namespace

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
    // Separate channels take precedence over a packed rgb field (which is then ignored).
    has_channels_ = std::any_of(slots.begin(), slots.end(), [](const FieldSlot& s) {
        return s.role == Role::kRed || s.role == Role::kGreen || s.role == Role::kBlue ||
               s.role == Role::kAlpha;
    });
    if (has_channels_) cloud_.colors.assign(points, Color{0, 0, 0, 255});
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
                if (!has_channels_) cloud_.colors.assign(points, unpack_color(0u));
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
            if (!has_channels_) cloud_.colors[i] = unpack_color(v.as_u32_bits());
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

void CloudAssembler::set_column(const FieldSlot& slot, int comp, const char* base,
                                std::size_t stride) {
    const std::size_t n = cloud_.positions.size();
    const ScalarType t = slot.type;
    auto floats = [&](auto&& put) { convert_column<float>(t, base, stride, n, put); };
    switch (slot.role) {
        case Role::kSkip:
            return;
        case Role::kX:
            return floats([this](std::size_t i, float v) { cloud_.positions[i].x() = v; });
        case Role::kY:
            return floats([this](std::size_t i, float v) { cloud_.positions[i].y() = v; });
        case Role::kZ:
            return floats([this](std::size_t i, float v) { cloud_.positions[i].z() = v; });
        case Role::kNx:
            return floats([this](std::size_t i, float v) { cloud_.normals[i].x() = v; });
        case Role::kNy:
            return floats([this](std::size_t i, float v) { cloud_.normals[i].y() = v; });
        case Role::kNz:
            return floats([this](std::size_t i, float v) { cloud_.normals[i].z() = v; });
        case Role::kCurvature:
            return floats([this](std::size_t i, float v) { cloud_.curvatures[i] = v; });
        case Role::kIntensity:
            return floats([this](std::size_t i, float v) { cloud_.intensities[i] = v; });
        case Role::kRgb:
            if (has_channels_) return;
            if (!is_32_bit(t)) break;  // as_u32_bits keeps the bits of 32-bit types only
            for (std::size_t i = 0; i < n; ++i)
                cloud_.colors[i] = unpack_color(load_raw<uint32_t>(base + i * stride));
            return;
        case Role::kLabel:
            if (t != ScalarType::kUint32) break;  // other types saturate (as_u32_value)
            for (std::size_t i = 0; i < n; ++i)
                cloud_.labels[i] = load_raw<uint32_t>(base + i * stride);
            return;
        case Role::kExtra: {
            auto& e = cloud_.extra_fields[static_cast<std::size_t>(slot.extra)];
            const auto count = static_cast<std::size_t>(e.count);
            double* out = e.values.data() + static_cast<std::size_t>(slot.offset + comp);
            convert_column<double>(t, base, stride, n,
                                   [out, count](std::size_t i, double v) { out[i * count] = v; });
            return;
        }
        default:
            break;
    }
    for (std::size_t i = 0; i < n; ++i)
        set(slot, i, comp, load_scalar(t, base + i * stride, false));
}

PointCloud CloudAssembler::take() { return std::move(cloud_); }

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

namespace pointkit::io_detail {

void get_column(const PointCloud& c, const FieldSlot& slot, int comp, char* base,
                std::size_t stride) {
    const std::size_t n = c.size();
    const ScalarType t = slot.type;
    // Float32 file fields of float attributes keep their bits (Scalar::from_float).
    auto floats = [&](auto&& get) {
        for (std::size_t i = 0; i < n; ++i) store_raw<float>(base + i * stride, get(i));
    };
    if (t == ScalarType::kFloat32) {
        switch (slot.role) {
            case Role::kX:
                return floats([&c](std::size_t i) { return c.positions[i].x(); });
            case Role::kY:
                return floats([&c](std::size_t i) { return c.positions[i].y(); });
            case Role::kZ:
                return floats([&c](std::size_t i) { return c.positions[i].z(); });
            case Role::kNx:
                return floats([&c](std::size_t i) { return c.normals[i].x(); });
            case Role::kNy:
                return floats([&c](std::size_t i) { return c.normals[i].y(); });
            case Role::kNz:
                return floats([&c](std::size_t i) { return c.normals[i].z(); });
            case Role::kCurvature:
                return floats([&c](std::size_t i) { return c.curvatures[i]; });
            case Role::kIntensity:
                return floats([&c](std::size_t i) { return c.intensities[i]; });
            default:
                break;
        }
    }
    if (slot.role == Role::kRgb && is_32_bit(t)) {  // Scalar::from_u32 keeps the bits
        for (std::size_t i = 0; i < n; ++i)
            store_raw<uint32_t>(base + i * stride, pack_color(c.colors[i]));
        return;
    }
    if (slot.role == Role::kLabel && is_32_bit(t)) {  // Scalar::from_u32 keeps the value's bits
        for (std::size_t i = 0; i < n; ++i) store_raw<uint32_t>(base + i * stride, c.labels[i]);
        return;
    }
    const std::size_t size = scalar_size(t);
    for (std::size_t i = 0; i < n; ++i) {
        const Scalar s = get_value(c, slot, i, comp);
        std::memcpy(base + i * stride, &s.bits, size);
    }
}

}  // namespace pointkit::io_detail
