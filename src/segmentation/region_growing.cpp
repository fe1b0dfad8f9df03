// SPDX-License-Identifier: BSD-3-Clause
// Region growing by normal angle and curvature (pcl::RegionGrowing's
// applySmoothRegionGrowingAlgorithm, growRegion and validatePoint, reproduced step by step).
#include "pointkit/segmentation/region_growing.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <queue>
#include <string>
#include <utility>

#include "pointkit/core/error.hpp"

namespace pointkit {

namespace {

void validate(const PointCloud& cloud, const KdTree& tree, const RegionGrowingParams& p) {
    const std::string who = "segment_region_growing: ";
    if (p.k < 1) throw InvalidArgument(who + "k must be >= 1, got " + std::to_string(p.k));
    if (!(p.smoothness_threshold >= 0.0f) || !std::isfinite(p.smoothness_threshold))
        throw InvalidArgument(who + "smoothness_threshold must be finite and >= 0, got " +
                              std::to_string(p.smoothness_threshold));
    if (std::isnan(p.curvature_threshold) || std::isnan(p.residual_threshold))
        throw InvalidArgument(who + "curvature_threshold and residual_threshold must not be NaN");
    if (p.min_cluster_size < 1)
        throw InvalidArgument(who + "min_cluster_size must be >= 1, got " +
                              std::to_string(p.min_cluster_size));
    if (p.max_cluster_size < p.min_cluster_size)
        throw InvalidArgument(who + "max_cluster_size (" + std::to_string(p.max_cluster_size) +
                              ") must be >= min_cluster_size (" +
                              std::to_string(p.min_cluster_size) + ")");
    if (cloud.normals.size() != cloud.size() || cloud.curvatures.size() != cloud.size())
        throw InvalidArgument(who + "the cloud needs normals and curvatures (" +
                              std::to_string(cloud.normals.size()) + " normals, " +
                              std::to_string(cloud.curvatures.size()) + " curvatures for " +
                              std::to_string(cloud.size()) + " points)");
    if (tree.source_size() != cloud.size())
        throw InvalidArgument(who + "the tree was built over " +
                              std::to_string(tree.source_size()) + " points, the cloud has " +
                              std::to_string(cloud.size()));
}

}  // namespace

RegionGrowingResult segment_region_growing(const PointCloud& cloud, const KdTree& tree,
                                           const RegionGrowingParams& params,
                                           std::span<const int> indices) {
    validate(cloud, tree, params);
    const std::size_t n = cloud.size();
    Indices order(indices.empty() ? n : 0);  // the candidate points, as PCL's indices_
    std::iota(order.begin(), order.end(), 0);
    if (!indices.empty()) {
        for (const int i : indices) {
            if (i < 0 || static_cast<std::size_t>(i) >= n)
                throw InvalidArgument("segment_region_growing: index " + std::to_string(i) +
                                      " out of range for " + std::to_string(n) + " points");
        }
        order.assign(indices.begin(), indices.end());
    }
    RegionGrowingResult result;
    if (order.empty()) return result;

    // Neighbour lists of the finite candidates (PCL: nearestKSearch per point, sorted).
    Indices finite;
    std::vector<Eigen::Vector3f> queries;
    for (const int i : order) {
        if (is_finite(cloud.positions[static_cast<std::size_t>(i)])) {
            finite.push_back(i);
            queries.push_back(cloud.positions[static_cast<std::size_t>(i)]);
        }
    }
    std::vector<int64_t> first(n, -1);  // row of point i in the batch
    for (std::size_t r = 0; r < finite.size(); ++r)
        first[static_cast<std::size_t>(finite[r])] = static_cast<int64_t>(r);
    NeighborhoodBatch batch;
    if (indices.empty()) {
        batch = tree.knn_batch(queries, params.k, params.threads);
    } else {
        // Neighbours among the candidates only: a tree over them, indices mapped back.
        const KdTree sub(queries);
        batch = sub.knn_batch(queries, params.k, params.threads);
        for (int& j : batch.indices) j = finite[static_cast<std::size_t>(j)];
    }
    if (params.progress != nullptr && *params.progress)
        report_progress(*params.progress, 0.5, "region growing: neighbours");

    // Seed order: PCL sorts (curvature, index) pairs by curvature with std::sort; the same
    // call on the same sequence gives the same order, ties included. NaN curvatures (which
    // would break the strict weak order) sort last.
    std::vector<std::pair<float, int>> seeds(order.size());
    for (std::size_t i = 0; i < order.size(); ++i) {
        const float c = cloud.curvatures[static_cast<std::size_t>(order[i])];
        seeds[i] = {params.sort_seeds_by_curvature
                        ? (std::isnan(c) ? std::numeric_limits<float>::infinity() : c)
                        : 0.0f,
                    order[i]};
    }
    if (params.sort_seeds_by_curvature) {
        std::sort(seeds.begin(), seeds.end(),
                  [](const std::pair<float, int>& a, const std::pair<float, int>& b) {
                      return a.first < b.first;
                  });
    }

    const float cos_threshold = std::cos(params.smoothness_threshold);
    std::vector<int> label(n, -1);
    const auto& pos = cloud.positions;
    const auto& nrm = cloud.normals;
    const auto& curv = cloud.curvatures;

    // validatePoint: may `nghbr` join the region grown from `initial` via `point`, and does it
    // become a seed itself?
    const auto validate_point = [&](int initial, int point, int nghbr, bool& is_seed) {
        is_seed = true;
        const Eigen::Vector3f& ref_normal = params.smooth_mode
                                                ? nrm[static_cast<std::size_t>(point)]
                                                : nrm[static_cast<std::size_t>(initial)];
        const float dot = std::abs(nrm[static_cast<std::size_t>(nghbr)].dot(ref_normal));
        if (dot < cos_threshold) return false;
        if (params.curvature_test &&
            curv[static_cast<std::size_t>(nghbr)] > params.curvature_threshold)
            is_seed = false;
        const float residual = std::abs(nrm[static_cast<std::size_t>(point)].dot(
            pos[static_cast<std::size_t>(point)] - pos[static_cast<std::size_t>(nghbr)]));
        if (params.residual_test && residual > params.residual_threshold) is_seed = false;
        return true;
    };

    std::vector<Indices> regions;
    std::queue<int> queue;
    for (const auto& s : seeds) {
        const int seed = s.second;
        if (label[static_cast<std::size_t>(seed)] != -1) continue;
        if (first[static_cast<std::size_t>(seed)] < 0) continue;  // non-finite: left out
        const int region = static_cast<int>(regions.size());
        regions.emplace_back();
        Indices& members = regions.back();
        label[static_cast<std::size_t>(seed)] = region;
        members.push_back(seed);
        queue.push(seed);
        while (!queue.empty()) {
            const int cur = queue.front();
            queue.pop();
            for (const int nb :
                 batch.neighbors(static_cast<std::size_t>(first[static_cast<std::size_t>(cur)]))) {
                if (label[static_cast<std::size_t>(nb)] != -1) continue;
                bool is_seed = false;
                if (!validate_point(seed, cur, nb, is_seed)) continue;
                label[static_cast<std::size_t>(nb)] = region;
                members.push_back(nb);
                if (is_seed) queue.push(nb);
            }
        }
    }
    result.regions = regions.size();
    for (auto& r : regions) {
        const auto size = static_cast<int64_t>(r.size());
        if (size < params.min_cluster_size || size > params.max_cluster_size) {
            ++result.dropped;
            continue;
        }
        std::sort(r.begin(), r.end());
        result.clusters.push_back(std::move(r));
    }
    if (params.progress != nullptr && *params.progress)
        report_progress(*params.progress, 1.0, "region growing");
    return result;
}

}  // namespace pointkit
