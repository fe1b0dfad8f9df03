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
// The eight-lane leaf scan: GCC or Clang on x86-64, picked at run time.
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define POINTKIT_LEAF_SCAN_AVX2 1
#include <immintrin.h>
#else
#define POINTKIT_LEAF_SCAN_AVX2 0
#endif

namespace pointkit::detail {

namespace {

/// Points per leaf at most (splits at the median, so leaves hold kLeafSize / 2 to kLeafSize).
/// With the eight-lane scan, 64 beats 32 (fewer leaves and levels per search: bunny 1.77 -> 1.59
/// leaves, 3.7 -> 3.0 levels): 19% less bunny point-to-plane time, 17% less milk; 16 and 128 are
/// slower. A multiple of eight (whole vectors), at most 64 (one bit per point in a uint64_t).
constexpr int kLeafSize = 64;
static_assert(kLeafSize % 8 == 0 && kLeafSize <= 64);
/// Deeper than any tree over int-indexed points (median splits: depth <= 31).
constexpr int kStackSize = 64;

/// The query for box_distance and face_distance: (x, y, z, 0).
#if defined(__SSE2__)
using QueryVec = __m128;
inline QueryVec query_vec(const Eigen::Vector3f& q) {
    return _mm_setr_ps(q.x(), q.y(), q.z(), 0.0f);
}
#else
using QueryVec = Eigen::Vector4f;
inline QueryVec query_vec(const Eigen::Vector3f& q) { return {q.x(), q.y(), q.z(), 0.0f}; }
#endif

/// Squared float distance from q to a box (lo, hi: four floats, the fourth 0), summed in the
/// order of the point metric: it is <= the computed squared distance of every point in the box
/// (rounding is monotone).
inline float box_distance(const float* lo, const float* hi, const QueryVec& q) {
#if defined(__SSE2__)
    // Per axis max(lo - q, q - hi, 0): lo - q when q < lo (then q - hi < 0), q - hi when q > hi,
    // else 0, as the branches of the scalar form; the fourth lane is 0. Then (e0^2 + e1^2) +
    // e2^2, the scalar order. No branches: whether q is below, inside or above a box along an
    // axis is unpredictable.
    const __m128 e =
        _mm_max_ps(_mm_max_ps(_mm_sub_ps(_mm_loadu_ps(lo), q), _mm_sub_ps(q, _mm_loadu_ps(hi))),
                   _mm_setzero_ps());
    const __m128 e2 = _mm_mul_ps(e, e);
    const __m128 d01 = _mm_add_ss(e2, _mm_shuffle_ps(e2, e2, 1));
    return _mm_cvtss_f32(_mm_add_ss(d01, _mm_movehl_ps(e2, e2)));
#else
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
#endif
}

/// A lower bound on the computed squared distance from q to every point outside a cell (lo, hi:
/// four floats, the fourth -inf and +inf; 0 when q is not strictly inside): the node's box lies
/// inside its cell, so such a point is beyond one of the faces.
inline float face_distance(const float* lo, const float* hi, const QueryVec& q) {
#if defined(__SSE2__)
    // The fourth lane is inside, at infinite distance; the minimum is exact in any order.
    const __m128 below = _mm_sub_ps(q, _mm_loadu_ps(lo));
    const __m128 above = _mm_sub_ps(_mm_loadu_ps(hi), q);
    const __m128 zero = _mm_setzero_ps();
    if (_mm_movemask_ps(_mm_and_ps(_mm_cmpgt_ps(below, zero), _mm_cmpgt_ps(above, zero))) != 0xF)
        return 0.0f;
    __m128 m = _mm_min_ps(_mm_mul_ps(below, below), _mm_mul_ps(above, above));
    m = _mm_min_ps(m, _mm_shuffle_ps(m, m, 0x4E));
    m = _mm_min_ps(m, _mm_shuffle_ps(m, m, 0xB1));
    return _mm_cvtss_f32(m);
#else
    float d = std::numeric_limits<float>::infinity();
    for (int a = 0; a < 3; ++a) {
        const float below = q[a] - lo[a];
        const float above = hi[a] - q[a];
        if (!(below > 0.0f && above > 0.0f)) return 0.0f;
        d = std::min(d, std::min(below * below, above * above));
    }
    return d;
#endif
}

/// One leaf scanned: the smallest squared distance of its points, the smallest distance among
/// its other points (the second smallest, equal to `best` on an exact tie) and, only when best
/// <= the caller's bound (otherwise the search has no use for them), the smallest original index
/// at `best` and its offset in the leaf (-1 when not wanted).
struct LeafScan {
    float best;
    float second;
    int id;
    int offset;
};

/// The point at `best` with the smallest index, from the bit mask of the leaf's points at
/// `best` (one bit, but for exact ties).
inline void pick_smallest_id(uint64_t at_best, const int* id, LeafScan& r) {
    r.id = std::numeric_limits<int>::max();
    for (; at_best != 0; at_best &= at_best - 1U) {
        const int j = std::countr_zero(at_best);
        if (id[j] < r.id) {
            r.id = id[j];
            r.offset = j;
        }
    }
}

/// Scans the `count` points of a leaf (coordinates x, y, z, original indices id; the arrays are
/// padded by kLeafSize, so reading a full leaf from any leaf's start stays in bounds). The
/// distances are the scalar metric's float operations in its order ((dx^2 + dy^2) + dz^2),
/// separate multiplies and adds (no FMA), so every path gives the same bits.
inline LeafScan scan_leaf(const float* x, const float* y, const float* z, const int* id, int count,
                          float qx, float qy, float qz, float bound) {
    LeafScan r{std::numeric_limits<float>::infinity(), std::numeric_limits<float>::infinity(), -1,
               -1};
#if defined(__SSE2__)
    // Four lanes of (smallest, second smallest) over the leaf, merged below: the second
    // smallest of a union is the smaller of the larger minimum and both second smallest. The
    // lanes past `count` are +inf.
    alignas(16) float d[kLeafSize];
    const __m128 inf = _mm_set1_ps(std::numeric_limits<float>::infinity());
    const __m128 qx4 = _mm_set1_ps(qx);
    const __m128 qy4 = _mm_set1_ps(qy);
    const __m128 qz4 = _mm_set1_ps(qz);
    const __m128i n = _mm_set1_epi32(count);
    __m128 m1 = inf;
    __m128 m2 = inf;
    for (int j = 0; j < kLeafSize; j += 4) {
        const __m128 dx = _mm_sub_ps(qx4, _mm_loadu_ps(x + j));
        const __m128 dy = _mm_sub_ps(qy4, _mm_loadu_ps(y + j));
        const __m128 dz = _mm_sub_ps(qz4, _mm_loadu_ps(z + j));
        __m128 dd =
            _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)), _mm_mul_ps(dz, dz));
        const __m128 inside =
            _mm_castsi128_ps(_mm_cmplt_epi32(_mm_setr_epi32(j, j + 1, j + 2, j + 3), n));
        dd = _mm_or_ps(_mm_and_ps(inside, dd), _mm_andnot_ps(inside, inf));
        _mm_store_ps(d + j, dd);
        m2 = _mm_min_ps(m2, _mm_max_ps(m1, dd));
        m1 = _mm_min_ps(m1, dd);
    }
    const auto merge = [&](__m128 o1, __m128 o2) {
        m2 = _mm_min_ps(_mm_max_ps(m1, o1), _mm_min_ps(m2, o2));
        m1 = _mm_min_ps(m1, o1);
    };
    merge(_mm_shuffle_ps(m1, m1, 0x4E), _mm_shuffle_ps(m2, m2, 0x4E));  // lanes 2 3 0 1
    merge(_mm_shuffle_ps(m1, m1, 0xB1), _mm_shuffle_ps(m2, m2, 0xB1));  // lanes 1 0 3 2
    r.best = _mm_cvtss_f32(m1);
    r.second = _mm_cvtss_f32(m2);
    if (!(r.best <= bound)) return r;
    // The points at the smallest distance, by bit.
    uint64_t at_best = 0;
    const __m128 best4 = _mm_shuffle_ps(m1, m1, 0);
    for (int j = 0; j < kLeafSize; j += 4)
        at_best |= static_cast<uint64_t>(_mm_movemask_ps(_mm_cmpeq_ps(_mm_load_ps(d + j), best4)))
                   << j;
    pick_smallest_id(at_best & (~uint64_t{0} >> (64 - count)), id, r);
#else
    float d[kLeafSize];
    for (int j = 0; j < count; ++j) {
        const float dx = qx - x[j];
        const float dy = qy - y[j];
        const float dz = qz - z[j];
        d[j] = dx * dx + dy * dy + dz * dz;
        r.second = std::min(r.second, std::max(r.best, d[j]));
        r.best = std::min(r.best, d[j]);
    }
    if (!(r.best <= bound)) return r;
    uint64_t at_best = 0;
    for (int j = 0; j < count; ++j) at_best |= static_cast<uint64_t>(d[j] == r.best) << j;
    pick_smallest_id(at_best, id, r);
#endif
    return r;
}

#if POINTKIT_LEAF_SCAN_AVX2
/// scan_leaf with eight lanes (AVX2, chosen at run time; the build targets baseline x86-64).
/// AVX2 only, not FMA: a fused multiply-add would round differently from the scalar metric.
__attribute__((target("avx2"))) LeafScan scan_leaf_avx2(const float* x, const float* y,
                                                        const float* z, const int* id, int count,
                                                        float qx, float qy, float qz, float bound) {
    alignas(32) float d[kLeafSize];
    const __m256 inf = _mm256_set1_ps(std::numeric_limits<float>::infinity());
    const __m256 qx8 = _mm256_set1_ps(qx);
    const __m256 qy8 = _mm256_set1_ps(qy);
    const __m256 qz8 = _mm256_set1_ps(qz);
    const __m256i n = _mm256_set1_epi32(count);
    const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    __m256 m1 = inf;
    __m256 m2 = inf;
    for (int j = 0; j < kLeafSize; j += 8) {
        const __m256 dx = _mm256_sub_ps(qx8, _mm256_loadu_ps(x + j));
        const __m256 dy = _mm256_sub_ps(qy8, _mm256_loadu_ps(y + j));
        const __m256 dz = _mm256_sub_ps(qz8, _mm256_loadu_ps(z + j));
        __m256 dd = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)),
                                  _mm256_mul_ps(dz, dz));
        const __m256i inside = _mm256_cmpgt_epi32(n, _mm256_add_epi32(lane, _mm256_set1_epi32(j)));
        dd = _mm256_blendv_ps(inf, dd, _mm256_castsi256_ps(inside));
        _mm256_store_ps(d + j, dd);
        m2 = _mm256_min_ps(m2, _mm256_max_ps(m1, dd));
        m1 = _mm256_min_ps(m1, dd);
    }
    // Eight lanes to four (the upper half onto the lower), then as scan_leaf.
    __m128 a1 = _mm256_castps256_ps128(m1);
    __m128 a2 = _mm256_castps256_ps128(m2);
    const auto merge = [&](__m128 o1, __m128 o2) {
        a2 = _mm_min_ps(_mm_max_ps(a1, o1), _mm_min_ps(a2, o2));
        a1 = _mm_min_ps(a1, o1);
    };
    merge(_mm256_extractf128_ps(m1, 1), _mm256_extractf128_ps(m2, 1));
    merge(_mm_shuffle_ps(a1, a1, 0x4E), _mm_shuffle_ps(a2, a2, 0x4E));  // lanes 2 3 0 1
    merge(_mm_shuffle_ps(a1, a1, 0xB1), _mm_shuffle_ps(a2, a2, 0xB1));  // lanes 1 0 3 2
    LeafScan r{_mm_cvtss_f32(a1), _mm_cvtss_f32(a2), -1, -1};
    if (!(r.best <= bound)) return r;
    uint64_t at_best = 0;
    const __m256 best8 = _mm256_broadcastss_ps(a1);
    for (int j = 0; j < kLeafSize; j += 8)
        at_best |= static_cast<uint64_t>(
                       _mm256_movemask_ps(_mm256_cmp_ps(_mm256_load_ps(d + j), best8, _CMP_EQ_OQ)))
                   << j;
    pick_smallest_id(at_best & (~uint64_t{0} >> (64 - count)), id, r);
    return r;
}
#endif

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

bool LeafStartTree::avx2_available() {
#if POINTKIT_LEAF_SCAN_AVX2
    static const bool available = __builtin_cpu_supports("avx2") != 0;
    return available;
#else
    return false;
#endif
}

LeafStartTree::LeafStartTree(const KdTree& tree, int threads, LeafScanPath path)
    : avx2_(path != LeafScanPath::kSse2 && avx2_available()) {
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
    for (int a = 0; a < 4; ++a) {  // the fourth lane too: face_distance's padding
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
    node.lo[3] = node.hi[3] = 0.0f;  // box_distance's padding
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
    const QueryVec qv = query_vec(q);
    const auto scan = [&](int leaf) {
        const Node& node = nodes_[static_cast<std::size_t>(leaf)];
        const auto b = static_cast<std::size_t>(node.begin);
        const float* x = xs_.data() + b;
        const float* y = ys_.data() + b;
        const float* z = zs_.data() + b;
        const int* id = ids_.data() + b;
        const int count = node.end - node.begin;
#if POINTKIT_LEAF_SCAN_AVX2
        const LeafScan r =
            avx2_ ? scan_leaf_avx2(x, y, z, id, count, q.x(), q.y(), q.z(), set.bound())
                  : scan_leaf(x, y, z, id, count, q.x(), q.y(), q.z(), set.bound());
#else
        const LeafScan r = scan_leaf(x, y, z, id, count, q.x(), q.y(), q.z(), set.bound());
#endif
        // (r.offset is set whenever the set takes the leaf's best: r.best <= set.bound().)
        set.add_leaf(r.best, r.id, node.begin + r.offset, r.second);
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
                                    nodes_[static_cast<std::size_t>(a)].hi, qv);
            float db = box_distance(nodes_[static_cast<std::size_t>(b)].lo,
                                    nodes_[static_cast<std::size_t>(b)].hi, qv);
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
        const float face = face_distance(cell.lo, cell.hi, qv);
        if (face > set.bound()) {
            set.skip(face);
            break;
        }
        const int parent = node.parent;
        const int first = nodes_[static_cast<std::size_t>(parent)].child;
        const int sibling = n == first ? first + 1 : first;
        const Node& other = nodes_[static_cast<std::size_t>(sibling)];
        const float d = box_distance(other.lo, other.hi, qv);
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
