// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/features/spin_image.hpp"
#include "detail/checks.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"

namespace pointkit {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr int64_t kGrain = 32;
constexpr double kDoubleEps = std::numeric_limits<double>::epsilon();

}  // namespace

DescriptorResult compute_spin_image(const PointCloud& cloud, const KdTree& tree,
                                    const SpinImageParams& params, std::span<const int> queries,
                                    std::span<const Eigen::Vector3f> rotation_axes) {
    const std::string fn = "compute_spin_image";
    detail::check_radius(fn, "radius", params.radius, false);
    if (params.image_width < 1)
        throw InvalidArgument(fn + ": image_width must be >= 1, got " +
                              std::to_string(params.image_width));
    if (!(params.support_angle_cos >= 0.0 && params.support_angle_cos <= 1.0))
        throw InvalidArgument(fn + ": support_angle_cos must be in [0, 1], got " +
                              std::to_string(params.support_angle_cos));
    if (params.min_neighbors < 0)
        throw InvalidArgument(fn + ": min_neighbors must be >= 0, got " +
                              std::to_string(params.min_neighbors));
    detail::check_search_input(fn, cloud, tree, queries, true);
    const bool all = queries.empty();
    const std::size_t n = all ? cloud.size() : queries.size();
    if (!rotation_axes.empty() && rotation_axes.size() != n)
        throw InvalidArgument(fn + ": " + std::to_string(rotation_axes.size()) +
                              " rotation axes for " + std::to_string(n) + " queries");

    const int w = params.image_width;
    const int rows = w + 1;
    const int cols = 2 * w + 1;
    const int size = rows * cols;
    DescriptorResult result;
    result.descriptors = Descriptors(w == kSpinImageWidth ? "spin_image" : "histogram", size, n);
    if (n == 0) return result;

    const auto radius = static_cast<double>(params.radius);
    // PCL: the cylinder of radius and half-height W b fits in the sphere of radius R.
    const double bin_size = params.radial ? radius / w : radius / w / std::sqrt(2.0);
    const double beta_bin_size = params.radial ? std::numbers::pi / 2 / w : bin_size;
    const double extent = bin_size * w;
    const bool compare_normals = params.support_angle_cos > 0.0 || params.angular;

    parallel_for(
        0, static_cast<int64_t>(n),
        [&](int64_t row) {
            thread_local Indices idx;
            thread_local std::vector<float> d2;
            thread_local std::vector<double> image;
            thread_local std::vector<double> angles;
            const auto slot = static_cast<std::size_t>(row);
            const auto index = all ? slot : static_cast<std::size_t>(queries[slot]);
            std::span<float> out = result.descriptors.row(slot);
            const auto invalid = [&] { std::fill(out.begin(), out.end(), kNaN); };
            const Eigen::Vector3f& p = cloud.positions[index];
            const Eigen::Vector3f& normal = cloud.normals[index];
            const Eigen::Vector3f& axis = rotation_axes.empty() ? normal : rotation_axes[slot];
            if (!is_finite(p) || !is_finite(axis) || (compare_normals && !is_finite(normal)))
                return invalid();
            const int found = tree.radius(p, params.radius, idx, d2, {.sorted = false});
            if (found < params.min_neighbors) return invalid();
            image.assign(static_cast<std::size_t>(size), 0.0);
            if (params.angular) angles.assign(static_cast<std::size_t>(size), 0.0);
            auto at = [&](std::vector<double>& m, int a, int b) -> double& {
                return m[static_cast<std::size_t>(a * cols + b)];
            };
            bool voted = false;
            for (std::size_t k = 0; k < idx.size(); ++k) {
                const auto q = static_cast<std::size_t>(idx[k]);
                double cos_normals = -2.0;
                if (compare_normals) {
                    const Eigen::Vector3f& nq = cloud.normals[q];
                    if (!is_finite(nq)) continue;
                    cos_normals = std::clamp(static_cast<double>(normal.dot(nq)), -1.0, 1.0);
                    // Counter-directed normals count (normals may be flipped).
                    if (std::abs(cos_normals) < params.support_angle_cos) continue;
                    cos_normals = std::abs(cos_normals);
                }
                const Eigen::Vector3f direction = cloud.positions[q] - p;
                const auto norm = static_cast<double>(direction.norm());
                if (std::abs(norm) < 10 * kDoubleEps) continue;  // the query itself
                const double cos_axis =
                    std::clamp(static_cast<double>(direction.dot(axis)) / norm, -1.0, 1.0);
                double alpha = 0.0;
                double beta = 0.0;
                if (params.radial) {
                    beta = std::asin(cos_axis);  // angle to the tangent plane
                    alpha = norm;
                } else {
                    beta = norm * cos_axis;
                    alpha = norm * std::sqrt(1.0 - cos_axis * cos_axis);
                    if (std::abs(beta) >= extent || alpha >= extent) continue;  // off the cylinder
                }
                int beta_bin = static_cast<int>(std::floor(beta / beta_bin_size)) + w;
                int alpha_bin = static_cast<int>(std::floor(alpha / bin_size));
                // PCL's border handling: the last edge belongs to the last bin.
                if (alpha_bin == w) {
                    --alpha_bin;
                    alpha = bin_size * (alpha_bin + 1) - kDoubleEps;
                }
                if (beta_bin == 2 * w) {
                    --beta_bin;
                    beta = beta_bin_size * (beta_bin - w + 1) - kDoubleEps;
                }
                if (alpha_bin < 0 || alpha_bin >= w || beta_bin < 0 || beta_bin >= 2 * w)
                    continue;  // rounding beyond R (not reached by PCL's asserts)
                const double a = alpha / bin_size - alpha_bin;
                const double b = beta / beta_bin_size - (beta_bin - w);
                at(image, alpha_bin, beta_bin) += (1 - a) * (1 - b);
                at(image, alpha_bin + 1, beta_bin) += a * (1 - b);
                at(image, alpha_bin, beta_bin + 1) += (1 - a) * b;
                at(image, alpha_bin + 1, beta_bin + 1) += a * b;
                if (params.angular) {
                    const double angle = std::acos(cos_normals);
                    at(angles, alpha_bin, beta_bin) += (1 - a) * (1 - b) * angle;
                    at(angles, alpha_bin + 1, beta_bin) += a * (1 - b) * angle;
                    at(angles, alpha_bin, beta_bin + 1) += (1 - a) * b * angle;
                    at(angles, alpha_bin + 1, beta_bin + 1) += a * b * angle;
                }
                voted = true;
            }
            if (!voted) return invalid();
            if (params.angular) {
                for (std::size_t k = 0; k < image.size(); ++k)
                    out[k] = static_cast<float>(angles[k] / (image[k] + kDoubleEps));
                return;
            }
            double sum = 0.0;
            for (const double v : image) sum += v;
            if (!(sum > 0.0)) return invalid();
            for (std::size_t k = 0; k < image.size(); ++k)
                out[k] = static_cast<float>(image[k] / sum);
        },
        {.threads = params.threads,
         .grain = kGrain,
         .progress = params.progress,
         .stage = "spin image"});
    result.invalid = result.descriptors.count_invalid();
    return result;
}

}  // namespace pointkit
