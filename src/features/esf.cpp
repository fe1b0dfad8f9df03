// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/features/esf.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <numbers>
#include <string>
#include <vector>

#include "detail/global_common.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"

namespace pointkit {

namespace {

constexpr int kGrid = 64;
constexpr int kGridHalf = kGrid / 2;

/// glibc's rand()/random() (TYPE_3: additive feedback r[i] = r[i-3] + r[i-31], seeded by the
/// 16807 LCG, first 310 outputs discarded), so that a seed reproduces PCL's srand/rand draws.
class GlibcRand {
  public:
    explicit GlibcRand(uint32_t seed) {
        if (seed == 0) seed = 1;
        r_[0] = static_cast<int32_t>(seed);
        for (int i = 1; i < 31; ++i) {
            // 16807 * r mod (2^31 - 1) by Schrage's method, as glibc.
            const int32_t hi = r_[i - 1] / 127773;
            const int32_t lo = r_[i - 1] % 127773;
            int32_t word = 16807 * lo - 2836 * hi;
            if (word < 0) word += 2147483647;
            r_[i] = word;
        }
        f_ = 3;  // front = r[3], rear = r[0] after glibc's setup
        b_ = 0;
        for (int i = 0; i < 310; ++i) (void)next();
    }
    int next() {
        r_[f_] =
            static_cast<int32_t>(static_cast<uint32_t>(r_[f_]) + static_cast<uint32_t>(r_[b_]));
        const int out = static_cast<int>(static_cast<uint32_t>(r_[f_]) >> 1);
        if (++f_ >= 31) f_ = 0;
        if (++b_ >= 31) b_ = 0;
        return out;
    }

  private:
    std::array<int32_t, 31> r_{};
    int f_ = 0;
    int b_ = 0;
};

float round_half_away(float x) {  // pcl_round(float)
    return x < 0.0f ? std::ceil(x - 0.5f) : std::floor(x + 0.5f);
}

int grid_coord(float v) {
    const int g = v < 0.0f ? static_cast<int>(std::floor(v) + kGridHalf)
                           : static_cast<int>(std::ceil(v) + kGridHalf - 1);
    // A coordinate one ulp beyond the 32-voxel sphere would fall off the grid (PCL reads out of
    // bounds there); keep it on the edge.
    return std::clamp(g, 0, kGrid - 1);
}

/// The 64^3 occupancy grid, one bit per voxel: word x * 64 + y holds z = 0..63. At 32 KiB it
/// stays in L1 while the traces read it.
struct BitGrid {
    std::array<uint64_t, kGrid * kGrid> rows{};
    void set(int x, int y, int z) {
        rows[static_cast<std::size_t>(x * kGrid + y)] |= uint64_t{1} << z;
    }
    [[nodiscard]] int at(int x, int y, int z) const {
        return static_cast<int>((rows[static_cast<std::size_t>(x * kGrid + y)] >> z) & 1u);
    }
};

/// A scaled point and its voxel, packed so one random sample touches one cache line.
struct EsfPoint {
    float x, y, z;
    uint8_t cx, cy, cz, pad;
};

/// Occupied voxels on the 3-D Bresenham line of pcl::ESFEstimation::lci from `a` along the
/// major axis `A` (steps `l`) with minor axes `B` (`m`) and `C` (`n`): the start voxel and the
/// next l - 1 (the end voxel itself is never visited). The error terms step without branches.
template <int A, int B, int C>
int count_in(const BitGrid& g, const int start[3], const int inc[3], int l, int m, int n) {
    int act[3] = {start[0], start[1], start[2]};
    const int l2 = 2 * l, m2 = 2 * m, n2 = 2 * n;
    int e1 = m2 - l, e2 = n2 - l;
    int in = 0;
    for (int i = 1; i < l; ++i) {
        in += g.at(act[0], act[1], act[2]);
        const int s1 = -static_cast<int>(e1 > 0);  // all ones when the minor axis steps
        const int s2 = -static_cast<int>(e2 > 0);
        act[B] += inc[B] & s1;
        e1 -= l2 & s1;
        act[C] += inc[C] & s2;
        e2 -= l2 & s2;
        e1 += m2;
        e2 += n2;
        act[A] += inc[A];
    }
    return in + g.at(act[0], act[1], act[2]);
}

/// pcl::ESFEstimation::lci between voxels p and q: 0 in, 1 out, 2 mixed (with its in-ratio);
/// `incnt` occupied of `pointcount` visited voxels.
int trace(const BitGrid& g, const EsfPoint& p, const EsfPoint& q, float& ratio, int& incnt,
          int& pointcount) {
    const int start[3] = {p.cx, p.cy, p.cz};
    const int dx = q.cx - p.cx, dy = q.cy - p.cy, dz = q.cz - p.cz;
    const int inc[3] = {dx < 0 ? -1 : 1, dy < 0 ? -1 : 1, dz < 0 ? -1 : 1};
    const int l = std::abs(dx), m = std::abs(dy), n = std::abs(dz);
    int voxel_in = 0, voxelcount = 0;
    if (l >= m && l >= n) {
        voxel_in = count_in<0, 1, 2>(g, start, inc, l, m, n);
        voxelcount = std::max(l, 1);
    } else if (m >= l && m >= n) {
        voxel_in = count_in<1, 0, 2>(g, start, inc, m, l, n);
        voxelcount = m;
    } else {
        voxel_in = count_in<2, 1, 0>(g, start, inc, n, m, l);
        voxelcount = n;
    }
    incnt = voxel_in;
    pointcount = voxelcount;
    if (voxel_in >= voxelcount - 1) return 0;
    if (voxel_in <= 7) return 1;
    ratio = static_cast<float>(voxel_in) / static_cast<float>(voxelcount);
    return 2;
}

/// |a - b| as Eigen's Vector3f norm.
float dist3(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
    const Eigen::Vector3f d = a - b;
    return std::sqrt(detail::dot3(d, d));
}

/// One accepted triangle of the sampling: its points, the |cosines| of its edge pairs (the angle
/// bins are taken later, in parallel), its edge lengths and its D3 value.
struct EsfSample {
    int i[3];
    float cosine[3];
    float d2[3];
    float d3;
};

/// The ten histograms of a block of samples as integers: counts, and the A3 sums in units of
/// 1/32. PCL adds the same values in float one by one; every partial sum is a multiple of 1/32
/// below 2^19 for the default 20000 samples, so both are exact and the order does not matter.
struct EsfCounts {
    std::array<int64_t, kEsfBins> a3_in{}, a3_out{}, a3_mix{}, d3_in{}, d3_out{}, d3_mix{}, d2_in{},
        d2_out{}, d2_mix{}, ratio{};
    void add(const EsfCounts& o) {
        for (int b = 0; b < kEsfBins; ++b) {
            const auto u = static_cast<std::size_t>(b);
            a3_in[u] += o.a3_in[u];
            a3_out[u] += o.a3_out[u];
            a3_mix[u] += o.a3_mix[u];
            d3_in[u] += o.d3_in[u];
            d3_out[u] += o.d3_out[u];
            d3_mix[u] += o.d3_mix[u];
            d2_in[u] += o.d2_in[u];
            d2_out[u] += o.d2_out[u];
            d2_mix[u] += o.d2_mix[u];
            ratio[u] += o.ratio[u];
        }
    }
};

/// Per-thread buffers kept between calls: fresh buffers of this size cost more in page faults
/// than the whole descriptor on small clusters.
struct EsfWorkspace {
    std::vector<EsfPoint> points;
    std::vector<EsfSample> samples;
    std::vector<EsfCounts> blocks;
    BitGrid grid;
};

/// Samples per block of the parallel pass (fixed, so results never depend on the threads).
constexpr std::size_t kEsfBlock = 1024;

}  // namespace

DescriptorResult compute_esf(const PointCloud& cloud, const EsfParams& params,
                             std::span<const int> indices) {
    detail::validate_cluster_input("compute_esf", cloud, indices, false);
    if (params.samples < 1)
        throw InvalidArgument("compute_esf: samples must be >= 1, got " +
                              std::to_string(params.samples));
    DescriptorResult result;
    result.descriptors = Descriptors("esf", kEsfSize, 1);
    const std::vector<int> idx = detail::valid_cluster(cloud, indices, false);
    const auto fail = [&] {
        result.descriptors.set_invalid(0);
        result.invalid = 1;
        return result;
    };
    if (idx.size() < 3) return fail();

    // Centre and scale to the 32-voxel sphere (scale_points_unit_sphere), PCL's float steps.
    thread_local EsfWorkspace ws;
    const Eigen::Vector3f c = detail::float_centroid(cloud, idx);
    std::vector<EsfPoint>& pts = ws.points;
    pts.resize(idx.size());
    float max_distance = 0.0f;
    for (std::size_t k = 0; k < idx.size(); ++k) {
        const Eigen::Vector3f& p = cloud.positions[static_cast<std::size_t>(idx[k])];
        const Eigen::Vector3f d(p.x() - c.x(), p.y() - c.y(), p.z() - c.z());
        pts[k] = {d.x(), d.y(), d.z(), 0, 0, 0, 0};
        const float dist = dist3(Eigen::Vector3f::Zero(), d);
        if (dist > max_distance) max_distance = dist;
    }
    if (!(max_distance > 0.0f)) return fail();  // all points coincide: no triangle exists
    const float scale = 1.0f / max_distance * static_cast<float>(kGridHalf);
    BitGrid& grid = ws.grid;  // voxelize9
    grid.rows.fill(0);
    for (EsfPoint& p : pts) {
        p.x *= scale;
        p.y *= scale;
        p.z *= scale;
        const int gx = grid_coord(p.x), gy = grid_coord(p.y), gz = grid_coord(p.z);
        p.cx = static_cast<uint8_t>(gx);
        p.cy = static_cast<uint8_t>(gy);
        p.cz = static_cast<uint8_t>(gz);
        for (int x = std::max(gx - 1, 0); x <= std::min(gx + 1, kGrid - 1); ++x)
            for (int y = std::max(gy - 1, 0); y <= std::min(gy + 1, kGrid - 1); ++y)
                for (int z = std::max(gz - 1, 0); z <= std::min(gz + 1, kGrid - 1); ++z)
                    grid.set(x, y, z);
    }

    // Pass 1 (serial, PCL's draw order): random triples of distinct points whose triangle has
    // area^2 > 0.001 and whose three angle bins are valid. acos of a |cosine| in [0, 1] always
    // gives a bin in [0, 63], so the bin test is |cosine| <= 1 (false for NaN, as PCL's cast
    // of a NaN angle to an out-of-range int).
    constexpr int kBins = kEsfBins;
    const auto samples = static_cast<std::size_t>(params.samples);
    std::vector<EsfSample>& taken = ws.samples;
    taken.resize(samples);
    const auto position = [&](std::size_t k) {
        return Eigen::Vector3f(pts[k].x, pts[k].y, pts[k].z);
    };
    GlibcRand rng(params.seed);
    // glibc's draws are < 2^31 and the cluster has < 2^31 points: 32-bit remainders (the
    // 64-bit division was a tenth of the sampling).
    const auto maxindex = static_cast<uint32_t>(pts.size());
    const uint64_t max_draws = 1000 * static_cast<uint64_t>(samples);
    uint64_t draws = 0;
    float maxd2 = 0.0f, maxd3 = 0.0f;
    for (std::size_t k = 0; k < samples;) {
        if (++draws > max_draws) return fail();
        const uint32_t i1 = static_cast<uint32_t>(rng.next()) % maxindex;
        const uint32_t i2 = static_cast<uint32_t>(rng.next()) % maxindex;
        const uint32_t i3 = static_cast<uint32_t>(rng.next()) % maxindex;
        if (i1 == i2 || i1 == i3 || i2 == i3) continue;
        const Eigen::Vector3f p1 = position(i1), p2 = position(i2), p3 = position(i3);
        // A3 (Vector4f arithmetic with w = 0 differences).
        Eigen::Vector3f v21 = p2 - p1, v31 = p3 - p1, v23 = p2 - p3;
        const float a = std::sqrt(detail::dot4(v21, v21));
        const float b = std::sqrt(detail::dot4(v31, v31));
        const float cc = std::sqrt(detail::dot4(v23, v23));
        const float s = (a + b + cc) * 0.5f;
        const float area2 = s * (s - a) * (s - b) * (s - cc);
        if (area2 <= 0.001f) continue;
        v21 /= a;
        v31 /= b;
        v23 /= cc;
        const float c1 = std::abs(detail::dot4(v21, v31));
        const float c2 = std::abs(detail::dot4(v23, v31));
        const float c3 = std::abs(detail::dot4(v23, v21));
        if (!(c1 <= 1.0f) || !(c2 <= 1.0f) || !(c3 <= 1.0f)) continue;
        EsfSample& e = taken[k++];
        e.i[0] = static_cast<int>(i1);
        e.i[1] = static_cast<int>(i2);
        e.i[2] = static_cast<int>(i3);
        e.cosine[0] = c1;
        e.cosine[1] = c2;
        e.cosine[2] = c3;
        // D2, and D3 by Heron's formula.
        e.d2[0] = dist3(p1, p2);
        e.d2[1] = dist3(p1, p3);
        e.d2[2] = dist3(p2, p3);
        e.d3 = std::sqrt(std::sqrt(area2));
        maxd2 = std::max({maxd2, e.d2[0], e.d2[1], e.d2[2]});
        maxd3 = std::max(maxd3, e.d3);
    }

    // Pass 2 (parallel over fixed blocks): angle bins, the traces of the three edges through
    // the grid, and every histogram, as integers.
    const float pih = std::numbers::pi_v<float> / 2.0f;
    const std::size_t nblocks = (samples + kEsfBlock - 1) / kEsfBlock;
    std::vector<EsfCounts>& blocks = ws.blocks;
    blocks.assign(nblocks, EsfCounts{});
    const auto bin = [](float v, float max) {
        return static_cast<std::size_t>(round_half_away(v / max * (kBins - 1)));
    };
    parallel_for(
        0, static_cast<int64_t>(nblocks),
        [&](int64_t blk) {
            EsfCounts& h = blocks[static_cast<std::size_t>(blk)];
            const std::size_t end =
                std::min(samples, (static_cast<std::size_t>(blk) + 1) * kEsfBlock);
            for (std::size_t k = static_cast<std::size_t>(blk) * kEsfBlock; k < end; ++k) {
                const EsfSample& e = taken[k];
                std::size_t th[3];
                for (int j = 0; j < 3; ++j)
                    th[j] = static_cast<std::size_t>(
                        round_half_away(std::acos(e.cosine[j]) / pih * (kBins - 1)));
                const EsfPoint& q1 = pts[static_cast<std::size_t>(e.i[0])];
                const EsfPoint& q2 = pts[static_cast<std::size_t>(e.i[1])];
                const EsfPoint& q3 = pts[static_cast<std::size_t>(e.i[2])];
                int vxlcnt_sum = 0, p_cnt = 0;
                int pcnt[3];
                const EsfPoint* ends[3][2] = {{&q1, &q2}, {&q1, &q3}, {&q2, &q3}};
                for (int j = 0; j < 3; ++j) {
                    float ratio = 0.0f;
                    int vxlcnt = 0;
                    const int w = trace(grid, *ends[j][0], *ends[j][1], ratio, vxlcnt, pcnt[j]);
                    const std::size_t u = bin(e.d2[j], maxd2);
                    if (w == 0) {
                        ++h.d2_in[u];
                    } else if (w == 1) {
                        ++h.d2_out[u];
                    } else {
                        ++h.d2_mix[u];
                        ++h.ratio[static_cast<std::size_t>(round_half_away(ratio * (kBins - 1)))];
                    }
                    vxlcnt_sum += vxlcnt;
                    p_cnt += pcnt[j];
                }
                float wt_d3 = 0.0f;
                std::array<int64_t, kBins>* a3 = nullptr;
                if (vxlcnt_sum <= 21) {
                    a3 = &h.a3_out;
                    wt_d3 = 0.0f;
                } else if (p_cnt - vxlcnt_sum < 4) {
                    a3 = &h.a3_in;
                    wt_d3 = 1.0f;
                } else {
                    a3 = &h.a3_mix;
                    wt_d3 = static_cast<float>(vxlcnt_sum) / static_cast<float>(p_cnt);
                }
                (*a3)[th[0]] += pcnt[2];
                (*a3)[th[1]] += pcnt[0];
                (*a3)[th[2]] += pcnt[1];
                const int d3_index = static_cast<int>(round_half_away(e.d3 / maxd3 * (kBins - 1)));
                if (d3_index < 0 || d3_index >= kBins) continue;
                const auto u = static_cast<std::size_t>(d3_index);
                if (wt_d3 >= 0.999)
                    ++h.d3_in[u];
                else if (wt_d3 <= 0.001)
                    ++h.d3_out[u];
                else
                    ++h.d3_mix[u];
            }
        },
        {.threads = params.threads, .grain = 1});
    EsfCounts total;
    for (const EsfCounts& b : blocks) total.add(b);
    std::array<float, kBins> h_in{}, h_out{}, h_mix{}, h_mix_ratio{}, h_a3_in{}, h_a3_out{},
        h_a3_mix{}, h_d3_in{}, h_d3_out{}, h_d3_mix{};
    for (std::size_t u = 0; u < static_cast<std::size_t>(kBins); ++u) {
        h_a3_in[u] = static_cast<float>(total.a3_in[u]) / 32.0f;
        h_a3_out[u] = static_cast<float>(total.a3_out[u]) / 32.0f;
        h_a3_mix[u] = static_cast<float>(total.a3_mix[u]) / 32.0f;
        h_d3_in[u] = static_cast<float>(total.d3_in[u]);
        h_d3_out[u] = static_cast<float>(total.d3_out[u]);
        h_d3_mix[u] = static_cast<float>(total.d3_mix[u]);
        h_in[u] = static_cast<float>(total.d2_in[u]);
        h_out[u] = static_cast<float>(total.d2_out[u]);
        h_mix[u] = static_cast<float>(total.d2_mix[u]);
        h_mix_ratio[u] = static_cast<float>(total.ratio[u]);
    }
    // PCL's weights per histogram (and its extra 0.5 on D2-in and the ratio).
    const std::array<const std::array<float, kBins>*, 10> parts{
        &h_a3_in,  &h_a3_out, &h_a3_mix, &h_d3_in, &h_d3_out,
        &h_d3_mix, &h_in,     &h_out,    &h_mix,   &h_mix_ratio};
    constexpr std::array<float, 10> kWeights{0.5f, 0.5f, 0.5f, 0.5f, 0.5f,
                                             1.0f, 1.0f, 2.0f, 2.0f, 2.0f};
    std::span<float> out = result.descriptors.row(0);
    std::size_t pos = 0;
    for (std::size_t h = 0; h < parts.size(); ++h)
        for (const float v : *parts[h])
            out[pos++] = (h == 6 || h == 9) ? v * 0.5f * kWeights[h] : v * kWeights[h];
    float sum = 0.0f;
    for (const float v : out) sum += v;
    for (float& v : out) v /= sum;
    return result;
}

}  // namespace pointkit
