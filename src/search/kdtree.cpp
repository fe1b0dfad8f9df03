// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/search/kdtree.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>

#include <nanoflann.hpp>

#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"

namespace pointkit {

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
/// Queries per block in the batch calls: fixed, so the output layout never depends on threads.
constexpr int64_t kBatchBlock = 128;
/// Bounded result sets switch from insertion into a sorted array to a binary heap above this.
constexpr int kInsertionCapacity = 48;

/// nanoflann dataset adaptor over the tree's own (leaf-ordered) copy of the points.
struct PointsAdaptor {
    const std::vector<Eigen::Vector3f>* points = nullptr;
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

/// The smallest float strictly greater than `v`: nanoflann's leaf test is `dist < worst`, so
/// reporting this as the worst distance admits points at exactly the k-th distance (ties).
inline float just_above(float v) { return std::nextafter(v, kInf); }

/// A (squared distance, slot) candidate; ordered by distance, ties by original index.
struct Candidate {
    float dist;
    uint32_t slot;
};

}  // namespace

struct KdTree::Impl {
    std::vector<Eigen::Vector3f> points;  // finite points in leaf order
    std::vector<int> original;            // slot -> original index
    std::vector<int> slot_of;             // original index -> slot (-1 for non-finite)
    std::size_t source_size = 0;
    PointsAdaptor adaptor;
    std::unique_ptr<NanoTree> tree;

    [[nodiscard]] bool before(const Candidate& a, const Candidate& b) const {
        return a.dist < b.dist || (a.dist == b.dist && original[a.slot] < original[b.slot]);
    }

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
        slot_of.assign(source_size, -1);
        std::vector<Eigen::Vector3f> compact;
        std::vector<int> compact_original;
        compact.reserve(source_size);
        compact_original.reserve(source_size);
        for (std::size_t i = 0; i < source_size; ++i) {
            if (!is_finite(input[i])) continue;
            compact.push_back(input[i]);
            compact_original.push_back(static_cast<int>(i));
        }
        points = std::move(compact);
        adaptor.points = &points;
        if (points.empty()) return;
            // GCC 12 reports a false "potential null pointer dereference" inside nanoflann's
            // index-array resize once it is inlined here.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wnull-dereference"
        tree = std::make_unique<NanoTree>(
            3, adaptor,
            nanoflann::KDTreeSingleIndexAdaptorParams(static_cast<std::size_t>(params.leaf_size)));
#pragma GCC diagnostic pop
        // Store the points in leaf order so a leaf scan reads contiguous memory: permute the
        // data by the tree's index array and make that array the identity. The nodes only
        // refer to ranges of the index array, so the tree stays valid.
        auto& order = tree->vAcc;
        std::vector<Eigen::Vector3f> reordered(points.size());
        original.resize(points.size());
        for (std::size_t s = 0; s < order.size(); ++s) {
            reordered[s] = points[order[s]];
            original[s] = compact_original[order[s]];
            order[s] = static_cast<uint32_t>(s);
        }
        points = std::move(reordered);
        for (std::size_t s = 0; s < original.size(); ++s)
            slot_of[static_cast<std::size_t>(original[s])] = static_cast<int>(s);
    }

    /// At most `capacity` nearest points within squared distance `max_sq`, in (dist, index)
    /// order. Insertion into a sorted array for small capacities, a heap for large ones.
    struct BoundedSet {
        const Impl& impl;
        std::vector<Candidate>& items;
        std::size_t capacity;
        float max_sq;
        bool heap;

        BoundedSet(const Impl& owner, std::vector<Candidate>& buffer, std::size_t cap, float bound)
            : impl(owner),
              items(buffer),
              capacity(cap),
              max_sq(bound),
              heap(cap > static_cast<std::size_t>(kInsertionCapacity)) {
            items.clear();
        }
        [[nodiscard]] std::size_t size() const { return items.size(); }
        [[nodiscard]] bool full() const { return items.size() == capacity; }
        [[nodiscard]] float worstDist() const {
            if (!full()) return max_sq;
            return std::min(max_sq, just_above(heap ? items.front().dist : items.back().dist));
        }
        bool addPoint(float dist, uint32_t slot) {
            if (!(dist < max_sq)) return true;
            const Candidate c{dist, slot};
            auto less = [this](const Candidate& a, const Candidate& b) {
                return impl.before(a, b);
            };
            if (heap) {
                if (!full()) {
                    items.push_back(c);
                    std::push_heap(items.begin(), items.end(), less);
                } else if (less(c, items.front())) {
                    std::pop_heap(items.begin(), items.end(), less);
                    items.back() = c;
                    std::push_heap(items.begin(), items.end(), less);
                }
                return true;
            }
            if (full()) {
                if (!less(c, items.back())) return true;
                items.pop_back();
            }
            auto pos = items.end();
            while (pos != items.begin() && less(c, *(pos - 1))) --pos;
            items.insert(pos, c);
            return true;
        }
        void finish() {
            if (heap)
                std::sort_heap(
                    items.begin(), items.end(),
                    [this](const Candidate& a, const Candidate& b) { return impl.before(a, b); });
        }
    };

    /// Every point closer than squared distance `max_sq`, in traversal order.
    struct AllWithin {
        std::vector<Candidate>& items;
        float max_sq;
        AllWithin(std::vector<Candidate>& buffer, float bound) : items(buffer), max_sq(bound) {
            items.clear();
        }
        [[nodiscard]] std::size_t size() const { return items.size(); }
        [[nodiscard]] bool full() const { return true; }
        [[nodiscard]] float worstDist() const { return max_sq; }
        bool addPoint(float dist, uint32_t slot) {
            if (dist < max_sq) items.push_back({dist, slot});
            return true;
        }
    };

    /// Accumulates the moments about the query without storing the neighbours.
    struct MomentsSet {
        const Eigen::Vector3f* pts;
        float max_sq;
        double acc[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
        int count = 0;
        double qx, qy, qz;
        MomentsSet(const Eigen::Vector3f* data, float bound, const Eigen::Vector3f& q)
            : pts(data), max_sq(bound), qx(q.x()), qy(q.y()), qz(q.z()) {}
        [[nodiscard]] std::size_t size() const { return static_cast<std::size_t>(count); }
        [[nodiscard]] bool full() const { return true; }
        [[nodiscard]] float worstDist() const { return max_sq; }
        bool addPoint(float dist, uint32_t slot) {
            if (!(dist < max_sq)) return true;
            const Eigen::Vector3f& p = pts[slot];
            const double x = static_cast<double>(p.x()) - qx;
            const double y = static_cast<double>(p.y()) - qy;
            const double z = static_cast<double>(p.z()) - qz;
            acc[0] += x;
            acc[1] += y;
            acc[2] += z;
            acc[3] += x * x;
            acc[4] += x * y;
            acc[5] += x * z;
            acc[6] += y * y;
            acc[7] += y * z;
            acc[8] += z * z;
            ++count;
            return true;
        }
    };

    static std::vector<Candidate>& scratch() {
        thread_local std::vector<Candidate> buffer;
        return buffer;
    }

    /// k nearest into `out` (sorted). Returns the count.
    std::size_t knn(const Eigen::Vector3f& q, int k, std::vector<Candidate>& out) const {
        out.clear();
        if (!tree || k <= 0 || !is_finite(q)) return 0;
        const std::size_t cap = std::min(static_cast<std::size_t>(k), points.size());
        BoundedSet set(*this, out, cap, kInf);
        tree->findNeighbors(set, q.data(), nanoflann::SearchParams());
        set.finish();
        return out.size();
    }

    std::size_t radius(const Eigen::Vector3f& q, float r, const RadiusSearchOptions& options,
                       std::vector<Candidate>& out) const {
        out.clear();
        if (!tree || !is_finite(q)) return 0;
        const float r2 = r * r;
        if (options.max_results > 0) {
            const std::size_t cap =
                std::min(static_cast<std::size_t>(options.max_results), points.size());
            BoundedSet set(*this, out, cap, r2);
            tree->findNeighbors(set, q.data(), nanoflann::SearchParams());
            set.finish();
        } else {
            AllWithin set(out, r2);
            tree->findNeighbors(set, q.data(), nanoflann::SearchParams());
            if (options.sorted) {
                std::sort(out.begin(), out.end(),
                          [this](const Candidate& a, const Candidate& b) { return before(a, b); });
            }
        }
        return out.size();
    }

    void emit(const std::vector<Candidate>& found, int* indices, float* dists) const {
        for (std::size_t j = 0; j < found.size(); ++j) {
            indices[j] = original[found[j].slot];
            dists[j] = found[j].dist;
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

std::size_t KdTree::size() const { return impl_->points.size(); }
std::size_t KdTree::source_size() const { return impl_->source_size; }

const Eigen::Vector3f& KdTree::point(int index) const {
    if (index < 0 || static_cast<std::size_t>(index) >= impl_->source_size ||
        impl_->slot_of[static_cast<std::size_t>(index)] < 0) {
        throw InvalidArgument("KdTree::point: index " + std::to_string(index) +
                              " is not a finite point of the tree's source");
    }
    return impl_->points[static_cast<std::size_t>(impl_->slot_of[static_cast<std::size_t>(index)])];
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
    impl_->emit(buffer, indices.data(), sq_distances.data());
    return static_cast<int>(n);
}

int KdTree::radius(const Eigen::Vector3f& query, float radius, Indices& indices,
                   std::vector<float>& sq_distances, const RadiusSearchOptions& options) const {
    check_radius(radius, "KdTree::radius");
    check_options(options, "KdTree::radius");
    auto& buffer = Impl::scratch();
    const std::size_t n = impl_->radius(query, radius, options, buffer);
    indices.resize(n);
    sq_distances.resize(n);
    impl_->emit(buffer, indices.data(), sq_distances.data());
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
    parallel_for(0, nq,
                 [&](int64_t q) {
                     auto& buffer = Impl::scratch();
                     const std::size_t n =
                         impl_->knn(queries[static_cast<std::size_t>(q)], k, buffer);
                     const std::size_t base = static_cast<std::size_t>(q) * per;
                     impl_->emit(buffer, out.indices.data() + base, out.sq_distances.data() + base);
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
    struct Block {
        std::vector<int> indices;
        std::vector<float> dists;
    };
    const int64_t blocks = (nq + kBatchBlock - 1) / kBatchBlock;
    std::vector<Block> parts(static_cast<std::size_t>(blocks));
    std::vector<int64_t> counts(static_cast<std::size_t>(nq), 0);
    parallel_for(0, blocks,
                 [&](int64_t b) {
                     auto& buffer = Impl::scratch();
                     Block& part = parts[static_cast<std::size_t>(b)];
                     const int64_t end = std::min(nq, (b + 1) * kBatchBlock);
                     for (int64_t q = b * kBatchBlock; q < end; ++q) {
                         const std::size_t n = impl_->radius(queries[static_cast<std::size_t>(q)],
                                                             radius, options, buffer);
                         const std::size_t base = part.indices.size();
                         part.indices.resize(base + n);
                         part.dists.resize(base + n);
                         impl_->emit(buffer, part.indices.data() + base, part.dists.data() + base);
                         counts[static_cast<std::size_t>(q)] = static_cast<int64_t>(n);
                     }
                 },
                 {.threads = threads, .grain = 1});
    for (int64_t q = 0; q < nq; ++q)
        out.offsets[static_cast<std::size_t>(q) + 1] =
            out.offsets[static_cast<std::size_t>(q)] + counts[static_cast<std::size_t>(q)];
    out.indices.resize(static_cast<std::size_t>(out.offsets.back()));
    out.sq_distances.resize(out.indices.size());
    std::size_t write = 0;
    for (auto& part : parts) {
        std::copy(part.indices.begin(), part.indices.end(),
                  out.indices.begin() + static_cast<std::ptrdiff_t>(write));
        std::copy(part.dists.begin(), part.dists.end(),
                  out.sq_distances.begin() + static_cast<std::ptrdiff_t>(write));
        write += part.indices.size();
        part = Block{};
    }
    return out;
}

namespace {
NeighborhoodMoments make_moments(const double* acc, int count, const Eigen::Vector3f& origin) {
    NeighborhoodMoments m;
    m.count = count;
    m.origin = origin.cast<double>();
    m.sum = Eigen::Vector3d(acc[0], acc[1], acc[2]);
    m.sum_outer << acc[3], acc[4], acc[5], acc[4], acc[6], acc[7], acc[5], acc[7], acc[8];
    return m;
}
}  // namespace

NeighborhoodMoments KdTree::radius_moments(const Eigen::Vector3f& query, float radius) const {
    check_radius(radius, "KdTree::radius_moments");
    const double zero[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
    if (!impl_->tree || !is_finite(query)) return make_moments(zero, 0, query);
    Impl::MomentsSet set(impl_->points.data(), radius * radius, query);
    impl_->tree->findNeighbors(set, query.data(), nanoflann::SearchParams());
    return make_moments(set.acc, set.count, query);
}

NeighborhoodMoments KdTree::knn_moments(const Eigen::Vector3f& query, int k) const {
    check_k(k, "KdTree::knn_moments");
    auto& buffer = Impl::scratch();
    impl_->knn(query, k, buffer);
    double acc[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
    const double qx = query.x(), qy = query.y(), qz = query.z();
    for (const Candidate& c : buffer) {
        const Eigen::Vector3f& p = impl_->points[c.slot];
        const double x = static_cast<double>(p.x()) - qx;
        const double y = static_cast<double>(p.y()) - qy;
        const double z = static_cast<double>(p.z()) - qz;
        acc[0] += x;
        acc[1] += y;
        acc[2] += z;
        acc[3] += x * x;
        acc[4] += x * y;
        acc[5] += x * z;
        acc[6] += y * y;
        acc[7] += y * z;
        acc[8] += z * z;
    }
    return make_moments(acc, static_cast<int>(buffer.size()), query);
}

}  // namespace pointkit
