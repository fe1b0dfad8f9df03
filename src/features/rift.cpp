// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/features/rift.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"

namespace pointkit {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr int64_t kGrain = 64;

}  // namespace

DescriptorResult compute_rift(const PointCloud& cloud, const KdTree& tree,
                              std::span<const Eigen::Vector3f> gradients, const RiftParams& params,
                              std::span<const int> queries) {
    const std::string fn = "compute_rift";
    if (!(params.radius > 0.0f && std::isfinite(params.radius)))
        throw InvalidArgument(fn + ": radius must be finite and > 0, got " +
                              std::to_string(params.radius));
    if (params.distance_bins < 1)
        throw InvalidArgument(fn + ": distance_bins must be >= 1, got " +
                              std::to_string(params.distance_bins));
    if (params.gradient_bins < 1)
        throw InvalidArgument(fn + ": gradient_bins must be >= 1, got " +
                              std::to_string(params.gradient_bins));
    if (gradients.size() != cloud.size())
        throw InvalidArgument(fn + ": " + std::to_string(gradients.size()) + " gradients for " +
                              std::to_string(cloud.size()) + " points");
    if (tree.source_size() != cloud.size())
        throw InvalidArgument(fn + ": the k-d tree is over " + std::to_string(tree.source_size()) +
                              " points, the cloud has " + std::to_string(cloud.size()));
    for (const int q : queries)
        if (q < 0 || static_cast<std::size_t>(q) >= cloud.size())
            throw InvalidArgument(fn + ": query index " + std::to_string(q) + " out of range for " +
                                  std::to_string(cloud.size()) + " points");
    const bool all = queries.empty();
    const std::size_t n = all ? cloud.size() : queries.size();
    const int nd = params.distance_bins;
    const int ng = params.gradient_bins;
    const bool standard = nd == kRiftDistanceBins && ng == kRiftGradientBins;
    DescriptorResult result;
    result.descriptors = Descriptors(standard ? "rift" : "histogram", nd * ng, n);
    if (n == 0) return result;

    const float radius = params.radius;
    constexpr float kEps = std::numeric_limits<float>::epsilon();
    const float pi = std::numbers::pi_v<float>;

    parallel_for(
        0, static_cast<int64_t>(n),
        [&](int64_t row) {
            thread_local Indices idx;
            thread_local std::vector<float> d2;
            // Dynamic like PCL's, so that Eigen's normalisation sums in the same order.
            thread_local Eigen::MatrixXf hist;
            const auto slot = static_cast<std::size_t>(row);
            const auto index = all ? slot : static_cast<std::size_t>(queries[slot]);
            std::span<float> out = result.descriptors.row(slot);
            const Eigen::Vector3f& p0 = cloud.positions[index];
            if (!is_finite(p0) || tree.radius(p0, radius, idx, d2) == 0) {
                std::fill(out.begin(), out.end(), kNaN);
                return;
            }
            hist.setZero(nd, ng);
            for (std::size_t k = 0; k < idx.size(); ++k) {
                const auto q = static_cast<std::size_t>(idx[k]);
                const Eigen::Vector3f& g = gradients[q];
                const float magnitude = g.norm();
                // acos of (g . u) / |g| with u the unit direction from the centre (u = 0 at the
                // centre itself, where Eigen's normalized() keeps the zero vector).
                float angle = std::acos(g.dot((cloud.positions[q] - p0).normalized()) / magnitude);
                if (!std::isfinite(angle)) angle = 0.0f;
                const float d = static_cast<float>(nd) * std::sqrt(d2[k]) / (radius + kEps);
                const float a = static_cast<float>(ng) * angle / (pi + kEps);
                const int d_min = std::max(static_cast<int>(std::ceil(d - 1)), 0);
                const int d_max = std::min(static_cast<int>(std::floor(d + 1)), nd - 1);
                const int a_min = static_cast<int>(std::ceil(a - 1));
                const int a_max = static_cast<int>(std::floor(a + 1));
                for (int ai = a_min; ai <= a_max; ++ai) {
                    const int wrapped = (ai + ng) % ng;  // the orientation is cyclic
                    for (int di = d_min; di <= d_max; ++di) {
                        const float w = (1.0f - std::abs(d - static_cast<float>(di))) *
                                        (1.0f - std::abs(a - static_cast<float>(ai)));
                        hist(di, wrapped) += w * magnitude;
                    }
                }
            }
            // A neighbour without a gradient poisons some bins; PCL's normalize() then skips the
            // scaling (its squared norm is NaN) and leaves a partly NaN row: here all of it.
            if (!hist.allFinite()) {
                std::fill(out.begin(), out.end(), kNaN);
                return;
            }
            hist.normalize();
            // Column-major: gradient bin by gradient bin, as PCL copies it.
            std::copy(hist.data(), hist.data() + hist.size(), out.begin());
        },
        {.threads = params.threads, .grain = kGrain, .progress = params.progress, .stage = "RIFT"});
    result.invalid = result.descriptors.count_invalid();
    return result;
}

}  // namespace pointkit
