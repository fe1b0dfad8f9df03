// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/filters/statistical_outlier_removal.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include <fmt/core.h>

#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"

namespace pointkit {

namespace {

// Queries handed to a thread at a time; each block reuses one pair of result buffers.
constexpr int64_t kQueryBlock = 256;

}  // namespace

OutlierResult statistical_outlier_removal(const PointCloud& cloud, const KdTree& tree,
                                          const StatisticalOutlierParams& params) {
    if (params.k < 1)
        throw InvalidArgument(
            fmt::format("statistical_outlier_removal: k {} must be >= 1", params.k));
    if (!std::isfinite(params.stddev_mul)) {
        throw InvalidArgument(fmt::format(
            "statistical_outlier_removal: stddev_mul {} must be finite", params.stddev_mul));
    }
    if (tree.source_size() != cloud.size()) {
        throw InvalidArgument(fmt::format(
            "statistical_outlier_removal: the k-d tree was built over {} points, the cloud has {}",
            tree.source_size(), cloud.size()));
    }
    const std::size_t n = cloud.size();
    if (tree.size() < static_cast<std::size_t>(params.k) + 1) {
        throw InvalidArgument(fmt::format(
            "statistical_outlier_removal: k {} needs at least {} finite points, the cloud has {}",
            params.k, params.k + 1, tree.size()));
    }
    const int search_k = params.k + 1;  // the query point is among its own neighbours

    // Mean distance to the k nearest other points (PCL: sum of sqrt(float squared distance) in
    // double, skipping the first result, divided by k, stored as float). NaN marks invalid.
    std::vector<float> mean_dist(n, std::numeric_limits<float>::quiet_NaN());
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
                         double sum = 0.0;
                         for (int j = 1; j < found; ++j) {
                             // Recomputed as FLANN's L2_Simple does, ((dx² + dy²) + dz²) in float,
                             // so the values do not depend on how the tree computes its distances.
                             const Eigen::Vector3f& p =
                                 cloud.positions[static_cast<std::size_t>(nn[j])];
                             const float dx = q.x() - p.x();
                             const float dy = q.y() - p.y();
                             const float dz = q.z() - p.z();
                             const float sq = dx * dx + dy * dy + dz * dz;
                             sum += std::sqrt(static_cast<double>(sq));
                         }
                         mean_dist[i] = static_cast<float>(sum / params.k);
                     }
                 },
                 {.threads = params.threads, .grain = 1});

    OutlierResult result;
    double sum = 0.0;
    double sq_sum = 0.0;
    std::size_t valid = 0;
    for (float d : mean_dist) {
        if (std::isnan(d)) continue;
        sum += d;
        sq_sum += static_cast<double>(d * d);  // squared in float, as PCL
        ++valid;
    }
    result.invalid = n - valid;
    const auto nv = static_cast<double>(valid);
    result.mean_distance = sum / nv;
    const double variance = (sq_sum - sum * sum / nv) / (nv - 1.0);
    result.stddev_distance = std::sqrt(variance);
    result.threshold = result.mean_distance + params.stddev_mul * result.stddev_distance;
    result.kept.reserve(valid);
    for (std::size_t i = 0; i < n; ++i) {
        const float d = mean_dist[i];
        if (std::isnan(d)) continue;
        const bool outlier = static_cast<double>(d) > result.threshold;
        (outlier != params.negative ? result.removed : result.kept).push_back(static_cast<int>(i));
    }
    return result;
}

OutlierResult statistical_outlier_removal(const PointCloud& cloud,
                                          const StatisticalOutlierParams& params) {
    if (params.k < 1)
        throw InvalidArgument(
            fmt::format("statistical_outlier_removal: k {} must be >= 1", params.k));
    const KdTree tree(cloud);
    return statistical_outlier_removal(cloud, tree, params);
}

}  // namespace pointkit
