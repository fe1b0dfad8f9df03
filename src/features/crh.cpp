// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/features/crh.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <cstdlib>
#include <numbers>
#include <string>
#include <utility>

#include "detail/global_common.hpp"

namespace pointkit {

namespace {

constexpr int kBinAngleDeg = 360 / kCrhSize;  // 4
/// Length of the zero-padded spectrum of the phase correlation (2-degree roll steps).
constexpr int kPaddedBins = 180;
/// Peaks closer than this many bins to a kept one are dropped.
constexpr int kPeakDistance = 5;

/// PCL's rotation that turns the viewing ray through `centroid` towards the camera's z axis
/// (pcl::CRHEstimation, pcl::CRHAlignment::computeTransformToZAxes).
Eigen::Affine3f transform_to_z(const Eigen::Vector3f& centroid) {
    Eigen::Vector3f plane_normal = -centroid;
    plane_normal.normalize();
    Eigen::Vector3f axis = plane_normal.cross(Eigen::Vector3f::UnitZ());
    const double rotation = -std::asin(axis.norm());
    axis.normalize();
    return Eigen::Affine3f(Eigen::AngleAxisf(static_cast<float>(rotation), axis));
}

void check_crh(const char* what, std::span<const float> h) {
    if (h.size() != static_cast<std::size_t>(kCrhSize))
        throw InvalidArgument(std::string("align_crh: ") + what + " has " +
                              std::to_string(h.size()) + " values, expected " +
                              std::to_string(kCrhSize));
    for (const float v : h)
        if (!std::isfinite(v))
            throw InvalidArgument(std::string("align_crh: ") + what + " has non-finite values");
}

}  // namespace

DescriptorResult compute_crh(const PointCloud& cloud, const Eigen::Vector3f& centroid,
                             std::span<const int> indices) {
    detail::validate_cluster_input("compute_crh", cloud, indices);
    if (!is_finite(centroid)) throw InvalidArgument("compute_crh: centroid must be finite");
    DescriptorResult result;
    result.descriptors = Descriptors("crh", kCrhSize, 1);
    const std::vector<int> points = detail::valid_cluster(cloud, indices);

    const Eigen::Matrix4f m = transform_to_z(centroid).matrix();
    std::array<float, kCrhSize> spatial{};
    float sum_w = 0.0f;
    for (const int i : points) {
        const Eigen::Vector3f& n = cloud.normals[static_cast<std::size_t>(i)];
        // PCL's SSE transform: r0 x + (r1 y + r2 z) per row.
        const float nx = m(0, 0) * n.x() + (m(0, 1) * n.y() + m(0, 2) * n.z());
        const float ny = m(1, 0) * n.x() + (m(1, 1) * n.y() + m(1, 2) * n.z());
        const double deg =
            (static_cast<double>(std::atan2(ny, nx)) + std::numbers::pi) * 180.0 / std::numbers::pi;
        const int bin = static_cast<int>(deg / kBinAngleDeg) % kCrhSize;
        const float w = std::sqrt(ny * ny + nx * nx);
        sum_w += w;
        spatial[static_cast<std::size_t>(bin)] += w;
    }
    if (!(sum_w > 0.0f)) {
        result.descriptors.set_invalid(0);
        result.invalid = 1;
        return result;
    }
    for (float& v : spatial) v /= sum_w;

    // Real DFT (eq. of the paper's CRH spectrum), in double: X_k = sum_n x_n e^{-2 pi i k n / N}.
    std::span<float> out = result.descriptors.row(0);
    constexpr int kHalf = kCrhSize / 2;
    for (int k = 0; k <= kHalf; ++k) {
        double re = 0.0, im = 0.0;
        for (int n = 0; n < kCrhSize; ++n) {
            const int phase = (k * n) % kCrhSize;  // exact reduction keeps the angles accurate
            const double a = -2.0 * std::numbers::pi * phase / kCrhSize;
            re += spatial[static_cast<std::size_t>(n)] * std::cos(a);
            im += spatial[static_cast<std::size_t>(n)] * std::sin(a);
        }
        if (k == 0) {
            out[0] = 1.0f;  // PCL divides X0 by itself (and then the rest by 1)
        } else if (k == kHalf) {
            out[kCrhSize - 1] = static_cast<float>(re);
        } else {
            out[static_cast<std::size_t>(2 * k - 1)] = static_cast<float>(re);
            out[static_cast<std::size_t>(2 * k)] = static_cast<float>(im);
        }
    }
    return result;
}

std::vector<CrhRoll> align_crh(std::span<const float> input_crh, std::span<const float> target_crh,
                               const Eigen::Vector3f& input_centroid,
                               const Eigen::Vector3f& target_centroid,
                               const CrhAlignmentParams& params) {
    check_crh("input CRH", input_crh);
    check_crh("target CRH", target_crh);
    if (params.max_peaks < 1)
        throw InvalidArgument("align_crh: max_peaks must be >= 1, got " +
                              std::to_string(params.max_peaks));
    if (!(params.quantile > 0.0f && params.quantile <= 1.0f))
        throw InvalidArgument("align_crh: quantile must be in (0, 1], got " +
                              std::to_string(params.quantile));
    if (!(params.accept_threshold >= 0.0f && params.accept_threshold <= 1.0f))
        throw InvalidArgument("align_crh: accept_threshold must be in [0, 1], got " +
                              std::to_string(params.accept_threshold));
    if (!is_finite(input_centroid) || !is_finite(target_centroid))
        throw InvalidArgument("align_crh: centroids must be finite");

    // Cross-power spectrum conj(I) T, normalised to unit magnitude except DC and Nyquist
    // (pcl::CRHAlignment::computeRollAngle), in PCL's padded layout.
    std::array<std::complex<double>, kPaddedBins> spectrum{};
    spectrum[0] = static_cast<double>(input_crh[0] * target_crh[0]);
    int k = 1;
    for (int i = 1; i < kCrhSize - 1; i += 2, ++k) {
        const float a = input_crh[static_cast<std::size_t>(i)];
        const float b = -input_crh[static_cast<std::size_t>(i + 1)];
        const float c = target_crh[static_cast<std::size_t>(i)];
        const float d = target_crh[static_cast<std::size_t>(i + 1)];
        float r = a * c - b * d;
        float im = b * c + a * d;
        const float mag = std::sqrt(r * r + im * im);
        r /= mag;
        im /= mag;
        spectrum[static_cast<std::size_t>(k)] = {r, im};
    }
    spectrum[kCrhSize - 1] =
        static_cast<double>(input_crh[kCrhSize - 1] * target_crh[kCrhSize - 1]);

    // Inverse DFT (unscaled, as kiss_fft), real part only.
    std::vector<std::pair<float, int>> scored(kPaddedBins);
    for (int n = 0; n < kPaddedBins; ++n) {
        double re = 0.0;
        for (int j = 0; j < kPaddedBins; ++j) {
            const auto& s = spectrum[static_cast<std::size_t>(j)];
            if (s == std::complex<double>{}) continue;
            const double a = 2.0 * std::numbers::pi * ((j * n) % kPaddedBins) / kPaddedBins;
            re += s.real() * std::cos(a) - s.imag() * std::sin(a);
        }
        scored[static_cast<std::size_t>(n)] = {static_cast<float>(re), n};
    }
    std::stable_sort(scored.begin(), scored.end(),
                     [](const auto& a, const auto& b) { return a.first > b.first; });

    std::vector<CrhRoll> rolls;
    std::vector<int> kept;
    const int candidates = static_cast<int>(params.quantile * static_cast<float>(kPaddedBins));
    for (int i = 0; i < candidates && static_cast<int>(rolls.size()) < params.max_peaks; ++i) {
        const auto [value, index] = scored[static_cast<std::size_t>(i)];
        if (!(value >= scored[0].first * params.accept_threshold)) continue;
        bool far = true;
        for (const int p : kept) {
            // PCL's test (it wraps in one direction only).
            if (std::abs(p - index) <= kPeakDistance ||
                std::abs(p - (index - kPaddedBins)) <= kPeakDistance) {
                far = false;
                break;
            }
        }
        if (!far) continue;
        kept.push_back(index);
        CrhRoll roll;
        roll.angle_deg = static_cast<float>(index * (360 / kPaddedBins));
        roll.score = value;
        // pcl::CRHAlignment::computeRollTransform and align.
        const Eigen::Affine3f input_to_z = transform_to_z(input_centroid).inverse();
        const Eigen::Affine3f rot(
            Eigen::AngleAxisf(-static_cast<float>(roll.angle_deg * std::numbers::pi / 180.0),
                              Eigen::Vector3f::UnitZ()));
        const Eigen::Affine3f target_to_z = transform_to_z(target_centroid);
        const Eigen::Affine3f roll_to_rot = input_to_z * rot * target_to_z;
        const Eigen::Vector3f moved = roll_to_rot * target_centroid;
        Eigen::Matrix4f translation = Eigen::Matrix4f::Identity();
        translation.block<3, 1>(0, 3) = input_centroid - moved;
        roll.T_input_target = translation * roll_to_rot.matrix();
        rolls.push_back(roll);
    }
    return rolls;
}

}  // namespace pointkit
