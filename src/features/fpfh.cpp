// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/features/fpfh.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <mutex>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include "detail/pair_histogram.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"

namespace pointkit {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
/// Each FPFH sub-histogram is scaled to sum to this (PCL's convention).
constexpr double kHistogramTotal = 100.0;
constexpr int64_t kGrain = 64;
using Spfh = std::array<float, kFpfhSize>;

/// Fills h from the bin counts of point p's SPFH (incr = 100 / (|list| - 1) added m times, in
/// float, for a bin hit m times), `sums` the running sums table.
void spfh_from_counts(std::size_t list_size, const std::array<int, kFpfhSize>& counts, Spfh& h,
                      std::vector<float>& sums) {
    const float incr = 100.0f / static_cast<float>(list_size - 1);
    sums.resize(list_size);
    sums[0] = 0.0f;
    for (std::size_t m = 1; m < list_size; ++m) sums[m] = sums[m - 1] + incr;
    for (std::size_t b = 0; b < static_cast<std::size_t>(kFpfhSize); ++b)
        h[b] = sums[static_cast<std::size_t>(counts[b])];
}

/// SPFH of point p from its neighbourhood `list` (any order; p itself may be in it), ICRA 2009
/// eq. (3) as PCL: every neighbour but p adds 100 / (|list| - 1) to its three bins, even when
/// its pair is undefined (which then adds nothing). The bins are counted first; a bin hit m
/// times holds incr added m times in float, which is what the sequential sum gives in any order.
void spfh_of(const PointCloud& cloud, std::size_t p, std::span<const int> list, Spfh& h,
             std::vector<float>& sums) {
    h.fill(0.0f);
    if (!detail::is_oriented(cloud, p) || list.size() < 2) return;
    std::array<int, kFpfhSize> counts{};
    const Eigen::Vector3f& pp = cloud.positions[p];
    const Eigen::Vector3f& pn = cloud.normals[p];
    int bins[3];
    for (const int q : list) {
        const auto qi = static_cast<std::size_t>(q);
        if (qi == p) continue;
        const Eigen::Vector3f& qn = cloud.normals[qi];
        if (!is_finite(qn)) continue;  // positions in the tree are finite
        if (!detail::pair_bins(pp, pn, cloud.positions[qi], qn, kFpfhBinsPerAngle, bins)) continue;
        ++counts[static_cast<std::size_t>(bins[0])];
        ++counts[static_cast<std::size_t>(kFpfhBinsPerAngle + bins[1])];
        ++counts[static_cast<std::size_t>(2 * kFpfhBinsPerAngle + bins[2])];
    }
    // sums[m] = incr added m times, sequentially (a bin holds at most |list| - 1 hits).
    spfh_from_counts(list.size(), counts, h, sums);
}

/// Squared distance from a query to a tree point exactly as the k-d tree computes it
/// (nanoflann's L2_Simple_Adaptor: ((0 + dx^2) + dy^2) + dz^2 with d = query - point), so that
/// recomputed distances equal the ones a search reports, bit for bit.
inline float tree_squared_distance(const Eigen::Vector3f& query, const Eigen::Vector3f& point) {
    const float dx = query.x() - point.x();
    const float dy = query.y() - point.y();
    const float dz = query.z() - point.z();
    float d = dx * dx;
    d += dy * dy;
    d += dz * dz;
    return d;
}

/// Points per task of the grid passes: consecutive points mostly share a grid cell.
constexpr int64_t kBlock = 256;

/// Fixed-radius neighbour grid over the finite points of a cloud: cells of edge slightly above
/// the radius, so every point closer than the radius lies in the 3 x 3 x 3 cells around the
/// query's. Points are stored sorted by cell (then index) with their coordinates side by side.
struct RadiusGrid {
    float inverse_cell = 0.0f;
    Eigen::Vector3f origin = Eigen::Vector3f::Zero();
    int64_t nx = 0, ny = 0;            // row lengths, with one empty cell of padding each side
    std::vector<int64_t> cell_keys;    // occupied cells, ascending
    std::vector<uint32_t> cell_start;  // cell_keys.size() + 1 offsets into the point arrays
    std::vector<Eigen::Vector3f> points;
    std::vector<int> index;

    [[nodiscard]] Eigen::Array3<int64_t> cell(const Eigen::Vector3f& p) const {
        return {static_cast<int64_t>(std::floor((p.x() - origin.x()) * inverse_cell)) + 1,
                static_cast<int64_t>(std::floor((p.y() - origin.y()) * inverse_cell)) + 1,
                static_cast<int64_t>(std::floor((p.z() - origin.z()) * inverse_cell)) + 1};
    }
    [[nodiscard]] int64_t key(const Eigen::Array3<int64_t>& c) const {
        return c.x() + nx * (c.y() + ny * c.z());
    }
};

/// A 1% margin on the cell edge absorbs the rounding of floor((p - origin) / cell).
constexpr float kCellMargin = 1.01f;

RadiusGrid build_grid(const PointCloud& cloud, float radius) {
    RadiusGrid g;
    const Bounds bounds = compute_bounds(cloud);
    if (bounds.empty()) return g;
    g.origin = bounds.min;
    g.inverse_cell = 1.0f / (radius * kCellMargin);
    const Eigen::Array3<int64_t> top = g.cell(bounds.max);
    g.nx = top.x() + 2;
    g.ny = top.y() + 2;
    std::vector<std::pair<int64_t, int>> keyed;
    keyed.reserve(cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i)
        if (is_finite(cloud.positions[i]))
            keyed.emplace_back(g.key(g.cell(cloud.positions[i])), static_cast<int>(i));
    std::sort(keyed.begin(), keyed.end());
    g.points.reserve(keyed.size());
    g.index.reserve(keyed.size());
    for (std::size_t s = 0; s < keyed.size(); ++s) {
        if (s == 0 || keyed[s].first != keyed[s - 1].first) {
            g.cell_keys.push_back(keyed[s].first);
            g.cell_start.push_back(static_cast<uint32_t>(s));
        }
        g.points.push_back(cloud.positions[static_cast<std::size_t>(keyed[s].second)]);
        g.index.push_back(keyed[s].second);
    }
    g.cell_start.push_back(static_cast<uint32_t>(keyed.size()));
    return g;
}

/// The point ranges of the 3 x 3 x 3 cells around one cell: each row of three cells along x is
/// contiguous in the grid's point arrays. Consecutive queries (a block of the cloud) mostly share
/// a cell, so the ranges are looked up once per cell rather than once per query.
struct GridCursor {
    int64_t cell = std::numeric_limits<int64_t>::min();
    std::array<std::pair<uint32_t, uint32_t>, 9> rows{};
};

void move_cursor(const RadiusGrid& g, int64_t key, const Eigen::Array3<int64_t>& c,
                 GridCursor& cursor) {
    if (cursor.cell == key) return;
    cursor.cell = key;
    std::size_t r = 0;
    for (int64_t dz = -1; dz <= 1; ++dz) {
        for (int64_t dy = -1; dy <= 1; ++dy) {
            const int64_t first = g.key({c.x() - 1, c.y() + dy, c.z() + dz});
            const auto lo = std::lower_bound(g.cell_keys.begin(), g.cell_keys.end(), first);
            auto hi = lo;
            while (hi != g.cell_keys.end() && *hi <= first + 2) ++hi;
            cursor.rows[r++] = {g.cell_start[static_cast<std::size_t>(lo - g.cell_keys.begin())],
                                g.cell_start[static_cast<std::size_t>(hi - g.cell_keys.begin())]};
        }
    }
}

/// The points closer than `radius` to `query` (squared distance < radius * radius in the tree's
/// arithmetic), sorted by (squared distance, index): exactly KdTree::radius's sorted result.
void grid_radius(const RadiusGrid& g, const Eigen::Vector3f& query, float radius,
                 GridCursor& cursor, std::vector<uint64_t>& keys) {
    keys.clear();
    if (g.cell_keys.empty()) return;
    const float r2 = radius * radius;
    const Eigen::Array3<int64_t> c = g.cell(query);
    move_cursor(g, g.key(c), c, cursor);
    for (const auto& [begin, end] : cursor.rows) {
        for (uint32_t s = begin; s < end; ++s) {
            const float d = tree_squared_distance(query, g.points[s]);
            if (d < r2)
                keys.push_back((static_cast<uint64_t>(std::bit_cast<uint32_t>(d)) << 32) |
                               static_cast<uint32_t>(g.index[s]));
        }
    }
    std::sort(keys.begin(), keys.end());
}

/// Bin counts of every point's SPFH, each unordered pair evaluated once (pair_bins_both): the
/// pair (p, q), q > p, adds its bins to both points. Counts are integers, so the result does not
/// depend on which thread adds what: each thread adds into its own array (16-bit counts; the
/// caller checks that no list is longer than 65535), and the arrays are summed afterwards.
class PairCounts {
  public:
    explicit PairCounts(std::size_t points) : points_(points) {}

    /// This thread's array (allocated, zeroed, on first use in this computation).
    std::uint16_t* mine() {
        thread_local const PairCounts* owner = nullptr;
        thread_local std::uint64_t owner_id = 0;
        thread_local std::uint16_t* array = nullptr;
        if (owner != this || owner_id != id_) {
            const std::lock_guard<std::mutex> lock(mutex_);
            arrays_.push_back(
                std::make_unique<std::uint16_t[]>(points_ * static_cast<std::size_t>(kFpfhSize)));
            array = arrays_.back().get();
            owner = this;
            owner_id = id_;
        }
        return array;
    }
    /// Point p's counts summed over the threads.
    void sum(std::size_t p, std::array<int, kFpfhSize>& out) const {
        out.fill(0);
        for (const auto& a : arrays_) {
            const std::uint16_t* row = a.get() + p * static_cast<std::size_t>(kFpfhSize);
            for (std::size_t b = 0; b < static_cast<std::size_t>(kFpfhSize); ++b) out[b] += row[b];
        }
    }

  private:
    static std::uint64_t next_id() {
        static std::atomic<std::uint64_t> counter{0};
        return ++counter;
    }
    std::size_t points_;
    std::uint64_t id_ = next_id();  // tells apart computations that reuse an address
    std::mutex mutex_;
    std::vector<std::unique_ptr<std::uint16_t[]>> arrays_;  // zeroed, one per thread
};

/// Longest list a 16-bit count can hold (a bin is hit at most |list| - 1 times).
constexpr std::size_t kMaxSymmetricList = 65536;

/// SPFH of every point from one grid scan per point, no neighbour list kept: the scan counts the
/// point's neighbourhood (the SPFH increment's denominator) and evaluates each unordered pair once,
/// from its lower index, for both points. False (and `spfh` unusable) when a neighbourhood is too
/// long for the 16-bit counts.
bool symmetric_spfh(const PointCloud& cloud, const RadiusGrid& grid, float radius,
                    const ParallelOptions& options, std::vector<Spfh>& spfh) {
    const std::size_t n = cloud.size();
    const float r2 = radius * radius;
    PairCounts counts(n);
    std::vector<uint32_t> sizes(n, 0);
    std::atomic<bool> fits{true};
    const int64_t blocks = (static_cast<int64_t>(n) + kBlock - 1) / kBlock;
    parallel_for(0, blocks,
                 [&](int64_t b) {
                     GridCursor cursor;  // per block: the grid differs between calls
                     const int64_t end = std::min(static_cast<int64_t>(n), (b + 1) * kBlock);
                     for (int64_t i = b * kBlock; i < end; ++i) {
                         const auto p = static_cast<std::size_t>(i);
                         if (!detail::is_oriented(cloud, p) || grid.cell_keys.empty()) continue;
                         std::uint16_t* c = counts.mine();
                         std::uint16_t* cp = c + p * static_cast<std::size_t>(kFpfhSize);
                         const Eigen::Vector3f& pp = cloud.positions[p];
                         const Eigen::Vector3f& pn = cloud.normals[p];
                         const Eigen::Array3<int64_t> cell = grid.cell(pp);
                         move_cursor(grid, grid.key(cell), cell, cursor);
                         uint32_t size = 0;
                         int fwd[3] = {0, 0, 0};
                         int rev[3] = {0, 0, 0};
                         for (const auto& [begin, stop] : cursor.rows) {
                             for (uint32_t s = begin; s < stop; ++s) {
                                 if (!(tree_squared_distance(pp, grid.points[s]) < r2)) continue;
                                 ++size;
                                 const auto qi = static_cast<std::size_t>(grid.index[s]);
                                 if (qi <= p) continue;  // each pair once, from its lower index
                                 const Eigen::Vector3f& qn = cloud.normals[qi];
                                 if (!is_finite(qn)) continue;  // no SPFH at q, no pair for p
                                 const auto [f, r] = detail::pair_bins_both(
                                     pp, pn, grid.points[s], qn, kFpfhBinsPerAngle, fwd, rev);
                                 if (f) {
                                     ++cp[fwd[0]];
                                     ++cp[kFpfhBinsPerAngle + fwd[1]];
                                     ++cp[2 * kFpfhBinsPerAngle + fwd[2]];
                                 }
                                 if (r) {
                                     std::uint16_t* cq =
                                         c + qi * static_cast<std::size_t>(kFpfhSize);
                                     ++cq[rev[0]];
                                     ++cq[kFpfhBinsPerAngle + rev[1]];
                                     ++cq[2 * kFpfhBinsPerAngle + rev[2]];
                                 }
                             }
                         }
                         sizes[p] = size;
                         if (size > kMaxSymmetricList) fits = false;
                     }
                 },
                 {.threads = options.threads, .grain = 1});
    if (!fits) return false;
    spfh.assign(n, Spfh{});
    parallel_for(
        0, static_cast<int64_t>(n),
        [&](int64_t i) {
            const auto p = static_cast<std::size_t>(i);
            thread_local std::vector<float> sums;
            if (sizes[p] < 2) return;  // not oriented or alone: zeros
            std::array<int, kFpfhSize> c{};
            counts.sum(p, c);
            spfh_from_counts(sizes[p], c, spfh[p], sums);
        },
        options);
    return true;
}

/// Smallest non-zero value of each sub-histogram of an SPFH (infinity when it has none).
using GroupMinima = std::array<float, 3>;

std::vector<GroupMinima> group_minima(const std::vector<Spfh>& spfh,
                                      const ParallelOptions& options) {
    std::vector<GroupMinima> minima(spfh.size());
    parallel_for(
        0, static_cast<int64_t>(spfh.size()),
        [&](int64_t i) {
            const Spfh& h = spfh[static_cast<std::size_t>(i)];
            GroupMinima& m = minima[static_cast<std::size_t>(i)];
            for (std::size_t g = 0; g < 3; ++g) {
                float lowest = std::numeric_limits<float>::infinity();
                for (std::size_t b = g * kFpfhBinsPerAngle; b < (g + 1) * kFpfhBinsPerAngle; ++b)
                    if (h[b] > 0.0f) lowest = std::min(lowest, h[b]);
                m[g] = lowest;
            }
        },
        options);
    return minima;
}

/// True when a sum of non-negative floats, each a multiple of the ulp of `lowest` (the smallest
/// non-zero term, or a lower bound of it), totalling about `total`, is exact in double in any
/// order: every partial sum is then a multiple of 2^q (q = that ulp's exponent) below 2^(q + 53).
/// The margin covers the rounding of `total` itself when it was not exact.
bool exact_in_double(float lowest, double total) {
    if (lowest == std::numeric_limits<float>::infinity()) return total == 0.0;  // nothing added
    if (!(lowest >= std::numeric_limits<float>::min()) || !std::isfinite(total)) return false;
    const int q = std::ilogb(lowest) - (std::numeric_limits<float>::digits - 1);
    return total * (1.0 + 1e-9) < std::ldexp(1.0, q + std::numeric_limits<double>::digits);
}

/// FPFH row of one query from its sorted neighbourhood (ICRA 2009 eq. (4) as PCL implements it:
/// weights 1 / d^2 (squared distance), the query and any duplicate at distance 0 left out,
/// sub-histogram sums accumulated in double). False when no neighbour is at non-zero distance.
///
/// PCL adds the weighted values of a sub-histogram one by one into a double, a chain of 11
/// dependent additions per neighbour. Here each bin keeps its own double sum (independent,
/// vectorised), and the bins' sums are added at the end. That is the same number when no addition
/// rounds, which exact_in_double() checks from each neighbour's smallest weighted value (a bound
/// from the SPFH's smallest non-zero bin: float products round monotonically); otherwise the
/// sub-histogram is summed again in PCL's order. With ~100 neighbours and SPFH bins of 0.5 to 100
/// that takes squared distances differing by a factor over about 2^15 (a neighbour within 0.2 mm
/// at a 30 mm radius); on the 5 mm milk scene the closest pair is 0.84 mm apart (ratio 2^10.3).
template <typename SquaredDistance>
bool weighted_sum(std::span<const int> list, const SquaredDistance& d2,
                  const std::vector<Spfh>& spfh, const std::vector<GroupMinima>& minima,
                  const std::vector<int>& spfh_row, std::span<float> out) {
    std::array<float, kFpfhSize> h{};
    std::array<double, kFpfhSize> bin_sum{};
    GroupMinima lowest;
    lowest.fill(std::numeric_limits<float>::infinity());
    std::size_t others = 0;
    const auto row_of = [&](std::size_t k) {
        return spfh_row.empty()
                   ? static_cast<std::size_t>(list[k])
                   : static_cast<std::size_t>(spfh_row[static_cast<std::size_t>(list[k])]);
    };
    for (std::size_t k = 0; k < list.size(); ++k) {
        const float dk = d2(k);
        if (dk == 0.0f) continue;
        ++others;
        const float weight = 1.0f / dk;
        const std::size_t row = row_of(k);
        const Spfh& s = spfh[row];
        for (std::size_t b = 0; b < static_cast<std::size_t>(kFpfhSize); ++b) {
            const float v = s[b] * weight;
            h[b] += v;
            bin_sum[b] += static_cast<double>(v);
        }
        for (std::size_t g = 0; g < 3; ++g)
            lowest[g] = std::min(lowest[g], minima[row][g] * weight);
    }
    if (others == 0) return false;
    std::array<double, 3> sum{};
    for (std::size_t g = 0; g < 3; ++g) {
        for (std::size_t b = g * kFpfhBinsPerAngle; b < (g + 1) * kFpfhBinsPerAngle; ++b)
            sum[g] += bin_sum[b];
        if (exact_in_double(lowest[g], sum[g])) continue;
        double acc = 0.0;  // PCL's order
        for (std::size_t k = 0; k < list.size(); ++k) {
            const float dk = d2(k);
            if (dk == 0.0f) continue;
            const float weight = 1.0f / dk;
            const Spfh& s = spfh[row_of(k)];
            for (std::size_t b = g * kFpfhBinsPerAngle; b < (g + 1) * kFpfhBinsPerAngle; ++b)
                acc += static_cast<double>(s[b] * weight);
        }
        sum[g] = acc;
    }
    for (std::size_t b = 0; b < static_cast<std::size_t>(kFpfhSize); ++b) {
        const double s = sum[b / kFpfhBinsPerAngle];
        const double scale = s != 0.0 ? kHistogramTotal / s : 0.0;
        out[b] = static_cast<float>(static_cast<double>(h[b]) * scale);
    }
    return true;
}

}  // namespace

DescriptorResult compute_fpfh(const PointCloud& cloud, const KdTree& tree, const FpfhParams& params,
                              std::span<const int> queries) {
    detail::validate_descriptor_input("compute_fpfh", cloud, tree, params.radius, queries);
    const bool all = queries.empty();
    const std::size_t n_cloud = cloud.size();
    const std::size_t n = all ? n_cloud : queries.size();
    const ParallelOptions options{.threads = params.threads, .grain = kGrain};
    DescriptorResult result;

    if (all) {
        // Every point is a query and needs an SPFH. No neighbour list is kept (for 66k points at
        // ~100 neighbours they would take 30 MB, more than all of PCL's working memory): one grid
        // scan per point builds the SPFHs (each pair evaluated once, order irrelevant), and a
        // second, sorted (the weighted sum's order), gives the FPFH rows. The grid finds exactly
        // the tree's neighbourhoods and squared distances, bit for bit.
        (void)tree;
        const RadiusGrid grid = build_grid(cloud, params.radius);
        std::vector<Spfh> spfh;
        if (!symmetric_spfh(cloud, grid, params.radius, options, spfh)) {
            spfh.assign(n_cloud, Spfh{});
            parallel_for(
                0, static_cast<int64_t>(n_cloud),
                [&](int64_t i) {
                    const auto p = static_cast<std::size_t>(i);
                    thread_local Indices list;
                    thread_local std::vector<float> d2;
                    thread_local std::vector<float> sums;
                    if (!detail::is_oriented(cloud, p)) return;
                    tree.radius(cloud.positions[p], params.radius, list, d2, {.sorted = false});
                    spfh_of(cloud, p, list, spfh[p], sums);
                },
                options);
        }
        const std::vector<GroupMinima> minima = group_minima(spfh, options);
        // Allocated only now, after the per-thread pair counts are freed: a lower peak.
        result.descriptors = Descriptors("fpfh", kFpfhSize, n);
        const int64_t blocks = (static_cast<int64_t>(n) + kBlock - 1) / kBlock;
        parallel_for(
            0, blocks,
            [&](int64_t b) {
                thread_local std::vector<uint64_t> keys;
                thread_local std::vector<int> list;
                thread_local std::vector<float> d2;
                GridCursor cursor;  // per block: the grid differs between calls
                const int64_t end = std::min(static_cast<int64_t>(n), (b + 1) * kBlock);
                for (int64_t row = b * kBlock; row < end; ++row) {
                    const auto p = static_cast<std::size_t>(row);
                    std::span<float> out = result.descriptors.row(p);
                    bool valid = detail::is_oriented(cloud, p);
                    if (valid) {
                        grid_radius(grid, cloud.positions[p], params.radius, cursor, keys);
                        list.resize(keys.size());
                        d2.resize(keys.size());
                        for (std::size_t k = 0; k < keys.size(); ++k) {
                            list[k] = static_cast<int>(static_cast<uint32_t>(keys[k]));
                            d2[k] = std::bit_cast<float>(static_cast<uint32_t>(keys[k] >> 32));
                        }
                        valid = weighted_sum(
                            list, [&](std::size_t k) { return d2[k]; }, spfh, minima, {}, out);
                    }
                    if (!valid)
                        for (float& v : out) v = kNaN;
                }
            },
            {.threads = params.threads, .grain = 1});
        result.invalid = result.descriptors.count_invalid();
        return result;
    }

    result.descriptors = Descriptors("fpfh", kFpfhSize, n);
    // Key points: the queries' neighbourhoods are searched once (sorted, for the weighted sum)
    // and kept; they decide which points need an SPFH, and a query's own list serves its SPFH.
    std::vector<Eigen::Vector3f> query_positions(n);
    constexpr float kInf = std::numeric_limits<float>::infinity();
    for (std::size_t s = 0; s < n; ++s) {
        const auto index = static_cast<std::size_t>(queries[s]);
        // A query without a normal finds nothing (a non-finite query point finds no neighbour).
        query_positions[s] = detail::is_oriented(cloud, index) ? cloud.positions[index]
                                                               : Eigen::Vector3f::Constant(kInf);
    }
    const NeighborhoodBatch nn =
        tree.radius_batch(query_positions, params.radius, {}, params.threads);

    // SPFH of every point in some query's neighbourhood (ICRA 2009, eq. (3)), once each.
    std::vector<int> spfh_row(n_cloud, -1);
    std::vector<int> query_slot(n_cloud, -1);
    for (std::size_t s = 0; s < n; ++s)
        query_slot[static_cast<std::size_t>(queries[s])] = static_cast<int>(s);
    std::vector<char> needed(n_cloud, 0);
    for (const int j : nn.indices) needed[static_cast<std::size_t>(j)] = 1;
    std::vector<int> spfh_points;
    for (std::size_t i = 0; i < n_cloud; ++i) {
        if (needed[i] == 0) continue;
        spfh_row[i] = static_cast<int>(spfh_points.size());
        spfh_points.push_back(static_cast<int>(i));
    }
    std::vector<Spfh> spfh(spfh_points.size());
    parallel_for(
        0, static_cast<int64_t>(spfh_points.size()),
        [&](int64_t r) {
            const auto p = static_cast<std::size_t>(spfh_points[static_cast<std::size_t>(r)]);
            Spfh& h = spfh[static_cast<std::size_t>(r)];
            thread_local Indices list;
            thread_local std::vector<float> d2;
            thread_local std::vector<float> sums;
            if (!detail::is_oriented(cloud, p)) {
                h.fill(0.0f);
                return;
            }
            const int slot = query_slot[p];
            if (slot >= 0) {
                spfh_of(cloud, p, nn.neighbors(static_cast<std::size_t>(slot)), h, sums);
            } else {
                tree.radius(cloud.positions[p], params.radius, list, d2, {.sorted = false});
                spfh_of(cloud, p, list, h, sums);
            }
        },
        options);

    const std::vector<GroupMinima> minima = group_minima(spfh, options);
    parallel_for(
        0, static_cast<int64_t>(n),
        [&](int64_t row) {
            const auto slot = static_cast<std::size_t>(row);
            std::span<float> out = result.descriptors.row(slot);
            const std::span<const float> d2 = nn.distances(slot);
            if (!weighted_sum(
                    nn.neighbors(slot), [&](std::size_t k) { return d2[k]; }, spfh, minima,
                    spfh_row, out))
                for (float& v : out) v = kNaN;
        },
        options);
    result.invalid = result.descriptors.count_invalid();
    return result;
}

}  // namespace pointkit
