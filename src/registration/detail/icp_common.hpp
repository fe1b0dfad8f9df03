// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The per-iteration work of ICP: nearest-neighbour correspondences (warm-started from the previous
// iteration's match), optional rejection, and the sums of the closed-form estimators, accumulated
// in fixed-size blocks added in order so that results do not depend on the thread count.

#include <bit>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "core/detail/scratch_allocator.hpp"
#include "pointkit/core/point_cloud.hpp"
#include "pointkit/registration/correspondence_rejection.hpp"
#include "pointkit/registration/icp.hpp"
#include "pointkit/registration/transformation_estimation.hpp"
#include "pointkit/search/kdtree.hpp"
#include "registration/detail/leaf_start_tree.hpp"
#include "registration/detail/match_grid.hpp"

namespace pointkit::detail {}  // namespace pointkit::detail

namespace pointkit {

/// IcpTarget's search structure.
struct IcpTarget::Search {
    explicit Search(const KdTree& kdtree) : tree(kdtree) {}
    detail::LeafStartTree tree;
};

}  // namespace pointkit

namespace pointkit::detail {

/// Sums of one ICP iteration.
struct IterationSums {
    CrossCovarianceSums cross;  ///< point-to-point
    PointToPlaneSums plane;     ///< point-to-plane
    double sum_sq_distance = 0.0;
    int count = 0;  ///< correspondences (after rejection)
};

class IcpWorkspace {
  public:
    /// `shared` (optional): a search structure built over `target_tree` (IcpTarget's), used
    /// instead of building one.
    IcpWorkspace(const PointCloud& source, const KdTree& target_tree, float max_distance,
                 const LeafStartTree* shared = nullptr);

    // Set by icp() before iterate().
    const PointCloud* target = nullptr;
    const KdTree* reciprocal_tree = nullptr;  ///< over the source, in its own frame
    IcpMethod method = IcpMethod::kPointToPoint;
    std::vector<CorrespondenceRejector> rejectors;

    /// Correspondences at pose T and the estimator sums (about T * source centroid).
    [[nodiscard]] IterationSums iterate(const Isometry3d& T, int threads);
    /// Number of finite source points.
    [[nodiscard]] std::size_t valid_count() const { return valid_.size(); }
    /// Fitness and inlier RMSE at pose T (no rejectors).
    [[nodiscard]] AlignmentQuality evaluate(const Isometry3d& T, int threads);

    /// The finite source points, in order: the indices v of match_of().
    [[nodiscard]] const ScratchVector<int>& valid() const { return valid_; }
    /// Builds the search tree (once, on `threads` threads: 0 = the default); call before
    /// match_of() runs on several threads.
    void prepare(int threads = 0);
    /// The nearest target point of valid source point v at q within the maximum distance (-1
    /// if none; the same point as KdTree::radius(q, r, ..., {.max_results = 1}) kept when
    /// d2 <= max_distance^2), first trying its cached match; updates its cache record. A search
    /// starts at the leaf of the point's previous match, else near the leaf of `hint` (a nearby
    /// source point's match; -1 = none), and sets `hint`. Threads may call it for different v.
    int match_of(int64_t v, const Eigen::Vector3f& q, float& d2, int& hint) {
        int misses = 0;
        return match_of(v, q, d2, hint, misses);
    }
    /// match_of(), counting in `misses` the calls whose cached match was not certified.
    int match_of(int64_t v, const Eigen::Vector3f& q, float& d2, int& hint, int& misses) {
        Cached& c = cache_[static_cast<std::size_t>(v)];
        if (c.previous >= 0) {
            // The candidate: the nearest of the point's `near` with the grid, else its match.
            float d = 0.0f;
            int k = -1;
            if (grid_) {
                k = nearest_of(near_[static_cast<std::size_t>(v)], q, d);
            } else {
                const float dx = q.x() - c.matched.x();
                const float dy = q.y() - c.matched.y();
                const float dz = q.z() - c.matched.z();
                d = dx * dx + dy * dy + dz * dz;
            }
            if (c.reach > 0.0f) {
                const float moved = (q - c.anchor).squaredNorm();
                // Every other target point was at least `reach` (less rounding) from the
                // anchor, so at least reach - |q - anchor| from q (triangle inequality): while
                // the candidate is closer than that it is still the nearest (tree's metric).
                if (moved < c.reach * c.reach && std::sqrt(d) + std::sqrt(moved) < c.reach) {
                    if (static_cast<double>(d) > max_sq_) return -1;
                    if (k >= 0) {
                        const MatchGrid::Near& near = near_[static_cast<std::size_t>(v)];
                        if (near.id[k] != c.previous) {
                            c.previous = near.id[k];
                            c.matched = Eigen::Vector3f(near.x[k], near.y[k], near.z[k]);
                        }
                    }
                    d2 = d;
                    hint = c.previous;
                    return c.previous;
                }
            }
            ++misses;
            // The candidate bounds the nearest distance: the grid scans the cells within (and
            // gathers a new `near`).
            if (grid_) return grid_match(v, q, d, d2, hint);
        } else if (c.reach > 0.0f) {
            // No target point was within `reach` of the anchor, so none is within the maximum
            // distance of q while |q - anchor| + maximum distance < reach.
            if (std::sqrt((q - c.anchor).squaredNorm()) + none_margin_ < c.reach) return -1;
        }
        return search_match(v, q, d2, hint);
    }

  private:
    /// The entry of `near` nearest to q (smallest (squared distance, index), the tree's metric)
    /// and its squared distance d.
    static int nearest_of(const MatchGrid::Near& near, const Eigen::Vector3f& q, float& d) {
#if defined(__SSE2__)
        const __m128 qx = _mm_set1_ps(q.x());
        const __m128 qy = _mm_set1_ps(q.y());
        const __m128 qz = _mm_set1_ps(q.z());
        const auto dist = [&](int j) {
            const __m128 dx = _mm_sub_ps(qx, _mm_load_ps(near.x + j));
            const __m128 dy = _mm_sub_ps(qy, _mm_load_ps(near.y + j));
            const __m128 dz = _mm_sub_ps(qz, _mm_load_ps(near.z + j));
            return _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)),
                              _mm_mul_ps(dz, dz));
        };
        static_assert(MatchGrid::Near::kSize == 8);
        const __m128 d0 = dist(0);
        const __m128 d1 = dist(4);
        __m128 m = _mm_min_ps(d0, d1);
        m = _mm_min_ps(m, _mm_shuffle_ps(m, m, 0x4E));  // lanes 2 3 0 1
        m = _mm_min_ps(m, _mm_shuffle_ps(m, m, 0xB1));  // lanes 1 0 3 2
        d = _mm_cvtss_f32(m);
        auto bits = static_cast<unsigned>(_mm_movemask_ps(_mm_cmpeq_ps(d0, m)) |
                                          (_mm_movemask_ps(_mm_cmpeq_ps(d1, m)) << 4));
        int k = std::countr_zero(bits | 0x100U);
        for (bits &= bits - 1U; bits != 0; bits &= bits - 1U) {
            const int j = std::countr_zero(bits);
            if (near.id[j] < near.id[k]) k = j;
        }
        return k & 7;
#else
        int k = 0;
        d = std::numeric_limits<float>::infinity();
        for (int j = 0; j < MatchGrid::Near::kSize; ++j) {
            const float dx = q.x() - near.x[j];
            const float dy = q.y() - near.y[j];
            const float dz = q.z() - near.z[j];
            const float dj = dx * dx + dy * dy + dz * dz;
            if (dj < d || (dj == d && near.id[j] < near.id[k])) {
                d = dj;
                k = j;
            }
        }
        return k;
#endif
    }
    /// match_of() when the cached match is not certified: searches and updates the record.
    int search_match(int64_t v, const Eigen::Vector3f& q, float& d2, int& hint);
    /// match_of() when the previous match, at squared distance `bound2`, is not certified: the
    /// grid's answer (or a search when the ball spans too many cells); updates the record.
    int grid_match(int64_t v, const Eigen::Vector3f& q, float bound2, float& d2, int& hint);
    /// Called at the start of each pass over the source (iterate(), evaluate()) at pose T:
    /// builds the grid when the steps between passes shrink slowly.
    void begin_pass(const Isometry3d& T, int threads);

    const PointCloud& source_;
    const KdTree& tree_;
    float max_distance_;
    double max_sq_;
    // The large buffers come from the scratch cache (core/detail/scratch_allocator.hpp): a
    // workspace per call, and repeated calls would otherwise page-fault them in each time.
    ScratchVector<int> valid_;  // finite source points
    // Per valid point, one record (its fields are read together): `previous` is its last match
    // (-1 = none), `matched` that target point's position and, when reach > 0, `anchor` the
    // source point's position when previous was found with every other target point at least
    // `reach` from it: while |q - matched| + |q - anchor| < reach, previous is still the
    // nearest neighbour of q (triangle inequality), so the search is skipped.
    struct Cached {
        Eigen::Vector3f anchor;
        float reach = -1.0f;
        Eigen::Vector3f matched;
        int previous = -1;
    };
    ScratchVector<Cached> cache_;
    // With the grid, per valid point with a record: the target points nearest to its anchor
    // (only `previous` after a k-d tree search); `reach` holds for every other target point.
    ScratchVector<MatchGrid::Near> near_;
    float grid_extra_ = 0.0f;  // how far beyond the nearest distance the grid gathers `near`
    Eigen::Vector3d centroid_ = Eigen::Vector3d::Zero();  // of the valid source points
    // Built on the first iterate() or evaluate(): every search runs on it, started at a leaf
    // near the answer.
    std::optional<LeafStartTree> own_search_;
    const LeafStartTree* search_ = nullptr;  // own_search_ or the shared one
    bool prepared_ = false;
    int passes_ = 0;                                 // begin_pass() calls
    Isometry3d last_pose_ = Isometry3d::Identity();  // of the last pass
    double last_step_ = -1.0;                        // displacement bound of the last pass
    double radius_ = 0.0;            // of the valid source points about their centroid
    std::vector<int> block_misses_;  // per block of the last pass: match_of() misses
    // From the second pass on: the nearest point of a query with a previous match.
    std::optional<MatchGrid> grid_;
    float search_r2_ = 0.0f;    // squared search radius: the maximum distance, widened
    float none_r2_ = 0.0f;      // squared search radius of a point without a match
    float none_margin_ = 0.0f;  // the maximum distance, widened for rounding
};

}  // namespace pointkit::detail
