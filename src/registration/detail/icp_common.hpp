// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The per-iteration work of ICP: nearest-neighbour correspondences (warm-started from the previous
// iteration's match), optional rejection, and the sums of the closed-form estimators, accumulated
// in fixed-size blocks added in order so that results do not depend on the thread count.

#include <cmath>
#include <memory>
#include <optional>
#include <vector>

#include "core/detail/scratch_allocator.hpp"
#include "pointkit/core/point_cloud.hpp"
#include "pointkit/registration/correspondence_rejection.hpp"
#include "pointkit/registration/icp.hpp"
#include "pointkit/registration/transformation_estimation.hpp"
#include "pointkit/search/kdtree.hpp"
#include "registration/detail/leaf_start_tree.hpp"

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
        const Cached& c = cache_[static_cast<std::size_t>(v)];
        if (c.previous >= 0 && c.reach > 0.0f) {
            const float moved = (q - c.anchor).squaredNorm();
            if (moved < c.reach * c.reach) {
                // Every other target point was at least `reach` (less rounding) from the
                // anchor, so at least reach - |q - anchor| from q (triangle inequality): while
                // the match is closer than that it is still the nearest (tree's metric).
                const Eigen::Vector3f& p = c.matched;
                const float dx = q.x() - p.x();
                const float dy = q.y() - p.y();
                const float dz = q.z() - p.z();
                const float d = dx * dx + dy * dy + dz * dz;
                if (std::sqrt(d) + std::sqrt(moved) < c.reach) {
                    if (static_cast<double>(d) > max_sq_) return -1;
                    d2 = d;
                    hint = c.previous;
                    return c.previous;
                }
            }
        }
        return search_match(v, q, d2, hint);
    }

  private:
    /// match_of() when the cached match is not certified: searches and updates the record.
    int search_match(int64_t v, const Eigen::Vector3f& q, float& d2, int& hint);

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
    Eigen::Vector3d centroid_ = Eigen::Vector3d::Zero();  // of the valid source points
    // Built on the first iterate() or evaluate(): every search runs on it, started at a leaf
    // near the answer.
    std::optional<LeafStartTree> own_search_;
    const LeafStartTree* search_ = nullptr;  // own_search_ or the shared one
    bool prepared_ = false;
    float search_r2_ = 0.0f;  // squared search radius: the maximum distance, widened
};

}  // namespace pointkit::detail
