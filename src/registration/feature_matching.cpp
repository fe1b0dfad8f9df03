// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/registration/feature_matching.hpp"

#include <limits>
#include <string>

#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "registration/detail/descriptor_kdtree.hpp"

namespace pointkit {

FeatureMatches match_features(const Descriptors& queries, const Descriptors& reference, int k,
                              int threads) {
    if (k < 1) throw InvalidArgument("match_features: k must be >= 1, got " + std::to_string(k));
    if (queries.rows() > 0 && reference.rows() > 0 && queries.dim != reference.dim)
        throw InvalidArgument("match_features: query descriptors have dimension " +
                              std::to_string(queries.dim) + " but reference descriptors " +
                              std::to_string(reference.dim));
    FeatureMatches out;
    out.k = k;
    const std::size_t n = queries.rows();
    out.indices.assign(n * static_cast<std::size_t>(k), -1);
    out.sq_distances.assign(n * static_cast<std::size_t>(k),
                            std::numeric_limits<float>::infinity());
    if (n == 0 || reference.rows() == 0) return out;
    const detail::DescriptorKdTree tree(reference);
    parallel_for(
        0, static_cast<int64_t>(n),
        [&](int64_t q) {
            if (!queries.is_valid(static_cast<std::size_t>(q))) return;
            thread_local std::vector<int> idx;
            thread_local std::vector<float> d2;
            const int found = tree.knn(queries.row(static_cast<std::size_t>(q)).data(), k, idx, d2);
            for (int j = 0; j < found; ++j) {
                out.indices[static_cast<std::size_t>(q) * k + j] = idx[static_cast<std::size_t>(j)];
                out.sq_distances[static_cast<std::size_t>(q) * k + j] =
                    d2[static_cast<std::size_t>(j)];
            }
        },
        {.threads = threads, .grain = 64});
    return out;
}

}  // namespace pointkit
