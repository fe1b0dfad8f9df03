// SPDX-License-Identifier: BSD-3-Clause
#include "registration/detail/leaf_start_tree.hpp"

#include <algorithm>
#include <bit>
#include <limits>
#include <utility>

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

LeafStartTree::LeafStartTree(const KdTree& tree) {
    const std::size_t n = tree.source_size();
    slot_of_.assign(n, -1);
    points_.reserve(tree.size());
    for (std::size_t i = 0; i < n; ++i) {
        const int id = static_cast<int>(i);
        if (!tree.contains(id)) continue;
        const Eigen::Vector3f& p = tree.point(id);
        points_.push_back({p.x(), p.y(), p.z(), id});
    }
    if (points_.empty()) return;
    nodes_.reserve(4 * points_.size() / kLeafSize + 2);
    nodes_.emplace_back();
    build(0, 0, static_cast<int>(points_.size()), -1);
    leaf_of_slot_.resize(points_.size());
    for (std::size_t k = 0; k < nodes_.size(); ++k) {
        const Node& node = nodes_[k];
        if (node.child >= 0) continue;
        for (int s = node.begin; s < node.end; ++s)
            leaf_of_slot_[static_cast<std::size_t>(s)] = static_cast<int>(k);
    }
    for (std::size_t s = 0; s < points_.size(); ++s)
        slot_of_[static_cast<std::size_t>(points_[s].id)] = static_cast<int>(s);
    // Leaf scans read the coordinates as three arrays (the distances vectorise).
    // Padded by one leaf: a leaf scan may read kLeafSize coordinates from any leaf's start.
    xs_.assign(points_.size() + kLeafSize, 0.0f);
    ys_.assign(points_.size() + kLeafSize, 0.0f);
    zs_.assign(points_.size() + kLeafSize, 0.0f);
    ids_.resize(points_.size());
    for (std::size_t s = 0; s < points_.size(); ++s) {
        xs_[s] = points_[s].x;
        ys_[s] = points_[s].y;
        zs_[s] = points_[s].z;
        ids_[s] = points_[s].id;
    }
    std::vector<Point>().swap(points_);
}

void LeafStartTree::build(int self, int begin, int end, int parent) {
    Node node{};
    node.begin = begin;
    node.end = end;
    node.parent = parent;
    node.child = -1;
    node.axis = 0;
    node.split = 0.0f;
    for (int a = 0; a < 3; ++a) {
        node.lo[a] = std::numeric_limits<float>::infinity();
        node.hi[a] = -std::numeric_limits<float>::infinity();
    }
    for (int s = begin; s < end; ++s) {
        const Point& p = points_[static_cast<std::size_t>(s)];
        const float c[3] = {p.x, p.y, p.z};
        for (int a = 0; a < 3; ++a) {
            node.lo[a] = std::min(node.lo[a], c[a]);
            node.hi[a] = std::max(node.hi[a], c[a]);
        }
    }
    if (end - begin > kLeafSize) {
        // Median split along the widest extent of the box.
        int axis = 0;
        for (int a = 1; a < 3; ++a)
            if (node.hi[a] - node.lo[a] > node.hi[axis] - node.lo[axis]) axis = a;
        const int mid = begin + (end - begin) / 2;
        const auto coord = [axis](const Point& p) {
            return axis == 0 ? p.x : (axis == 1 ? p.y : p.z);
        };
        std::nth_element(points_.begin() + begin, points_.begin() + mid, points_.begin() + end,
                         [&](const Point& a, const Point& b) { return coord(a) < coord(b); });
        node.axis = axis;
        node.split = coord(points_[static_cast<std::size_t>(mid)]);
        node.child = static_cast<int>(nodes_.size());
        nodes_.emplace_back();
        nodes_.emplace_back();
        nodes_[static_cast<std::size_t>(self)] = node;
        build(node.child, begin, mid, self);
        build(node.child + 1, mid, end, self);
        return;
    }
    nodes_[static_cast<std::size_t>(self)] = node;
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
        const float face = face_distance(node.lo, node.hi, q);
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
