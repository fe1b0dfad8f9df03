// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The nearest target point of an ICP query that already has a candidate nearby: a uniform grid
// over the target, scanned over the cells that the ball about the query through the candidate
// (plus a margin) overlaps, which also gathers the target points nearest to the query. In a slow
// point-to-point slide most queries are within a fraction of the point spacing of their
// previous candidates, so a few cells (a few dozen points) hold every point that can be closer,
// and the gathered points let the next iterations certify the answer without a search.
//
// The answer is exact: the point with the smallest (squared distance, index), distances summed
// in float as nanoflann's metric ((dx^2 + dy^2) + dz^2), the same point LeafStartTree::nearest
// and KdTree::radius(q, r, ..., {.max_results = 1}) return. The cell of a coordinate is a
// monotone function of it, computed the same way when points are binned and when a ball's
// cell range is taken, so every point whose float distance is within the ball is scanned.

#include <cstdint>

#include <Eigen/Core>

#include "core/detail/scratch_allocator.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit::detail {

class MatchGrid {
  public:
    /// Over the finite points of `tree` (indices are the tree's original indices); the cell side
    /// follows the point spacing. Only speed depends on it.
    explicit MatchGrid(const KdTree& tree);

    /// The nearest points of a query, for the certificate of later queries nearby: unused
    /// entries have coordinates +inf (any finite query is infinitely far from them).
    struct Near {
        static constexpr int kSize = 8;
        alignas(16) float x[kSize];
        float y[kSize];
        float z[kSize];
        int id[kSize];
        /// Only `p` (index id), as a k-d tree search finds it.
        void set_one(int i, const Eigen::Vector3f& p);
    };

    /// Result of nearest().
    struct Hit {
        int id = -1;      ///< nearest point
        float d2 = 0.0f;  ///< its squared distance
        /// A lower bound on the squared distance of every point not in `near`.
        float second = 0.0f;
        /// Position of `id` (the tree's copy, as KdTree::point).
        Eigen::Vector3f position = Eigen::Vector3f::Zero();
    };

    /// The nearest point of finite `q`, given that some point lies at squared distance <= `bound2`
    /// (the float metric), and in `near` the Near::kSize nearest of the points within about
    /// `extra` beyond that distance (fewer if there are fewer; `near` holds the nearest). False
    /// (and `hit`, `near` untouched) when the ball of that radius spans more cells or points
    /// than a k-d tree search costs: the caller searches instead.
    bool nearest(const Eigen::Vector3f& q, float bound2, float extra, Hit& hit, Near& near) const;

    /// The side of a cell.
    [[nodiscard]] float side() const { return side_; }
    [[nodiscard]] bool empty() const { return ids_.empty(); }

  private:
    /// Cell coordinate along axis a of coordinate x (clamped to the grid): monotone in x.
    [[nodiscard]] int cell_of(float x, int a) const {
        const float c = (x - origin_[a]) * inv_side_;
        const float top = static_cast<float>(dims_[a] - 1);
        return static_cast<int>(c < 0.0f ? 0.0f : (c > top ? top : c));
    }

    float origin_[3] = {0.0f, 0.0f, 0.0f};
    float side_ = 1.0f;
    float inv_side_ = 1.0f;
    int dims_[3] = {0, 0, 0};
    ScratchVector<int> start_;           // cell (x fastest) -> first slot; one past the end last
    ScratchVector<float> xs_, ys_, zs_;  // the points in cell order (slots), by coordinate
    ScratchVector<int> ids_;             // slot -> original index
};

}  // namespace pointkit::detail
