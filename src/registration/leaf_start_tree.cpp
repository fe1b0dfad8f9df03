// SPDX-License-Identifier: BSD-3-Clause
#include "registration/detail/leaf_start_tree.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <utility>

#include "pointkit/core/parallel.hpp"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace pointkit::detail {

namespace {

/// Points per leaf at most (splits at the median, so leaves hold kLeafSize / 2 to kLeafSize).
/// With the vectorised leaf scan, 32 beats 16 (fewer levels to walk, the search ball more often
/// inside the start leaf) and ties with 48: 7% less ICP time on the milk scene.
constexpr int kLeafSize = 32;
/// Deeper than any tree over int-indexed points (median splits: depth <= 31).
constexpr int kStackSize = 64;

/// Squared float distance from q to a box, summed in the order of the point metric: it is <=
/// the computed squared distance of every point in the box (rounding is monotone).
inline float box_distance(const float* lo, const float* hi, const Eigen::Vector3f& q) {
    float d = 0.0f;
    for (int a = 0; a < 3; ++a) {
        float e = 0.0f;
        if (q[a] < lo[a]) {
            e = lo[a] - q[a];
        } else if (q[a] > hi[a]) {
            e = q[a] - hi[a];
        }
        d += e * e;
    }
    return d;
}

/// A lower bound on the computed squared distance from q to every point outside the box (0
/// when q is outside it): the node's box lies inside its cell, so such a point is beyond one of
/// the faces.
inline float face_distance(const float* lo, const float* hi, const Eigen::Vector3f& q) {
    float d = std::numeric_limits<float>::infinity();
    for (int a = 0; a < 3; ++a) {
        const float below = q[a] - lo[a];
        const float above = hi[a] - q[a];
        if (!(below > 0.0f && above > 0.0f)) return 0.0f;
        d = std::min(d, std::min(below * below, above * above));
    }
    return d;
}

}  // namespace

namespace {

/// Nodes of at most this many points are split by std::nth_element directly; larger ones are
/// narrowed to one bucket of a histogram first.
constexpr int kDirectSelect = 64;

/// Nodes of the subtree over m points (median splits down to kLeafSize): depends on m only, so
/// every subtree's node range is known before it is built.
int subtree_nodes(int m, std::vector<std::pair<int, int>>& memo) {
    if (m <= kLeafSize) return 1;
    for (const auto& [size, nodes] : memo)
        if (size == m) return nodes;
    const int nodes = 1 + subtree_nodes(m / 2, memo) + subtree_nodes(m - m / 2, memo);
    memo.emplace_back(m, nodes);
    return nodes;
}

/// The order of the median split along `axis`: by coordinate, ties by index. A strict total
/// order (indices are unique), so the points of every node do not depend on how they were
/// partitioned.
struct AxisLess {
    int axis;
    bool operator()(const LeafStartTree::BuildPoint& a, const LeafStartTree::BuildPoint& b) const {
        const float ca = a.c[axis];
        const float cb = b.c[axis];
        return ca < cb || (ca == cb && a.id < b.id);
    }
};

/// Writes the m points of `src` to `dst` with the m / 2 first in AxisLess order in front (and
/// the median at dst[m / 2]). The coordinates lie in [lo, hi]. A histogram of the coordinate
/// over equal-width buckets (monotone in the coordinate, so every point of a lower bucket
/// precedes every point of a higher one) finds the bucket holding the median; one pass scatters
/// the points below, in and above that bucket, and std::nth_element orders the bucket alone.
/// Two passes over the points instead of std::nth_element's unpredictable branches.
void select_half(const LeafStartTree::BuildPoint* src, LeafStartTree::BuildPoint* dst, int m,
                 int axis, float lo, float hi) {
    const int half = m / 2;
    const AxisLess less{axis};
    const int buckets =
        std::clamp(static_cast<int>(std::bit_ceil(static_cast<unsigned>(m)) / 8), 32, 4096);
    const float scale = static_cast<float>(buckets) / (hi - lo);
    if (m <= kDirectSelect || !(hi > lo) || !std::isfinite(scale)) {
        std::copy(src, src + m, dst);
        std::nth_element(dst, dst + half, dst + m, less);
        return;
    }
    const auto bucket_of = [&](const LeafStartTree::BuildPoint& p) {
        return std::min(static_cast<int>((p.c[axis] - lo) * scale), buckets - 1);
    };
    // Four interleaved histograms: neighbouring points often share a bucket, and one counter
    // incremented by consecutive points would wait on its own store.
    thread_local std::vector<int> counts;
    counts.assign(4 * static_cast<std::size_t>(buckets), 0);
    int* c0 = counts.data();
    int* c1 = c0 + buckets;
    int* c2 = c1 + buckets;
    int* c3 = c2 + buckets;
    int k = 0;
    for (; k + 4 <= m; k += 4) {
        ++c0[bucket_of(src[k])];
        ++c1[bucket_of(src[k + 1])];
        ++c2[bucket_of(src[k + 2])];
        ++c3[bucket_of(src[k + 3])];
    }
    for (; k < m; ++k) ++c0[bucket_of(src[k])];
    const auto count = [&](int b) { return c0[b] + c1[b] + c2[b] + c3[b]; };
    int median_bucket = 0;
    int below = 0;
    while (below + count(median_bucket) <= half) below += count(median_bucket++);
    const int in_bucket = count(median_bucket);
    // The three destinations in registers (selects, no stores to a cursor table).
    int low = 0;
    int mid = below;
    int high = below + in_bucket;
    for (k = 0; k < m; ++k) {
        const int b = bucket_of(src[k]);
        const bool is_low = b < median_bucket;
        const bool is_high = b > median_bucket;
        dst[is_low ? low : (is_high ? high : mid)] = src[k];
        low += static_cast<int>(is_low);
        high += static_cast<int>(is_high);
        mid += static_cast<int>(!is_low && !is_high);
    }
    std::nth_element(dst + below, dst + half, dst + below + in_bucket, less);
}

}  // namespace

LeafStartTree::LeafStartTree(const KdTree& tree, int threads) {
    const std::size_t n = tree.source_size();
    slot_of_.assign(n, -1);
    BuildBuffer points;
    points.reserve(tree.size());
    for (std::size_t i = 0; i < n; ++i) {
        const int id = static_cast<int>(i);
        if (!tree.contains(id)) continue;
        const Eigen::Vector3f& p = tree.point(id);
        points.push_back({{p.x(), p.y(), p.z()}, id});
    }
    if (points.empty()) return;
    const int size = static_cast<int>(points.size());
    BuildBuffer other(points.size());
    std::vector<std::pair<int, int>> memo;
    nodes_.resize(static_cast<std::size_t>(subtree_nodes(size, memo)));
    // Leaf scans read the coordinates as three arrays (the distances vectorise).
    // Padded by one leaf: a leaf scan may read kLeafSize coordinates from any leaf's start.
    xs_.assign(points.size() + kLeafSize, 0.0f);
    ys_.assign(points.size() + kLeafSize, 0.0f);
    zs_.assign(points.size() + kLeafSize, 0.0f);
    ids_.resize(points.size());
    leaf_of_slot_.resize(points.size());
    // The top levels on this thread, down to enough subtrees for the threads, then those
    // subtrees in parallel. Every node's points, number and place depend on the points only,
    // so the tree is the same at any thread count.
    std::vector<Subtree> pending{{0, -1, 1, 0, size, false}};
    const int workers = resolve_threads(threads);
    if (workers > 1 && size >= 8192) {
        for (int level = 0; level < 3; ++level) {
            std::vector<Subtree> next;
            for (const Subtree& t : pending) {
                BuildPoint* src = t.in_other ? other.data() : points.data();
                BuildPoint* dst = t.in_other ? points.data() : other.data();
                if (!split(t, src, dst)) continue;  // a leaf: stored
                const Node& node = nodes_[static_cast<std::size_t>(t.self)];
                const int mid = t.begin + (t.end - t.begin) / 2;
                const int left_nodes = subtree_nodes(mid - t.begin, memo);
                next.push_back({node.child, t.self, t.next + 2, t.begin, mid, !t.in_other});
                next.push_back(
                    {node.child + 1, t.self, t.next + 1 + left_nodes, mid, t.end, !t.in_other});
            }
            pending = std::move(next);
        }
    }
    parallel_for(0, static_cast<int64_t>(pending.size()),
                 [&](int64_t k) {
                     std::vector<std::pair<int, int>> local = memo;
                     build(pending[static_cast<std::size_t>(k)], points.data(), other.data(),
                           local);
                 },
                 {.threads = workers, .grain = 1});
    // Cells: the root's is all of space; a child's is its parent's cut at the split plane.
    // Parents precede their children.
    cells_.resize(nodes_.size());
    for (int a = 0; a < 3; ++a) {
        cells_[0].lo[a] = -std::numeric_limits<float>::infinity();
        cells_[0].hi[a] = std::numeric_limits<float>::infinity();
    }
    for (std::size_t k = 0; k < nodes_.size(); ++k) {
        const Node& node = nodes_[k];
        if (node.child < 0) continue;
        Cell left = cells_[k];
        Cell right = cells_[k];
        left.hi[node.axis] = node.split;
        right.lo[node.axis] = node.split;
        cells_[static_cast<std::size_t>(node.child)] = left;
        cells_[static_cast<std::size_t>(node.child) + 1] = right;
    }
    // After the parallel part: written by index, from two threads they would share cache lines.
    for (std::size_t k = 0; k < ids_.size(); ++k)
        slot_of_[static_cast<std::size_t>(ids_[k])] = static_cast<int>(k);
}

bool LeafStartTree::split(const Subtree& t, const BuildPoint* src, BuildPoint* dst) {
    Node& node = nodes_[static_cast<std::size_t>(t.self)];
    node.begin = t.begin;
    node.end = t.end;
    node.parent = t.parent;
    node.child = -1;
    node.axis = 0;
    node.split = 0.0f;
    // The box in registers (node may alias nothing, but the compiler cannot tell).
    float lo[3] = {std::numeric_limits<float>::infinity(), std::numeric_limits<float>::infinity(),
                   std::numeric_limits<float>::infinity()};
    float hi[3] = {-lo[0], -lo[1], -lo[2]};
#if defined(__SSE2__)
    __m128 lo4 = _mm_set1_ps(lo[0]);
    __m128 hi4 = _mm_set1_ps(hi[0]);
    for (int s = t.begin; s < t.end; ++s) {
        // The fourth lane (the index's bits) is ignored.
        const __m128 v = _mm_loadu_ps(src[s].c);
        lo4 = _mm_min_ps(lo4, v);
        hi4 = _mm_max_ps(hi4, v);
    }
    float lanes[4];
    _mm_storeu_ps(lanes, lo4);
    std::copy(lanes, lanes + 3, lo);
    _mm_storeu_ps(lanes, hi4);
    std::copy(lanes, lanes + 3, hi);
#else
    for (int s = t.begin; s < t.end; ++s) {
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::min(lo[a], src[s].c[a]);
            hi[a] = std::max(hi[a], src[s].c[a]);
        }
    }
#endif
    for (int a = 0; a < 3; ++a) {
        node.lo[a] = lo[a];
        node.hi[a] = hi[a];
    }
    if (t.end - t.begin <= kLeafSize) {
        for (int s = t.begin; s < t.end; ++s) {
            const BuildPoint& p = src[s];
            const auto k = static_cast<std::size_t>(s);
            xs_[k] = p.c[0];
            ys_[k] = p.c[1];
            zs_[k] = p.c[2];
            ids_[k] = p.id;
            leaf_of_slot_[k] = t.self;
        }
        return false;
    }
    // Median split along the widest extent of the box.
    int axis = 0;
    for (int a = 1; a < 3; ++a)
        if (node.hi[a] - node.lo[a] > node.hi[axis] - node.lo[axis]) axis = a;
    const int mid = t.begin + (t.end - t.begin) / 2;
    select_half(src + t.begin, dst + t.begin, t.end - t.begin, axis, node.lo[axis], node.hi[axis]);
    node.axis = axis;
    node.split = dst[mid].c[axis];
    node.child = t.next;
    return true;
}

void LeafStartTree::build(const Subtree& t, BuildPoint* points, BuildPoint* other,
                          std::vector<std::pair<int, int>>& memo) {
    BuildPoint* src = t.in_other ? other : points;
    BuildPoint* dst = t.in_other ? points : other;
    if (!split(t, src, dst)) return;
    const int child = nodes_[static_cast<std::size_t>(t.self)].child;
    const int mid = t.begin + (t.end - t.begin) / 2;
    const int left_nodes = subtree_nodes(mid - t.begin, memo);
    build({child, t.self, t.next + 2, t.begin, mid, !t.in_other}, points, other, memo);
    build({child + 1, t.self, t.next + 1 + left_nodes, mid, t.end, !t.in_other}, points, other,
          memo);
}

int LeafStartTree::leaf_near(int leaf, const Eigen::Vector3f& p) const {
    int n = leaf;
    const auto holds = [&](int k) {
        const Cell& c = cells_[static_cast<std::size_t>(k)];
        return c.lo[0] <= p.x() && p.x() <= c.hi[0] && c.lo[1] <= p.y() && p.y() <= c.hi[1] &&
               c.lo[2] <= p.z() && p.z() <= c.hi[2];
    };
    while (nodes_[static_cast<std::size_t>(n)].parent >= 0 && !holds(n))
        n = nodes_[static_cast<std::size_t>(n)].parent;
    while (nodes_[static_cast<std::size_t>(n)].child >= 0) {
        const Node& node = nodes_[static_cast<std::size_t>(n)];
        n = node.child + (p[node.axis] < node.split ? 0 : 1);
    }
    return n;
}

int LeafStartTree::descend(const Eigen::Vector3f& q) const {
    int n = 0;
    while (nodes_[static_cast<std::size_t>(n)].child >= 0) {
        const Node& node = nodes_[static_cast<std::size_t>(n)];
        n = node.child + (q[node.axis] < node.split ? 0 : 1);
    }
    return n;
}

template <typename Set>
void LeafStartTree::search(const Eigen::Vector3f& q, int start, Set& set) const {
    const auto scan = [&](int leaf) {
        const Node& node = nodes_[static_cast<std::size_t>(leaf)];
        const auto b = static_cast<std::size_t>(node.begin);
        const int count = node.end - node.begin;
        const float* x = xs_.data() + b;
        const float* y = ys_.data() + b;
        const float* z = zs_.data() + b;
        float d[kLeafSize];
        float leaf_best = 0.0f;
        float leaf_second = 0.0f;
#if defined(__SSE2__)
        // Four lanes of (smallest, second smallest) over the leaf, merged below: the second
        // smallest of a union is the smaller of the larger minimum and both second smallest.
        // The coordinate arrays are padded by kLeafSize, so reading a full leaf stays in bounds;
        // the lanes past `count` are +inf. Same float operations, in the same order, as the
        // scalar metric.
        const __m128 inf = _mm_set1_ps(std::numeric_limits<float>::infinity());
        const __m128 qx = _mm_set1_ps(q.x());
        const __m128 qy = _mm_set1_ps(q.y());
        const __m128 qz = _mm_set1_ps(q.z());
        const __m128i n = _mm_set1_epi32(count);
        __m128 m1 = inf;
        __m128 m2 = inf;
        for (int j = 0; j < kLeafSize; j += 4) {
            const __m128 dx = _mm_sub_ps(qx, _mm_loadu_ps(x + j));
            const __m128 dy = _mm_sub_ps(qy, _mm_loadu_ps(y + j));
            const __m128 dz = _mm_sub_ps(qz, _mm_loadu_ps(z + j));
            __m128 dd =
                _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)), _mm_mul_ps(dz, dz));
            const __m128 inside =
                _mm_castsi128_ps(_mm_cmplt_epi32(_mm_setr_epi32(j, j + 1, j + 2, j + 3), n));
            dd = _mm_or_ps(_mm_and_ps(inside, dd), _mm_andnot_ps(inside, inf));
            _mm_storeu_ps(d + j, dd);
            m2 = _mm_min_ps(m2, _mm_max_ps(m1, dd));
            m1 = _mm_min_ps(m1, dd);
        }
        const auto merge = [&](__m128 o1, __m128 o2) {
            m2 = _mm_min_ps(_mm_max_ps(m1, o1), _mm_min_ps(m2, o2));
            m1 = _mm_min_ps(m1, o1);
        };
        merge(_mm_shuffle_ps(m1, m1, 0x4E), _mm_shuffle_ps(m2, m2, 0x4E));  // lanes 2 3 0 1
        merge(_mm_shuffle_ps(m1, m1, 0xB1), _mm_shuffle_ps(m2, m2, 0xB1));  // lanes 1 0 3 2
        leaf_best = _mm_cvtss_f32(m1);
        leaf_second = _mm_cvtss_f32(m2);
        // The points at the smallest distance (one, but for exact ties), by bit.
        uint64_t at_best = 0;
        const __m128 best4 = _mm_shuffle_ps(m1, m1, 0);
        for (int j = 0; j < kLeafSize; j += 4)
            at_best |=
                static_cast<uint64_t>(_mm_movemask_ps(_mm_cmpeq_ps(_mm_loadu_ps(d + j), best4)))
                << j;
        at_best &= (uint64_t{1} << count) - 1U;
        const int* id = ids_.data() + b;
        int leaf_id = std::numeric_limits<int>::max();
        int leaf_slot = -1;
        for (; at_best != 0; at_best &= at_best - 1U) {
            const int j = std::countr_zero(at_best);
            if (id[j] < leaf_id) {
                leaf_id = id[j];
                leaf_slot = node.begin + j;
            }
        }
#else
        const float qx = q.x(), qy = q.y(), qz = q.z();
        leaf_best = leaf_second = std::numeric_limits<float>::infinity();
        for (int j = 0; j < count; ++j) {
            const float dx = qx - x[j];
            const float dy = qy - y[j];
            const float dz = qz - z[j];
            d[j] = dx * dx + dy * dy + dz * dz;
            leaf_second = std::min(leaf_second, std::max(leaf_best, d[j]));
            leaf_best = std::min(leaf_best, d[j]);
        }
        const int* id = ids_.data() + b;
        int leaf_id = std::numeric_limits<int>::max();
        int leaf_slot = -1;
        for (int j = 0; j < count; ++j) {
            if (d[j] == leaf_best && id[j] < leaf_id) {
                leaf_id = id[j];
                leaf_slot = node.begin + j;
            }
        }
#endif
        set.add_leaf(leaf_best, leaf_id, leaf_slot, leaf_second);
    };
    // Depth first below `root`, nearer child first; a box farther than the set's bound holds no
    // point the set would take.
    const auto visit = [&](int root, float root_distance) {
        int stack[kStackSize];
        float bound[kStackSize];
        int top = 0;
        stack[top] = root;
        bound[top] = root_distance;
        ++top;
        while (top > 0) {
            --top;
            if (bound[top] > set.bound()) {
                set.skip(bound[top]);
                continue;
            }
            const Node& node = nodes_[static_cast<std::size_t>(stack[top])];
            if (node.child < 0) {
                scan(stack[top]);
                continue;
            }
            int a = node.child;
            int b = a + 1;
            float da = box_distance(nodes_[static_cast<std::size_t>(a)].lo,
                                    nodes_[static_cast<std::size_t>(a)].hi, q);
            float db = box_distance(nodes_[static_cast<std::size_t>(b)].lo,
                                    nodes_[static_cast<std::size_t>(b)].hi, q);
            if (db < da) {
                std::swap(a, b);
                std::swap(da, db);
            }
            if (db <= set.bound()) {
                stack[top] = b;
                bound[top] = db;
                ++top;
            } else {
                set.skip(db);
            }
            if (da <= set.bound()) {
                stack[top] = a;
                bound[top] = da;
                ++top;
            } else {
                set.skip(da);
            }
        }
    };
    const int leaf = start >= 0 ? start : descend(q);
    scan(leaf);
    // Up to the root: each sibling subtree that may hold a point within the bound. Once the
    // ball of that radius about q lies inside the current subtree's box, nothing outside it
    // can be closer.
    for (int n = leaf; nodes_[static_cast<std::size_t>(n)].parent >= 0;) {
        const Node& node = nodes_[static_cast<std::size_t>(n)];
        const Cell& cell = cells_[static_cast<std::size_t>(n)];
        const float face = face_distance(cell.lo, cell.hi, q);
        if (face > set.bound()) {
            set.skip(face);
            break;
        }
        const int parent = node.parent;
        const int first = nodes_[static_cast<std::size_t>(parent)].child;
        const int sibling = n == first ? first + 1 : first;
        const Node& other = nodes_[static_cast<std::size_t>(sibling)];
        const float d = box_distance(other.lo, other.hi, q);
        if (d <= set.bound()) {
            visit(sibling, d);
        } else {
            set.skip(d);
        }
        n = parent;
    }
}

namespace {

/// The smallest (squared distance, index) below r2, pruning at the best distance, and a lower
/// bound on the squared distance of every other point: the smallest among the other points
/// scanned, and the box or face distance of everything skipped (r2 when nothing is closer).
struct NearestSet {
    float best;
    float second;
    int best_id = -1;
    int best_slot = -1;
    explicit NearestSet(float r2) : best(r2), second(r2) {}
    /// Subtrees farther than this are skipped (a point at exactly `best` may have a smaller
    /// index, so equality is visited).
    [[nodiscard]] float bound() const { return best; }
    void skip(float d) { second = std::min(second, d); }
    /// The points of one leaf, given by their smallest squared distance, the smallest index at
    /// that distance and the smallest distance of every other point of the leaf: the same best
    /// and second as adding the points one at a time. (Updating the set point by point, through
    /// memory, was a quarter of the search.)
    void add_leaf(float leaf_best, int leaf_id, int leaf_slot, float leaf_second) {
        if (leaf_best < best || (leaf_best == best && best_id >= 0 && leaf_id < best_id)) {
            if (best_id >= 0) second = std::min(second, best);
            second = std::min(second, leaf_second);
            best = leaf_best;
            best_id = leaf_id;
            best_slot = leaf_slot;
        } else {
            second = std::min(second, leaf_best);
        }
    }
};

}  // namespace

LeafStartTree::Hit LeafStartTree::nearest(const Eigen::Vector3f& q, float r2, int start) const {
    Hit hit;
    if (ids_.empty()) return hit;
    NearestSet set(r2);
    search(q, start, set);
    hit.id = set.best_id;
    hit.d2 = set.best;
    hit.second = set.second;
    if (set.best_slot >= 0) {
        const auto k = static_cast<std::size_t>(set.best_slot);
        hit.position = Eigen::Vector3f(xs_[k], ys_[k], zs_[k]);
    }
    return hit;
}

}  // namespace pointkit::detail
