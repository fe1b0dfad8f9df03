// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/features/esf.hpp"

#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <numbers>
#include <string>
#include <vector>

#include "detail/global_common.hpp"
#include "pointkit/core/error.hpp"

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
    return v < 0.0f ? static_cast<int>(std::floor(v) + kGridHalf)
                    : static_cast<int>(std::ceil(v) + kGridHalf - 1);
}

struct Grid {
    std::vector<uint8_t> occupied = std::vector<uint8_t>(kGrid * kGrid * kGrid, 0);
    [[nodiscard]] int at(int x, int y, int z) const {
        return occupied[static_cast<std::size_t>((x * kGrid + y) * kGrid + z)];
    }
};

/// pcl::ESFEstimation::lci: 3-D Bresenham from voxel 1 to voxel 2; 0 in, 1 out, 2 mixed.
int trace(const Grid& g, int x1, int y1, int z1, int x2, int y2, int z2, float& ratio, int& incnt,
          int& pointcount) {
    int voxelcount = 0, voxel_in = 0;
    int act[3] = {x1, y1, z1};
    const int dx = x2 - x1, dy = y2 - y1, dz = z2 - z1;
    const int x_inc = dx < 0 ? -1 : 1, y_inc = dy < 0 ? -1 : 1, z_inc = dz < 0 ? -1 : 1;
    const int l = std::abs(dx), m = std::abs(dy), n = std::abs(dz);
    const int dx2 = 2 * l, dy2 = 2 * m, dz2 = 2 * n;
    if (l >= m && l >= n) {
        int e1 = dy2 - l, e2 = dz2 - l;
        for (int i = 1; i < l; ++i) {
            ++voxelcount;
            voxel_in += g.at(act[0], act[1], act[2]) == 1;
            if (e1 > 0) {
                act[1] += y_inc;
                e1 -= dx2;
            }
            if (e2 > 0) {
                act[2] += z_inc;
                e2 -= dx2;
            }
            e1 += dy2;
            e2 += dz2;
            act[0] += x_inc;
        }
    } else if (m >= l && m >= n) {
        int e1 = dx2 - m, e2 = dz2 - m;
        for (int i = 1; i < m; ++i) {
            ++voxelcount;
            voxel_in += g.at(act[0], act[1], act[2]) == 1;
            if (e1 > 0) {
                act[0] += x_inc;
                e1 -= dy2;
            }
            if (e2 > 0) {
                act[2] += z_inc;
                e2 -= dy2;
            }
            e1 += dx2;
            e2 += dz2;
            act[1] += y_inc;
        }
    } else {
        int e1 = dy2 - n, e2 = dx2 - n;
        for (int i = 1; i < n; ++i) {
            ++voxelcount;
            voxel_in += g.at(act[0], act[1], act[2]) == 1;
            if (e1 > 0) {
                act[1] += y_inc;
                e1 -= dz2;
            }
            if (e2 > 0) {
                act[0] += x_inc;
                e2 -= dz2;
            }
            e1 += dy2;
            e2 += dx2;
            act[2] += z_inc;
        }
    }
    ++voxelcount;
    voxel_in += g.at(act[0], act[1], act[2]) == 1;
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
    const Eigen::Vector3f c = detail::float_centroid(cloud, idx);
    std::vector<Eigen::Vector3f> pc(idx.size());
    float max_distance = 0.0f;
    for (std::size_t k = 0; k < idx.size(); ++k) {
        const Eigen::Vector3f& p = cloud.positions[static_cast<std::size_t>(idx[k])];
        pc[k] = Eigen::Vector3f(p.x() - c.x(), p.y() - c.y(), p.z() - c.z());
        const float d = dist3(Eigen::Vector3f::Zero(), pc[k]);
        if (d > max_distance) max_distance = d;
    }
    const float scale = 1.0f / max_distance * static_cast<float>(kGridHalf);
    for (auto& p : pc) p = Eigen::Vector3f(p.x() * scale, p.y() * scale, p.z() * scale);

    Grid grid;  // voxelize9
    std::vector<std::array<int, 3>> cell(pc.size());
    for (std::size_t k = 0; k < pc.size(); ++k) {
        cell[k] = {grid_coord(pc[k].x()), grid_coord(pc[k].y()), grid_coord(pc[k].z())};
        for (int x = -1; x < 2; ++x)
            for (int y = -1; y < 2; ++y)
                for (int z = -1; z < 2; ++z) {
                    const int xi = cell[k][0] + x, yi = cell[k][1] + y, zi = cell[k][2] + z;
                    if (xi < 0 || yi < 0 || zi < 0 || xi >= kGrid || yi >= kGrid || zi >= kGrid)
                        continue;
                    grid.occupied[static_cast<std::size_t>((xi * kGrid + yi) * kGrid + zi)] = 1;
                }
    }

    constexpr int kBins = kEsfBins;
    const auto samples = static_cast<std::size_t>(params.samples);
    std::array<float, kBins> h_in{}, h_out{}, h_mix{}, h_mix_ratio{}, h_a3_in{}, h_a3_out{},
        h_a3_mix{}, h_d3_in{}, h_d3_out{}, h_d3_mix{};
    std::vector<float> d2v, d3v, wt_d3;
    std::vector<int> wt_d2;
    d2v.reserve(3 * samples);
    wt_d2.reserve(3 * samples);
    d3v.reserve(samples);
    wt_d3.reserve(samples);
    const float pih = std::numbers::pi_v<float> / 2.0f;
    float ratio = 0.0f;
    GlibcRand rng(params.seed);
    const std::size_t maxindex = pc.size();
    const uint64_t max_draws = 1000 * static_cast<uint64_t>(samples);
    uint64_t draws = 0;
    for (std::size_t taken = 0; taken < samples;) {
        if (++draws > max_draws) return fail();
        const auto i1 = static_cast<std::size_t>(static_cast<std::size_t>(rng.next()) % maxindex);
        const auto i2 = static_cast<std::size_t>(static_cast<std::size_t>(rng.next()) % maxindex);
        const auto i3 = static_cast<std::size_t>(static_cast<std::size_t>(rng.next()) % maxindex);
        if (i1 == i2 || i1 == i3 || i2 == i3) continue;
        const Eigen::Vector3f &p1 = pc[i1], &p2 = pc[i2], &p3 = pc[i3];
        // A3 (Vector4f arithmetic with w = 0 differences).
        Eigen::Vector3f v21 = p2 - p1, v31 = p3 - p1, v23 = p2 - p3;
        const float a = std::sqrt(detail::dot4(v21, v21));
        const float b = std::sqrt(detail::dot4(v31, v31));
        const float cc = std::sqrt(detail::dot4(v23, v23));
        const float s = (a + b + cc) * 0.5f;
        if (s * (s - a) * (s - b) * (s - cc) <= 0.001f) continue;
        v21 /= a;
        v31 /= b;
        v23 /= cc;
        const int th1 = static_cast<int>(
            round_half_away(std::acos(std::abs(detail::dot4(v21, v31))) / pih * (kBins - 1)));
        const int th2 = static_cast<int>(
            round_half_away(std::acos(std::abs(detail::dot4(v23, v31))) / pih * (kBins - 1)));
        const int th3 = static_cast<int>(
            round_half_away(std::acos(std::abs(detail::dot4(v23, v21))) / pih * (kBins - 1)));
        if (th1 < 0 || th1 >= kBins || th2 < 0 || th2 >= kBins || th3 < 0 || th3 >= kBins) continue;
        ++taken;
        // D2
        d2v.push_back(dist3(p1, p2));
        d2v.push_back(dist3(p1, p3));
        d2v.push_back(dist3(p2, p3));
        int vxlcnt = 0, vxlcnt_sum = 0, p_cnt = 0, pcnt1 = 0, pcnt2 = 0, pcnt3 = 0;
        const auto edge = [&](std::size_t u, std::size_t v, int& pcnt) {
            wt_d2.push_back(trace(grid, cell[u][0], cell[u][1], cell[u][2], cell[v][0], cell[v][1],
                                  cell[v][2], ratio, vxlcnt, pcnt));
            if (wt_d2.back() == 2)
                h_mix_ratio[static_cast<std::size_t>(round_half_away(ratio * (kBins - 1)))]++;
            vxlcnt_sum += vxlcnt;
            p_cnt += pcnt;
        };
        edge(i1, i2, pcnt1);
        edge(i1, i3, pcnt2);
        edge(i2, i3, pcnt3);
        // D3 (Heron's formula)
        d3v.push_back(std::sqrt(std::sqrt(s * (s - a) * (s - b) * (s - cc))));
        const auto t1 = static_cast<std::size_t>(th1), t2 = static_cast<std::size_t>(th2),
                   t3 = static_cast<std::size_t>(th3);
        if (vxlcnt_sum <= 21) {
            wt_d3.push_back(0);
            h_a3_out[t1] += static_cast<float>(pcnt3) / 32.0f;
            h_a3_out[t2] += static_cast<float>(pcnt1) / 32.0f;
            h_a3_out[t3] += static_cast<float>(pcnt2) / 32.0f;
        } else if (p_cnt - vxlcnt_sum < 4) {
            h_a3_in[t1] += static_cast<float>(pcnt3) / 32.0f;
            h_a3_in[t2] += static_cast<float>(pcnt1) / 32.0f;
            h_a3_in[t3] += static_cast<float>(pcnt2) / 32.0f;
            wt_d3.push_back(1);
        } else {
            h_a3_mix[t1] += static_cast<float>(pcnt3) / 32.0f;
            h_a3_mix[t2] += static_cast<float>(pcnt1) / 32.0f;
            h_a3_mix[t3] += static_cast<float>(pcnt2) / 32.0f;
            wt_d3.push_back(static_cast<float>(vxlcnt_sum) / static_cast<float>(p_cnt));
        }
    }

    float maxd2 = 0.0f, maxd3 = 0.0f;
    for (std::size_t k = 0; k < samples; ++k) {
        if (d2v[k] > maxd2) maxd2 = d2v[k];
        if (d2v[samples + k] > maxd2) maxd2 = d2v[samples + k];
        if (d2v[2 * samples + k] > maxd2) maxd2 = d2v[2 * samples + k];
        if (d3v[k] > maxd3) maxd3 = d3v[k];
    }
    for (std::size_t k = 0; k < samples; ++k) {
        const int index = static_cast<int>(round_half_away(d3v[k] / maxd3 * (kBins - 1)));
        if (index < 0 || index >= kBins) continue;
        const auto u = static_cast<std::size_t>(index);
        if (wt_d3[k] >= 0.999)
            h_d3_in[u]++;
        else if (wt_d3[k] <= 0.001)
            h_d3_out[u]++;
        else
            h_d3_mix[u]++;
    }
    for (std::size_t k = 0; k < d2v.size(); ++k) {
        const auto u = static_cast<std::size_t>(round_half_away(d2v[k] / maxd2 * (kBins - 1)));
        if (wt_d2[k] == 0) h_in[u]++;
        if (wt_d2[k] == 1) h_out[u]++;
        if (wt_d2[k] == 2) h_mix[u]++;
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
