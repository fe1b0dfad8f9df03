// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/search/organized_neighbors.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <utility>

#include "pointkit/core/error.hpp"

namespace pointkit {

namespace {

void check_organized(const PointCloud& cloud, const char* where) {
    if (cloud.width == 0 || static_cast<std::size_t>(cloud.width) * cloud.height != cloud.size()) {
        throw InvalidArgument(std::string(where) + ": cloud is not organized (width " +
                              std::to_string(cloud.width) + " x height " +
                              std::to_string(cloud.height) + " != " + std::to_string(cloud.size()) +
                              " points)");
    }
}

void check_window(const OrganizedWindow& w, const char* where) {
    if (w.half_width < 0 || w.half_height < 0) {
        throw InvalidArgument(std::string(where) + ": window half sizes must be >= 0, got " +
                              std::to_string(w.half_width) + " x " + std::to_string(w.half_height));
    }
}

void check_index(const PointCloud& cloud, int index, const char* where) {
    if (index < 0 || static_cast<std::size_t>(index) >= cloud.size()) {
        throw InvalidArgument(std::string(where) + ": index " + std::to_string(index) +
                              " out of range for " + std::to_string(cloud.size()) + " points");
    }
}

/// Squared distance in the same summation order as the k-d tree, so both searches agree.
inline float sq_dist(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
    const float dx = a.x() - b.x();
    const float dy = a.y() - b.y();
    const float dz = a.z() - b.z();
    float r = 0.0f;
    r += dx * dx;
    r += dy * dy;
    r += dz * dz;
    return r;
}

/// Calls f(index) for every pixel of the window around (row, col), row-major.
template <typename F>
void for_window(const PointCloud& cloud, uint32_t row, uint32_t col, const OrganizedWindow& w,
                F&& f) {
    const int64_t r0 = std::max<int64_t>(0, static_cast<int64_t>(row) - w.half_height);
    const int64_t r1 = std::min<int64_t>(static_cast<int64_t>(cloud.height) - 1,
                                         static_cast<int64_t>(row) + w.half_height);
    const int64_t c0 = std::max<int64_t>(0, static_cast<int64_t>(col) - w.half_width);
    const int64_t c1 = std::min<int64_t>(static_cast<int64_t>(cloud.width) - 1,
                                         static_cast<int64_t>(col) + w.half_width);
    for (int64_t r = r0; r <= r1; ++r)
        for (int64_t c = c0; c <= c1; ++c) f(static_cast<int>(r * cloud.width + c));
}

using Hit = std::pair<float, int>;  // (squared distance, index): lexicographic = ties by index

void emit(std::vector<Hit>& hits, bool sort, std::size_t keep, Indices& indices,
          std::vector<float>& sq_distances) {
    if (keep < hits.size()) {
        std::partial_sort(hits.begin(), hits.begin() + static_cast<std::ptrdiff_t>(keep),
                          hits.end());
        hits.resize(keep);
    } else if (sort) {
        std::sort(hits.begin(), hits.end());
    }
    indices.resize(hits.size());
    sq_distances.resize(hits.size());
    for (std::size_t i = 0; i < hits.size(); ++i) {
        sq_distances[i] = hits[i].first;
        indices[i] = hits[i].second;
    }
}

std::vector<Hit>& scratch() {
    thread_local std::vector<Hit> hits;
    hits.clear();
    return hits;
}

}  // namespace

int organized_window_neighbors(const PointCloud& cloud, uint32_t row, uint32_t col,
                               const OrganizedWindow& window, Indices& indices) {
    constexpr const char* kWhere = "organized_window_neighbors";
    check_organized(cloud, kWhere);
    check_window(window, kWhere);
    if (row >= cloud.height || col >= cloud.width) {
        throw InvalidArgument(std::string(kWhere) + ": pixel (" + std::to_string(row) + ", " +
                              std::to_string(col) + ") outside the " + std::to_string(cloud.width) +
                              " x " + std::to_string(cloud.height) + " image");
    }
    indices.clear();
    for_window(cloud, row, col, window, [&](int i) {
        if (is_finite(cloud.positions[static_cast<std::size_t>(i)])) indices.push_back(i);
    });
    return static_cast<int>(indices.size());
}

int organized_radius(const PointCloud& cloud, int index, float radius,
                     const OrganizedWindow& window, Indices& indices,
                     std::vector<float>& sq_distances, const RadiusSearchOptions& options) {
    constexpr const char* kWhere = "organized_radius";
    check_organized(cloud, kWhere);
    check_window(window, kWhere);
    check_index(cloud, index, kWhere);
    if (!(radius >= 0.0f) || !std::isfinite(radius)) {
        throw InvalidArgument(std::string(kWhere) + ": radius must be finite and >= 0, got " +
                              std::to_string(radius));
    }
    if (options.max_results < 0) {
        throw InvalidArgument(std::string(kWhere) + ": max_results must be >= 0, got " +
                              std::to_string(options.max_results));
    }
    auto& hits = scratch();
    const Eigen::Vector3f& q = cloud.positions[static_cast<std::size_t>(index)];
    if (is_finite(q)) {
        const float r2 = radius * radius;
        const auto u = static_cast<uint32_t>(index);
        for_window(cloud, u / cloud.width, u % cloud.width, window, [&](int i) {
            const Eigen::Vector3f& p = cloud.positions[static_cast<std::size_t>(i)];
            if (!is_finite(p)) return;
            const float d = sq_dist(q, p);
            if (d < r2) hits.emplace_back(d, i);
        });
    }
    const std::size_t keep =
        options.max_results > 0 ? static_cast<std::size_t>(options.max_results) : hits.size();
    emit(hits, options.sorted || options.max_results > 0, keep, indices, sq_distances);
    return static_cast<int>(indices.size());
}

int organized_knn(const PointCloud& cloud, int index, int k, const OrganizedWindow& window,
                  Indices& indices, std::vector<float>& sq_distances) {
    constexpr const char* kWhere = "organized_knn";
    check_organized(cloud, kWhere);
    check_window(window, kWhere);
    check_index(cloud, index, kWhere);
    if (k < 0)
        throw InvalidArgument(std::string(kWhere) + ": k must be >= 0, got " + std::to_string(k));
    auto& hits = scratch();
    const Eigen::Vector3f& q = cloud.positions[static_cast<std::size_t>(index)];
    if (is_finite(q) && k > 0) {
        const auto u = static_cast<uint32_t>(index);
        for_window(cloud, u / cloud.width, u % cloud.width, window, [&](int i) {
            const Eigen::Vector3f& p = cloud.positions[static_cast<std::size_t>(i)];
            if (is_finite(p)) hits.emplace_back(sq_dist(q, p), i);
        });
    }
    emit(hits, true, std::min(hits.size(), static_cast<std::size_t>(k)), indices, sq_distances);
    return static_cast<int>(indices.size());
}

}  // namespace pointkit
