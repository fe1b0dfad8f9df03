// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/filters/radius_outlier_removal.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include <fmt/core.h>

#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"

namespace pointkit {

namespace {

constexpr int64_t kQueryBlock = 256;

// Verdict per point, written by index (so the result never depends on the thread count).
enum class Verdict : uint8_t { kInvalid, kInlier, kOutlier };

void check_params(const RadiusOutlierParams& params) {
    if (!std::isfinite(params.radius) || params.radius <= 0.0f) {
        throw InvalidArgument(
            fmt::format("radius_outlier_removal: radius {} must be finite and > 0", params.radius));
    }
    if (params.min_neighbors < 0) {
        throw InvalidArgument(fmt::format("radius_outlier_removal: min_neighbors {} must be >= 0",
                                          params.min_neighbors));
    }
}

}  // namespace

OutlierResult radius_outlier_removal(const PointCloud& cloud, const KdTree& tree,
                                     const RadiusOutlierParams& params) {
    check_params(params);
    if (tree.source_size() != cloud.size()) {
        throw InvalidArgument(fmt::format(
            "radius_outlier_removal: the k-d tree was built over {} points, the cloud has {}",
            tree.source_size(), cloud.size()));
    }
    const std::size_t n = cloud.size();
    // The point itself is found too, so min_neighbors others means min_neighbors + 1 results
    // within the radius: the (min_neighbors + 1)-th nearest must be within it.
    const int search_k = params.min_neighbors + 1;
    const float r2 = params.radius * params.radius;
    std::vector<Verdict> verdict(n, Verdict::kInvalid);
    const auto blocks = static_cast<int64_t>((n + kQueryBlock - 1) / kQueryBlock);
    parallel_for(0, blocks,
                 [&](int64_t blk) {
                     Indices nn;
                     std::vector<float> d2;
                     const auto b = static_cast<std::size_t>(blk * kQueryBlock);
                     const std::size_t e = std::min(n, b + static_cast<std::size_t>(kQueryBlock));
                     for (std::size_t i = b; i < e; ++i) {
                         const Eigen::Vector3f& q = cloud.positions[i];
                         if (!is_finite(q)) continue;
                         const int found = tree.knn(q, search_k, nn, d2);
                         bool inlier = found == search_k;
                         if (inlier) {
                             const Eigen::Vector3f& p = cloud.positions[static_cast<std::size_t>(
                                 nn[static_cast<std::size_t>(found - 1)])];
                             const float dx = q.x() - p.x();
                             const float dy = q.y() - p.y();
                             const float dz = q.z() - p.z();
                             inlier = dx * dx + dy * dy + dz * dz <= r2;
                         }
                         verdict[i] = inlier ? Verdict::kInlier : Verdict::kOutlier;
                     }
                 },
                 {.threads = params.threads, .grain = 1});
    OutlierResult result;
    for (std::size_t i = 0; i < n; ++i) {
        if (verdict[i] == Verdict::kInvalid) {
            ++result.invalid;
            continue;
        }
        const bool outlier = verdict[i] == Verdict::kOutlier;
        (outlier != params.negative ? result.removed : result.kept).push_back(static_cast<int>(i));
    }
    return result;
}

OutlierResult radius_outlier_removal(const PointCloud& cloud, const RadiusOutlierParams& params) {
    check_params(params);
    const KdTree tree(cloud);
    return radius_outlier_removal(cloud, tree, params);
}

}  // namespace pointkit
