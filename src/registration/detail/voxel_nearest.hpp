// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Exact nearest neighbour within a small radius on a dense voxel grid: ICP's warm-started
// searches (the bound is the distance to the previous match, usually a fraction of the point
// spacing) touch one to eight cells here instead of descending the k-d tree.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "pointkit/search/kdtree.hpp"

namespace pointkit::detail {

class VoxelNearest {
  public:
    /// Grid over the points of `tree` with cells of about twice their median spacing. `usable()`
    /// is false when the grid would be too large for the cloud (then use the tree).
    explicit VoxelNearest(const KdTree& tree) {
        const auto n = tree.source_size();
        std::vector<Eigen::Vector3f> pts;
        std::vector<int> ids;
        pts.reserve(tree.size());
        ids.reserve(tree.size());
        for (std::size_t i = 0; i < n; ++i) {
            if (!tree.contains(static_cast<int>(i))) continue;
            pts.push_back(tree.point(static_cast<int>(i)));
            ids.push_back(static_cast<int>(i));
        }
        if (pts.size() < 2) return;
        // Median nearest-neighbour spacing of up to 256 evenly spread points.
        std::vector<float> spacing;
        const std::size_t stride = std::max<std::size_t>(1, pts.size() / 256);
        Indices idx;
        std::vector<float> d2;
        for (std::size_t i = 0; i < pts.size(); i += stride)
            if (tree.knn(pts[i], 2, idx, d2) == 2 && d2[1] > 0.0f) spacing.push_back(d2[1]);
        if (spacing.empty()) return;
        std::nth_element(spacing.begin(), spacing.begin() + spacing.size() / 2, spacing.end());
        cell_ = 2.0f * std::sqrt(spacing[spacing.size() / 2]);
        inv_cell_ = 1.0f / cell_;
        Eigen::Vector3f lo = pts[0], hi = pts[0];
        for (const auto& p : pts) {
            lo = lo.cwiseMin(p);
            hi = hi.cwiseMax(p);
        }
        for (int a = 0; a < 3; ++a) {
            origin_[a] = std::floor(lo[a] * inv_cell_);
            const double cells = std::floor(hi[a] * inv_cell_) - origin_[a] + 1.0;
            if (!(cells < 1e6)) return;
            dims_[a] = static_cast<int64_t>(cells);
        }
        const int64_t total = dims_[0] * dims_[1] * dims_[2];
        // Dense offsets: at most 64 cells per point and 2^24 cells (64 MiB).
        if (total > std::min<int64_t>(int64_t{1} << 24, 64 * static_cast<int64_t>(pts.size())))
            return;
        std::vector<uint32_t> cell_of(pts.size());
        start_.assign(static_cast<std::size_t>(total) + 1, 0);
        for (std::size_t i = 0; i < pts.size(); ++i) {
            int64_t c[3];
            for (int a = 0; a < 3; ++a)
                c[a] = std::clamp<int64_t>(coord(pts[i][a], a), 0, dims_[a] - 1);
            cell_of[i] = static_cast<uint32_t>(c[0] + dims_[0] * (c[1] + dims_[1] * c[2]));
            ++start_[cell_of[i] + 1];
        }
        for (std::size_t c = 1; c < start_.size(); ++c) start_[c] += start_[c - 1];
        std::vector<uint32_t> fill(start_.begin(), start_.end() - 1);
        x_.resize(pts.size());
        y_.resize(pts.size());
        z_.resize(pts.size());
        ids_.resize(pts.size());
        for (std::size_t i = 0; i < pts.size(); ++i) {
            const uint32_t s = fill[cell_of[i]]++;
            x_[s] = pts[i].x();
            y_[s] = pts[i].y();
            z_[s] = pts[i].z();
            ids_[s] = ids[i];
        }
        usable_ = true;
    }

    [[nodiscard]] bool usable() const { return usable_; }

    /// Whether a search of radius `r` is cheap here (spans at most 3 cells per axis).
    [[nodiscard]] bool covers(float r) const { return usable_ && r <= cell_; }

    /// The point with the smallest (squared distance, index) among those with squared distance
    /// < r * r, or -1: exactly what KdTree::radius(q, r, ..., {.max_results = 1}) returns. The
    /// squared distance is summed as nanoflann's metric, ((dx^2 + dy^2) + dz^2) with d = q - p.
    int nearest(const Eigen::Vector3f& q, float r, float& sq_distance) const {
        const float r2 = r * r;
        // The cell range of the box q +- r, widened so float rounding never drops a cell.
        const float pad = r * 1.0e-5f + 1.0e-30f;
        int64_t lo[3], hi[3];
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::max<int64_t>(coord(q[a] - r - pad, a), 0);
            hi[a] = std::min<int64_t>(coord(q[a] + r + pad, a), dims_[a] - 1);
            if (lo[a] > hi[a]) return -1;
        }
        float best = r2;
        int best_id = -1;
        for (int64_t z = lo[2]; z <= hi[2]; ++z) {
            for (int64_t y = lo[1]; y <= hi[1]; ++y) {
                // The cells lo[0]..hi[0] of one row are one contiguous range of points.
                const int64_t row = dims_[0] * (y + dims_[1] * z);
                const uint32_t begin = start_[static_cast<std::size_t>(row + lo[0])];
                const uint32_t end = start_[static_cast<std::size_t>(row + hi[0] + 1)];
                for (uint32_t s = begin; s < end; ++s) {
                    const float dx = q.x() - x_[s];
                    const float dy = q.y() - y_[s];
                    const float dz = q.z() - z_[s];
                    const float d = dx * dx + dy * dy + dz * dz;
                    // best < r2 once a point is kept, so this also enforces d < r2.
                    if (d < best || (d == best && best_id >= 0 && ids_[s] < best_id)) {
                        best = d;
                        best_id = ids_[s];
                    }
                }
            }
        }
        if (best_id >= 0) sq_distance = best;
        return best_id;
    }

  private:
    [[nodiscard]] int64_t coord(float v, int a) const {
        const double c = std::floor(static_cast<double>(v * inv_cell_)) - origin_[a];
        // Clamp before the conversion: a query far outside the grid must not overflow.
        return static_cast<int64_t>(std::clamp(c, -1.0, static_cast<double>(dims_[a])));
    }

    bool usable_ = false;
    float cell_ = 0.0f;
    float inv_cell_ = 0.0f;
    double origin_[3] = {0.0, 0.0, 0.0};
    int64_t dims_[3] = {0, 0, 0};
    std::vector<uint32_t> start_;   // cell -> first point; cells + 1 entries
    std::vector<float> x_, y_, z_;  // points in cell order
    std::vector<int> ids_;          // original index of each
};

}  // namespace pointkit::detail
