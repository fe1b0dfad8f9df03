// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/features/shot.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#if defined(__linux__)
#include <sys/mman.h>
#endif

#include "detail/checks.hpp"
#include "detail/fast_math.hpp"
#include "detail/shot_frame.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"

namespace pointkit {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr int64_t kGrain = 32;
/// Fewer neighbours within R (the query included) give no descriptor (PCL's rule).
constexpr std::size_t kMinNeighbors = 5;
constexpr double kPi = std::numbers::pi;
constexpr double kRad45 = kPi / 4;
constexpr double kRad90 = kPi / 2;
constexpr double kRad135 = 3 * kPi / 4;
/// Start of azimuth sector 0 (-7 pi / 8): sector s is centred on -7 pi / 8 + s pi / 4.
constexpr double kAzimuthStart = -7 * kPi / 8;
/// PCL zeroes frame coordinates below this magnitude before binning.
constexpr double kTiny = 1e-30;
constexpr double kInvRad90 = 1.0 / kRad90;
constexpr double kInvRad45 = 1.0 / kRad45;

/// Sizes `d.data` to `values` zeros. The output is large (93 MB for 66k SHOT rows, 355 MB for
/// colour SHOT) and freshly mapped on every call; on Linux it is first advised to use transparent
/// huge pages, which cuts the page faults of zero-filling it by 512x (on a virtual machine they
/// took a fifth of the run time). The advice is best effort: errors are ignored.
void allocate_rows(Descriptors& d, std::size_t values) {
    d.data.reserve(values);
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    constexpr std::uintptr_t kHugePage = std::uintptr_t{2} << 20;
    const auto begin = reinterpret_cast<std::uintptr_t>(d.data.data());
    const std::uintptr_t end = begin + values * sizeof(float);
    const std::uintptr_t first = (begin + kHugePage - 1) & ~(kHugePage - 1);
    const std::uintptr_t last = end & ~(kHugePage - 1);
    if (last > first) (void)madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);
#endif
    d.data.resize(values);
}

// ---- CIELab as pcl::SHOTColorEstimation::RGB2CIELAB (its look-up tables, in float) -------------

constexpr int kXyzTableSize = 4000;

const std::array<float, 256>& srgb_table() {
    static const std::array<float, 256> table = [] {
        std::array<float, 256> t{};
        for (std::size_t i = 0; i < t.size(); ++i) {
            const float f = static_cast<float>(i) / 255.0f;
            t[i] = static_cast<double>(f) > 0.04045
                       ? std::pow((f + 0.055f) / 1.055f, 2.4f)  // inverse sRGB gamma
                       : f / 12.92f;
        }
        return t;
    }();
    return table;
}

const std::array<float, kXyzTableSize>& xyz_table() {
    static const std::array<float, kXyzTableSize> table = [] {
        std::array<float, kXyzTableSize> t{};
        for (std::size_t i = 0; i < t.size(); ++i) {
            const float f = static_cast<float>(i) / static_cast<float>(kXyzTableSize);
            t[i] = f > 0.008856f ? std::pow(f, 1.0f / 3.0f) : 7.87f * f + 16.0f / 116.0f;
        }
        return t;
    }();
    return table;
}

/// (L / 100, a / 120, b / 120) of an 8-bit sRGB colour.
Eigen::Vector3f normalized_lab(const Color& c) {
    const auto& srgb = srgb_table();
    const auto& xyz = xyz_table();
    const float fr = srgb[c.r];
    const float fg = srgb[c.g];
    const float fb = srgb[c.b];
    const float x = fr * 0.412453f + fg * 0.357580f + fb * 0.180423f;
    const float y = fr * 0.212671f + fg * 0.715160f + fb * 0.072169f;
    const float z = fr * 0.019334f + fg * 0.119193f + fb * 0.950227f;
    // PCL indexes its table with int(v * 4000) unchecked; white reaches 4000 (past the end).
    auto f = [&](float v) {
        const int i = std::clamp(static_cast<int>(v * static_cast<float>(kXyzTableSize)), 0,
                                 kXyzTableSize - 1);
        return xyz[static_cast<std::size_t>(i)];
    };
    const float vx = f(x / 0.95047f);
    const float vy = f(y);
    const float vz = f(z / 1.08883f);
    const float l = std::min(116.0f * vy - 16.0f, 100.0f);
    const float a = std::clamp(500.0f * (vx - vy), -120.0f, 120.0f);
    const float b = std::clamp(200.0f * (vy - vz), -120.0f, 120.0f);
    return {l / 100.0f, a / 120.0f, b / 120.0f};
}

// ---- Trigonometry for the interpolation weights -------------------------------------------------
// The weights need the elevation and azimuth angles only to ~1e-7 (they are compared with PCL at
// 1e-3 relative L1), so polynomial approximations (Abramowitz & Stegun 4.4.46 and 4.4.49, absolute
// error <= 2e-8 rad) replace libm's acos and atan2, which took a fifth of the time.

/// acos(x) for x in [-1, 1].
double fast_acos(double x) {
    const double a = std::abs(x);
    double p = -0.0012624911;
    p = p * a + 0.0066700901;
    p = p * a - 0.0170881256;
    p = p * a + 0.0308918810;
    p = p * a - 0.0501743046;
    p = p * a + 0.0889789874;
    p = p * a - 0.2145988016;
    p = p * a + 1.5707963050;
    const double r = std::sqrt(1.0 - a) * p;
    return x >= 0.0 ? r : kPi - r;
}

// ---- The SHOT histogram
// --------------------------------------------------------------------------

/// Where one neighbour falls: its volume and the interpolation weights towards the neighbouring
/// volumes (ECCV 2010, section 5: quadrilinear interpolation), exactly as PCL's
/// interpolateSingleChannel / interpolateDoubleChannel.
struct Vote {
    int volume = 0;          ///< desc_index: 0..31
    double own = 0.0;        ///< weight of the own volume from radius, elevation and azimuth
    int radial_volume = -1;  ///< volume of the radial neighbour (-1: none)
    double radial = 0.0;     ///< its (signed, as PCL adds it) weight
    int elevation_volume = -1;
    double elevation = 0.0;
    int azimuth_volume = -1;
    double azimuth = 0.0;
};

/// The spatial part of a vote of offset (x, y, z) in the frame at distance d from the query.
Vote spatial_vote(double x, double y, double z, double d, double r_half, double inv_r_half,
                  double r_quarter, double r_three_quarters) {
    if (std::abs(y) < kTiny) y = 0;
    if (std::abs(x) < kTiny) x = 0;
    if (std::abs(z) < kTiny) z = 0;
    Vote v;
    // Volume index: azimuth sector (bits 2-4), elevation (bit 0), radius (bit 1).
    const int bit4 = (y > 0 || (y == 0.0 && x < 0)) ? 1 : 0;
    const int bit3 = (x > 0 || (x == 0.0 && y > 0)) ? 1 - bit4 : bit4;
    int volume = ((bit4 << 3) + (bit3 << 2)) << 1;
    if (x * y > 0 || x == 0.0)
        volume += std::abs(x) >= std::abs(y) ? 0 : 4;
    else
        volume += std::abs(x) > std::abs(y) ? 4 : 0;
    volume += z > 0 ? 1 : 0;
    volume += d > r_half ? 2 : 0;
    v.volume = volume;

    // Radius: the shells meet at R/2; within a quarter radius of it, share with the other shell.
    if (d > r_half) {
        const double t = (d - r_three_quarters) * inv_r_half;
        if (d > r_three_quarters) {
            v.own += 1 - t;
        } else {
            v.own += 1 + t;
            v.radial_volume = volume - 2;
            v.radial = -t;
        }
    } else {
        const double t = (d - r_quarter) * inv_r_half;
        if (d < r_quarter) {
            v.own += 1 + t;
        } else {
            v.own += 1 - t;
            v.radial_volume = volume + 2;
            v.radial = t;
        }
    }

    // Elevation: hemispheres meet at 90 deg; PCL takes the lower one for z <= 0.
    const double cosine = std::clamp(z / d, -1.0, 1.0);
    const double inclination = fast_acos(cosine);
    if (z <= 0) {
        const double t = (inclination - kRad135) * kInvRad90;
        if (inclination > kRad135) {
            v.own += 1 - t;
        } else {
            v.own += 1 + t;
            v.elevation_volume = volume + 1;
            v.elevation = -t;
        }
    } else {
        const double t = (inclination - kRad45) * kInvRad90;
        if (inclination < kRad45) {
            v.own += 1 + t;
        } else {
            v.own += 1 - t;
            v.elevation_volume = volume - 1;
            v.elevation = t;
        }
    }

    // Azimuth: share with the adjacent sector on the side the offset leans to.
    if (y != 0.0 || x != 0.0) {
        const double azimuth = detail::fast_atan2(y, x);
        const int sector = volume >> 2;
        const double t =
            std::clamp((azimuth - (kAzimuthStart + kRad45 * sector)) * kInvRad45, -0.5, 0.5);
        if (t > 0) {
            v.own += 1 - t;
            v.azimuth_volume = (volume + 4) % kShotVolumes;
            v.azimuth = t;
        } else {
            v.own += 1 + t;
            v.azimuth_volume = (volume - 4 + kShotVolumes) % kShotVolumes;
            v.azimuth = -t;
        }
    }
    return v;
}

/// Adds one vote with bin position `bin` (in bins, not yet rounded) to the histogram of `kBins`
/// bins per volume (kBins + 1 slots) starting at `out`.
template <int kBins>
void add_vote(const Vote& v, double bin, float* out) {
    constexpr int bins = kBins;
    constexpr int stride = bins + 1;
    const int step = static_cast<int>(std::floor(bin + 0.5));
    const double frac = bin - step;
    // Cosine (or colour) interpolation wraps around the bins, as PCL does.
    if (frac > 0)
        out[v.volume * stride + (step + 1) % bins] += static_cast<float>(frac);
    else
        out[v.volume * stride + (step - 1 + bins) % bins] += static_cast<float>(-frac);
    if (v.radial_volume >= 0) out[v.radial_volume * stride + step] += static_cast<float>(v.radial);
    if (v.elevation_volume >= 0)
        out[v.elevation_volume * stride + step] += static_cast<float>(v.elevation);
    if (v.azimuth_volume >= 0)
        out[v.azimuth_volume * stride + step] += static_cast<float>(v.azimuth);
    out[v.volume * stride + step] += static_cast<float>((1 - std::abs(frac)) + v.own);
}

template <bool kColor>
DescriptorResult compute(const char* function, const PointCloud& cloud, const KdTree& tree,
                         const ShotParams& params, std::span<const int> queries,
                         std::span<const Eigen::Matrix3f> frames) {
    const std::string fn(function);
    detail::check_radius(fn, "radius", params.radius, false);
    detail::check_radius(fn, "lrf_radius", params.lrf_radius, true);
    detail::check_search_input(fn, cloud, tree, queries, true);
    if (kColor && !cloud.empty() && !cloud.has_colors())
        throw InvalidArgument(fn + ": the cloud has no colors");
    const bool all = queries.empty();
    const std::size_t n = all ? cloud.size() : queries.size();
    if (!frames.empty() && frames.size() != n)
        throw InvalidArgument(fn + ": " + std::to_string(frames.size()) + " frames for " +
                              std::to_string(n) + " queries");

    constexpr int kSize = kColor ? kShotColorSize : kShotSize;
    DescriptorResult result;
    result.descriptors = Descriptors(kColor ? "shot_color" : "shot", kSize, 0);
    allocate_rows(result.descriptors, n * static_cast<std::size_t>(kSize));
    result.descriptors.frames.assign(n * Descriptors::kFrameValues, kNaN);

    std::vector<Eigen::Vector3f> lab;
    if constexpr (kColor) {
        lab.resize(cloud.size());
        parallel_for(0, static_cast<int64_t>(cloud.size()),
                     [&](int64_t i) {
                         lab[static_cast<std::size_t>(i)] =
                             normalized_lab(cloud.colors[static_cast<std::size_t>(i)]);
                     },
                     {.threads = params.threads, .grain = 4096});
    }

    const float radius = params.radius;
    const float lrf_radius = params.lrf_radius > 0.0f ? params.lrf_radius : radius;
    const auto r = static_cast<double>(radius);
    const double r_half = r / 2;
    const double inv_r_half = 1.0 / r_half;
    const double r_quarter = r / 4;
    const double r_three_quarters = r * 3 / 4;

    parallel_for(
        0, static_cast<int64_t>(n),
        [&](int64_t row) {
            thread_local detail::ShotSupportScratch support;
            const auto slot = static_cast<std::size_t>(row);
            const auto index = all ? slot : static_cast<std::size_t>(queries[slot]);
            // Rows start as zeros (allocate_rows() above); each is written once: NaN, or
            // the histogram built in `hist`, which stays in L1 cache.
            std::span<float> out = result.descriptors.row(slot);
            const auto invalid = [&] { std::fill(out.begin(), out.end(), kNaN); };
            const Eigen::Vector3f& p = cloud.positions[index];
            if (!is_finite(p)) return invalid();
            Eigen::Matrix3f axes;
            if (!detail::shot_support(tree, cloud.positions, p, radius, lrf_radius,
                                      frames.empty() ? nullptr : &frames[slot], axes,
                                      result.descriptors.frame(slot), support))
                return invalid();
            const Indices& idx = support.indices;
            const std::vector<float>& d2 = support.sq_distances;
            if (idx.size() < kMinNeighbors) return invalid();

            std::array<float, kSize> hist{};
            const Eigen::Vector3f ax = axes.row(0).transpose();
            const Eigen::Vector3f ay = axes.row(1).transpose();
            const Eigen::Vector3f az = axes.row(2).transpose();
            Eigen::Vector3f lab_p = Eigen::Vector3f::Zero();
            if constexpr (kColor) lab_p = lab[index];
            for (std::size_t k = 0; k < idx.size(); ++k) {
                const auto q = static_cast<std::size_t>(idx[k]);
                const Eigen::Vector3f& nq = cloud.normals[q];
                if (!is_finite(nq)) continue;
                const double d = std::sqrt(static_cast<double>(d2[k]));
                if (d < 1e-15) continue;  // the query itself and its duplicates
                const Eigen::Vector3f delta = cloud.positions[q] - p;
                const Vote v = spatial_vote(static_cast<double>(delta.dot(ax)),
                                            static_cast<double>(delta.dot(ay)),
                                            static_cast<double>(delta.dot(az)), d, r_half,
                                            inv_r_half, r_quarter, r_three_quarters);
                // Shape: cos(normal, z) mapped to [0, 10] bins (eq. (7)).
                const double cosine = std::clamp(static_cast<double>(nq.dot(az)), -1.0, 1.0);
                add_vote<kShotShapeBins>(v, (1.0 + cosine) * kShotShapeBins / 2, hist.data());
                if constexpr (kColor) {
                    // Colour: the L1-like CIELab distance to the query (ICIP 2011), in [0, 1].
                    const Eigen::Vector3f& lq = lab[q];
                    const double distance = std::clamp(
                        static_cast<double>(
                            (std::abs(lab_p.x() - lq.x()) +
                             (std::abs(lab_p.y() - lq.y()) + std::abs(lab_p.z() - lq.z())) / 2) /
                            3),
                        0.0, 1.0);
                    add_vote<kShotColorBins>(v, distance * kShotColorBins, hist.data() + kShotSize);
                }
            }
            // L2 normalisation (PCL's choice, not the paper's sum normalisation).
            double norm = 0.0;
            for (const float x : hist) norm += static_cast<double>(x * x);
            if (!(norm > 0.0)) return invalid();
            const auto scale = static_cast<float>(std::sqrt(norm));
            for (std::size_t k = 0; k < hist.size(); ++k) out[k] = hist[k] / scale;
        },
        {.threads = params.threads,
         .grain = kGrain,
         .progress = params.progress,
         .stage = kColor ? "shot color" : "shot"});
    result.invalid = result.descriptors.count_invalid();
    return result;
}

}  // namespace

DescriptorResult compute_shot(const PointCloud& cloud, const KdTree& tree, const ShotParams& params,
                              std::span<const int> queries,
                              std::span<const Eigen::Matrix3f> frames) {
    return compute<false>("compute_shot", cloud, tree, params, queries, frames);
}

DescriptorResult compute_shot_color(const PointCloud& cloud, const KdTree& tree,
                                    const ShotParams& params, std::span<const int> queries,
                                    std::span<const Eigen::Matrix3f> frames) {
    return compute<true>("compute_shot_color", cloud, tree, params, queries, frames);
}

}  // namespace pointkit
