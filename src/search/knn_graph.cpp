// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/search/knn_graph.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"

namespace pointkit {

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
/// Points per leaf at most (median splits: leaves hold kLeafSize / 2 to kLeafSize). About the k
/// of covariance and normal neighbourhoods (10-30), so a start leaf holds most of a row.
constexpr int kLeafSize = 32;
/// Deeper than any median-split tree over int-indexed points (depth <= 31).
constexpr int kStackSize = 64;
/// Leaves handed to a thread at a time.
constexpr int64_t kLeafGrain = 8;

/// A candidate as (squared distance bits << 32 | index): distances are >= 0, so one integer
/// comparison orders candidates by distance and breaks ties by index, as KdTree::knn.
using Key = uint64_t;
inline Key make_key(float d2, int index) {
    return (static_cast<Key>(std::bit_cast<uint32_t>(d2)) << 32) | static_cast<uint32_t>(index);
}
inline float key_dist(Key k) { return std::bit_cast<float>(static_cast<uint32_t>(k >> 32)); }
inline int key_index(Key k) { return static_cast<int>(static_cast<uint32_t>(k)); }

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

/// A k-d tree over the finite points with the points in leaf order, as coordinate arrays.
class LeafTree {
  public:
    explicit LeafTree(std::span<const Eigen::Vector3f> input) {
        std::vector<BuildPoint> pts;
        pts.reserve(input.size());
        for (std::size_t i = 0; i < input.size(); ++i)
            if (is_finite(input[i]))
                pts.push_back({{input[i].x(), input[i].y(), input[i].z()}, static_cast<int>(i)});
        if (pts.empty()) return;
        nodes_.reserve(4 * pts.size() / kLeafSize + 2);
        nodes_.emplace_back();
        build(pts, 0, 0, static_cast<int>(pts.size()), -1);
        const std::size_t n = pts.size();
        xs_.resize(n);
        ys_.resize(n);
        zs_.resize(n);
        ids_.resize(n);
        for (std::size_t s = 0; s < n; ++s) {
            xs_[s] = pts[s].v[0];
            ys_[s] = pts[s].v[1];
            zs_[s] = pts[s].v[2];
            ids_[s] = pts[s].id;
        }
        for (std::size_t k = 0; k < nodes_.size(); ++k)
            if (nodes_[k].child < 0) leaves_.push_back(static_cast<int>(k));
    }

    [[nodiscard]] std::size_t size() const { return ids_.size(); }
    [[nodiscard]] const std::vector<int>& leaves() const { return leaves_; }
    [[nodiscard]] const Node& node(int i) const { return nodes_[static_cast<std::size_t>(i)]; }
    [[nodiscard]] int id(int slot) const { return ids_[static_cast<std::size_t>(slot)]; }
    [[nodiscard]] const float* xs() const { return xs_.data(); }
    [[nodiscard]] const float* ys() const { return ys_.data(); }
    [[nodiscard]] const float* zs() const { return zs_.data(); }
    [[nodiscard]] const int* ids() const { return ids_.data(); }

  private:
    struct BuildPoint {
        float v[3];
        int id;
    };
    using Points = std::vector<BuildPoint>;

    static void bounds(const Points& pts, int begin, int end, float* lo, float* hi) {
        for (int a = 0; a < 3; ++a) {
            lo[a] = kInf;
            hi[a] = -kInf;
        }
        for (int s = begin; s < end; ++s) {
            const float* v = pts[static_cast<std::size_t>(s)].v;
            for (int a = 0; a < 3; ++a) {
                lo[a] = std::min(lo[a], v[a]);
                hi[a] = std::max(hi[a], v[a]);
            }
        }
    }

    static int widest(const float* lo, const float* hi) {
        int axis = 0;
        for (int a = 1; a < 3; ++a)
            if (hi[a] - lo[a] > hi[axis] - lo[axis]) axis = a;
        return axis;
    }

    /// Median split of pts[begin, end) on the widest axis of the box; returns the first slot of
    /// the upper half.
    static int split(Points& pts, int begin, int end, const float* lo, const float* hi) {
        const int axis = widest(lo, hi);
        const int mid = begin + (end - begin) / 2;
        std::nth_element(pts.begin() + begin, pts.begin() + mid, pts.begin() + end,
                         [axis](const BuildPoint& l, const BuildPoint& r) {
                             return l.v[axis] < r.v[axis] ||
                                    (l.v[axis] == r.v[axis] && l.id < r.id);
                         });
        return mid;
    }

    void build(Points& pts, int self, int begin, int end, int parent) {
        Node nd{};
        nd.begin = begin;
        nd.end = end;
        nd.parent = parent;
        nd.child = -1;
        bounds(pts, begin, end, nd.lo, nd.hi);
        if (end - begin > kLeafSize) {
            const int mid = split(pts, begin, end, nd.lo, nd.hi);
            nd.child = static_cast<int>(nodes_.size());
            nodes_.emplace_back();
            nodes_.emplace_back();
            nodes_[static_cast<std::size_t>(self)] = nd;
            build(pts, nd.child, begin, mid, self);
            build(pts, nd.child + 1, mid, end, self);
            return;
        }
        nodes_[static_cast<std::size_t>(self)] = nd;
        order_leaf(pts, begin, end);
    }

    /// Orders a leaf's points by further median splits (down to pairs), so that consecutive
    /// points of a leaf are near each other: a search seeded with the previous point's
    /// neighbours then gets a tight bound.
    static void order_leaf(Points& pts, int begin, int end) {
        if (end - begin <= 2) return;
        float lo[3], hi[3];
        bounds(pts, begin, end, lo, hi);
        const int mid = split(pts, begin, end, lo, hi);
        order_leaf(pts, begin, mid);
        order_leaf(pts, mid, end);
    }

    std::vector<Node> nodes_;
    std::vector<float> xs_, ys_, zs_;  // slot -> coordinates
    std::vector<int> ids_;             // slot -> original index
    std::vector<int> leaves_;          // leaf nodes, in slot order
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

class Searcher {
  public:
    Searcher(const LeafTree& tree, std::span<const Eigen::Vector3f> points, std::size_t cap)
        : tree_(tree), points_(points), cap_(cap), top_(cap), result_(cap) {}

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
            seeded_ = true;
            return;
        }
        // The previous point (usually next to this one) found cap points: their largest
        // distance from this point bounds its cap-th distance. Every point within the bound is
        // collected, and the nearest cap of them are sorted out at once.
        float r2 = 0.0f;
        const float qx = q_[0], qy = q_[1], qz = q_[2];
        const Key* previous = result_.data();
        for (std::size_t j = 0; j < cap_; ++j) {
            const Eigen::Vector3f& p = points_[static_cast<std::size_t>(key_index(previous[j]))];
            const float dx = qx - p.x();
            const float dy = qy - p.y();
            const float dz = qz - p.z();
            r2 = std::max(r2, (dx * dx + dy * dy) + dz * dz);
        }
        bound_ = r2;
        m_ = 0;
        walk<true>(leaf);
        sort_prefix(buffer_.data(), m_, cap_, r2, scratch_);
        std::copy_n(buffer_.begin(), cap_, result_.begin());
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
    std::vector<Key> buffer_ = std::vector<Key>(256);
    std::size_t m_ = 0;
    float bound_ = 0.0f;
    bool seeded_ = false;
    SortScratch scratch_;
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
                     Searcher searcher(tree, points, cap);
                     std::vector<int> indices(cap);
                     std::vector<float> dists(cap);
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
