// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Nearest-neighbour search that starts at a leaf instead of the root: a k-d tree over the
// target whose search scans a given leaf first (where the answer probably is: the leaf of the
// query's previous match, or of its neighbour's match) and then walks up to the root, visiting
// each sibling subtree only when its bounding box can hold a closer point. This is the
// "cached k-d tree" of Nüchter, Lingemann, Hertzberg ("Cached k-d tree search for ICP
// algorithms", 3DIM 2007): an ICP query moves little between iterations, so the search touches
// a few leaves near the start instead of descending from the root and backtracking.
//
// The answer is exact and does not depend on the start leaf: the point with the smallest
// (squared distance, index), distances summed in float as nanoflann's metric
// ((dx^2 + dy^2) + dz^2), so the same point KdTree::radius(q, r, ..., {.max_results = 1})
// returns. A subtree is skipped only when the float distance to its box, summed in the same
// order, exceeds the bound; rounding is monotone, so no point inside can be closer.

#include <cstdint>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "core/detail/scratch_allocator.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit::detail {

/// How a leaf is scanned: kAuto picks AVX2 (eight points at a time) when the CPU has it, else
/// SSE2 (four); the others force a path, for tests (every path gives the same bits; kAvx2 is
/// kSse2 unless LeafStartTree::avx2_available()).
enum class LeafScanPath { kAuto, kSse2, kAvx2 };

class LeafStartTree {
  public:
    /// Over the finite points of `tree` (indices are the tree's original indices), built on
    /// `threads` threads (0 = the default); the tree is the same at any thread count.
    explicit LeafStartTree(const KdTree& tree, int threads = 0,
                           LeafScanPath path = LeafScanPath::kAuto);
    /// Whether this build and CPU can run the AVX2 leaf scan (checked once).
    [[nodiscard]] static bool avx2_available();

    /// A point while the tree is built.
    struct BuildPoint {
        float c[3];
        int id;
    };
    /// The build's two point buffers (in the scratch cache, as the members).
    using BuildBuffer = ScratchVector<BuildPoint>;

    /// Result of nearest().
    struct Hit {
        int id = -1;      ///< nearest point, -1 when none has d2 < r2
        float d2 = 0.0f;  ///< its squared distance
        /// A lower bound on the squared distance of every other point (<= r2).
        float second = 0.0f;
        /// Position of `id` (the tree's copy, as KdTree::point), when id >= 0.
        Eigen::Vector3f position = Eigen::Vector3f::Zero();
    };

    /// The nearest point of `q` among those with squared distance < `r2`, and a lower bound on
    /// the squared distance of every other point (the closest other point scanned, or the
    /// distance of a box that was skipped). The search starts at leaf `start` (leaf_of() of a
    /// point, or -1 to descend from the root). `q` must be finite.
    [[nodiscard]] Hit nearest(const Eigen::Vector3f& q, float r2, int start) const;

    /// Leaf holding original point `id` (which must be in the tree).
    [[nodiscard]] int leaf_of(int id) const {
        return leaf_of_slot_[static_cast<std::size_t>(slot_of_[static_cast<std::size_t>(id)])];
    }
    [[nodiscard]] bool empty() const { return ids_.empty(); }
    /// The leaf whose cell holds `p`, found from leaf `leaf` (up to the first ancestor whose
    /// cell holds p, then down): near `leaf` when p is, cheaper than a descent from the root.
    [[nodiscard]] int leaf_near(int leaf, const Eigen::Vector3f& p) const;

  private:
    struct Node {
        float lo[4], hi[4];  // bounding box of the node's points (x, y, z; the fourth 0)
        int begin, end;      // slots
        int parent;          // -1 at the root
        int child;           // first child (the second is child + 1); -1 for a leaf
        int axis;            // split axis of an inner node
        float split;         // left points have coordinate <= split, right ones >= split
    };

    /// A subtree to build: node `self` over slots [begin, end), its descendants numbered from
    /// `next`; its points are in the build's second buffer when `in_other`.
    struct Subtree {
        int self, parent, next, begin, end;
        bool in_other;
    };
    /// Fills node t.self; for an inner node, writes its points to `dst` split at the median and
    /// returns true; for a leaf, stores its points in the slots and returns false.
    bool split(const Subtree& t, const BuildPoint* src, BuildPoint* dst);
    void build(const Subtree& t, BuildPoint* points, BuildPoint* other,
               std::vector<std::pair<int, int>>& memo);
    [[nodiscard]] int descend(const Eigen::Vector3f& q) const;
    template <typename Set>
    void search(const Eigen::Vector3f& q, int start, Set& set) const;

    // The buffers come from the scratch cache (core/detail/scratch_allocator.hpp): ICP builds
    // a tree per call, and repeated calls would otherwise page-fault them in each time.
    ScratchVector<float> xs_, ys_, zs_;  // the points in leaf order (slots), by coordinate
    ScratchVector<int> ids_;             // slot -> original index
    ScratchVector<Node> nodes_;
    /// The region of space a node stands for: its parent's cut at the parent's split plane
    /// (its points lie inside; every point outside the node lies beyond one of its faces).
    /// Four floats per corner for SSE loads, the fourth -inf and +inf.
    struct Cell {
        float lo[4], hi[4];
    };
    ScratchVector<Cell> cells_;
    ScratchVector<int> slot_of_;       // original index -> slot (-1 when not in the tree)
    ScratchVector<int> leaf_of_slot_;  // slot -> leaf node
    bool avx2_ = false;                // leaf scans with eight lanes
};

}  // namespace pointkit::detail
