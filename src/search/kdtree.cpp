// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/search/kdtree.hpp"

#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <mutex>
#include <string>
#include <utility>

#include <nanoflann.hpp>

#include "core/detail/scratch_allocator.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "search/detail/distance_key.hpp"
#include "search/detail/moment_sums.hpp"

namespace pointkit {

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
/// Queries per block in the batch calls: fixed, so the output layout never depends on threads.
constexpr int64_t kBatchBlock = 128;
/// Blocks searched in parallel before their results are appended to a radius batch.
constexpr int64_t kWaveBlocks = 64;
/// Every kSampleStride-th query is counted first to size a radius batch's output.
constexpr int64_t kSampleStride = 64;
/// Output reserved beyond the estimated size, so an estimate slightly low does not reallocate.
constexpr double kReserveMargin = 1.1;
/// Bounded result sets switch from insertion into a sorted array to a binary heap above this
/// (with integer keys, insertion is the faster of the two up to k of about 100).
constexpr int kInsertionCapacity = 128;

/// nanoflann dataset adaptor over the tree's own (leaf-ordered) copy of the points.
struct PointsAdaptor {
    const detail::ScratchVector<Eigen::Vector3f>* points = nullptr;
    [[nodiscard]] std::size_t kdtree_get_point_count() const { return points->size(); }
    [[nodiscard]] float kdtree_get_pt(uint32_t idx, std::size_t dim) const {
        return (*points)[idx][static_cast<Eigen::Index>(dim)];
    }
    template <class BBox>
    bool kdtree_get_bbox(BBox&) const {
        return false;
    }
};

using NanoTree = nanoflann::KDTreeSingleIndexAdaptor<
    nanoflann::L2_Simple_Adaptor<float, PointsAdaptor, float, uint32_t>, PointsAdaptor, 3,
    uint32_t>;

/// The smallest float strictly greater than `v` (a squared distance, so >= 0 or +inf):
/// nanoflann's leaf test is `dist < worst`, so reporting this as the worst distance admits points
/// at exactly the k-th distance (ties). Same value as std::nextafter(v, inf), without the call.
inline float just_above(float v) {
    if (v == kInf) return v;
    return std::bit_cast<float>(std::bit_cast<uint32_t>(v) + 1u);
}

using detail::Key;  // candidates as (squared distance bits << 32 | index), as KdTree::knn
using detail::key_dist;
using detail::key_index;
using detail::make_key;

/// Below this many neighbours a sorted radius search uses std::sort.
constexpr std::size_t kBucketSortMin = 16;
/// With a bucket holding more keys than this (duplicate points, a skewed spread), std::sort.
constexpr uint32_t kBucketMax = 64;

/// Sorts the keys of one radius search (squared distances in [0, r2)) in increasing order. The
/// distances of a surface neighbourhood spread evenly over [0, r2): a counting sort into about
/// one bucket per two keys by floor(d2 B / r2), which is monotonic in d2, leaves every key next
/// to its place, and one insertion pass finishes the order. About three times faster than
/// std::sort at a few hundred neighbours; the keys are distinct, so the order is std::sort's.
void sort_radius_keys(Key* keys, std::size_t n, float r2) {
    const uint32_t b = std::max<uint32_t>(8, std::bit_ceil(static_cast<uint32_t>(n)) / 2);
    const float scale = static_cast<float>(b) / r2;
    if (n < kBucketSortMin || !std::isfinite(scale)) {
        std::sort(keys, keys + n);
        return;
    }
    thread_local std::vector<Key> unsorted;
    thread_local std::vector<uint32_t> bucket_of;
    thread_local std::vector<uint32_t> starts;
    unsorted.assign(keys, keys + n);
    bucket_of.resize(n);
    starts.assign(b + 1, 0);
    for (std::size_t k = 0; k < n; ++k) {
        const uint32_t bucket =
            std::min(static_cast<uint32_t>(key_dist(unsorted[k]) * scale), b - 1);
        bucket_of[k] = bucket;
        ++starts[bucket + 1];
    }
    uint32_t largest = 0;
    for (uint32_t i = 0; i < b; ++i) {
        largest = std::max(largest, starts[i + 1]);
        starts[i + 1] += starts[i];
    }
    if (largest > kBucketMax) {
        std::sort(keys, keys + n);
        return;
    }
    for (std::size_t k = 0; k < n; ++k) keys[starts[bucket_of[k]]++] = unsorted[k];
    for (std::size_t k = 1; k < n; ++k) {
        const Key key = keys[k];
        std::size_t j = k;
        for (; j > 0 && key < keys[j - 1]; --j) keys[j] = keys[j - 1];
        keys[j] = key;
    }
}

}  // namespace

struct KdTree::Impl {
    // Built by the constructor: the finite points in the cloud's order, which point() returns.
    // The point copies and index maps come from the scratch cache
    // (core/detail/scratch_allocator.hpp): callers often build a tree per call (ICP's target
    // and reciprocal trees), and repeated calls would otherwise page-fault them in each time.
    detail::ScratchVector<Eigen::Vector3f> compact;  // finite points, in the cloud's order
    detail::ScratchVector<int> compact_original;     // compact slot -> original index
    detail::ScratchVector<int> slot_of;  // original index -> compact slot (-1 for non-finite)
    std::size_t source_size = 0;
    std::size_t leaf_size = 0;
    // The search index, built on the first query (ensure_index()): a caller that only needs
    // the points (ICP builds its own search structure over them) never pays for it. The tree
    // and the results are those of building it eagerly.
    mutable std::atomic<bool> index_built{false};
    mutable std::mutex index_mutex;
    mutable detail::ScratchVector<Eigen::Vector3f> points;  // finite points in leaf order
    mutable detail::ScratchVector<int> original;            // leaf slot -> original index
    mutable PointsAdaptor adaptor;
    mutable std::unique_ptr<NanoTree> tree;

    void build(std::span<const Eigen::Vector3f> input, const KdTreeParams& params) {
        if (params.leaf_size < 1) {
            throw InvalidArgument("KdTree: leaf_size must be >= 1, got " +
                                  std::to_string(params.leaf_size));
        }
        if (input.size() > static_cast<std::size_t>(std::numeric_limits<int>::max())) {
            throw InvalidArgument("KdTree: " + std::to_string(input.size()) +
                                  " points exceed the int index range");
        }
        source_size = input.size();
        leaf_size = static_cast<std::size_t>(params.leaf_size);
        slot_of.assign(source_size, -1);
        compact.reserve(source_size);
        compact_original.reserve(source_size);
        for (std::size_t i = 0; i < source_size; ++i) {
            if (!is_finite(input[i])) continue;
            slot_of[i] = static_cast<int>(compact.size());
            compact.push_back(input[i]);
            compact_original.push_back(static_cast<int>(i));
        }
    }

    /// Builds the search index once (thread-safe; concurrent first queries wait for it).
    void ensure_index() const {
        if (index_built.load(std::memory_order_acquire)) return;
        const std::lock_guard<std::mutex> lock(index_mutex);
        if (index_built.load(std::memory_order_relaxed)) return;
        build_index();
        index_built.store(true, std::memory_order_release);
    }

    void build_index() const {
        if (compact.empty()) return;
        points = compact;
        adaptor.points = &points;
        // GCC 12 reports a false "potential null pointer dereference" inside nanoflann's
        // index-array resize once it is inlined here.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wnull-dereference"
        tree = std::make_unique<NanoTree>(3, adaptor,
                                          nanoflann::KDTreeSingleIndexAdaptorParams(leaf_size));
#pragma GCC diagnostic pop
        // Store the points in leaf order so a leaf scan reads contiguous memory: permute the
        // data by the tree's index array and make that array the identity. The nodes only
        // refer to ranges of the index array, so the tree stays valid.
        auto& order = tree->vAcc;
        detail::ScratchVector<Eigen::Vector3f> reordered(points.size());
        original.resize(points.size());
        for (std::size_t s = 0; s < order.size(); ++s) {
            reordered[s] = points[order[s]];
            original[s] = compact_original[order[s]];
            order[s] = static_cast<uint32_t>(s);
        }
        points = std::move(reordered);
    }

    /// At most `capacity` nearest points within squared distance `max_sq`, in key order.
    /// Insertion into a sorted array for small capacities, a max-heap for large ones.
    struct BoundedSet {
        const int* original;
        std::vector<Key>& items;
        std::size_t capacity;
        float max_sq;
        float worst;  // what worstDist() reports, updated when the set changes
        bool heap;

        BoundedSet(const int* slot_to_original, std::vector<Key>& buffer, std::size_t cap,
                   float bound)
            : original(slot_to_original),
              items(buffer),
              capacity(cap),
              max_sq(bound),
              worst(bound),
              heap(cap > static_cast<std::size_t>(kInsertionCapacity)) {
            items.clear();
        }
        [[nodiscard]] std::size_t size() const { return items.size(); }
        [[nodiscard]] bool full() const { return items.size() == capacity; }
        [[nodiscard]] float worstDist() const { return worst; }
        bool addPoint(float dist, uint32_t slot) {
            if (!(dist < max_sq)) return true;
            const Key c = make_key(dist, original[slot]);
            if (heap) {
                if (!full()) {
                    items.push_back(c);
                    std::push_heap(items.begin(), items.end());
                } else if (c < items.front()) {
                    std::pop_heap(items.begin(), items.end());
                    items.back() = c;
                    std::push_heap(items.begin(), items.end());
                }
                if (full()) worst = std::min(max_sq, just_above(key_dist(items.front())));
                return true;
            }
            if (full()) {
                if (!(c < items.back())) return true;
                items.pop_back();
            }
            items.push_back(c);
            std::size_t j = items.size() - 1;
            for (; j > 0 && c < items[j - 1]; --j) items[j] = items[j - 1];
            items[j] = c;
            if (full()) worst = std::min(max_sq, just_above(key_dist(items.back())));
            return true;
        }
        void finish() {
            if (heap) std::sort_heap(items.begin(), items.end());
        }
    };

    /// Every point closer than squared distance `max_sq`, appended to `items` in traversal order.
    struct AllWithin {
        const int* original;
        std::vector<Key>& items;
        std::size_t first;
        float max_sq;
        AllWithin(const int* slot_to_original, std::vector<Key>& buffer, float bound)
            : original(slot_to_original), items(buffer), first(buffer.size()), max_sq(bound) {}
        [[nodiscard]] std::size_t size() const { return items.size() - first; }
        [[nodiscard]] bool full() const { return true; }
        [[nodiscard]] float worstDist() const { return max_sq; }
        bool addPoint(float dist, uint32_t slot) {
            if (dist < max_sq) items.push_back(make_key(dist, original[slot]));
            return true;
        }
    };

    /// Counts the points closer than squared distance `max_sq`.
    struct CountWithin {
        float max_sq;
        int64_t count = 0;
        [[nodiscard]] std::size_t size() const { return static_cast<std::size_t>(count); }
        [[nodiscard]] bool full() const { return true; }
        [[nodiscard]] float worstDist() const { return max_sq; }
        bool addPoint(float dist, uint32_t) {
            count += dist < max_sq ? 1 : 0;
            return true;
        }
    };

    /// Accumulates the moments about the query without storing the neighbours.
    struct MomentsSet {
        const Eigen::Vector3f* pts;
        float max_sq;
        detail::MomentSums sums;
        MomentsSet(const Eigen::Vector3f* data, float bound, const Eigen::Vector3f& q)
            : pts(data), max_sq(bound), sums(q) {}
        [[nodiscard]] std::size_t size() const { return static_cast<std::size_t>(sums.count()); }
        [[nodiscard]] bool full() const { return true; }
        [[nodiscard]] float worstDist() const { return max_sq; }
        bool addPoint(float dist, uint32_t slot) {
            if (dist < max_sq) sums.add(pts[slot]);
            return true;
        }
    };

    static std::vector<Key>& scratch() {
        thread_local std::vector<Key> buffer;
        return buffer;
    }

    /// k nearest into `out` (sorted). Returns the count.
    std::size_t knn(const Eigen::Vector3f& q, int k, std::vector<Key>& out) const {
        out.clear();
        ensure_index();
        if (!tree || k <= 0 || !is_finite(q)) return 0;
        const std::size_t cap = std::min(static_cast<std::size_t>(k), points.size());
        BoundedSet set(original.data(), out, cap, kInf);
        tree->findNeighbors(set, q.data(), nanoflann::SearchParams());
        set.finish();
        return out.size();
    }

    /// The neighbours of `q`, appended to `out` (which keeps its earlier entries). Returns the
    /// number appended.
    std::size_t radius(const Eigen::Vector3f& q, float r, const RadiusSearchOptions& options,
                       std::vector<Key>& out) const {
        ensure_index();
        if (!tree || !is_finite(q)) return 0;
        const float r2 = r * r;
        if (options.max_results > 0) {
            const std::size_t cap =
                std::min(static_cast<std::size_t>(options.max_results), points.size());
            auto& bounded = bounded_scratch();
            BoundedSet set(original.data(), bounded, cap, r2);
            tree->findNeighbors(set, q.data(), nanoflann::SearchParams());
            set.finish();
            out.insert(out.end(), bounded.begin(), bounded.end());
            return bounded.size();
        }
        AllWithin set(original.data(), out, r2);
        tree->findNeighbors(set, q.data(), nanoflann::SearchParams());
        if (options.sorted) sort_radius_keys(out.data() + set.first, set.size(), r2);
        return set.size();
    }

    static std::vector<Key>& bounded_scratch() {
        thread_local std::vector<Key> buffer;
        return buffer;
    }

    static void emit(const Key* found, std::size_t n, int* indices, float* dists) {
        for (std::size_t j = 0; j < n; ++j) {
            indices[j] = key_index(found[j]);
            dists[j] = key_dist(found[j]);
        }
    }
};

namespace {
void check_radius(float radius, const char* where) {
    if (!(radius >= 0.0f) || !std::isfinite(radius)) {
        throw InvalidArgument(std::string(where) + ": radius must be finite and >= 0, got " +
                              std::to_string(radius));
    }
}
void check_k(int k, const char* where) {
    if (k < 0)
        throw InvalidArgument(std::string(where) + ": k must be >= 0, got " + std::to_string(k));
}
void check_options(const RadiusSearchOptions& options, const char* where) {
    if (options.max_results < 0) {
        throw InvalidArgument(std::string(where) + ": max_results must be >= 0, got " +
                              std::to_string(options.max_results));
    }
}
}  // namespace

KdTree::KdTree(const PointCloud& cloud, const KdTreeParams& params)
    : impl_(std::make_unique<Impl>()) {
    impl_->build(cloud.positions, params);
}

KdTree::KdTree(std::span<const Eigen::Vector3f> points, const KdTreeParams& params)
    : impl_(std::make_unique<Impl>()) {
    impl_->build(points, params);
}

KdTree::~KdTree() = default;
KdTree::KdTree(KdTree&&) noexcept = default;
KdTree& KdTree::operator=(KdTree&&) noexcept = default;

std::size_t KdTree::size() const { return impl_->compact.size(); }
std::size_t KdTree::source_size() const { return impl_->source_size; }

const Eigen::Vector3f& KdTree::point(int index) const {
    if (index < 0 || static_cast<std::size_t>(index) >= impl_->source_size ||
        impl_->slot_of[static_cast<std::size_t>(index)] < 0) {
        throw InvalidArgument("KdTree::point: index " + std::to_string(index) +
                              " is not a finite point of the tree's source");
    }
    return impl_
        ->compact[static_cast<std::size_t>(impl_->slot_of[static_cast<std::size_t>(index)])];
}

bool KdTree::contains(int index) const {
    return index >= 0 && static_cast<std::size_t>(index) < impl_->source_size &&
           impl_->slot_of[static_cast<std::size_t>(index)] >= 0;
}

int KdTree::knn(const Eigen::Vector3f& query, int k, Indices& indices,
                std::vector<float>& sq_distances) const {
    check_k(k, "KdTree::knn");
    auto& buffer = Impl::scratch();
    const std::size_t n = impl_->knn(query, k, buffer);
    indices.resize(n);
    sq_distances.resize(n);
    Impl::emit(buffer.data(), n, indices.data(), sq_distances.data());
    return static_cast<int>(n);
}

int KdTree::radius(const Eigen::Vector3f& query, float radius, Indices& indices,
                   std::vector<float>& sq_distances, const RadiusSearchOptions& options) const {
    check_radius(radius, "KdTree::radius");
    check_options(options, "KdTree::radius");
    auto& buffer = Impl::scratch();
    buffer.clear();
    const std::size_t n = impl_->radius(query, radius, options, buffer);
    indices.resize(n);
    sq_distances.resize(n);
    Impl::emit(buffer.data(), n, indices.data(), sq_distances.data());
    return static_cast<int>(n);
}

NeighborhoodBatch KdTree::knn_batch(std::span<const Eigen::Vector3f> queries, int k,
                                    int threads) const {
    check_k(k, "KdTree::knn_batch");
    NeighborhoodBatch out;
    const auto nq = static_cast<int64_t>(queries.size());
    out.offsets.assign(static_cast<std::size_t>(nq) + 1, 0);
    const std::size_t per = std::min(static_cast<std::size_t>(k), size());
    // Fixed stride per query (a non-finite query finds nothing), compacted afterwards.
    std::vector<int> counts(static_cast<std::size_t>(nq), 0);
    out.indices.resize(static_cast<std::size_t>(nq) * per);
    out.sq_distances.resize(out.indices.size());
    parallel_for(
        0, nq,
        [&](int64_t q) {
            auto& buffer = Impl::scratch();
            const std::size_t n = impl_->knn(queries[static_cast<std::size_t>(q)], k, buffer);
            const std::size_t base = static_cast<std::size_t>(q) * per;
            Impl::emit(buffer.data(), n, out.indices.data() + base, out.sq_distances.data() + base);
            counts[static_cast<std::size_t>(q)] = static_cast<int>(n);
        },
        {.threads = threads});
    std::size_t write = 0;
    for (int64_t q = 0; q < nq; ++q) {
        const std::size_t base = static_cast<std::size_t>(q) * per;
        const auto n = static_cast<std::size_t>(counts[static_cast<std::size_t>(q)]);
        if (write != base) {
            std::copy_n(out.indices.begin() + static_cast<std::ptrdiff_t>(base), n,
                        out.indices.begin() + static_cast<std::ptrdiff_t>(write));
            std::copy_n(out.sq_distances.begin() + static_cast<std::ptrdiff_t>(base), n,
                        out.sq_distances.begin() + static_cast<std::ptrdiff_t>(write));
        }
        write += n;
        out.offsets[static_cast<std::size_t>(q) + 1] = static_cast<int64_t>(write);
    }
    out.indices.resize(write);
    out.sq_distances.resize(write);
    return out;
}

NeighborhoodBatch KdTree::radius_batch(std::span<const Eigen::Vector3f> queries, float radius,
                                       const RadiusSearchOptions& options, int threads) const {
    check_radius(radius, "KdTree::radius_batch");
    check_options(options, "KdTree::radius_batch");
    NeighborhoodBatch out;
    const auto nq = static_cast<int64_t>(queries.size());
    out.offsets.assign(static_cast<std::size_t>(nq) + 1, 0);
    const int64_t blocks = (nq + kBatchBlock - 1) / kBatchBlock;
    // A wave of blocks is searched in parallel into per-block key buffers that are reused from
    // wave to wave (so they stay in warm memory), then appended to the output in block order.
    // Results reach fresh memory once, and the layout does not depend on the thread count.
    std::vector<std::vector<Key>> wave(static_cast<std::size_t>(std::min(blocks, kWaveBlocks)));
    // The output is reserved from a count over a strided sample of the queries (which spans
    // the whole set, unlike the first wave), so that it is rarely reallocated while it grows;
    // reserved pages that stay unused are never touched.
    impl_->ensure_index();
    if (nq > 0) {
        const int64_t samples = (nq + kSampleStride - 1) / kSampleStride;
        std::vector<int64_t> sample_counts(static_cast<std::size_t>(samples), 0);
        const float r2 = radius * radius;
        parallel_for(0, samples,
                     [&](int64_t s) {
                         const Eigen::Vector3f& q =
                             queries[static_cast<std::size_t>(s * kSampleStride)];
                         if (!impl_->tree || !is_finite(q)) return;
                         Impl::CountWithin set{r2};
                         impl_->tree->findNeighbors(set, q.data(), nanoflann::SearchParams());
                         sample_counts[static_cast<std::size_t>(s)] = set.count;
                     },
                     {.threads = threads});
        int64_t sampled = 0;
        for (const int64_t c : sample_counts) sampled += c;
        auto estimate = static_cast<double>(sampled) * kSampleStride * kReserveMargin;
        if (options.max_results > 0)
            estimate = std::min(estimate,
                                static_cast<double>(options.max_results) * static_cast<double>(nq));
        const auto capacity = static_cast<std::size_t>(estimate) + 1024;
        out.indices.reserve(capacity);
        out.sq_distances.reserve(capacity);
    }
    for (int64_t w0 = 0; w0 < blocks; w0 += kWaveBlocks) {
        const int64_t w1 = std::min(blocks, w0 + kWaveBlocks);
        parallel_for(w0, w1,
                     [&](int64_t b) {
                         auto& keys = wave[static_cast<std::size_t>(b - w0)];
                         keys.clear();
                         const int64_t end = std::min(nq, (b + 1) * kBatchBlock);
                         for (int64_t q = b * kBatchBlock; q < end; ++q) {
                             const std::size_t n = impl_->radius(
                                 queries[static_cast<std::size_t>(q)], radius, options, keys);
                             out.offsets[static_cast<std::size_t>(q) + 1] =
                                 static_cast<int64_t>(n);  // a count until the prefix sum
                         }
                     },
                     {.threads = threads, .grain = 1});
        std::size_t total = out.indices.size();
        for (const auto& keys : wave) total += keys.size();
        if (total > out.indices.capacity()) {
            // The sample underestimated: reserve at the density seen so far.
            const auto done = static_cast<double>(std::min(nq, w1 * kBatchBlock));
            const auto estimate = static_cast<std::size_t>(
                static_cast<double>(total) * static_cast<double>(nq) / done * kReserveMargin);
            const std::size_t capacity = std::max(total, estimate);
            out.indices.reserve(capacity);
            out.sq_distances.reserve(capacity);
        }
        for (int64_t b = w0; b < w1; ++b) {
            for (const Key k : wave[static_cast<std::size_t>(b - w0)]) {
                out.indices.push_back(key_index(k));
                out.sq_distances.push_back(key_dist(k));
            }
        }
    }
    for (int64_t q = 0; q < nq; ++q)
        out.offsets[static_cast<std::size_t>(q) + 1] += out.offsets[static_cast<std::size_t>(q)];
    return out;
}

NeighborhoodMoments KdTree::radius_moments(const Eigen::Vector3f& query, float radius) const {
    check_radius(radius, "KdTree::radius_moments");
    impl_->ensure_index();
    if (!impl_->tree || !is_finite(query)) return detail::MomentSums(query).moments();
    Impl::MomentsSet set(impl_->points.data(), radius * radius, query);
    impl_->tree->findNeighbors(set, query.data(), nanoflann::SearchParams());
    return set.sums.moments();
}

NeighborhoodMoments KdTree::knn_moments(const Eigen::Vector3f& query, int k) const {
    check_k(k, "KdTree::knn_moments");
    auto& buffer = Impl::scratch();
    impl_->knn(query, k, buffer);
    detail::MomentSums sums(query);
    for (const Key c : buffer) {
        const auto slot = impl_->slot_of[static_cast<std::size_t>(key_index(c))];
        sums.add(impl_->compact[static_cast<std::size_t>(slot)]);
    }
    return sums.moments();
}

}  // namespace pointkit
