// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Mapping between file fields (PCD fields, PLY vertex properties) and PointCloud attributes,
// shared by the PCD and PLY readers and writers.

#include <cstddef>
#include <string>
#include <vector>

#include "io/detail/common.hpp"
#include "pointkit/core/point_cloud.hpp"

namespace pointkit::io_detail {

/// What a file field feeds.
enum class Role : uint8_t {
    kSkip,  // padding: read and dropped
    kX,
    kY,
    kZ,
    kNx,
    kNy,
    kNz,
    kCurvature,
    kRgb,  // packed 0xAARRGGBB as U4/I4/F4 bits
    kRed,
    kGreen,
    kBlue,
    kAlpha,  // separate channels (PLY)
    kIntensity,
    kLabel,
    kExtra,
};

/// One file field and where its values go.
struct FieldSlot {
    std::string name;  // as in the file
    ScalarType type = ScalarType::kFloat32;
    int count = 1;  // values per point in the file
    Role role = Role::kExtra;
    int extra = -1;  // index into the cloud's extra_fields (kExtra)
    int offset = 0;  // first component inside that extra field (PLY base_i grouping)
};

/// Builds a PointCloud from per-value writes. Extra fields are given up front (name, type, count).
class CloudAssembler {
  public:
    CloudAssembler(std::size_t points, const std::vector<FieldSlot>& slots,
                   std::vector<ExtraField> extras);
    void set(const FieldSlot& slot, std::size_t point, int comp, const Scalar& v);
    /// set() for every point at once: point i's value of component `comp` is the raw
    /// little-endian scalar of slot.type at base + i * stride. Same conversions as set(), but the
    /// role and type are dispatched once per column instead of once per value.
    void set_column(const FieldSlot& slot, int comp, const char* base, std::size_t stride);
    [[nodiscard]] PointCloud take();

  private:
    PointCloud cloud_;
    bool has_channels_ = false;  // separate colour channels (a packed rgb field is then ignored)
};

/// The value of `slot`'s component `comp` for point i of `cloud` (writers).
[[nodiscard]] Scalar get_value(const PointCloud& cloud, const FieldSlot& slot, std::size_t i,
                               int comp);

/// get_value() for every point at once: component `comp` of `slot` for point i is written as the
/// raw little-endian scalar of slot.type at base + i * stride (same bits as get_value()).
void get_column(const PointCloud& cloud, const FieldSlot& slot, int comp, char* base,
                std::size_t stride);

/// 0xAARRGGBB.
[[nodiscard]] inline uint32_t pack_color(const Color& c) {
    return (uint32_t{c.a} << 24) | (uint32_t{c.r} << 16) | (uint32_t{c.g} << 8) | uint32_t{c.b};
}
[[nodiscard]] inline Color unpack_color(uint32_t v) {
    return Color{static_cast<uint8_t>((v >> 16) & 0xff), static_cast<uint8_t>((v >> 8) & 0xff),
                 static_cast<uint8_t>(v & 0xff), static_cast<uint8_t>((v >> 24) & 0xff)};
}

/// Colour channel from a PLY property value: integers are taken as 0-255, floats as 0-1.
[[nodiscard]] uint8_t channel_from_scalar(const Scalar& v);

}  // namespace pointkit::io_detail
