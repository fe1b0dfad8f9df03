// SPDX-License-Identifier: BSD-3-Clause
#include <cmath>
#include <limits>
#include <string>

#include "detail/checks.hpp"
#include "detail/shot_frame.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/features/local_reference_frame.hpp"

namespace pointkit {

namespace {

constexpr int64_t kGrain = 64;

}  // namespace

std::vector<float> LrfResult::flattened() const {
    std::vector<float> out;
    out.reserve(frames.size() * 9);
    for (const Eigen::Matrix3f& f : frames)
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) out.push_back(f(r, c));
    return out;
}

LrfResult compute_shot_lrf(const PointCloud& cloud, const KdTree& tree, const ShotLrfParams& params,
                           std::span<const int> queries) {
    detail::check_radius("compute_shot_lrf", "radius", params.radius, false);
    detail::check_search_input("compute_shot_lrf", cloud, tree, queries, false);
    const bool all = queries.empty();
    const std::size_t n = all ? cloud.size() : queries.size();
    LrfResult result;
    result.frames.assign(n, Eigen::Matrix3f::Constant(std::numeric_limits<float>::quiet_NaN()));
    const auto radius = static_cast<double>(params.radius);
    parallel_for(0, static_cast<int64_t>(n),
                 [&](int64_t row) {
                     thread_local detail::ShotFrameScratch scratch;
                     thread_local Indices idx;
                     thread_local std::vector<float> d2;
                     const auto slot = static_cast<std::size_t>(row);
                     const auto index = all ? slot : static_cast<std::size_t>(queries[slot]);
                     const Eigen::Vector3f& p = cloud.positions[index];
                     if (!is_finite(p)) return;
                     tree.radius(p, params.radius, idx, d2, {.sorted = false});
                     detail::shot_frame(p, cloud.positions, idx, d2, radius, result.frames[slot],
                                        scratch);
                 },
                 {.threads = params.threads,
                  .grain = kGrain,
                  .progress = params.progress,
                  .stage = "shot lrf"});
    for (const auto& f : result.frames) result.invalid += std::isfinite(f(0, 0)) ? 0 : 1;
    return result;
}

}  // namespace pointkit
