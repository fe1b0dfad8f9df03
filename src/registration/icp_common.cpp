// SPDX-License-Identifier: BSD-3-Clause
#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <memory>
#include <type_traits>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "pointkit/core/parallel.hpp"
#include "registration/detail/icp_common.hpp"

namespace pointkit::detail {

namespace {

/// Source points per accumulation block. Fixed (never derived from the thread count), so the
/// order of the floating-point sums is always the same.
constexpr int64_t kBlock = 256;
/// Relative widening of a search radius: the tree's radius test is strict and the bound is a
/// distance to a point that must itself be found.
constexpr float kRadiusSlack = 1e-5f;
constexpr float kRadiusFloor = 1e-12f;
/// Relative rounding margin of a cached match's reach.
constexpr float kMarginSlack = 1e-5f;
/// How far beyond its nearest distance a grid search gathers a point's nearest target points,
/// in cells: the farther, the longer its record certifies the answer as the point moves, but
/// the more points the search scans.
constexpr float kGatherBeyond = 0.25f;
/// The grid is built once a pass's step is at least this fraction of the previous one.
constexpr double kSlowSteps = 0.35;
/// ... and the last pass missed (searched for) at least this fraction of the cached matches.
constexpr double kMissFraction = 0.1;
/// ... and the candidate sets (read by every query) stay small: on the milk scene (66k source
/// points, 8 MB of sets) the grid cost 8% CPU, on the bunny (6.5k, 0.8 MB) it saved 7%.
constexpr std::size_t kMaxNearBytes = std::size_t{1} << 20;
/// How much wider than the maximum distance (relative) a point searches when it had no match
/// at its last search: the ball's radius less its motion bounds the maximum distance.
constexpr float kNoMatchBeyond = 0.5f;

/// Runs body(b) for every block b in [0, blocks) on `threads` threads, each taking one fixed
/// contiguous range of blocks: with the same team, a thread gets the same range in every pass,
/// so the records of a block's source points stay in the cache of the core that updated them in
/// the last pass (dynamic scheduling moved them between the cores' caches every pass: 11% of a
/// 2-thread bunny point-to-point run). Ranges go to threads by thread number, else (a thread
/// that runs two bodies, a smaller team) to the first range not taken.
template <typename Body>
void for_blocks(int64_t blocks, int threads, Body&& body) {
    const auto t = static_cast<int>(std::min<int64_t>(resolve_threads(threads), blocks));
    if (t <= 1) {
        for (int64_t b = 0; b < blocks; ++b) body(b);
        return;
    }
    const auto taken = std::make_unique<std::atomic<bool>[]>(static_cast<std::size_t>(t));
    parallel_for(0, t,
                 [&](int64_t) {
                     int r = 0;
#ifdef _OPENMP
                     r = omp_get_thread_num();
#endif
                     if (r >= t || taken[static_cast<std::size_t>(r)].exchange(true)) {
                         r = 0;
                         while (taken[static_cast<std::size_t>(r)].exchange(true)) ++r;
                     }
                     for (int64_t b = r * blocks / t; b < (r + 1) * blocks / t; ++b) body(b);
                 },
                 {.threads = t, .grain = 1});
}

void add_sums(IterationSums& into, const IterationSums& b) {
    into.cross.weight += b.cross.weight;
    into.cross.source_sum += b.cross.source_sum;
    into.cross.target_sum += b.cross.target_sum;
    into.cross.cross += b.cross.cross;
    into.cross.count += b.cross.count;
    into.plane.ata += b.plane.ata;
    into.plane.atb += b.plane.atb;
    into.plane.count += b.plane.count;
    into.sum_sq_distance += b.sum_sq_distance;
    into.count += b.count;
}

/// Adds the pair (q, p) at squared distance d2 to the sums about `origin`; point-to-plane reads
/// the normal of target point `match` (pairs with a non-finite normal add only to the distance
/// sums). Inlined into the block loops: the sums then stay in registers and q needs no reload.
template <bool kPlane>
[[gnu::always_inline]] inline void add_pair(IterationSums& s, const Eigen::Vector3d& origin,
                                            const Eigen::Vector3f& q, const Eigen::Vector3f& p,
                                            const Eigen::Vector3f* normals, int match, float d2) {
    const Eigen::Vector3d a = q.cast<double>() - origin;
    const Eigen::Vector3d b = p.cast<double>() - origin;
    s.sum_sq_distance += static_cast<double>(d2);
    ++s.count;
    if constexpr (!kPlane) {
        s.cross.weight += 1.0;
        s.cross.source_sum += a;
        s.cross.target_sum += b;
        s.cross.cross.noalias() += a * b.transpose();
        ++s.cross.count;
    } else {
        const Eigen::Vector3f& nf = normals[match];
        if (!is_finite(nf)) return;
        const Eigen::Vector3d n = nf.cast<double>();
        const Eigen::Vector3d c = a.cross(n);
        const double r = n.dot(b - a);
        // The upper triangle of row row^T, row = (a x n, n) (what selfadjointView<Upper>()
        // .rankUpdate adds, product for product), unrolled: Eigen's rank update is an
        // out-of-line call here.
#if defined(__SSE2__)
        // Two rows of a column at a time (a pair below the diagonal too: the strictly lower
        // triangle is overwritten by the upper one's transpose after the sums), the row's
        // pairs built in registers (assembled as a 6-vector, its halves were stored as scalars
        // and reloaded in pairs, which stalls store forwarding). Same products and sums.
        const __m128d rows[3] = {_mm_set_pd(c.y(), c.x()), _mm_set_pd(n.x(), c.z()),
                                 _mm_set_pd(n.z(), n.y())};
        const double row[6] = {c.x(), c.y(), c.z(), n.x(), n.y(), n.z()};
        double* ata = s.plane.ata.data();  // column-major
        for (int j = 0; j < 6; ++j) {
            const __m128d rj = _mm_set1_pd(row[j]);
            for (int k = 0; 2 * k <= j; ++k) {
                double* to = ata + 6 * j + 2 * k;
                _mm_storeu_pd(to, _mm_add_pd(_mm_loadu_pd(to), _mm_mul_pd(rows[k], rj)));
            }
        }
        const __m128d r2 = _mm_set1_pd(r);
        double* atb = s.plane.atb.data();
        for (int k = 0; k < 3; ++k)
            _mm_storeu_pd(atb + 2 * k,
                          _mm_add_pd(_mm_loadu_pd(atb + 2 * k), _mm_mul_pd(r2, rows[k])));
#else
        const double row[6] = {c.x(), c.y(), c.z(), n.x(), n.y(), n.z()};
        for (int j = 0; j < 6; ++j)
            for (int i = 0; i <= j; ++i) s.plane.ata(i, j) += row[i] * row[j];
        for (int i = 0; i < 6; ++i) s.plane.atb(i) += r * row[i];
#endif
        ++s.plane.count;
    }
}

}  // namespace

IcpWorkspace::IcpWorkspace(const PointCloud& source, const KdTree& target_tree, float max_distance,
                           const LeafStartTree* shared)
    : source_(source),
      tree_(target_tree),
      max_distance_(max_distance),
      max_sq_(static_cast<double>(max_distance) * static_cast<double>(max_distance)),
      search_(shared) {
    valid_.reserve(source.size());  // finite_indices(source), in the scratch cache
    for (std::size_t i = 0; i < source.size(); ++i)
        if (is_finite(source.positions[i])) valid_.push_back(static_cast<int>(i));
    cache_.resize(valid_.size());
    for (int i : valid_) centroid_ += source.positions[static_cast<std::size_t>(i)].cast<double>();
    if (!valid_.empty()) centroid_ /= static_cast<double>(valid_.size());
    for (int i : valid_) {
        radius_ = std::max(
            radius_,
            (source.positions[static_cast<std::size_t>(i)].cast<double>() - centroid_).norm());
    }
}

int IcpWorkspace::search_match(int64_t v, const Eigen::Vector3f& q, float& d2, int& hint) {
    Cached& c = cache_[static_cast<std::size_t>(v)];
    const int previous = c.previous;
    if (!is_finite(q)) return -1;
    // Start at the leaf of the previous match, else near a nearby source point's match: at the
    // leaf whose cell holds that match moved by the offset between the two source points (the
    // first iteration's seed; 3.75 -> 3.65 leaves per search on the milk scene, 2.2 -> 2.0 on
    // the bunny). Any start gives the same answer.
    const int start = previous >= 0 ? previous : hint;
    int start_leaf = start >= 0 ? search_->leaf_of(start) : -1;
    if (previous < 0 && hint >= 0 && v > 0) {
        const Cached& before = cache_[static_cast<std::size_t>(v - 1)];
        if (before.previous == hint)
            start_leaf = search_->leaf_near(start_leaf, before.matched + (q - before.anchor));
    }
    // A point that had no match at its last search searches a wider ball: when it holds no
    // target point within the maximum distance either, the record certifies that for the next
    // passes.
    const bool unmatched = previous < 0 && c.reach > 0.0f;
    const LeafStartTree::Hit hit =
        search_->nearest(q, unmatched ? none_r2_ : search_r2_, start_leaf);
    if (hit.id < 0 || static_cast<double>(hit.d2) > max_sq_) {
        if (previous < 0) {
            // Every target point at least this far (squared) from q.
            const float bound2 = hit.id < 0 ? hit.second : std::min(hit.d2, hit.second);
            const float reach = std::sqrt(bound2) * (1.0f - 2.0f * kMarginSlack) - kRadiusFloor;
            c.reach = std::isfinite(reach) ? reach : -1.0f;
            c.anchor = q;
        }
        return -1;
    }
    d2 = hit.d2;
    hint = hit.id;
    c.previous = hit.id;
    c.matched = hit.position;
    if (grid_) near_[static_cast<std::size_t>(v)].set_one(hit.id, hit.position);
    // Every other point at least `second` away (squared), less a rounding margin: the float
    // distances are within a few 1e-7 of the exact ones, so a gap of 1e-5 cannot invert.
    const float reach = std::sqrt(hit.second) * (1.0f - 2.0f * kMarginSlack) - kRadiusFloor;
    c.reach = std::isfinite(reach) ? reach : -1.0f;
    c.anchor = q;
    return hit.id;
}

int IcpWorkspace::grid_match(int64_t v, const Eigen::Vector3f& q, float bound2, float& d2,
                             int& hint) {
    MatchGrid::Hit hit;
    if (!is_finite(q) ||
        !grid_->nearest(q, bound2, grid_extra_, hit, near_[static_cast<std::size_t>(v)]))
        return search_match(v, q, d2, hint);
    // The record is renewed even when the nearest point is too far: `near` was.
    Cached& c = cache_[static_cast<std::size_t>(v)];
    c.previous = hit.id;
    c.matched = hit.position;
    const float reach = std::sqrt(hit.second) * (1.0f - 2.0f * kMarginSlack) - kRadiusFloor;
    c.reach = std::isfinite(reach) ? reach : -1.0f;
    c.anchor = q;
    if (static_cast<double>(hit.d2) > max_sq_) return -1;
    d2 = hit.d2;
    hint = hit.id;
    return hit.id;
}

void IcpWorkspace::begin_pass(const Isometry3d& T, int threads) {
    prepare(threads);
    ++passes_;
    // How far the source moved since the last pass: its centroid's shift plus the rotation
    // angle times its radius (a bound on every point's displacement).
    double step = -1.0;
    if (passes_ > 1) {
        const Isometry3d delta = T * last_pose_.inverse();
        const double cos_angle = std::clamp(0.5 * (delta.linear().trace() - 1.0), -1.0, 1.0);
        step = (delta * (last_pose_ * centroid_) - last_pose_ * centroid_).norm() +
               std::acos(cos_angle) * radius_;
    }
    int64_t misses = 0;  // of the last pass
    for (int m : block_misses_) misses += m;
    const auto n = static_cast<int64_t>(valid_.size());
    block_misses_.assign(static_cast<std::size_t>((n + kBlock - 1) / kBlock), 0);
    // The grid pays for itself over several passes: it is built once the steps shrink slowly
    // (point-to-point ICP's linear convergence), not while they fall fast (point-to-plane's
    // few large steps: its last passes certify their matches without it), and while many
    // cached matches are not certified.
    if (!grid_ && step >= 0.0 && last_step_ > 0.0 && step >= kSlowSteps * last_step_ &&
        static_cast<double>(misses) >= kMissFraction * static_cast<double>(n) &&
        static_cast<std::size_t>(n) * sizeof(MatchGrid::Near) <= kMaxNearBytes) {
        grid_.emplace(tree_);
        near_.resize(valid_.size());
        for (std::size_t v = 0; v < valid_.size(); ++v)
            if (cache_[v].previous >= 0) near_[v].set_one(cache_[v].previous, cache_[v].matched);
        grid_extra_ = kGatherBeyond * grid_->side();
    }
    last_pose_ = T;
    last_step_ = step;
}

void IcpWorkspace::prepare(int threads) {
    if (prepared_) return;
    prepared_ = true;
    if (search_ == nullptr) search_ = &own_search_.emplace(tree_, threads);
    const float r = max_distance_ * (1.0f + kRadiusSlack) + kRadiusFloor;
    search_r2_ = r * r;
    const float wide = r + kNoMatchBeyond * max_distance_;
    none_r2_ = std::isfinite(wide) ? wide * wide : search_r2_;
    none_margin_ = max_distance_ * (1.0f + 2.0f * kMarginSlack) + kRadiusFloor;
}

IterationSums IcpWorkspace::iterate(const Isometry3d& T, int threads) {
    begin_pass(T, threads);
    const Isometry3f Tf = T.cast<float>();
    const Isometry3f Tf_inv = T.inverse().cast<float>();
    const Eigen::Vector3d origin = T * centroid_;
    const auto n = static_cast<int64_t>(valid_.size());
    const int64_t blocks = (n + kBlock - 1) / kBlock;
    const bool reject = !rejectors.empty();

    // Calls fn(v, q, match, d2) for each valid source point v of block b, in order: q is the
    // point at pose T, match its target point (-1 when none passes the distance and the
    // reciprocity test) at squared distance d2. A block's searches start near the previous
    // point's match.
    const auto for_each_match = [&](int64_t b, auto&& fn) {
        const int64_t end = std::min(n, (b + 1) * kBlock);
        int hint = -1;
        int misses = 0;
        const Isometry3f tf = Tf;
        for (int64_t v = b * kBlock; v < end; ++v) {
            const int si = valid_[static_cast<std::size_t>(v)];
            const Eigen::Vector3f q = tf * source_.positions[static_cast<std::size_t>(si)];
            float d2 = 0.0f;
            int match = match_of(v, q, d2, hint, misses);
            if (match >= 0 && reciprocal_tree != nullptr) {
                thread_local Indices idx;
                thread_local std::vector<float> dist;
                const Eigen::Vector3f back = Tf_inv * tree_.point(match);
                const int found =
                    std::isfinite(max_distance_)
                        ? reciprocal_tree->radius(
                              back, max_distance_ * (1.0f + kRadiusSlack) + kRadiusFloor, idx, dist,
                              {.max_results = 1})
                        : reciprocal_tree->knn(back, 1, idx, dist);
                if (found < 1 || idx[0] != si || static_cast<double>(dist[0]) > max_sq_) match = -1;
            }
            fn(v, q, match, d2);
        }
        block_misses_[static_cast<std::size_t>(b)] = misses;
    };

    IterationSums total;
    total.cross.origin_source = origin;
    total.cross.origin_target = origin;
    total.plane.origin = origin;
    const bool plane = method == IcpMethod::kPointToPlane;
    const Eigen::Vector3f* normals = plane ? target->normals.data() : nullptr;
    if (!reject) {
        ScratchVector<IterationSums> partial(static_cast<std::size_t>(blocks));
        for_blocks(blocks, threads, [&](int64_t b) {
            // Summed in locals and stored once per block: the partial sums of
            // neighbouring blocks share cache lines, and so may the other thread's
            // stack (where origin lives), and the two threads usually work on
            // neighbouring blocks.
            IterationSums s;
            const Eigen::Vector3d o = origin;
            const auto sum_block = [&](auto is_plane) {
                for_each_match(b, [&](int64_t v, const Eigen::Vector3f& q, int match, float d2) {
                    if (match >= 0)
                        add_pair<decltype(is_plane)::value>(
                            s, o, q, cache_[static_cast<std::size_t>(v)].matched, normals, match,
                            d2);
                });
            };
            if (plane)
                sum_block(std::true_type{});
            else
                sum_block(std::false_type{});
            partial[static_cast<std::size_t>(b)] = s;
        });
        for (const auto& s : partial) add_sums(total, s);
    } else {
        // Correspondences first (source mapped into the target frame, normals rotated), then
        // the rejection pipeline, then the sums.
        ScratchVector<Eigen::Vector3f> moved(
            source_.size(), Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN()));
        ScratchVector<Correspondence> slots(valid_.size());
        for_blocks(blocks, threads, [&](int64_t b) {
            for_each_match(b, [&](int64_t v, const Eigen::Vector3f& q, int match, float d2) {
                const int si = valid_[static_cast<std::size_t>(v)];
                moved[static_cast<std::size_t>(si)] = q;
                slots[static_cast<std::size_t>(v)] =
                    Correspondence{match >= 0 ? si : -1, match, d2};
            });
        });
        Correspondences corr;
        corr.reserve(slots.size());
        for (const auto& c : slots)
            if (c.query >= 0) corr.push_back(c);
        ScratchVector<Eigen::Vector3f> moved_normals;
        RejectionInput input{.source = moved, .target = target->positions};
        if (source_.normals.size() == source_.size() && target->normals.size() == target->size()) {
            moved_normals.resize(source_.size());
            for (std::size_t i = 0; i < source_.size(); ++i)
                moved_normals[i] = Tf.linear() * source_.normals[i];
            input.source_normals = moved_normals;
            input.target_normals = target->normals;
        }
        corr = reject_correspondences(corr, rejectors, input);
        const auto m = static_cast<int64_t>(corr.size());
        const int64_t cblocks = (m + kBlock - 1) / kBlock;
        ScratchVector<IterationSums> partial(static_cast<std::size_t>(cblocks));
        parallel_for(0, cblocks,
                     [&](int64_t b) {
                         IterationSums s;  // locals, as above
                         const Eigen::Vector3d o = origin;
                         const int64_t end = std::min(m, (b + 1) * kBlock);
                         for (int64_t k = b * kBlock; k < end; ++k) {
                             const Correspondence& c = corr[static_cast<std::size_t>(k)];
                             const Eigen::Vector3f& q = moved[static_cast<std::size_t>(c.query)];
                             if (plane)
                                 add_pair<true>(s, o, q, tree_.point(c.match), normals, c.match,
                                                c.distance);
                             else
                                 add_pair<false>(s, o, q, tree_.point(c.match), normals, c.match,
                                                 c.distance);
                         }
                         partial[static_cast<std::size_t>(b)] = s;
                     },
                     {.threads = threads, .grain = 1});
        for (const auto& s : partial) add_sums(total, s);
    }
    // add_pair filled the upper triangle only.
    total.plane.ata.triangularView<Eigen::StrictlyLower>() = total.plane.ata.transpose();
    return total;
}

AlignmentQuality IcpWorkspace::evaluate(const Isometry3d& T, int threads) {
    AlignmentQuality q;
    if (valid_.empty() || tree_.size() == 0) return q;
    begin_pass(T, threads);
    const Isometry3f Tf = T.cast<float>();
    const auto n = static_cast<int64_t>(valid_.size());
    const int64_t blocks = (n + kBlock - 1) / kBlock;
    std::vector<double> sums(static_cast<std::size_t>(blocks), 0.0);
    std::vector<int> counts(static_cast<std::size_t>(blocks), 0);
    for_blocks(blocks, threads, [&](int64_t b) {
        const int64_t end = std::min(n, (b + 1) * kBlock);
        int hint = -1;
        int misses = 0;
        double sum = 0.0;  // locals: neighbouring blocks' slots share cache lines
        int count = 0;
        for (int64_t v = b * kBlock; v < end; ++v) {
            const int si = valid_[static_cast<std::size_t>(v)];
            const Eigen::Vector3f p = Tf * source_.positions[static_cast<std::size_t>(si)];
            float d2 = 0.0f;
            if (match_of(v, p, d2, hint, misses) < 0) continue;
            sum += static_cast<double>(d2);
            ++count;
        }
        sums[static_cast<std::size_t>(b)] = sum;
        block_misses_[static_cast<std::size_t>(b)] = misses;
        counts[static_cast<std::size_t>(b)] = count;
    });
    double total = 0.0;
    for (int64_t b = 0; b < blocks; ++b) {
        total += sums[static_cast<std::size_t>(b)];
        q.inliers += counts[static_cast<std::size_t>(b)];
    }
    q.fitness = static_cast<double>(q.inliers) / static_cast<double>(valid_.size());
    q.inlier_rmse = q.inliers > 0 ? std::sqrt(total / q.inliers) : 0.0;
    return q;
}

}  // namespace pointkit::detail
