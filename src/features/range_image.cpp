// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/features/range_image.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#if defined(__SSE__) || defined(__x86_64__)
#include <xmmintrin.h>
#endif

#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"

namespace pointkit {

namespace {

constexpr float kPiF = static_cast<float>(std::numbers::pi);
constexpr double kPi = std::numbers::pi;

// PCL projects through look-up tables of asin, atan and cos with 20001 entries (range_image.cpp:
// createLookupTables). The tables, the index arithmetic and the float/double mix below follow
// it step by step: a different rounding anywhere moves points across pixel boundaries.
constexpr int kLookupSize = 20001;
constexpr float kHalfLookup = static_cast<float>(kLookupSize - 1) / 2.0f;

struct LookupTables {
    std::vector<float> asin_table;
    std::vector<float> atan_table;
    std::vector<float> cos_table;
    LookupTables() : asin_table(kLookupSize), atan_table(kLookupSize), cos_table(kLookupSize) {
        const int half = (kLookupSize - 1) / 2;
        for (int i = 0; i < kLookupSize; ++i) {
            const float value = static_cast<float>(i - half) / static_cast<float>(half);
            asin_table[i] = std::asin(value);
            atan_table[i] = std::atan(value);
            const float angle =
                static_cast<float>(i) * 2.0f * kPiF / static_cast<float>(kLookupSize - 1);
            cos_table[i] = std::cos(angle);
        }
    }
};

const LookupTables& tables() {
    static const LookupTables t;
    return t;
}

/// lrintf (round half to even in the default rounding mode) without the libm call: SSE's
/// cvtss2si rounds by MXCSR, which is round-to-nearest-even unless the caller changed it (so
/// does lrintf). Values out of int range do not occur here (indices and pixel coordinates).
inline int round_to_int(float v) {
#if defined(__SSE__) || defined(__x86_64__)
    return _mm_cvt_ss2si(_mm_set_ss(v));
#else
    return static_cast<int>(std::lrint(v));
#endif
}

inline int table_index(float value) {
    return static_cast<int>(static_cast<float>(round_to_int(kHalfLookup * value)) + kHalfLookup);
}

inline float asin_lookup(const LookupTables& t, float value) {
    return t.asin_table[table_index(value)];
}

inline float atan2_lookup(const LookupTables& t, float y, float x) {
    if (x == 0 && y == 0) return 0;
    float ret;
    if (std::abs(x) < std::abs(y)) {
        ret = t.atan_table[table_index(x / y)];
        ret = static_cast<float>(x * y > 0 ? kPi / 2 - ret : -kPi / 2 - ret);
    } else {
        ret = t.atan_table[table_index(y / x)];
    }
    if (x < 0) ret = static_cast<float>(y < 0 ? ret - kPi : ret + kPi);
    return ret;
}

inline float cos_lookup(const LookupTables& t, float value) {
    const int cell = static_cast<int>(
        round_to_int(static_cast<float>(kLookupSize - 1) * std::abs(value) / (2.0f * kPiF)));
    return t.cos_table[cell];
}

void require(bool ok, const std::string& message) {
    if (!ok) throw InvalidArgument(message);
}

std::string num(float v) { return std::to_string(v); }

Eigen::Affine3f frame_transform(RangeImageFrame frame) {
    Eigen::Affine3f t = Eigen::Affine3f::Identity();
    if (frame == RangeImageFrame::kLaser) {
        Eigen::Matrix4f m;
        m << 0, 0, 1, 0, -1, 0, 0, 0, 0, -1, 0, 0, 0, 0, 0, 1;
        t.matrix() = m;
    }
    return t;
}

/// Where one input point goes: its nearest pixel, its range, and where the floor and ceil of
/// its continuous position lie relative to that pixel (PCL's three extra neighbours: the floor
/// is the pixel or the one before it, the ceil the pixel or the one after it). 16 bytes, so the
/// projections of a whole frame stay small.
struct Projected {
    float range;
    int x;  ///< nearest pixel
    int y;
    uint32_t flags;  ///< kFloorX | kCeilX | kFloorY | kCeilY: that coordinate is x - 1 / x + 1
    static constexpr uint32_t kFloorX = 1;
    static constexpr uint32_t kCeilX = 2;
    static constexpr uint32_t kFloorY = 4;
    static constexpr uint32_t kCeilY = 8;
    [[nodiscard]] int fx() const { return x - ((flags & kFloorX) ? 1 : 0); }
    [[nodiscard]] int cx() const { return x + ((flags & kCeilX) ? 1 : 0); }
    [[nodiscard]] int fy() const { return y - ((flags & kFloorY) ? 1 : 0); }
    [[nodiscard]] int cy() const { return y + ((flags & kCeilY) ? 1 : 0); }
};

/// The projected points in input order (in chunks, which are never concatenated) and the box of
/// the pixels the z-buffer will touch.
struct ProjectedCloud {
    std::vector<std::vector<Projected>> chunks;
    int top = std::numeric_limits<int>::max();
    int right = -1;
    int bottom = -1;
    int left = std::numeric_limits<int>::max();
};

}  // namespace

struct RangeImageAccess {
    /// RangeImage::project with the look-up tables passed in (inlined into the projection loop).
    static inline void project(const RangeImage& image, const LookupTables& lt,
                               const Eigen::Vector3f& p, float& image_x, float& image_y,
                               float& range) {
        const Eigen::Vector3f t = image.to_image_ * p;
        if (image.projection_ == RangeImage::Projection::kPlanar) {
            if (t[2] <= 0) {
                image_x = image_y = range = -1.0f;
                return;
            }
            range = t.norm();
            image_x = image.center_x_ + image.focal_length_x_ * t[0] / t[2] -
                      static_cast<float>(image.offset_x_);
            image_y = image.center_y_ + image.focal_length_y_ * t[1] / t[2] -
                      static_cast<float>(image.offset_y_);
            return;
        }
        range = t.norm();
        if (range < std::numeric_limits<float>::epsilon()) {
            image_x = image_y = 0.0f;
            return;
        }
        const float angle_x = atan2_lookup(lt, t[0], t[2]);
        const float angle_y = asin_lookup(lt, t[1] / range);
        image_x =
            (angle_x * cos_lookup(lt, angle_y) + kPiF) * image.angular_resolution_x_reciprocal_ -
            static_cast<float>(image.offset_x_);
        image_y = (angle_y + 0.5f * kPiF) * image.angular_resolution_y_reciprocal_ -
                  static_cast<float>(image.offset_y_);
    }

    /// The z-buffer of pcl::RangeImage::doZBuffer on an image whose pixel (0, 0) is pixel
    /// (origin_x, origin_y) of the projection; `counters` as PCL's. A pixel's result depends only
    /// on the operations on that pixel, in input order, so the image is cut into bands of rows
    /// and each band (one per thread) replays every point but applies only the operations on its
    /// own pixels: identical for any thread count.
    static void zbuffer(RangeImage& image, const ProjectedCloud& cloud, float noise_level,
                        int origin_x, int origin_y, int full_width, int full_height, int threads) {
        const int w = image.width_;
        const int h = image.height_;
        if (w <= 0 || h <= 0) return;
        std::vector<int> counters(image.ranges_.size(), 0);
        const int bands = std::max(1, std::min(resolve_threads(threads), h / 16));
        parallel_for(0, bands,
                     [&](int64_t band) {
                         const int row_begin = static_cast<int>(band * h / bands);
                         const int row_end = static_cast<int>((band + 1) * h / bands);
                         // Local pixel -> position in the band, or -1 outside the band or the
                         // image.
                         auto position = [&](int x, int y) -> int64_t {
                             if (x < 0 || x >= full_width || y < 0 || y >= full_height) return -1;
                             const int ly = y - origin_y;
                             if (ly < row_begin || ly >= row_end) return -1;
                             return static_cast<int64_t>(ly) * w + (x - origin_x);
                         };
                         for (const std::vector<Projected>& chunk : cloud.chunks) {
                             for (const Projected& p : chunk) {
                                 const int ly = p.y - origin_y;
                                 if (ly + 1 < row_begin || ly - 1 >= row_end) continue;
                                 const int fx = p.fx();
                                 const int cx = p.cx();
                                 const int fy = p.fy();
                                 const int cy = p.cy();
                                 const std::array<int, 4> nx{fx, fx, cx, cx};
                                 const std::array<int, 4> ny{fy, cy, fy, cy};
                                 for (int i = 0; i < 4; ++i) {
                                     if (nx[i] == p.x && ny[i] == p.y) continue;
                                     const int64_t pos = position(nx[i], ny[i]);
                                     if (pos < 0) continue;
                                     if (counters[static_cast<std::size_t>(pos)] == 0) {
                                         float& r = image.ranges_[static_cast<std::size_t>(pos)];
                                         r = std::isinf(r) ? p.range : std::min(r, p.range);
                                     }
                                 }
                                 const int64_t pos = position(p.x, p.y);
                                 if (pos < 0) continue;
                                 float& r = image.ranges_[static_cast<std::size_t>(pos)];
                                 int& counter = counters[static_cast<std::size_t>(pos)];
                                 if (counter == 0 || p.range < r - noise_level) {
                                     counter = 1;
                                     r = p.range;
                                 } else if (std::fabs(p.range - r) <= noise_level) {
                                     ++counter;
                                     r += (p.range - r) / static_cast<float>(counter);
                                 }
                             }
                         }
                     },
                     {.threads = threads, .grain = 1});
    }

    /// Projects every finite point with range >= min_range that lands in the (full) image, in
    /// fixed chunks (so the order and the box do not depend on the thread count).
    static ProjectedCloud project_all(const RangeImage& image, const PointCloud& cloud,
                                      float min_range, int full_width, int full_height,
                                      int threads) {
        const int64_t n = static_cast<int64_t>(cloud.size());
        constexpr int64_t kChunk = 8192;
        const int64_t chunks = (n + kChunk - 1) / kChunk;
        struct Box {
            int top = std::numeric_limits<int>::max();
            int right = -1;
            int bottom = -1;
            int left = std::numeric_limits<int>::max();
        };
        const LookupTables& lt = tables();
        ProjectedCloud all;
        all.chunks.resize(static_cast<std::size_t>(chunks));
        std::vector<Box> boxes(static_cast<std::size_t>(chunks));
        parallel_for(0, chunks,
                     [&](int64_t c) {
                         std::vector<Projected>& part = all.chunks[static_cast<std::size_t>(c)];
                         Box box;
                         const int64_t end = std::min(n, (c + 1) * kChunk);
                         part.reserve(static_cast<std::size_t>(end - c * kChunk));
                         for (int64_t i = c * kChunk; i < end; ++i) {
                             const Eigen::Vector3f& q =
                                 cloud.positions[static_cast<std::size_t>(i)];
                             if (!is_finite(q)) continue;
                             float x_real = 0.0f;
                             float y_real = 0.0f;
                             Projected p{};
                             project(image, lt, q, x_real, y_real, p.range);
                             p.x = round_to_int(x_real);
                             p.y = round_to_int(y_real);
                             if (p.range < min_range || p.x < 0 || p.x >= full_width || p.y < 0 ||
                                 p.y >= full_height)
                                 continue;
                             const int fx = round_to_int(std::floor(x_real));
                             const int fy = round_to_int(std::floor(y_real));
                             const int cx = round_to_int(std::ceil(x_real));
                             const int cy = round_to_int(std::ceil(y_real));
                             p.flags = (fx != p.x ? Projected::kFloorX : 0u) |
                                       (cx != p.x ? Projected::kCeilX : 0u) |
                                       (fy != p.y ? Projected::kFloorY : 0u) |
                                       (cy != p.y ? Projected::kCeilY : 0u);
                             // The touched box: the pixel and its in-image neighbours.
                             auto touch = [&](int x, int y) {
                                 if (x < 0 || x >= full_width || y < 0 || y >= full_height) return;
                                 box.top = std::min(box.top, y);
                                 box.bottom = std::max(box.bottom, y);
                                 box.left = std::min(box.left, x);
                                 box.right = std::max(box.right, x);
                             };
                             touch(p.x, p.y);
                             touch(fx, fy);
                             touch(fx, cy);
                             touch(cx, fy);
                             touch(cx, cy);
                             part.push_back(p);
                         }
                         boxes[static_cast<std::size_t>(c)] = box;
                     },
                     {.threads = threads, .grain = 1});
        for (const Box& box : boxes) {
            all.top = std::min(all.top, box.top);
            all.bottom = std::max(all.bottom, box.bottom);
            all.left = std::min(all.left, box.left);
            all.right = std::max(all.right, box.right);
        }
        return all;
    }

    /// PCL's recalculate3DPointPositions: every pixel with a finite range gets the point on its
    /// ray; other pixels NaN.
    static void recompute_points(RangeImage& image, int threads) {
        const float nan = std::numeric_limits<float>::quiet_NaN();
        image.points_.resize(image.ranges_.size());
        const int w = image.width_;
        const bool spherical = image.projection_ == RangeImage::Projection::kSpherical;
        parallel_for(
            0, image.height_,
            [&](int64_t row) {
                const int y = static_cast<int>(row);
                // unproject() with the row's elevation terms computed once (same expressions).
                const float angle_y =
                    (static_cast<float>(y) + static_cast<float>(image.offset_y_)) *
                        image.angular_resolution_y_ -
                    0.5f * kPiF;
                const float cos_y = std::cos(angle_y);
                const float sin_y = std::sin(angle_y);
                for (int x = 0; x < w; ++x) {
                    const std::size_t i = image.index(x, y);
                    const float r = image.ranges_[i];
                    Eigen::Vector3f& out = image.points_[i];
                    if (std::isinf(r)) {
                        out = Eigen::Vector3f::Constant(nan);
                    } else if (!spherical) {
                        out = image.unproject(static_cast<float>(x), static_cast<float>(y), r);
                    } else {
                        const float angle_x =
                            cos_y == 0.0f
                                ? 0.0f
                                : ((static_cast<float>(x) + static_cast<float>(image.offset_x_)) *
                                       image.angular_resolution_x_ -
                                   kPiF) /
                                      cos_y;
                        const Eigen::Vector3f local(r * std::sin(angle_x) * cos_y, r * sin_y,
                                                    r * std::cos(angle_x) * cos_y);
                        out = image.to_world_ * local;
                    }
                }
            },
            {.threads = threads, .grain = 8});
    }
};

void RangeImage::set_pose(const Isometry3f& T_world_sensor, RangeImageFrame frame) {
    Eigen::Affine3f sensor;
    sensor.matrix() = T_world_sensor.matrix();
    to_world_ = sensor * frame_transform(frame);
    to_image_ = to_world_.inverse(Eigen::Isometry);
}

void RangeImage::allocate(int width, int height) {
    width_ = width;
    height_ = height;
    const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
    ranges_.assign(n, kUnobserved);
    points_.assign(n, Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN()));
}

void RangeImage::project(const Eigen::Vector3f& p, float& image_x, float& image_y,
                         float& range) const {
    RangeImageAccess::project(*this, tables(), p, image_x, image_y, range);
}

void RangeImage::project(const Eigen::Vector3f& p, int& x, int& y, float& range) const {
    float fx = 0.0f;
    float fy = 0.0f;
    project(p, fx, fy, range);
    x = round_to_int(fx);
    y = round_to_int(fy);
}

Eigen::Vector3f RangeImage::unproject(float image_x, float image_y, float range) const {
    Eigen::Vector3f point;
    if (projection_ == Projection::kPlanar) {
        const float dx =
            (image_x + static_cast<float>(offset_x_) - center_x_) * focal_length_x_reciprocal_;
        const float dy =
            (image_y + static_cast<float>(offset_y_) - center_y_) * focal_length_y_reciprocal_;
        point[2] = range / std::sqrt(dx * dx + dy * dy + 1);
        point[0] = dx * point[2];
        point[1] = dy * point[2];
        return to_world_ * point;
    }
    const float angle_y =
        (image_y + static_cast<float>(offset_y_)) * angular_resolution_y_ - 0.5f * kPiF;
    const float cos_y = std::cos(angle_y);
    const float angle_x =
        cos_y == 0.0f
            ? 0.0f
            : ((image_x + static_cast<float>(offset_x_)) * angular_resolution_x_ - kPiF) / cos_y;
    point = Eigen::Vector3f(range * std::sin(angle_x) * cos_y, range * std::sin(angle_y),
                            range * std::cos(angle_x) * cos_y);
    return to_world_ * point;
}

float RangeImage::range_difference(const Eigen::Vector3f& p) const {
    int x = 0;
    int y = 0;
    float r = 0.0f;
    project(p, x, y, r);
    if (!in_image(x, y)) return -std::numeric_limits<float>::infinity();
    const float image_range = ranges_[index(x, y)];
    if (std::isinf(image_range)) return image_range;
    return image_range - r;
}

void RangeImage::set_unseen_to_max_range() {
    for (float& r : ranges_)
        if (std::isinf(r)) r = kFarRange;
}

PointCloud RangeImage::to_point_cloud() const {
    PointCloud cloud;
    cloud.positions = points_;
    ExtraField field{.name = "range", .type = ScalarType::kFloat32, .count = 1, .values = {}};
    field.values.assign(ranges_.begin(), ranges_.end());
    cloud.extra_fields.push_back(std::move(field));
    cloud.width = static_cast<uint32_t>(width_);
    cloud.height = static_cast<uint32_t>(height_);
    if (height_ <= 1) cloud.width = static_cast<uint32_t>(points_.size());
    if (height_ == 0) cloud.height = 1;
    cloud.sensor_origin = to_world_.translation();
    return cloud;
}

void RangeImage::min_max_range(float& min_range, float& max_range) const {
    min_range = std::numeric_limits<float>::infinity();
    max_range = -std::numeric_limits<float>::infinity();
    for (float r : ranges_) {
        if (!std::isfinite(r)) continue;
        min_range = std::min(min_range, r);
        max_range = std::max(max_range, r);
    }
}

Isometry3f cloud_sensor_pose(const PointCloud& cloud) {
    Isometry3f pose = Isometry3f::Identity();
    pose.linear() = cloud.sensor_orientation.normalized().toRotationMatrix();
    pose.translation() = cloud.sensor_origin;
    return pose;
}

namespace {

void check_pose(const Isometry3f& pose) {
    require(pose.matrix().allFinite(), "range image: T_world_sensor is not finite");
}

}  // namespace

RangeImage create_range_image(const PointCloud& cloud, const Isometry3f& T_world_sensor,
                              const RangeImageParams& params) {
    const float two_pi = range_image_deg2rad(360.0f);
    require(std::isfinite(params.angular_resolution_x) && params.angular_resolution_x > 0.0f,
            "range image: angular_resolution_x must be finite and > 0, got " +
                num(params.angular_resolution_x));
    require(std::isfinite(params.angular_resolution_y) && params.angular_resolution_y > 0.0f,
            "range image: angular_resolution_y must be finite and > 0, got " +
                num(params.angular_resolution_y));
    require(
        params.max_angle_width > 0.0f && params.max_angle_width <= two_pi,
        "range image: max_angle_width must be in (0, 2 pi], got " + num(params.max_angle_width));
    require(
        params.max_angle_height > 0.0f && params.max_angle_height <= range_image_deg2rad(180.0f),
        "range image: max_angle_height must be in (0, pi], got " + num(params.max_angle_height));
    require(params.noise_level >= 0.0f && std::isfinite(params.noise_level),
            "range image: noise_level must be finite and >= 0, got " + num(params.noise_level));
    require(params.min_range >= 0.0f && std::isfinite(params.min_range),
            "range image: min_range must be finite and >= 0, got " + num(params.min_range));
    require(params.border_size >= 0,
            "range image: border_size must be >= 0, got " + std::to_string(params.border_size));
    check_pose(T_world_sensor);

    RangeImage image;
    image.projection_ = RangeImage::Projection::kSpherical;
    image.angular_resolution_x_ = params.angular_resolution_x;
    image.angular_resolution_y_ = params.angular_resolution_y;
    image.angular_resolution_x_reciprocal_ = 1.0f / params.angular_resolution_x;
    image.angular_resolution_y_reciprocal_ = 1.0f / params.angular_resolution_y;
    // Image size and offset as PCL (float products, floor, then integer halves).
    const float deg360 = range_image_deg2rad(360.0f);
    const float deg180 = range_image_deg2rad(180.0f);
    const int width = static_cast<int>(
        std::lrint(std::floor(params.max_angle_width * image.angular_resolution_x_reciprocal_)));
    const int height = static_cast<int>(
        std::lrint(std::floor(params.max_angle_height * image.angular_resolution_y_reciprocal_)));
    const int full_width =
        static_cast<int>(std::lrint(std::floor(deg360 * image.angular_resolution_x_reciprocal_)));
    const int full_height =
        static_cast<int>(std::lrint(std::floor(deg180 * image.angular_resolution_y_reciprocal_)));
    image.offset_x_ = (full_width - width) / 2;
    image.offset_y_ = (full_height - height) / 2;
    image.set_pose(T_world_sensor, params.frame);

    const ProjectedCloud projected = RangeImageAccess::project_all(image, cloud, params.min_range,
                                                                   width, height, params.threads);

    if (!params.crop) {
        image.allocate(width, height);
        RangeImageAccess::zbuffer(image, projected, params.noise_level, 0, 0, width, height,
                                  params.threads);
        return image;
    }

    // The z-buffer touches, per point, its pixel and the in-image pixels around its continuous
    // position; PCL crops to the box of all touched pixels (whatever order they are touched in),
    // so the box is known before the z-buffer runs and only the box is allocated.
    const int top = projected.top;
    const int bottom = projected.bottom;
    const int left = projected.left;
    const int right = projected.right;
    if (bottom < 0) {  // nothing observed: PCL's cropImage empties the image
        image.allocate(0, 0);
        image.offset_x_ = image.offset_y_ = 0;
        return image;
    }
    // Z-buffer straight into the cropped image: the box plus `border_size` unobserved pixels.
    const int b = params.border_size;
    image.width_ = right - left + 1 + 2 * b;
    image.height_ = bottom - top + 1 + 2 * b;
    image.ranges_.assign(static_cast<std::size_t>(image.width_) * image.height_,
                         RangeImage::kUnobserved);
    RangeImageAccess::zbuffer(image, projected, params.noise_level, left - b, top - b, width,
                              height, params.threads);
    image.offset_x_ += left - b;
    image.offset_y_ += top - b;
    RangeImageAccess::recompute_points(image, params.threads);
    return image;
}

RangeImage create_planar_range_image(const PointCloud& cloud, const Isometry3f& T_world_sensor,
                                     const PlanarRangeImageParams& params) {
    require(params.width > 0,
            "planar range image: width must be > 0, got " + std::to_string(params.width));
    require(params.height > 0,
            "planar range image: height must be > 0, got " + std::to_string(params.height));
    require(std::isfinite(params.focal_length_x) && params.focal_length_x > 0.0f,
            "planar range image: focal_length_x must be finite and > 0, got " +
                num(params.focal_length_x));
    require(std::isfinite(params.focal_length_y) && params.focal_length_y > 0.0f,
            "planar range image: focal_length_y must be finite and > 0, got " +
                num(params.focal_length_y));
    require(std::isfinite(params.center_x) && std::isfinite(params.center_y),
            "planar range image: center_x/center_y must be finite, got " + num(params.center_x) +
                ", " + num(params.center_y));
    require(
        params.noise_level >= 0.0f && std::isfinite(params.noise_level),
        "planar range image: noise_level must be finite and >= 0, got " + num(params.noise_level));
    require(params.min_range >= 0.0f && std::isfinite(params.min_range),
            "planar range image: min_range must be finite and >= 0, got " + num(params.min_range));
    check_pose(T_world_sensor);

    RangeImage image;
    image.projection_ = RangeImage::Projection::kPlanar;
    image.center_x_ = params.center_x;
    image.center_y_ = params.center_y;
    image.focal_length_x_ = params.focal_length_x;
    image.focal_length_y_ = params.focal_length_y;
    image.focal_length_x_reciprocal_ = 1 / params.focal_length_x;
    image.focal_length_y_reciprocal_ = 1 / params.focal_length_y;
    // PCL keeps the default angular resolution (0.5 deg) of a reset image here.
    image.angular_resolution_x_ = image.angular_resolution_y_ = range_image_deg2rad(0.5f);
    image.angular_resolution_x_reciprocal_ = image.angular_resolution_y_reciprocal_ =
        1.0f / image.angular_resolution_x_;
    image.set_pose(T_world_sensor, params.frame);
    image.allocate(params.width, params.height);
    const ProjectedCloud projected = RangeImageAccess::project_all(
        image, cloud, params.min_range, params.width, params.height, params.threads);
    RangeImageAccess::zbuffer(image, projected, params.noise_level, 0, 0, params.width,
                              params.height, params.threads);
    RangeImageAccess::recompute_points(image, params.threads);
    return image;
}

RangeImage range_image_from_depth(std::span<const float> depth, int width, int height,
                                  float center_x, float center_y, float focal_length_x,
                                  float focal_length_y, float desired_angular_resolution) {
    require(width > 0 && height > 0, "range image from depth: width and height must be > 0, got " +
                                         std::to_string(width) + " x " + std::to_string(height));
    require(depth.size() == static_cast<std::size_t>(width) * static_cast<std::size_t>(height),
            "range image from depth: " + std::to_string(depth.size()) + " depth values for a " +
                std::to_string(width) + " x " + std::to_string(height) + " image");
    require(std::isfinite(focal_length_x) && focal_length_x > 0.0f &&
                std::isfinite(focal_length_y) && focal_length_y > 0.0f,
            "range image from depth: focal lengths must be finite and > 0, got " +
                num(focal_length_x) + ", " + num(focal_length_y));
    require(std::isfinite(center_x) && std::isfinite(center_y),
            "range image from depth: center must be finite, got " + num(center_x) + ", " +
                num(center_y));

    RangeImage image;
    image.projection_ = RangeImage::Projection::kPlanar;
    const float own = std::asin(0.5f * static_cast<float>(width) / focal_length_x) /
                      (0.5f * static_cast<float>(width));
    int skip = 1;
    if (desired_angular_resolution >= 2.0f * own)
        skip = static_cast<int>(std::lrint(std::floor(desired_angular_resolution / own)));
    const float fskip = static_cast<float>(skip);
    image.angular_resolution_x_ = image.angular_resolution_y_ = own * fskip;
    image.angular_resolution_x_reciprocal_ = image.angular_resolution_y_reciprocal_ =
        1.0f / image.angular_resolution_x_;
    image.focal_length_x_ = focal_length_x / fskip;
    image.focal_length_y_ = focal_length_y / fskip;
    image.focal_length_x_reciprocal_ = 1.0f / image.focal_length_x_;
    image.focal_length_y_reciprocal_ = 1.0f / image.focal_length_y_;
    image.center_x_ = center_x / fskip;
    image.center_y_ = center_y / fskip;
    image.allocate(width / skip, height / skip);
    for (int y = 0; y < image.height_; ++y) {
        for (int x = 0; x < image.width_; ++x) {
            const float z = depth[static_cast<std::size_t>(y * skip) * width +
                                  static_cast<std::size_t>(x * skip)];
            if (z <= 0.0f || !std::isfinite(z)) continue;
            Eigen::Vector3f p;
            p.z() = z;
            p.x() = (static_cast<float>(x) - image.center_x_) * p.z() *
                    image.focal_length_x_reciprocal_;
            p.y() = (static_cast<float>(y) - image.center_y_) * p.z() *
                    image.focal_length_y_reciprocal_;
            image.points_[image.index(x, y)] = p;
            image.ranges_[image.index(x, y)] = p.norm();
        }
    }
    return image;
}

}  // namespace pointkit
