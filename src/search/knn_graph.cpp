// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/search/knn_graph.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "core/detail/scratch_allocator.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "search/detail/distance_key.hpp"

namespace pointkit {

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
/// Points per leaf at most. 64 beats 32 by about 10% with the guessed bound on the milk scene
/// (k = 20; fewer nodes to walk, and one leaf scan vectorises); 96 is no faster.
constexpr int kLeafSize = 64;
/// Deeper than any tree here: 30 code bits plus halvings of runs of equal codes (<= 31).
constexpr int kStackSize = 96;
/// Relative widening of a seeded search's bound, far above float rounding (1e-7).
constexpr float kBoundMargin = 1.0001f;
/// A seeded search first guesses the k-th distance as the previous query's plus this share of
/// the distance between the two (0.15-0.3 all give the same speed on the milk scene).
constexpr float kGuessShare = 0.25f;
/// Leaves handed to a thread at a time.
constexpr int64_t kLeafGrain = 8;

using detail::Key;  // candidates as (squared distance bits << 32 | index), as KdTree::knn
using detail::key_dist;
using detail::key_index;
using detail::make_key;

struct Node {
    float lo[3], hi[3];  // bounding box of the node's points
    int begin, end;      // slots
    int parent;          // -1 at the root
    int child;           // first child (the second is child + 1); -1 for a leaf
};

/// Squared float distance from q to a box, summed in the order of the point metric: <= the
/// computed squared distance of every point in the box (rounding is monotone).
inline float box_distance(const Node& n, const float* q) {
    float d = 0.0f;
    for (int a = 0; a < 3; ++a) {
        float e = 0.0f;
        if (q[a] < n.lo[a]) {
            e = n.lo[a] - q[a];
        } else if (q[a] > n.hi[a]) {
            e = q[a] - n.hi[a];
        }
        d += e * e;
    }
    return d;
}

/// A lower bound on the computed squared distance from q to every point outside the node's
/// subtree (0 unless q is strictly inside the box): such a point is outside the node's cell,
/// which holds the box, so it is beyond one of the box's faces.
inline float face_distance(const Node& n, const float* q) {
    float d = kInf;
    for (int a = 0; a < 3; ++a) {
        const float below = q[a] - n.lo[a];
        const float above = n.hi[a] - q[a];
        if (!(below > 0.0f && above > 0.0f)) return 0.0f;
        d = std::min(d, std::min(below * below, above * above));
    }
    return d;
}

/// Spreads the low 10 bits of v to every third bit (bit i goes to bit 3i).
inline uint32_t spread_bits(uint32_t v) {
    v &= 0x3ffu;
    v = (v | (v << 16)) & 0x030000ffu;
    v = (v | (v << 8)) & 0x0300f00fu;
    v = (v | (v << 4)) & 0x030c30c3u;
    v = (v | (v << 2)) & 0x09249249u;
    return v;
}

/// A binary tree over the finite points in Morton (Z-) order of a 1024^3 grid over their
/// bounding cube: a node's points are a run of the order, split where the codes' highest
/// differing bit changes (so each split halves a grid cell, like an octree), or at the middle
/// of a run of equal codes. Leaves hold at most kLeafSize points; boxes are the points' bounds.
/// The points are stored in that order as coordinate arrays, so a leaf is contiguous and
/// consecutive points of a leaf are near each other. Building is a radix sort and one pass.
class LeafTree {
  public:
    explicit LeafTree(std::span<const Eigen::Vector3f> input) {
        float lo[3] = {kInf, kInf, kInf};
        float hi[3] = {-kInf, -kInf, -kInf};
        std::size_t n = 0;
        for (const auto& p : input) {
            if (!is_finite(p)) continue;
            ++n;
            for (int a = 0; a < 3; ++a) {
                lo[a] = std::min(lo[a], p[a]);
                hi[a] = std::max(hi[a], p[a]);
            }
        }
        slot_of_.assign(input.size(), -1);
        if (n == 0) return;
        const float extent = std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]});
        const float scale =
            extent > 0.0f && std::isfinite(extent) ? static_cast<float>(kGridCells) / extent : 0.0f;
        // (code << 32 | index), in index order; a stable radix sort on the code keeps ties in
        // index order, so the order is deterministic.
        detail::ScratchVector<uint64_t> keys;
        keys.reserve(n);
        for (std::size_t i = 0; i < input.size(); ++i) {
            const Eigen::Vector3f& p = input[i];
            if (!is_finite(p)) continue;
            uint32_t cell[3];
            for (int a = 0; a < 3; ++a) {
                const float c = (p[a] - lo[a]) * scale;
                cell[a] = c >= static_cast<float>(kGridCells - 1)
                              ? kGridCells - 1
                              : (c > 0.0f ? static_cast<uint32_t>(c) : 0u);
            }
            const uint32_t code =
                spread_bits(cell[0]) | (spread_bits(cell[1]) << 1) | (spread_bits(cell[2]) << 2);
            keys.push_back((static_cast<uint64_t>(code) << 32) | static_cast<uint32_t>(i));
        }
        radix_sort_codes(keys);
        xs_.resize(n);
        ys_.resize(n);
        zs_.resize(n);
        ids_.resize(n);
        codes_.resize(n);
        for (std::size_t s = 0; s < n; ++s) {
            const auto id = static_cast<uint32_t>(keys[s]);
            const Eigen::Vector3f& p = input[id];
            xs_[s] = p.x();
            ys_[s] = p.y();
            zs_[s] = p.z();
            ids_[s] = static_cast<int>(id);
            codes_[s] = static_cast<uint32_t>(keys[s] >> 32);
            slot_of_[id] = static_cast<int>(s);
        }
        nodes_.reserve(4 * n / kLeafSize + 2);
        nodes_.emplace_back();
        build(0, 0, static_cast<int>(n), -1);
        codes_ = decltype(codes_)();  // frees the block (`= {}` would keep its capacity)
        for (std::size_t k = 0; k < nodes_.size(); ++k)
            if (nodes_[k].child < 0) leaves_.push_back(static_cast<int>(k));
    }

    [[nodiscard]] std::size_t size() const { return ids_.size(); }
    [[nodiscard]] const detail::ScratchVector<int>& leaves() const { return leaves_; }
    [[nodiscard]] const Node& node(int i) const { return nodes_[static_cast<std::size_t>(i)]; }
    [[nodiscard]] int id(int slot) const { return ids_[static_cast<std::size_t>(slot)]; }
    [[nodiscard]] const float* xs() const { return xs_.data(); }
    [[nodiscard]] const float* ys() const { return ys_.data(); }
    [[nodiscard]] const float* zs() const { return zs_.data(); }
    [[nodiscard]] const int* ids() const { return ids_.data(); }

  private:
    static constexpr uint32_t kGridCells = 1024;  // per axis: 30-bit codes
    static constexpr int kRadixBits = 10;

    /// Stable LSD radix sort of (code << 32 | index) keys on the 30 code bits.
    static void radix_sort_codes(detail::ScratchVector<uint64_t>& keys) {
        detail::ScratchVector<uint64_t> other(keys.size());
        std::vector<uint32_t> count(std::size_t{1} << kRadixBits);
        for (int shift = 32; shift < 62; shift += kRadixBits) {
            std::fill(count.begin(), count.end(), 0u);
            const uint64_t mask = (uint64_t{1} << kRadixBits) - 1;
            for (const uint64_t k : keys) ++count[(k >> shift) & mask];
            uint32_t sum = 0;
            for (auto& c : count) {
                const uint32_t here = c;
                c = sum;
                sum += here;
            }
            for (const uint64_t k : keys) other[count[(k >> shift) & mask]++] = k;
            keys.swap(other);
        }
    }

    void build(int self, int begin, int end, int parent) {
        Node nd{};
        nd.begin = begin;
        nd.end = end;
        nd.parent = parent;
        nd.child = -1;
        if (end - begin <= kLeafSize) {
            for (int a = 0; a < 3; ++a) {
                nd.lo[a] = kInf;
                nd.hi[a] = -kInf;
            }
            for (int s = begin; s < end; ++s) {
                const auto u = static_cast<std::size_t>(s);
                const float v[3] = {xs_[u], ys_[u], zs_[u]};
                for (int a = 0; a < 3; ++a) {
                    nd.lo[a] = std::min(nd.lo[a], v[a]);
                    nd.hi[a] = std::max(nd.hi[a], v[a]);
                }
            }
            nodes_[static_cast<std::size_t>(self)] = nd;
            return;
        }
        const uint32_t first = codes_[static_cast<std::size_t>(begin)];
        const uint32_t last = codes_[static_cast<std::size_t>(end - 1)];
        int mid = begin + (end - begin) / 2;
        if (first != last) {
            // The first code with the highest differing bit set (codes are sorted).
            const uint32_t bit = uint32_t{1} << (31 - std::countl_zero(first ^ last));
            const auto it = std::partition_point(codes_.begin() + begin, codes_.begin() + end,
                                                 [bit](uint32_t c) { return (c & bit) == 0; });
            mid = static_cast<int>(it - codes_.begin());
        }
        nd.child = static_cast<int>(nodes_.size());
        nodes_.emplace_back();
        nodes_.emplace_back();
        build(nd.child, begin, mid, self);
        build(nd.child + 1, mid, end, self);
        const Node& l = nodes_[static_cast<std::size_t>(nd.child)];
        const Node& r = nodes_[static_cast<std::size_t>(nd.child) + 1];
        for (int a = 0; a < 3; ++a) {
            nd.lo[a] = std::min(l.lo[a], r.lo[a]);
            nd.hi[a] = std::max(l.hi[a], r.hi[a]);
        }
        nodes_[static_cast<std::size_t>(self)] = nd;
    }

    // In the scratch cache (core/detail/scratch_allocator.hpp): a tree per call, and repeated
    // calls would otherwise page-fault the buffers in each time.
    detail::ScratchVector<Node> nodes_;
    detail::ScratchVector<float> xs_, ys_, zs_;  // slot -> coordinates
    detail::ScratchVector<int> ids_;             // slot -> original index
    detail::ScratchVector<int> slot_of_;         // original index -> slot (-1 when not finite)
    detail::ScratchVector<uint32_t> codes_;      // slot -> Morton code, while building
    detail::ScratchVector<int> leaves_;          // leaf nodes, in slot order
};

/// The k smallest keys seen, sorted (insertion into a short sorted array: k is small).
class TopK {
  public:
    explicit TopK(std::size_t cap) : keys_(cap) {}
    void clear() {
        n_ = 0;
        worst_ = kInf;
    }
    /// Candidates farther than this cannot enter.
    [[nodiscard]] float worst() const { return worst_; }
    [[nodiscard]] bool full() const { return n_ == keys_.size(); }
    void add(Key key) {
        std::size_t j = n_;
        if (full()) {
            if (!(key < keys_[j - 1])) return;
            --j;
        } else {
            ++n_;
        }
        for (; j > 0 && key < keys_[j - 1]; --j) keys_[j] = keys_[j - 1];
        keys_[j] = key;
        if (full()) worst_ = key_dist(keys_[n_ - 1]);
    }
    [[nodiscard]] std::size_t size() const { return n_; }
    [[nodiscard]] Key operator[](std::size_t i) const { return keys_[i]; }

  private:
    std::vector<Key> keys_;
    std::size_t n_ = 0;
    float worst_ = kInf;
};

/// Below this many keys, sort_prefix uses insertion sort.
constexpr std::size_t kSmallSort = 16;
/// With a bucket holding more keys than this (duplicates, a skewed spread), std::partial_sort.
constexpr uint32_t kBucketMax = 32;

/// Scratch buffers of sort_prefix.
struct SortScratch {
    std::vector<Key> tmp;
    std::vector<uint32_t> bucket_of;
    std::vector<uint32_t> starts;
};

void insertion_sort(Key* keys, std::size_t n) {
    for (std::size_t i = 1; i < n; ++i) {
        const Key key = keys[i];
        std::size_t j = i;
        for (; j > 0 && key < keys[j - 1]; --j) keys[j] = keys[j - 1];
        keys[j] = key;
    }
}

/// Reorders keys[0, m) (distances in [0, r2]) so that keys[0, cap) are the cap smallest, in
/// increasing order. Squared distances of a neighbourhood spread about evenly over [0, r2): a
/// counting sort into about one bucket per two keys by floor(d2 B / r2), which is monotonic in
/// d2 (a lower bucket holds only smaller keys), then one insertion pass over the buckets that
/// reach the cap-th key.
void sort_prefix(Key* keys, std::size_t m, std::size_t cap, float r2, SortScratch& scratch) {
    if (m <= kSmallSort) {
        insertion_sort(keys, m);
        return;
    }
    const uint32_t b = std::max<uint32_t>(8, std::bit_ceil(static_cast<uint32_t>(m)) / 2);
    const float scale = static_cast<float>(b) / r2;
    if (!std::isfinite(scale)) {
        std::partial_sort(keys, keys + cap, keys + m);
        return;
    }
    auto& tmp = scratch.tmp;
    auto& bucket_of = scratch.bucket_of;
    auto& starts = scratch.starts;
    tmp.assign(keys, keys + m);
    bucket_of.resize(m);
    starts.assign(b + 1, 0);
    for (std::size_t k = 0; k < m; ++k) {
        const uint32_t bucket = std::min(static_cast<uint32_t>(key_dist(tmp[k]) * scale), b - 1);
        bucket_of[k] = bucket;
        ++starts[bucket + 1];
    }
    uint32_t largest = 0;
    for (uint32_t i = 0; i < b; ++i) {
        largest = std::max(largest, starts[i + 1]);
        starts[i + 1] += starts[i];
    }
    if (largest > kBucketMax) {
        std::partial_sort(keys, keys + cap, keys + m);
        return;
    }
    // The keys up to the end of the bucket holding position cap - 1.
    uint32_t bucket = 0;
    while (starts[bucket + 1] < cap) ++bucket;
    const std::size_t end = starts[bucket + 1];
    for (std::size_t k = 0; k < m; ++k) keys[starts[bucket_of[k]]++] = tmp[k];
    insertion_sort(keys, end);
}

/// A thread's growable buffers of Searcher, kept for the thread's life: a Searcher per chunk of
/// leaves allocating its own would ask malloc for them hundreds of times a call, and after the
/// C library has trimmed its heap (between calls) page-fault them in again. Their contents never
/// carry over: every search writes what it reads.
struct SearchBuffers {
    std::vector<Key> collected = std::vector<Key>(256);
    SortScratch sort;
    std::vector<int> indices;
    std::vector<float> dists;
    bool in_use = false;
};

/// The calling thread's SearchBuffers while the lease lives, or buffers of its own when they are
/// taken (a visitor that runs for_each_knn itself, on the same thread).
class BuffersLease {
  public:
    BuffersLease() {
        thread_local SearchBuffers shared;
        buffers_ = shared.in_use ? &own_.emplace() : &shared;
        buffers_->in_use = true;
    }
    ~BuffersLease() { buffers_->in_use = false; }
    BuffersLease(const BuffersLease&) = delete;
    BuffersLease& operator=(const BuffersLease&) = delete;
    [[nodiscard]] SearchBuffers& get() { return *buffers_; }

  private:
    std::optional<SearchBuffers> own_;
    SearchBuffers* buffers_;
};

class Searcher {
  public:
    Searcher(const LeafTree& tree, std::span<const Eigen::Vector3f> points, std::size_t cap,
             SearchBuffers& buffers)
        : tree_(tree),
          points_(points),
          cap_(cap),
          top_(cap),
          result_(cap),
          buffer_(buffers.collected),
          scratch_(buffers.sort) {}

    /// The k nearest of the point at `slot`, whose leaf is `leaf`: result() afterwards.
    void search(int slot, int leaf) {
        const auto s = static_cast<std::size_t>(slot);
        q_[0] = tree_.xs()[s];
        q_[1] = tree_.ys()[s];
        q_[2] = tree_.zs()[s];
        if (!seeded_) {
            top_.clear();
            walk<false>(leaf);
            for (std::size_t j = 0; j < cap_; ++j) result_[j] = top_[j];
            std::copy_n(q_, 3, previous_);
            seeded_ = true;
            return;
        }
        // The previous point (usually next to this one) has cap neighbours within its cap-th
        // distance rk: by the triangle inequality they are within rk + |q - previous| of this
        // point, which bounds its cap-th distance (widened far beyond float rounding). Every
        // point within a bound is collected and the nearest cap sorted out at once, which is
        // exact as soon as at least cap points are within the bound. Neighbouring points have
        // about the same cap-th distance, so a tighter guess, rk + kGuessShare |q - previous|,
        // is tried first (it holds for most points and collects far fewer); then the sure
        // bound; should rounding still leave fewer than cap, the unbounded search runs.
        const float dx = q_[0] - previous_[0];
        const float dy = q_[1] - previous_[1];
        const float dz = q_[2] - previous_[2];
        const float rk = std::sqrt(key_dist(result_[cap_ - 1]));
        const float delta = std::sqrt(dx * dx + dy * dy + dz * dz);
        for (const float share : {kGuessShare, 1.0f}) {
            const float r = rk + share * delta;
            const float r2 = r * r * kBoundMargin;
            bound_ = r2;
            m_ = 0;
            walk<true>(leaf);
            if (m_ >= cap_) {
                sort_prefix(buffer_.data(), m_, cap_, r2, scratch_);
                std::copy_n(buffer_.begin(), cap_, result_.begin());
                std::copy_n(q_, 3, previous_);
                return;
            }
        }
        top_.clear();
        walk<false>(leaf);
        for (std::size_t j = 0; j < cap_; ++j) result_[j] = top_[j];
        std::copy_n(q_, 3, previous_);
    }

    /// The neighbours of the last search, nearest first.
    [[nodiscard]] std::span<const Key> result() const { return {result_.data(), cap_}; }

  private:
    template <bool kCollect>
    [[nodiscard]] float worst() const {
        return kCollect ? bound_ : top_.worst();
    }

    /// Scans `leaf`, then walks up: an ancestor's sibling can hold a nearer point only when its
    /// box is within the bound; once the ball of the bound is inside a node's box, no point
    /// outside the node can enter.
    template <bool kCollect>
    void walk(int leaf) {
        scan<kCollect>(tree_.node(leaf));
        int at = leaf;
        while (true) {
            const Node& nd = tree_.node(at);
            if (nd.parent < 0) break;
            if ((kCollect || top_.full()) && face_distance(nd, q_) > worst<kCollect>()) break;
            const Node& parent = tree_.node(nd.parent);
            descend<kCollect>(at == parent.child ? parent.child + 1 : parent.child);
            at = nd.parent;
        }
    }

    template <bool kCollect>
    void scan(const Node& nd) {
        const int n = nd.end - nd.begin;
        const float* xs = tree_.xs() + nd.begin;
        const float* ys = tree_.ys() + nd.begin;
        const float* zs = tree_.zs() + nd.begin;
        const float qx = q_[0], qy = q_[1], qz = q_[2];
        float d[kLeafSize];
        // The tree's metric, ((0 + dx^2) + dy^2) + dz^2; 0 + x == x.
        for (int j = 0; j < n; ++j) {
            const float dx = qx - xs[j];
            const float dy = qy - ys[j];
            const float dz = qz - zs[j];
            d[j] = (dx * dx + dy * dy) + dz * dz;
        }
        const int* ids = tree_.ids() + nd.begin;
        if constexpr (kCollect) {
            // Locals: the output must not alias the count or the bound.
            std::size_t m = m_;
            const float bound = bound_;
            if (buffer_.size() < m + static_cast<std::size_t>(n))
                buffer_.resize(2 * (m + static_cast<std::size_t>(n)));
            Key* out = buffer_.data();
            for (int j = 0; j < n; ++j) {
                out[m] = make_key(d[j], ids[j]);
                m += d[j] <= bound ? 1 : 0;
            }
            m_ = m;
        } else {
            for (int j = 0; j < n; ++j)
                if (d[j] <= top_.worst()) top_.add(make_key(d[j], ids[j]));
        }
    }

    template <bool kCollect>
    void descend(int root) {
        int stack[kStackSize];
        float bound[kStackSize];
        int top = 0;
        const float d0 = box_distance(tree_.node(root), q_);
        if (d0 > worst<kCollect>()) return;
        stack[top] = root;
        bound[top++] = d0;
        while (top > 0) {
            --top;
            if (bound[top] > worst<kCollect>()) continue;
            const Node& nd = tree_.node(stack[top]);
            if (nd.child < 0) {
                scan<kCollect>(nd);
                continue;
            }
            const int a = nd.child;
            const int b = nd.child + 1;
            const float da = box_distance(tree_.node(a), q_);
            const float db = box_distance(tree_.node(b), q_);
            // Nearer child on top, so it is searched first.
            const bool a_first = da <= db;
            const int first = a_first ? a : b;
            const int second = a_first ? b : a;
            const float df = a_first ? da : db;
            const float ds = a_first ? db : da;
            if (ds <= worst<kCollect>()) {
                stack[top] = second;
                bound[top++] = ds;
            }
            if (df <= worst<kCollect>()) {
                stack[top] = first;
                bound[top++] = df;
            }
        }
    }

    const LeafTree& tree_;
    std::span<const Eigen::Vector3f> points_;
    std::size_t cap_;
    TopK top_;
    std::vector<Key> result_;
    float previous_[3] = {0.0f, 0.0f, 0.0f};  // the previous query
    std::vector<Key>& buffer_;                // SearchBuffers::collected
    std::size_t m_ = 0;
    float bound_ = 0.0f;
    bool seeded_ = false;
    SortScratch& scratch_;  // SearchBuffers::sort
    float q_[3] = {0.0f, 0.0f, 0.0f};
};

void check_k(int k, const char* where) {
    if (k < 0)
        throw InvalidArgument(std::string(where) + ": k must be >= 0, got " + std::to_string(k));
}

}  // namespace

void for_each_knn(std::span<const Eigen::Vector3f> points, int k, const KnnVisitor& visit,
                  int threads) {
    check_k(k, "for_each_knn");
    if (points.size() > static_cast<std::size_t>(std::numeric_limits<int>::max()))
        throw InvalidArgument("for_each_knn: " + std::to_string(points.size()) +
                              " points exceed the int index range");
    const LeafTree tree(points);
    const std::size_t cap = std::min(static_cast<std::size_t>(k), tree.size());
    const auto& leaves = tree.leaves();
    const auto nleaves = static_cast<int64_t>(leaves.size());
    const int64_t chunks = (nleaves + kLeafGrain - 1) / kLeafGrain;
    parallel_for(0, chunks,
                 [&](int64_t c) {
                     BuffersLease lease;
                     SearchBuffers& buffers = lease.get();
                     Searcher searcher(tree, points, cap, buffers);
                     std::vector<int>& indices = buffers.indices;
                     std::vector<float>& dists = buffers.dists;
                     indices.resize(cap);
                     dists.resize(cap);
                     const int64_t end = std::min(nleaves, (c + 1) * kLeafGrain);
                     for (int64_t l = c * kLeafGrain; l < end; ++l) {
                         const int leaf = leaves[static_cast<std::size_t>(l)];
                         const Node& nd = tree.node(leaf);
                         for (int s = nd.begin; s < nd.end; ++s) {
                             std::size_t n = 0;
                             if (cap > 0) {
                                 searcher.search(s, leaf);
                                 const std::span<const Key> r = searcher.result();
                                 n = r.size();
                                 for (std::size_t j = 0; j < n; ++j) {
                                     indices[j] = key_index(r[j]);
                                     dists[j] = key_dist(r[j]);
                                 }
                             }
                             visit(tree.id(s), std::span<const int>(indices.data(), n),
                                   std::span<const float>(dists.data(), n));
                         }
                     }
                 },
                 {.threads = threads, .grain = 1});
}

NeighborhoodBatch knn_graph(std::span<const Eigen::Vector3f> points, int k, int threads) {
    check_k(k, "knn_graph");
    NeighborhoodBatch out;
    const std::size_t n = points.size();
    out.offsets.assign(n + 1, 0);
    std::size_t finite = 0;
    for (const auto& p : points) finite += is_finite(p) ? 1 : 0;
    const std::size_t per = std::min(static_cast<std::size_t>(std::max(k, 0)), finite);
    // Every finite point's row has `per` entries; prefix sums give each row's place.
    for (std::size_t i = 0; i < n; ++i)
        out.offsets[i + 1] =
            out.offsets[i] + (is_finite(points[i]) ? static_cast<int64_t>(per) : 0);
    out.indices.resize(static_cast<std::size_t>(out.offsets[n]));
    out.sq_distances.resize(out.indices.size());
    for_each_knn(
        points, k,
        [&](int i, std::span<const int> idx, std::span<const float> d2) {
            const auto base = static_cast<std::size_t>(out.offsets[static_cast<std::size_t>(i)]);
            std::copy(idx.begin(), idx.end(),
                      out.indices.begin() + static_cast<std::ptrdiff_t>(base));
            std::copy(d2.begin(), d2.end(),
                      out.sq_distances.begin() + static_cast<std::ptrdiff_t>(base));
        },
        threads);
    return out;
}

}  // namespace pointkit
