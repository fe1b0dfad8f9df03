// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/registration/correspondence_estimation.hpp"

#include <cmath>
#include <string>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "registration/detail/nearest.hpp"

namespace pointkit {

Correspondences estimate_correspondences(std::span<const Eigen::Vector3f> source,
                                         const KdTree& target_tree,
                                         const CorrespondenceParams& params,
                                         const Isometry3f& T_target_source,
                                         const KdTree* source_tree,
                                         std::span<const int> source_indices) {
    if (std::isnan(params.max_distance) || params.max_distance < 0.0f) {
        throw InvalidArgument("estimate_correspondences: max_distance must be >= 0, got " +
                              std::to_string(params.max_distance));
    }
    if (params.reciprocal && source_tree == nullptr) {
        throw InvalidArgument(
            "estimate_correspondences: reciprocal = true needs a k-d tree over the source");
    }
    const bool all = source_indices.empty();
    const auto n = static_cast<int64_t>(all ? source.size() : source_indices.size());
    for (int64_t i = 0; !all && i < n; ++i) {
        const int idx = source_indices[static_cast<std::size_t>(i)];
        if (idx < 0 || static_cast<std::size_t>(idx) >= source.size()) {
            throw InvalidArgument("estimate_correspondences: source index " + std::to_string(idx) +
                                  " out of range (source has " + std::to_string(source.size()) +
                                  " points)");
        }
    }
    Correspondences out;
    if (n == 0 || target_tree.size() == 0) return out;

    const detail::NearestSearch target_search(target_tree, params.max_distance);
    const Isometry3f T_source_target = T_target_source.inverse();
    std::vector<Correspondence> slots(static_cast<std::size_t>(n));
    parallel_for(
        0, n,
        [&](int64_t i) {
            const int idx = all ? static_cast<int>(i) : source_indices[static_cast<std::size_t>(i)];
            Correspondence& c = slots[static_cast<std::size_t>(i)];
            c = Correspondence{};
            const Eigen::Vector3f& p = source[static_cast<std::size_t>(idx)];
            if (!is_finite(p)) return;
            const Eigen::Vector3f q = T_target_source * p;
            float d2 = 0.0f;
            const int match = target_search.nearest(q, d2);
            if (match < 0) return;
            if (params.reciprocal) {
                const Eigen::Vector3f back = T_source_target * target_tree.point(match);
                float back_d2 = 0.0f;
                const detail::NearestSearch source_search(*source_tree, params.max_distance);
                if (source_search.nearest(back, back_d2) != idx) return;
            }
            c = Correspondence{idx, match, d2};
        },
        {.threads = params.threads, .grain = 512});
    out.reserve(slots.size());
    for (const auto& c : slots)
        if (c.query >= 0) out.push_back(c);
    return out;
}

}  // namespace pointkit
