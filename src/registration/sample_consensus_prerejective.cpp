// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/registration/sample_consensus_prerejective.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "registration/detail/descriptor_kdtree.hpp"
#include "registration/detail/rigid_sample.hpp"

namespace pointkit {

namespace {

constexpr int kMaxSamples = 16;  ///< polygon cardinality limit (stack arrays)

void validate(const PointCloud& source, const Descriptors& source_features,
              const PointCloud& target, const Descriptors& target_features,
              const KdTree& target_tree, const PrerejectiveParams& p) {
    const auto fail = [](const std::string& what) {
        throw InvalidArgument("sample_consensus_prerejective: " + what);
    };
    if (!(p.max_correspondence_distance > 0.0f) || !std::isfinite(p.max_correspondence_distance))
        fail("max_correspondence_distance must be finite and > 0, got " +
             std::to_string(p.max_correspondence_distance));
    if (p.max_iterations < 1)
        fail("max_iterations must be >= 1, got " + std::to_string(p.max_iterations));
    if (p.correspondence_randomness < 1)
        fail("correspondence_randomness must be >= 1, got " +
             std::to_string(p.correspondence_randomness));
    if (!(p.similarity_threshold >= 0.0f && p.similarity_threshold < 1.0f))
        fail("similarity_threshold must be in [0, 1), got " +
             std::to_string(p.similarity_threshold));
    if (!(p.inlier_fraction >= 0.0f && p.inlier_fraction <= 1.0f))
        fail("inlier_fraction must be in [0, 1], got " + std::to_string(p.inlier_fraction));
    if (p.samples < 3 || p.samples > kMaxSamples)
        fail("samples must be in [3, " + std::to_string(kMaxSamples) + "], got " +
             std::to_string(p.samples));
    if (source_features.rows() != source.size())
        fail("source has " + std::to_string(source.size()) + " points but " +
             std::to_string(source_features.rows()) + " feature rows");
    if (target_features.rows() != target.size())
        fail("target has " + std::to_string(target.size()) + " points but " +
             std::to_string(target_features.rows()) + " feature rows");
    if (!source.empty() && !target.empty() && source_features.dim != target_features.dim)
        fail("source features have dimension " + std::to_string(source_features.dim) +
             " but target features " + std::to_string(target_features.dim));
    if (target_tree.source_size() != target.size())
        fail("target_tree is over " + std::to_string(target_tree.source_size()) +
             " points, the target has " + std::to_string(target.size()));
}

/// Smallest inlier count m with m / n >= fraction, in PCL's float arithmetic.
std::size_t required_inliers(float fraction, std::size_t n) {
    if (fraction <= 0.0f) return 0;
    auto m = static_cast<std::size_t>(std::ceil(static_cast<double>(fraction) * n));
    const auto ok = [&](std::size_t c) {
        return static_cast<float>(c) / static_cast<float>(n) >= fraction;
    };
    while (m > 0 && ok(m - 1)) --m;
    while (m <= n && !ok(m)) ++m;
    return m;  // n + 1 when unreachable
}

uint64_t uniform_below(std::mt19937_64& rng, uint64_t n) {
    // Rejection sampling: unbiased and identical on every platform (unlike
    // std::uniform_int_distribution, whose algorithm is implementation-defined).
    const uint64_t limit =
        std::numeric_limits<uint64_t>::max() - std::numeric_limits<uint64_t>::max() % n;
    uint64_t x = rng();
    while (x >= limit) x = rng();
    return x % n;
}

enum class Outcome : uint8_t { kPrerejected, kDegenerate, kTooFewInliers, kScored };

struct Hypothesis {
    Outcome outcome = Outcome::kPrerejected;
    std::size_t inliers = 0;
    float mse = std::numeric_limits<float>::max();
    Isometry3f T = Isometry3f::Identity();
};

}  // namespace

PrerejectiveResult sample_consensus_prerejective(const PointCloud& source,
                                                 const Descriptors& source_features,
                                                 const PointCloud& target,
                                                 const Descriptors& target_features,
                                                 const KdTree& target_tree,
                                                 const PrerejectiveParams& params) {
    validate(source, source_features, target, target_features, target_tree, params);
    PrerejectiveResult result;

    // Usable points: finite position and valid feature row.
    Indices candidates;
    for (std::size_t i = 0; i < source.size(); ++i)
        if (is_finite(source.positions[i]) && source_features.is_valid(i))
            candidates.push_back(static_cast<int>(i));
    Indices target_rows;
    for (std::size_t i = 0; i < target.size(); ++i)
        if (is_finite(target.positions[i]) && target_features.is_valid(i))
            target_rows.push_back(static_cast<int>(i));
    result.candidates = candidates.size();
    const auto n = candidates.size();
    if (n < static_cast<std::size_t>(params.samples) || target_rows.empty() ||
        target_tree.size() == 0)
        return result;

    // k nearest target features of every candidate (PCL fills this cache lazily; all of it
    // here, in parallel, so no thread ever waits on another).
    const detail::DescriptorKdTree feature_tree(target_features, target_rows);
    const int k =
        std::min<int>(params.correspondence_randomness, static_cast<int>(feature_tree.size()));
    std::vector<int> similar(n * static_cast<std::size_t>(k));
    parallel_for(0, static_cast<int64_t>(n),
                 [&](int64_t c) {
                     thread_local std::vector<int> idx;
                     thread_local std::vector<float> d2;
                     const auto row = source_features.row(static_cast<std::size_t>(candidates[c]));
                     feature_tree.knn(row.data(), k, idx, d2);
                     std::copy(idx.begin(), idx.end(),
                               similar.begin() + static_cast<std::ptrdiff_t>(c * k));
                 },
                 {.threads = params.threads, .grain = 64});

    // Draw every sample in sequence (the only use of the random stream), so the hypotheses do
    // not depend on how they are later scored.
    const int s = params.samples;
    const auto iterations = static_cast<std::size_t>(params.max_iterations);
    std::vector<int> sample_source(iterations * static_cast<std::size_t>(s));
    std::vector<int> sample_target(iterations * static_cast<std::size_t>(s));
    std::mt19937_64 rng(params.seed);
    for (std::size_t it = 0; it < iterations; ++it) {
        int* src = &sample_source[it * static_cast<std::size_t>(s)];
        int* tgt = &sample_target[it * static_cast<std::size_t>(s)];
        std::array<std::size_t, kMaxSamples> picked{};
        for (int j = 0; j < s; ++j) {
            std::size_t c = 0;
            bool fresh = false;
            while (!fresh) {
                c = uniform_below(rng, n);
                fresh = std::find(picked.begin(), picked.begin() + j, c) == picked.begin() + j;
            }
            picked[static_cast<std::size_t>(j)] = c;
            const std::size_t choice = k == 1 ? 0 : uniform_below(rng, static_cast<uint64_t>(k));
            src[j] = candidates[c];
            tgt[j] = similar[c * static_cast<std::size_t>(k) + choice];
        }
    }

    const float max_range = params.max_correspondence_distance * params.max_correspondence_distance;
    const float sim_sq = params.similarity_threshold * params.similarity_threshold;
    const std::size_t need = required_inliers(params.inlier_fraction, n);
    const std::size_t max_outliers = need > n ? 0 : n - need;

    std::vector<Hypothesis> hypotheses(iterations);
    parallel_for(0, static_cast<int64_t>(iterations),
                 [&](int64_t it) {
                     Hypothesis& h = hypotheses[static_cast<std::size_t>(it)];
                     const int* src = &sample_source[static_cast<std::size_t>(it) * s];
                     const int* tgt = &sample_target[static_cast<std::size_t>(it) * s];
                     // Pre-rejection on the closed polygon
                     // (CorrespondenceRejectorPoly::thresholdPolygon): squared edge ratios against
                     // the squared threshold.
                     for (int j = 0; j < s; ++j) {
                         const int j2 = (j + 1) % s;
                         const float ds =
                             (source.positions[src[j2]] - source.positions[src[j]]).squaredNorm();
                         const float dt =
                             (target.positions[tgt[j2]] - target.positions[tgt[j]]).squaredNorm();
                         const float sim = ds < dt ? ds / dt : dt / ds;
                         if (!(sim >= sim_sq)) {  // also rejects 0/0 (coincident matches)
                             h.outcome = Outcome::kPrerejected;
                             return;
                         }
                     }
                     std::array<Eigen::Vector3d, kMaxSamples> ps;
                     std::array<Eigen::Vector3d, kMaxSamples> pt;
                     for (int j = 0; j < s; ++j) {
                         ps[static_cast<std::size_t>(j)] = source.positions[src[j]].cast<double>();
                         pt[static_cast<std::size_t>(j)] = target.positions[tgt[j]].cast<double>();
                     }
                     const auto T = detail::rigid_from_sample(
                         std::span<const Eigen::Vector3d>(ps.data(), static_cast<std::size_t>(s)),
                         std::span<const Eigen::Vector3d>(pt.data(), static_cast<std::size_t>(s)));
                     if (!T) {
                         h.outcome = Outcome::kDegenerate;
                         return;
                     }
                     h.T = T->cast<float>();
                     const Eigen::Matrix3f R = h.T.linear();
                     const Eigen::Vector3f t = h.T.translation();
                     thread_local Indices idx;
                     thread_local std::vector<float> d2;
                     std::size_t inliers = 0;
                     std::size_t outliers = 0;
                     double sum = 0.0;
                     for (std::size_t c = 0; c < n; ++c) {
                         const Eigen::Vector3f q = R * source.positions[candidates[c]] + t;
                         if (target_tree.knn(q, 1, idx, d2) == 1 && d2[0] < max_range) {
                             ++inliers;
                             sum += d2[0];
                         } else if (++outliers > max_outliers) {
                             h.outcome = Outcome::kTooFewInliers;
                             return;
                         }
                     }
                     h.inliers = inliers;
                     h.outcome = inliers >= need ? Outcome::kScored : Outcome::kTooFewInliers;
                     h.mse = inliers > 0 ? static_cast<float>(sum / static_cast<double>(inliers))
                                         : std::numeric_limits<float>::max();
                 },
                 {.threads = params.threads,
                  .grain = 4,
                  .progress = params.progress,
                  .stage = "sample consensus prerejective"});

    // The best hypothesis in iteration order (strictly lower error replaces), as PCL's loop.
    float lowest = std::numeric_limits<float>::max();
    std::size_t best = iterations;
    for (std::size_t it = 0; it < iterations; ++it) {
        const Hypothesis& h = hypotheses[it];
        if (h.outcome == Outcome::kPrerejected) ++result.prerejected;
        if (h.outcome == Outcome::kDegenerate) ++result.degenerate;
        if (h.outcome != Outcome::kScored || h.inliers == 0) continue;
        if (h.mse < lowest) {
            lowest = h.mse;
            best = it;
        }
    }
    result.iterations = static_cast<int>(iterations);
    if (best == iterations) return result;

    const Hypothesis& h = hypotheses[best];
    result.converged = true;
    result.T_target_source = h.T;
    result.inlier_mse = h.mse;
    result.fitness = static_cast<float>(h.inliers) / static_cast<float>(n);
    result.sample.assign(&sample_source[best * s], &sample_source[best * s] + s);
    result.sample_matches.assign(&sample_target[best * s], &sample_target[best * s] + s);
    Indices idx;
    std::vector<float> d2;
    const Eigen::Matrix3f R = h.T.linear();
    const Eigen::Vector3f t = h.T.translation();
    result.inliers.reserve(h.inliers);
    for (const int i : candidates) {
        const Eigen::Vector3f q = R * source.positions[static_cast<std::size_t>(i)] + t;
        if (target_tree.knn(q, 1, idx, d2) == 1 && d2[0] < max_range) result.inliers.push_back(i);
    }
    return result;
}

}  // namespace pointkit
