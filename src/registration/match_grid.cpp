// SPDX-License-Identifier: BSD-3-Clause
#include "registration/detail/match_grid.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace pointkit::detail {

namespace {

/// Points per occupied cell the side aims at (a surface's points per cell grow with the side
/// squared): the ball through a previous match then spans a few cells of a few points each.
constexpr float kTargetOccupancy = 4.0f;
/// Cells at most, per point (and at least kMinCells): bounds the memory of sparse boxes.
constexpr int64_t kCellsPerPoint = 8;
constexpr int64_t kMinCells = 4096;
/// A ball spanning more (y, z) rows of cells or more points than this is left to the k-d tree.
constexpr int kMaxRows = 9;
constexpr int kMaxScan = 64;
/// Nor a ball of radius beyond this, in cells (it spans too many).
constexpr float kMaxReach = 1.0f;
/// Relative widening of a ball's radius (the float distances are within a few 1e-7 of the exact
/// ones) and of a face's rounding margin, and an absolute floor for distances near zero.
constexpr float kSlack = 1e-5f;
constexpr float kFloor = 1e-12f;

int64_t cell_count(const float* extent, float side, int* dims) {
    int64_t cells = 1;
    for (int a = 0; a < 3; ++a) {
        const double d = std::floor(static_cast<double>(extent[a]) / static_cast<double>(side));
        const double clamped = std::min(d + 1.0, 1e6);
        dims[a] = static_cast<int>(clamped);
        cells *= dims[a];
        if (cells > (int64_t{1} << 40)) return cells;
    }
    return cells;
}

}  // namespace

MatchGrid::MatchGrid(const KdTree& tree) {
    ScratchVector<int> ids;
    ids.reserve(tree.size());
    float lo[3] = {std::numeric_limits<float>::infinity(), std::numeric_limits<float>::infinity(),
                   std::numeric_limits<float>::infinity()};
    float hi[3] = {-lo[0], -lo[1], -lo[2]};
    for (std::size_t i = 0; i < tree.source_size(); ++i) {
        const int id = static_cast<int>(i);
        if (!tree.contains(id)) continue;
        const Eigen::Vector3f& p = tree.point(id);
        if (!p.allFinite()) continue;
        ids.push_back(id);
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::min(lo[a], p[a]);
            hi[a] = std::max(hi[a], p[a]);
        }
    }
    if (ids.empty()) return;
    const auto m = static_cast<int64_t>(ids.size());
    float extent[3];
    float widest = 0.0f;
    for (int a = 0; a < 3; ++a) {
        extent[a] = hi[a] - lo[a];
        widest = std::max(widest, extent[a]);
        origin_[a] = lo[a];
    }
    if (!(widest > 0.0f) || !std::isfinite(widest)) widest = 1.0f;
    // A first side with about one cell per point over the box (flat boxes count as 1e-3 of the
    // widest extent thick), then the side at which the occupied cells would hold
    // kTargetOccupancy points, as on a surface.
    double volume = 1.0;
    for (float e : extent) volume *= std::max(static_cast<double>(e), 1e-3 * widest);
    auto side = static_cast<float>(std::cbrt(volume / static_cast<double>(m)));
    const int64_t cap = std::max(kCellsPerPoint * m, kMinCells);
    const auto fit = [&](float s) {
        while (cell_count(extent, s, dims_) > cap) s *= 1.25f;
        return s;
    };
    side = fit(side);
    {
        const float inv = 1.0f / side;
        ScratchVector<unsigned char> used(
            static_cast<std::size_t>(cell_count(extent, side, dims_)));
        int64_t occupied = 0;
        for (int id : ids) {
            const Eigen::Vector3f& p = tree.point(id);
            int64_t k = 0;
            for (int a = 2; a >= 0; --a) {
                const auto c = std::min(static_cast<int>((p[a] - lo[a]) * inv), dims_[a] - 1);
                k = k * dims_[a] + c;
            }
            occupied += used[static_cast<std::size_t>(k)] == 0 ? 1 : 0;
            used[static_cast<std::size_t>(k)] = 1;
        }
        const float occupancy = static_cast<float>(m) / static_cast<float>(occupied);
        side = fit(side * std::sqrt(kTargetOccupancy / occupancy));
    }
    side_ = side;
    inv_side_ = 1.0f / side;
    const int64_t cells = cell_count(extent, side_, dims_);
    // Counting sort of the points by cell.
    ScratchVector<int> cell(static_cast<std::size_t>(m));
    start_.assign(static_cast<std::size_t>(cells) + 1, 0);
    for (int64_t k = 0; k < m; ++k) {
        const Eigen::Vector3f& p = tree.point(ids[static_cast<std::size_t>(k)]);
        const int c =
            (cell_of(p.z(), 2) * dims_[1] + cell_of(p.y(), 1)) * dims_[0] + cell_of(p.x(), 0);
        cell[static_cast<std::size_t>(k)] = c;
        ++start_[static_cast<std::size_t>(c) + 1];
    }
    for (std::size_t c = 1; c < start_.size(); ++c) start_[c] += start_[c - 1];
    ScratchVector<int> next(start_.begin(), start_.end() - 1);
    // Padded by four: a run's last four-lane load may read past the last point.
    xs_.assign(static_cast<std::size_t>(m) + 4, 0.0f);
    ys_.assign(static_cast<std::size_t>(m) + 4, 0.0f);
    zs_.assign(static_cast<std::size_t>(m) + 4, 0.0f);
    ids_.resize(static_cast<std::size_t>(m));
    for (int64_t k = 0; k < m; ++k) {
        const int id = ids[static_cast<std::size_t>(k)];
        const Eigen::Vector3f& p = tree.point(id);
        const auto s = static_cast<std::size_t>(
            next[static_cast<std::size_t>(cell[static_cast<std::size_t>(k)])]++);
        xs_[s] = p.x();
        ys_[s] = p.y();
        zs_[s] = p.z();
        ids_[s] = id;
    }
}

void MatchGrid::Near::set_one(int i, const Eigen::Vector3f& p) {
    for (int k = 0; k < kSize; ++k) {
        x[k] = y[k] = z[k] = std::numeric_limits<float>::infinity();
        id[k] = -1;
    }
    x[0] = p.x();
    y[0] = p.y();
    z[0] = p.z();
    id[0] = i;
}

bool MatchGrid::nearest(const Eigen::Vector3f& q, float bound2, float extra, Hit& hit,
                        Near& near) const {
    if (ids_.empty()) return false;
    // Every point with float squared distance <= bound2 lies within r of q along each axis.
    // The scan covers `extra` more: `near` takes the points within that.
    const float r = std::sqrt(bound2) * (1.0f + kSlack) + kFloor + extra;
    if (r > kMaxReach * side_) return false;
    int lo[3];
    int hi[3];
    for (int a = 0; a < 3; ++a) {
        lo[a] = cell_of(q[a] - r, a);
        hi[a] = cell_of(q[a] + r, a);
    }
    if ((hi[1] - lo[1] + 1) * (hi[2] - lo[2] + 1) > kMaxRows) return false;
    // The runs of slots of the (y, z) rows of cells, x from lo to hi.
    int run_begin[kMaxRows];
    int run_end[kMaxRows];
    int runs = 0;
    int scanned = 0;
    for (int z = lo[2]; z <= hi[2]; ++z) {
        for (int y = lo[1]; y <= hi[1]; ++y) {
            const auto row = static_cast<std::size_t>((z * dims_[1] + y) * dims_[0]);
            const int b = start_[row + static_cast<std::size_t>(lo[0])];
            const int e = start_[row + static_cast<std::size_t>(hi[0]) + 1];
            run_begin[runs] = b;
            run_end[runs] = e;
            runs += e > b ? 1 : 0;
            scanned += e - b;
        }
    }
    if (scanned > kMaxScan) return false;
    // One pass: the points within r (squared, `limit`) are kept; the others bound the rest.
    const float limit = r * r;
    struct Scanned {
        float d;
        int slot;
    };
    Scanned kept[kMaxScan];
    int count = 0;
    float rest = std::numeric_limits<float>::infinity();
#if defined(__SSE2__)
    // Four lanes at a time, as LeafStartTree's leaf scan. The coordinate arrays are padded by
    // four, so a run's last load stays in bounds; lanes past the run are left out. Same float
    // operations, in the same order, as the metric.
    const __m128 inf = _mm_set1_ps(std::numeric_limits<float>::infinity());
    const __m128 qx = _mm_set1_ps(q.x());
    const __m128 qy = _mm_set1_ps(q.y());
    const __m128 qz = _mm_set1_ps(q.z());
    const __m128 limit4 = _mm_set1_ps(limit);
    __m128 left_out = inf;
    for (int k = 0; k < runs; ++k) {
        const int b = run_begin[k];
        const int len = run_end[k] - b;
        const __m128i n = _mm_set1_epi32(len);
        const float* x = xs_.data() + b;
        const float* y = ys_.data() + b;
        const float* z = zs_.data() + b;
        for (int j = 0; j < len; j += 4) {
            const __m128 dx = _mm_sub_ps(qx, _mm_loadu_ps(x + j));
            const __m128 dy = _mm_sub_ps(qy, _mm_loadu_ps(y + j));
            const __m128 dz = _mm_sub_ps(qz, _mm_loadu_ps(z + j));
            const __m128 dd =
                _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)), _mm_mul_ps(dz, dz));
            const __m128 inside =
                _mm_castsi128_ps(_mm_cmplt_epi32(_mm_setr_epi32(j, j + 1, j + 2, j + 3), n));
            const __m128 in = _mm_and_ps(inside, _mm_cmple_ps(dd, limit4));
            const __m128 out = _mm_andnot_ps(in, inside);
            left_out =
                _mm_min_ps(left_out, _mm_or_ps(_mm_and_ps(out, dd), _mm_andnot_ps(out, inf)));
            alignas(16) float d4[4];
            _mm_store_ps(d4, dd);
            for (auto bits = static_cast<unsigned>(_mm_movemask_ps(in)); bits != 0;
                 bits &= bits - 1U) {
                const int lane = std::countr_zero(bits);
                kept[count++] = {d4[lane], b + j + lane};
            }
        }
    }
    left_out = _mm_min_ps(left_out, _mm_shuffle_ps(left_out, left_out, 0x4E));  // lanes 2 3 0 1
    left_out = _mm_min_ps(left_out, _mm_shuffle_ps(left_out, left_out, 0xB1));  // lanes 1 0 3 2
    rest = _mm_cvtss_f32(left_out);
#else
    for (int k = 0; k < runs; ++k) {
        for (int s = run_begin[k]; s < run_end[k]; ++s) {
            const auto i = static_cast<std::size_t>(s);
            const float dx = q.x() - xs_[i];
            const float dy = q.y() - ys_[i];
            const float dz = q.z() - zs_[i];
            const float d = dx * dx + dy * dy + dz * dz;
            if (d <= limit) {
                kept[count++] = {d, s};
            } else {
                rest = std::min(rest, d);
            }
        }
    }
#endif
    // The nearest: the smallest (squared distance, index) kept (every point within bound2 is).
    int best = -1;
    for (int k = 0; k < count; ++k) {
        if (best < 0 || kept[k].d < kept[best].d ||
            (kept[k].d == kept[best].d && ids_[static_cast<std::size_t>(kept[k].slot)] <
                                              ids_[static_cast<std::size_t>(kept[best].slot)]))
            best = k;
    }
    if (best < 0 || !(kept[best].d <= bound2)) return false;  // cannot happen; be safe
    const Scanned nearest = kept[best];
    // Points outside the scanned cells lie beyond one of the scanned box's inner faces (grid
    // borders have none beyond them), and farther than bound2.
    float outside = std::numeric_limits<float>::infinity();
    for (int a = 0; a < 3; ++a) {
        const float margin = kSlack * (std::abs(q[a]) + std::abs(origin_[a]) +
                                       side_ * static_cast<float>(dims_[a])) +
                             kFloor;
        if (lo[a] > 0) {
            const float face = q[a] - (origin_[a] + static_cast<float>(lo[a]) * side_) - margin;
            outside = std::min(outside, face > 0.0f ? face * face : 0.0f);
        }
        if (hi[a] < dims_[a] - 1) {
            const float face = (origin_[a] + static_cast<float>(hi[a] + 1) * side_) - q[a] - margin;
            outside = std::min(outside, face > 0.0f ? face * face : 0.0f);
        }
    }
    rest = std::min(rest, std::max(outside, bound2));
    if (count > Near::kSize) {
        // Rare: the nearest kSize.
        std::nth_element(kept, kept + Near::kSize, kept + count,
                         [](const Scanned& u, const Scanned& w) { return u.d < w.d; });
        rest = std::min(rest, kept[Near::kSize].d);
        count = Near::kSize;
    }
    for (int k = 0; k < Near::kSize; ++k) {
        if (k < count) {
            const auto i = static_cast<std::size_t>(kept[k].slot);
            near.x[k] = xs_[i];
            near.y[k] = ys_[i];
            near.z[k] = zs_[i];
            near.id[k] = ids_[i];
        } else {
            near.x[k] = near.y[k] = near.z[k] = std::numeric_limits<float>::infinity();
            near.id[k] = -1;
        }
    }
    const auto i = static_cast<std::size_t>(nearest.slot);
    hit.id = ids_[i];
    hit.d2 = nearest.d;
    hit.second = rest;
    hit.position = Eigen::Vector3f(xs_[i], ys_[i], zs_[i]);
    return true;
}

}  // namespace pointkit::detail
