// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Exact k-nearest-neighbour search over descriptor rows (any dimension, squared L2), as
// pcl::KdTreeFLANN<FeatureT> with its default exact single k-d tree. Ties are broken by row
// index, so results are deterministic. Header-only: the module globs only its top-level .cpp.

#include <algorithm>
#include <cstdint>
#include <limits>
#include <numeric>
#include <span>
#include <utility>
#include <vector>

#include "pointkit/core/descriptors.hpp"

namespace pointkit::detail {

class DescriptorKdTree {
  public:
    /// Builds over the rows `rows` of `descriptors` (an empty span = every valid row). The tree
    /// keeps its own copy of the rows; results are indices into `descriptors`.
    explicit DescriptorKdTree(const Descriptors& descriptors, std::span<const int> rows = {},
                              int leaf_size = 12)
        : dim_(descriptors.dim), leaf_size_(std::max(1, leaf_size)) {
        std::vector<int> ids;
        if (rows.empty()) {
            for (std::size_t i = 0; i < descriptors.rows(); ++i)
                if (descriptors.is_valid(i)) ids.push_back(static_cast<int>(i));
        } else {
            ids.assign(rows.begin(), rows.end());
        }
        const std::size_t n = ids.size();
        data_.resize(n * static_cast<std::size_t>(dim_));
        ids_ = ids;
        for (std::size_t i = 0; i < n; ++i) {
            const auto r = descriptors.row(static_cast<std::size_t>(ids[i]));
            std::copy(r.begin(), r.end(), data_.begin() + static_cast<std::ptrdiff_t>(i * dim_));
        }
        std::vector<uint32_t> order(n);
        std::iota(order.begin(), order.end(), 0U);
        if (n > 0) build(order, 0, static_cast<uint32_t>(n));
        // Reorder the rows into leaf order so leaves are contiguous.
        std::vector<float> data(data_.size());
        std::vector<int> sorted_ids(n);
        for (std::size_t i = 0; i < n; ++i) {
            std::copy_n(data_.begin() + static_cast<std::ptrdiff_t>(order[i] * dim_), dim_,
                        data.begin() + static_cast<std::ptrdiff_t>(i * dim_));
            sorted_ids[i] = ids_[order[i]];
        }
        data_ = std::move(data);
        ids_ = std::move(sorted_ids);
    }

    [[nodiscard]] std::size_t size() const { return ids_.size(); }
    [[nodiscard]] int dim() const { return dim_; }

    /// The k nearest rows of `query` (dim values), nearest first (ties by row index). Returns
    /// how many were found (min(k, size())).
    int knn(const float* query, int k, std::vector<int>& indices,
            std::vector<float>& sq_distances) const {
        indices.clear();
        sq_distances.clear();
        if (k <= 0 || ids_.empty()) return 0;
        Search s;
        s.query = query;
        s.k = std::min<std::size_t>(static_cast<std::size_t>(k), ids_.size());
        s.heap.reserve(s.k + 1);
        s.offsets.assign(static_cast<std::size_t>(dim_), 0.0f);
        search(0, 0.0f, s);
        std::sort_heap(s.heap.begin(), s.heap.end());
        for (const auto& [d, id] : s.heap) {
            indices.push_back(id);
            sq_distances.push_back(d);
        }
        return static_cast<int>(indices.size());
    }

  private:
    struct Node {
        int32_t left = -1;  ///< child nodes, or -1 for a leaf
        int32_t right = -1;
        int32_t split_dim = 0;
        float split = 0.0f;
        uint32_t begin = 0;  ///< leaf rows [begin, end) in leaf order
        uint32_t end = 0;
    };
    struct Search {
        const float* query = nullptr;
        std::size_t k = 1;
        std::vector<std::pair<float, int>> heap;  ///< max-heap on (distance, id)
        std::vector<float> offsets;               ///< per-dimension offset to the current cell
        [[nodiscard]] float worst() const {
            return heap.size() < k ? std::numeric_limits<float>::infinity() : heap.front().first;
        }
    };

    const float* row(uint32_t i) const { return data_.data() + static_cast<std::size_t>(i) * dim_; }

    int32_t build(std::vector<uint32_t>& order, uint32_t begin, uint32_t end) {
        const auto index = static_cast<int32_t>(nodes_.size());
        nodes_.emplace_back();
        if (end - begin <= static_cast<uint32_t>(leaf_size_)) {
            nodes_[static_cast<std::size_t>(index)].begin = begin;
            nodes_[static_cast<std::size_t>(index)].end = end;
            return index;
        }
        // Split the dimension of largest spread at its median (exact tree, as FLANN's single
        // index; the split rule affects only speed, never results).
        int best_dim = 0;
        float best_spread = -1.0f;
        for (int d = 0; d < dim_; ++d) {
            float lo = std::numeric_limits<float>::infinity();
            float hi = -lo;
            for (uint32_t i = begin; i < end; ++i) {
                const float v = row(order[i])[d];
                lo = std::min(lo, v);
                hi = std::max(hi, v);
            }
            if (hi - lo > best_spread) {
                best_spread = hi - lo;
                best_dim = d;
            }
        }
        if (best_spread <= 0.0f) {  // all rows identical: one leaf
            nodes_[static_cast<std::size_t>(index)].begin = begin;
            nodes_[static_cast<std::size_t>(index)].end = end;
            return index;
        }
        const uint32_t mid = begin + (end - begin) / 2;
        std::nth_element(
            order.begin() + begin, order.begin() + mid, order.begin() + end,
            [&](uint32_t a, uint32_t b) { return row(a)[best_dim] < row(b)[best_dim]; });
        const float split = row(order[mid])[best_dim];
        const int32_t left = build(order, begin, mid);
        const int32_t right = build(order, mid, end);
        Node& node = nodes_[static_cast<std::size_t>(index)];
        node.left = left;
        node.right = right;
        node.split_dim = best_dim;
        node.split = split;
        return index;
    }

    void search(int32_t node_index, float min_dist, Search& s) const {
        const Node& node = nodes_[static_cast<std::size_t>(node_index)];
        if (node.left < 0) {
            for (uint32_t i = node.begin; i < node.end; ++i) {
                const float* r = row(i);
                float d = 0.0f;
                for (int j = 0; j < dim_; ++j) {
                    const float diff = r[j] - s.query[j];
                    d += diff * diff;
                }
                const std::pair<float, int> cand{d, ids_[i]};
                if (s.heap.size() < s.k) {
                    s.heap.push_back(cand);
                    std::push_heap(s.heap.begin(), s.heap.end());
                } else if (cand < s.heap.front()) {
                    std::pop_heap(s.heap.begin(), s.heap.end());
                    s.heap.back() = cand;
                    std::push_heap(s.heap.begin(), s.heap.end());
                }
            }
            return;
        }
        // Left holds values <= split, right values >= split (the median may sit on both sides).
        const float diff = s.query[node.split_dim] - node.split;
        const int32_t near = diff <= 0.0f ? node.left : node.right;
        const int32_t far = diff <= 0.0f ? node.right : node.left;
        search(near, min_dist, s);
        const auto d = static_cast<std::size_t>(node.split_dim);
        const float old = s.offsets[d];
        const float far_dist = min_dist - old * old + diff * diff;
        if (far_dist <= s.worst()) {  // <=: an equal distance may still win on the index tie
            s.offsets[d] = diff;
            search(far, far_dist, s);
            s.offsets[d] = old;
        }
    }

    int dim_ = 0;
    int leaf_size_ = 12;
    std::vector<float> data_;
    std::vector<int> ids_;
    std::vector<Node> nodes_;
};

}  // namespace pointkit::detail
