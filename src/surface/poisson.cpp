// SPDX-License-Identifier: BSD-3-Clause
// Screened Poisson reconstruction: see the header for the energy and the scheme. Equation
// numbers refer to Kazhdan & Hoppe 2013.

#include "pointkit/surface/poisson.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/surface/hole_filling.hpp"
#include "pointkit/surface/mesh_cleanup.hpp"
#include "surface/detail/edge_table.hpp"
#include "surface/detail/marching_tetrahedra.hpp"

namespace pointkit {

namespace {

/// Levels up to this depth are solved on the whole domain cube; finer ones on a band.
constexpr int kDenseDepth = 5;
/// Block size of the deterministic parallel reductions.
constexpr int64_t kReduceBlock = 8192;

struct Sample {
    Eigen::Vector3d p;  ///< in the unit domain cube
    Eigen::Vector3d n;  ///< unit normal
};

/// Cubic B-spline (the trilinear kernel convolved with the hat basis, per axis) and its
/// derivative, of t in cell units; support (-2, 2).
inline double bspline3(double t) {
    const double a = std::abs(t);
    if (a < 1.0) return (4.0 - 6.0 * a * a + 3.0 * a * a * a) / 6.0;
    if (a < 2.0) return (2.0 - a) * (2.0 - a) * (2.0 - a) / 6.0;
    return 0.0;
}
inline double bspline3_derivative(double t) {
    const double a = std::abs(t);
    const double s = t < 0.0 ? -1.0 : 1.0;
    if (a < 1.0) return s * (-12.0 * a + 9.0 * a * a) / 6.0;
    if (a < 2.0) return -s * 0.5 * (2.0 - a) * (2.0 - a);
    return 0.0;
}

/// Deterministic parallel sum of f(i) over [0, n): fixed blocks, summed in order.
template <typename F>
double reduce_sum(int64_t n, F&& f, int threads) {
    const int64_t blocks = (n + kReduceBlock - 1) / kReduceBlock;
    std::vector<double> partial(static_cast<std::size_t>(blocks), 0.0);
    parallel_for(0, blocks,
                 [&](int64_t b) {
                     double s = 0.0;
                     const int64_t end = std::min(n, (b + 1) * kReduceBlock);
                     for (int64_t i = b * kReduceBlock; i < end; ++i) s += f(i);
                     partial[static_cast<std::size_t>(b)] = s;
                 },
                 {.threads = threads, .grain = 1});
    double s = 0.0;
    for (double v : partial) s += v;
    return s;
}

/// One level of the cascade: a grid of (2^d + 1)^3 nodes over the unit cube.
struct Grid {
    int d = 0;
    int64_t n = 0;         ///< nodes per axis
    double h = 0;          ///< cell size
    std::vector<float> x;  ///< the solution at every node (prolonged where not solved)
    [[nodiscard]] int64_t index(int64_t i, int64_t j, int64_t k) const {
        return (k * n + j) * n + i;
    }
};

/// Trilinear prolongation of `coarse` onto the nodes of `fine` (exact for the hat basis).
void prolong(const Grid& coarse, Grid& fine, int threads) {
    const int64_t n = fine.n;
    fine.x.assign(static_cast<std::size_t>(n * n * n), 0.0f);
    parallel_for(0, n,
                 [&](int64_t k) {
                     const int64_t k0 = k / 2, k1 = (k + 1) / 2;
                     for (int64_t j = 0; j < n; ++j) {
                         const int64_t j0 = j / 2, j1 = (j + 1) / 2;
                         for (int64_t i = 0; i < n; ++i) {
                             const int64_t i0 = i / 2, i1 = (i + 1) / 2;
                             const float v =
                                 0.125f *
                                 (coarse.x[static_cast<std::size_t>(coarse.index(i0, j0, k0))] +
                                  coarse.x[static_cast<std::size_t>(coarse.index(i1, j0, k0))] +
                                  coarse.x[static_cast<std::size_t>(coarse.index(i0, j1, k0))] +
                                  coarse.x[static_cast<std::size_t>(coarse.index(i1, j1, k0))] +
                                  coarse.x[static_cast<std::size_t>(coarse.index(i0, j0, k1))] +
                                  coarse.x[static_cast<std::size_t>(coarse.index(i1, j0, k1))] +
                                  coarse.x[static_cast<std::size_t>(coarse.index(i0, j1, k1))] +
                                  coarse.x[static_cast<std::size_t>(coarse.index(i1, j1, k1))]);
                             fine.x[static_cast<std::size_t>(fine.index(i, j, k))] = v;
                         }
                     }
                 },
                 {.threads = threads, .grain = 1});
}

/// A sample's cell and trilinear weights on a grid.
struct SampleCell {
    int64_t i, j, k;
    std::array<double, 8> w;  ///< corner c = bits (x, y, z)
};

SampleCell locate(const Eigen::Vector3d& p, const Grid& g) {
    SampleCell c{};
    const double cells = static_cast<double>(g.n - 1);
    std::array<double, 3> f{};
    std::array<int64_t, 3> b{};
    for (int a = 0; a < 3; ++a) {
        const double u = std::clamp(p[a] * cells, 0.0, cells - 1e-9);
        b[static_cast<std::size_t>(a)] = static_cast<int64_t>(std::floor(u));
        f[static_cast<std::size_t>(a)] = u - static_cast<double>(b[static_cast<std::size_t>(a)]);
    }
    c.i = b[0];
    c.j = b[1];
    c.k = b[2];
    for (int q = 0; q < 8; ++q) {
        c.w[static_cast<std::size_t>(q)] = ((q & 1) ? f[0] : 1.0 - f[0]) *
                                           (((q >> 1) & 1) ? f[1] : 1.0 - f[1]) *
                                           (((q >> 2) & 1) ? f[2] : 1.0 - f[2]);
    }
    return c;
}

inline int64_t corner_index(const Grid& g, const SampleCell& c, int q) {
    return g.index(c.i + (q & 1), c.j + ((q >> 1) & 1), c.k + ((q >> 2) & 1));
}

/// Dilates a cube of cell flags by r cells along each axis (separable running window). Along
/// x the lines are contiguous and a task takes whole lines; along y and z a task takes a whole
/// plane and slides the window over its rows (contiguous runs of c flags), so no two tasks ever
/// write to the same cache line (per-line tasks along y or z interleaved their bytes in every
/// line of the output: false sharing at two threads).
void dilate(std::vector<uint8_t>& flags, int64_t c, int r, int threads) {
    std::vector<uint8_t> tmp(flags.size());
    const auto at = [](int64_t i) { return static_cast<std::size_t>(i); };
    parallel_for(0, c * c,
                 [&](int64_t line) {
                     const int64_t start = line * c;
                     int count = 0;
                     // Window [i - r, i + r].
                     for (int64_t i = 0; i < std::min<int64_t>(r, c); ++i)
                         count += flags[at(start + i)];
                     for (int64_t i = 0; i < c; ++i) {
                         if (i + r < c) count += flags[at(start + i + r)];
                         if (i - r - 1 >= 0) count -= flags[at(start + i - r - 1)];
                         tmp[at(start + i)] = count > 0 ? 1 : 0;
                     }
                 },
                 {.threads = threads, .grain = 16});
    flags.swap(tmp);
    for (int axis = 1; axis < 3; ++axis) {
        // Plane q holds c rows of c flags; row i of it starts at base + i * stride.
        const int64_t plane_step = axis == 1 ? c * c : c;
        const int64_t stride = axis == 1 ? c : c * c;
        parallel_for(0, c,
                     [&](int64_t q) {
                         const int64_t base = q * plane_step;
                         std::vector<int> count(static_cast<std::size_t>(c), 0);
                         const auto add = [&](int64_t row, int sign) {
                             const uint8_t* f = flags.data() + base + row * stride;
                             for (int64_t a = 0; a < c; ++a) count[at(a)] += sign * f[a];
                         };
                         for (int64_t i = 0; i < std::min<int64_t>(r, c); ++i) add(i, 1);
                         for (int64_t i = 0; i < c; ++i) {
                             if (i + r < c) add(i + r, 1);
                             if (i - r - 1 >= 0) add(i - r - 1, -1);
                             uint8_t* out = tmp.data() + base + i * stride;
                             for (int64_t a = 0; a < c; ++a) out[a] = count[at(a)] > 0 ? 1 : 0;
                         }
                     },
                     {.threads = threads, .grain = 1});
        flags.swap(tmp);
    }
}

/// The linear system of one level restricted to its free nodes (Dirichlet elsewhere).
struct LevelSystem {
    std::vector<int64_t> node;                ///< free node -> grid index
    std::vector<std::array<int32_t, 6>> nbr;  ///< free neighbours (-1: fixed or outside)
    std::vector<uint8_t> degree;              ///< neighbours inside the domain
    std::vector<double> diag;
    std::vector<double> b;
    // Screening: per free node its (sample, weight) entries; per relevant sample its corners.
    std::vector<int64_t> s_offset;
    std::vector<int32_t> s_sample;
    std::vector<double> s_weight;                       ///< sigma * phi_f(p_s)
    std::vector<std::array<int32_t, 8>> sample_corner;  ///< free index or -1
    std::vector<std::array<double, 8>> sample_w;
};

/// First half of the operator: the screening's point evaluations u = W v (per relevant sample).
void apply_samples(const LevelSystem& sys, const std::vector<double>& v, std::vector<double>& u,
                   int threads) {
    const auto ns = static_cast<int64_t>(sys.sample_corner.size());
    parallel_for(0, ns,
                 [&](int64_t s) {
                     double a = 0.0;
                     const auto& c = sys.sample_corner[static_cast<std::size_t>(s)];
                     const auto& w = sys.sample_w[static_cast<std::size_t>(s)];
                     for (int q = 0; q < 8; ++q)
                         if (c[static_cast<std::size_t>(q)] >= 0)
                             a += w[static_cast<std::size_t>(q)] *
                                  v[static_cast<std::size_t>(c[static_cast<std::size_t>(q)])];
                     u[static_cast<std::size_t>(s)] = a;
                 },
                 {.threads = threads, .grain = 4096});
}

/// Second half, row f of the operator: h L v + W^T u (u from apply_samples).
inline double apply_row(const LevelSystem& sys, double h, const std::vector<double>& v,
                        const std::vector<double>& u, std::size_t fs) {
    double acc = static_cast<double>(sys.degree[fs]) * v[fs];
    for (int q = 0; q < 6; ++q) {
        const int32_t o = sys.nbr[fs][static_cast<std::size_t>(q)];
        if (o >= 0) acc -= v[static_cast<std::size_t>(o)];
    }
    acc *= h;
    for (int64_t e = sys.s_offset[fs]; e < sys.s_offset[fs + 1]; ++e)
        acc += sys.s_weight[static_cast<std::size_t>(e)] *
               u[static_cast<std::size_t>(sys.s_sample[static_cast<std::size_t>(e)])];
    return acc;
}

/// Runs body(f) over [0, m) in the fixed blocks of reduce_sum, one block per task, and returns
/// per block the sums of the two values body adds to its accumulators, in index order: the
/// same sums reduce_sum gives, computed in the loop that also updates the vectors, so a CG
/// iteration needs four parallel regions instead of seven.
template <typename Body>
void blocked_sums(int64_t m, Body&& body, std::vector<double>& first, std::vector<double>& second,
                  int threads) {
    const int64_t blocks = (m + kReduceBlock - 1) / kReduceBlock;
    first.assign(static_cast<std::size_t>(blocks), 0.0);
    second.assign(static_cast<std::size_t>(blocks), 0.0);
    parallel_for(0, blocks,
                 [&](int64_t blk) {
                     double a = 0.0, b = 0.0;
                     const int64_t end = std::min(m, (blk + 1) * kReduceBlock);
                     for (int64_t f = blk * kReduceBlock; f < end; ++f)
                         body(static_cast<std::size_t>(f), a, b);
                     first[static_cast<std::size_t>(blk)] = a;
                     second[static_cast<std::size_t>(blk)] = b;
                 },
                 {.threads = threads, .grain = 1});
}

double sum_in_order(const std::vector<double>& v) {
    double s = 0.0;
    for (const double x : v) s += x;
    return s;
}

/// Builds and solves one level. `free_node` (grid-sized, -1 = fixed) gives the unknowns.
int solve_level(Grid& g, const std::vector<Sample>& samples, const std::vector<int32_t>& free_node,
                const std::vector<int64_t>& free_list, double area_per_sample, double alpha,
                const PoissonParams& params) {
    // Small levels run on the calling thread: their loops are too short to pay for a parallel
    // region each (a CG iteration has six), which dominates on a loaded machine.
    constexpr std::size_t kParallelUnknowns = 262144;
    const int threads = free_list.size() < kParallelUnknowns ? 1 : params.threads;
    const double h = g.h;
    const int64_t n = g.n;
    const int64_t cells = n - 1;
    LevelSystem sys;
    sys.node = free_list;
    const auto m = static_cast<int64_t>(free_list.size());
    if (m == 0) return 0;
    sys.nbr.resize(static_cast<std::size_t>(m));
    sys.degree.resize(static_cast<std::size_t>(m));
    parallel_for(0, m,
                 [&](int64_t f) {
                     const int64_t id = free_list[static_cast<std::size_t>(f)];
                     const int64_t i = id % n, j = (id / n) % n, k = id / (n * n);
                     const std::array<std::array<int64_t, 3>, 6> off{
                         {{-1, 0, 0}, {1, 0, 0}, {0, -1, 0}, {0, 1, 0}, {0, 0, -1}, {0, 0, 1}}};
                     uint8_t deg = 0;
                     for (int q = 0; q < 6; ++q) {
                         const int64_t a = i + off[static_cast<std::size_t>(q)][0];
                         const int64_t b = j + off[static_cast<std::size_t>(q)][1];
                         const int64_t c = k + off[static_cast<std::size_t>(q)][2];
                         int32_t o = -1;
                         if (a >= 0 && a < n && b >= 0 && b < n && c >= 0 && c < n) {
                             ++deg;
                             o = free_node[static_cast<std::size_t>(g.index(a, b, c))];
                         }
                         sys.nbr[static_cast<std::size_t>(f)][static_cast<std::size_t>(q)] = o;
                     }
                     sys.degree[static_cast<std::size_t>(f)] = deg;
                 },
                 {.threads = threads, .grain = 4096});

    // Samples touching a free node: trilinear corners (screening) and the B-spline splat of the
    // normal field (right-hand side b_i = integral V . grad phi_i).
    const double sigma = alpha * std::ldexp(1.0, g.d) * area_per_sample;
    std::vector<int32_t> relevant;
    std::vector<SampleCell> loc(samples.size());
    for (std::size_t s = 0; s < samples.size(); ++s) {
        loc[s] = locate(samples[s].p, g);
        bool any = false;
        for (int q = 0; q < 8 && !any; ++q)
            any = free_node[static_cast<std::size_t>(corner_index(g, loc[s], q))] >= 0;
        if (any) relevant.push_back(static_cast<int32_t>(s));
    }
    sys.sample_corner.resize(relevant.size());
    sys.sample_w.resize(relevant.size());
    std::vector<int64_t> count(static_cast<std::size_t>(m) + 1, 0);
    for (std::size_t r = 0; r < relevant.size(); ++r) {
        const auto& c = loc[static_cast<std::size_t>(relevant[r])];
        for (int q = 0; q < 8; ++q) {
            const int32_t f = free_node[static_cast<std::size_t>(corner_index(g, c, q))];
            sys.sample_corner[r][static_cast<std::size_t>(q)] = f;
            sys.sample_w[r][static_cast<std::size_t>(q)] = c.w[static_cast<std::size_t>(q)];
            if (f >= 0) ++count[static_cast<std::size_t>(f) + 1];
        }
    }
    for (std::size_t f = 1; f < count.size(); ++f) count[f] += count[f - 1];
    sys.s_offset = count;
    sys.s_sample.resize(static_cast<std::size_t>(count.back()));
    sys.s_weight.resize(static_cast<std::size_t>(count.back()));
    sys.diag.assign(static_cast<std::size_t>(m), 0.0);
    for (std::size_t r = 0; r < relevant.size(); ++r) {
        for (int q = 0; q < 8; ++q) {
            const int32_t f = sys.sample_corner[r][static_cast<std::size_t>(q)];
            if (f < 0) continue;
            const auto e = static_cast<std::size_t>(count[static_cast<std::size_t>(f)]++);
            const double w = sys.sample_w[r][static_cast<std::size_t>(q)];
            sys.s_sample[e] = static_cast<int32_t>(r);
            sys.s_weight[e] = sigma * w;
            sys.diag[static_cast<std::size_t>(f)] += sigma * w * w;
        }
    }
    for (int64_t f = 0; f < m; ++f)
        sys.diag[static_cast<std::size_t>(f)] += h * sys.degree[static_cast<std::size_t>(f)];

    sys.b.assign(static_cast<std::size_t>(m), 0.0);
    for (const int32_t s : relevant) {
        const Sample& smp = samples[static_cast<std::size_t>(s)];
        std::array<int64_t, 3> i0{};
        std::array<std::array<double, 4>, 3> val{}, der{};
        for (int a = 0; a < 3; ++a) {
            const double u = smp.p[a] / h;
            i0[static_cast<std::size_t>(a)] = static_cast<int64_t>(std::floor(u)) - 1;
            for (int q = 0; q < 4; ++q) {
                const double t = u - static_cast<double>(i0[static_cast<std::size_t>(a)] + q);
                val[static_cast<std::size_t>(a)][static_cast<std::size_t>(q)] = bspline3(t);
                der[static_cast<std::size_t>(a)][static_cast<std::size_t>(q)] =
                    bspline3_derivative(t) / h;
            }
        }
        const Eigen::Vector3d an = area_per_sample * smp.n;
        for (int qk = 0; qk < 4; ++qk) {
            const int64_t k = i0[2] + qk;
            if (k < 0 || k > cells) continue;
            for (int qj = 0; qj < 4; ++qj) {
                const int64_t j = i0[1] + qj;
                if (j < 0 || j > cells) continue;
                for (int qi = 0; qi < 4; ++qi) {
                    const int64_t i = i0[0] + qi;
                    if (i < 0 || i > cells) continue;
                    const int32_t f = free_node[static_cast<std::size_t>(g.index(i, j, k))];
                    if (f < 0) continue;
                    const auto si = static_cast<std::size_t>(qi), sj = static_cast<std::size_t>(qj),
                               sk = static_cast<std::size_t>(qk);
                    const double gx = der[0][si] * val[1][sj] * val[2][sk];
                    const double gy = val[0][si] * der[1][sj] * val[2][sk];
                    const double gz = val[0][si] * val[1][sj] * der[2][sk];
                    sys.b[static_cast<std::size_t>(f)] += an.x() * gx + an.y() * gy + an.z() * gz;
                }
            }
        }
    }

    // Residual of the current (prolonged) solution, fixed nodes included.
    std::vector<double> r(static_cast<std::size_t>(m));
    {
        std::vector<double> chi(relevant.size());
        parallel_for(0, static_cast<int64_t>(relevant.size()),
                     [&](int64_t q) {
                         const auto& c =
                             loc[static_cast<std::size_t>(relevant[static_cast<std::size_t>(q)])];
                         double a = 0.0;
                         for (int z = 0; z < 8; ++z)
                             a += c.w[static_cast<std::size_t>(z)] *
                                  g.x[static_cast<std::size_t>(corner_index(g, c, z))];
                         chi[static_cast<std::size_t>(q)] = a;
                     },
                     {.threads = threads, .grain = 4096});
        parallel_for(
            0, m,
            [&](int64_t f) {
                const auto fs = static_cast<std::size_t>(f);
                const int64_t id = free_list[fs];
                const int64_t i = id % n, j = (id / n) % n, k = id / (n * n);
                double acc =
                    static_cast<double>(sys.degree[fs]) * g.x[static_cast<std::size_t>(id)];
                if (i > 0) acc -= g.x[static_cast<std::size_t>(id - 1)];
                if (i + 1 < n) acc -= g.x[static_cast<std::size_t>(id + 1)];
                if (j > 0) acc -= g.x[static_cast<std::size_t>(id - n)];
                if (j + 1 < n) acc -= g.x[static_cast<std::size_t>(id + n)];
                if (k > 0) acc -= g.x[static_cast<std::size_t>(id - n * n)];
                if (k + 1 < n) acc -= g.x[static_cast<std::size_t>(id + n * n)];
                acc *= h;
                for (int64_t e = sys.s_offset[fs]; e < sys.s_offset[fs + 1]; ++e)
                    acc += sys.s_weight[static_cast<std::size_t>(e)] *
                           chi[static_cast<std::size_t>(sys.s_sample[static_cast<std::size_t>(e)])];
                r[fs] = sys.b[fs] - acc;
            },
            {.threads = threads, .grain = 4096});
    }

    // Jacobi-preconditioned conjugate gradients on the correction. Every dot product is summed
    // in the fixed blocks of reduce_sum, in order, inside the loop that updates its vectors.
    std::vector<double> dx(static_cast<std::size_t>(m), 0.0), z(static_cast<std::size_t>(m)),
        p(static_cast<std::size_t>(m)), ap(static_cast<std::size_t>(m)),
        u(sys.sample_corner.size());
    std::vector<double> sums_a, sums_b;
    blocked_sums(
        m,
        [&](std::size_t f, double& rz_acc, double& rr_acc) {
            z[f] = r[f] / sys.diag[f];
            p[f] = z[f];
            rz_acc += r[f] * z[f];
            rr_acc += r[f] * r[f];
        },
        sums_a, sums_b, threads);
    double rz = sum_in_order(sums_a);
    const double r0 = std::sqrt(sum_in_order(sums_b));
    int it = 0;
    if (r0 > 0.0) {
        for (; it < params.max_cg_iterations; ++it) {
            apply_samples(sys, p, u, threads);
            blocked_sums(
                m,
                [&](std::size_t f, double& pap_acc, double&) {
                    ap[f] = apply_row(sys, h, p, u, f);
                    pap_acc += p[f] * ap[f];
                },
                sums_a, sums_b, threads);
            const double pap = sum_in_order(sums_a);
            if (!(pap > 0.0)) break;
            const double alpha_cg = rz / pap;
            blocked_sums(
                m,
                [&](std::size_t f, double& rr_acc, double& rz_acc) {
                    dx[f] += alpha_cg * p[f];
                    r[f] -= alpha_cg * ap[f];
                    z[f] = r[f] / sys.diag[f];
                    rr_acc += r[f] * r[f];
                    rz_acc += r[f] * z[f];
                },
                sums_a, sums_b, threads);
            const double rr = std::sqrt(sum_in_order(sums_a));
            if (rr <= static_cast<double>(params.cg_tolerance) * r0) {
                ++it;
                break;
            }
            const double rz_new = sum_in_order(sums_b);
            const double beta = rz_new / rz;
            rz = rz_new;
            parallel_for(0, m,
                         [&](int64_t f) {
                             const auto fs = static_cast<std::size_t>(f);
                             p[fs] = z[fs] + beta * p[fs];
                         },
                         {.threads = threads, .grain = 4096});
        }
    }
    for (int64_t f = 0; f < m; ++f) {
        auto& xv = g.x[static_cast<std::size_t>(free_list[static_cast<std::size_t>(f)])];
        xv = static_cast<float>(static_cast<double>(xv) + dx[static_cast<std::size_t>(f)]);
    }
    return it;
}

void check_params(const PoissonParams& p) {
    auto bad = [](const std::string& what) { throw InvalidArgument("poisson: " + what); };
    if (p.depth < 1 || p.depth > 10) bad("depth must be in 1..10, got " + std::to_string(p.depth));
    if (!(p.point_weight >= 0.0f) || !std::isfinite(p.point_weight))
        bad("point_weight must be >= 0, got " + std::to_string(p.point_weight));
    if (!(p.samples_per_node >= 0.0f) || !std::isfinite(p.samples_per_node))
        bad("samples_per_node must be >= 0, got " + std::to_string(p.samples_per_node));
    if (!(p.scale > 1.0f) || !std::isfinite(p.scale))
        bad("scale must be > 1, got " + std::to_string(p.scale));
    if (!(p.trim_quantile >= 0.0f && p.trim_quantile < 1.0f))
        bad("trim_quantile must be in [0, 1), got " + std::to_string(p.trim_quantile));
    if (p.band_width < 2) bad("band_width must be >= 2, got " + std::to_string(p.band_width));
    if (p.max_cg_iterations < 1)
        bad("max_cg_iterations must be >= 1, got " + std::to_string(p.max_cg_iterations));
    if (!(p.cg_tolerance > 0.0f))
        bad("cg_tolerance must be > 0, got " + std::to_string(p.cg_tolerance));
}

/// Removes low-density surface and closes the mesh again (see PoissonParams::trim_quantile).
void trim(PoissonResult& res, float quantile) {
    const auto nv = res.mesh.vertices.size();
    if (nv == 0) return;
    std::vector<float> sorted = res.densities;
    const auto qi = static_cast<std::size_t>(
        std::floor(static_cast<double>(quantile) * static_cast<double>(nv - 1)));
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(qi),
                     sorted.end());
    const float threshold = sorted[qi];
    Mesh kept;
    kept.vertices = res.mesh.vertices;
    // Below the quantile, or with no sample in the density kernel's support at all.
    auto low = [&](int v) {
        const float dv = res.densities[static_cast<std::size_t>(v)];
        return dv < threshold || dv <= 0.0f;
    };
    for (const auto& t : res.mesh.triangles) {
        if (low(t[0]) || low(t[1]) || low(t[2])) continue;
        kept.triangles.push_back(t);
    }
    res.trimmed_triangles = res.mesh.triangles.size() - kept.triangles.size();
    // Small pieces left by the cut go, bow-tie vertices are split, holes are filled.
    std::vector<int> label;
    const int ncomp = surface_detail::triangle_components(kept, label);
    std::vector<std::size_t> count(static_cast<std::size_t>(ncomp), 0);
    for (int l : label) ++count[static_cast<std::size_t>(l)];
    const std::size_t largest = count.empty() ? 0 : *std::max_element(count.begin(), count.end());
    Mesh big;
    big.vertices = kept.vertices;
    for (std::size_t t = 0; t < kept.triangles.size(); ++t)
        if (100 * count[static_cast<std::size_t>(label[t])] >= largest)
            big.triangles.push_back(kept.triangles[t]);
    res.trimmed_triangles += kept.triangles.size() - big.triangles.size();
    // Vertex densities follow their vertices through the split (copies are appended).
    Mesh split = split_non_manifold_vertices(big);
    std::vector<float> dens = res.densities;
    if (split.vertices.size() > nv) {
        // A copy's source: the vertex whose slot it replaced in a triangle.
        dens.resize(split.vertices.size(), 0.0f);
        for (std::size_t t = 0; t < big.triangles.size(); ++t)
            for (int c = 0; c < 3; ++c)
                if (split.triangles[t][c] != big.triangles[t][c])
                    dens[static_cast<std::size_t>(split.triangles[t][c])] =
                        res.densities[static_cast<std::size_t>(big.triangles[t][c])];
    }
    HoleFillingResult filled = fill_holes(split);
    res.holes_filled = filled.holes_filled;
    res.holes_left_open = filled.holes_failed;
    // Drop unreferenced vertices, carrying densities.
    std::vector<int> remap(filled.mesh.vertices.size(), -1);
    for (const auto& t : filled.mesh.triangles)
        for (int c = 0; c < 3; ++c) remap[static_cast<std::size_t>(t[c])] = 0;
    Mesh out;
    std::vector<float> out_d;
    for (std::size_t v = 0; v < remap.size(); ++v) {
        if (remap[v] < 0) continue;
        remap[v] = static_cast<int>(out.vertices.size());
        out.vertices.push_back(filled.mesh.vertices[v]);
        out_d.push_back(dens[v]);
    }
    for (const auto& t : filled.mesh.triangles)
        out.triangles.emplace_back(remap[static_cast<std::size_t>(t[0])],
                                   remap[static_cast<std::size_t>(t[1])],
                                   remap[static_cast<std::size_t>(t[2])]);
    res.mesh = std::move(out);
    res.densities = std::move(out_d);
}

}  // namespace

PoissonResult reconstruct_poisson(const PointCloud& cloud, const PoissonParams& params) {
    check_params(params);
    if (!cloud.has_normals())
        throw InvalidArgument("poisson: the cloud has no normals (compute them first)");
    const ProgressCallback* progress = params.progress;
    auto report = [&](double f, std::string_view stage) {
        if (progress != nullptr) report_progress(*progress, f, stage);
    };
    const int threads = params.threads;
    PoissonResult res;

    // Usable samples and the domain cube.
    std::vector<Sample> samples;
    samples.reserve(cloud.size());
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
    Eigen::Vector3d hi = -lo;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
        const Eigen::Vector3d p = cloud.positions[i].cast<double>();
        const Eigen::Vector3d nn = cloud.normals[i].cast<double>();
        if (!p.allFinite() || !nn.allFinite() || nn.norm() <= 0.0) continue;
        samples.push_back({p, nn.normalized()});
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
    }
    res.samples = samples.size();
    if (samples.size() < 3)
        throw InvalidArgument("poisson: need at least 3 points with finite normals, got " +
                              std::to_string(samples.size()));
    const double extent = std::max((hi - lo).maxCoeff(), 1e-12);
    const double side = extent * static_cast<double>(params.scale);
    const Eigen::Vector3d origin = 0.5 * (lo + hi) - Eigen::Vector3d::Constant(0.5 * side);
    for (auto& s : samples) s.p = (s.p - origin) / side;
    report(0.02, "poisson: samples");

    // Area per sample: occupied cells of the finest level at which they hold >= 4 samples on
    // average, times the mean cross-section of a cell cut by a plane (h^2 / 1.5).
    double area_per_sample = 0.0;
    for (int d = params.depth; d >= 1; --d) {
        const auto c = static_cast<int64_t>(1) << d;
        std::vector<int64_t> keys(samples.size());
        for (std::size_t s = 0; s < samples.size(); ++s) {
            std::array<int64_t, 3> b{};
            for (int a = 0; a < 3; ++a)
                b[static_cast<std::size_t>(a)] = std::clamp<int64_t>(
                    static_cast<int64_t>(samples[s].p[a] * static_cast<double>(c)), 0, c - 1);
            keys[s] = (b[2] * c + b[1]) * c + b[0];
        }
        std::sort(keys.begin(), keys.end());
        const auto occupied =
            static_cast<double>(std::unique(keys.begin(), keys.end()) - keys.begin());
        if (static_cast<double>(samples.size()) >= 4.0 * occupied || d == 1) {
            const double hd = 1.0 / static_cast<double>(c);
            area_per_sample = occupied * hd * hd / 1.5 / static_cast<double>(samples.size());
            break;
        }
    }
    const double alpha = params.point_weight;

    // Cascade: dense coarse levels, then narrow bands.
    const int d0 = std::min(params.depth, kDenseDepth);
    Grid g;
    std::vector<int32_t> free_node;
    std::vector<int64_t> free_list;
    for (int d = d0; d <= params.depth; ++d) {
        Grid level;
        level.d = d;
        level.n = (static_cast<int64_t>(1) << d) + 1;
        level.h = 1.0 / static_cast<double>(level.n - 1);
        const int64_t n = level.n;
        const int64_t cells = n - 1;
        if (d == d0)
            level.x.assign(static_cast<std::size_t>(n * n * n), 0.0f);
        else
            prolong(g, level, threads);
        // Every entry is written below (the dense level numbers all nodes, a band level writes
        // each node's index or -1 plane by plane), so the vector is only sized here.
        free_node.resize(static_cast<std::size_t>(n * n * n));
        free_list.clear();
        if (d == d0) {
            free_list.resize(static_cast<std::size_t>(n * n * n));
            for (int64_t id = 0; id < n * n * n; ++id) {
                free_node[static_cast<std::size_t>(id)] = static_cast<int32_t>(id);
                free_list[static_cast<std::size_t>(id)] = id;
            }
        } else {
            // Seed cells: hold a sample whose parent cell holds >= samples_per_node samples.
            const int64_t pc = cells / 2;
            std::vector<uint16_t> parent_count(static_cast<std::size_t>(pc * pc * pc), 0);
            std::vector<int64_t> cell_of(samples.size()), parent_of(samples.size());
            for (std::size_t s = 0; s < samples.size(); ++s) {
                std::array<int64_t, 3> b{};
                for (int a = 0; a < 3; ++a)
                    b[static_cast<std::size_t>(a)] = std::clamp<int64_t>(
                        static_cast<int64_t>(samples[s].p[a] * static_cast<double>(cells)), 0,
                        cells - 1);
                cell_of[s] = (b[2] * cells + b[1]) * cells + b[0];
                parent_of[s] = ((b[2] / 2) * pc + b[1] / 2) * pc + b[0] / 2;
                auto& pcnt = parent_count[static_cast<std::size_t>(parent_of[s])];
                if (pcnt < 65535) ++pcnt;
            }
            std::vector<uint8_t> band(static_cast<std::size_t>(cells * cells * cells), 0);
            for (std::size_t s = 0; s < samples.size(); ++s)
                if (static_cast<float>(parent_count[static_cast<std::size_t>(parent_of[s])]) >=
                    params.samples_per_node)
                    band[static_cast<std::size_t>(cell_of[s])] = 1;
            dilate(band, cells, params.band_width, threads);
            // A node is free when every incident cell inside the domain is in the band. Free
            // nodes are numbered in grid order: counted per plane k, then numbered from each
            // plane's prefix sum, so the numbering does not depend on the thread count.
            std::vector<uint8_t> is_free(static_cast<std::size_t>(n * n * n), 0);
            std::vector<int64_t> plane_start(static_cast<std::size_t>(n) + 1, 0);
            parallel_for(
                0, n,
                [&](int64_t k) {
                    int64_t count = 0;
                    for (int64_t j = 0; j < n; ++j) {
                        for (int64_t i = 0; i < n; ++i) {
                            bool all = true;
                            for (int q = 0; q < 8 && all; ++q) {
                                const int64_t a = i - 1 + (q & 1), b = j - 1 + ((q >> 1) & 1),
                                              c = k - 1 + ((q >> 2) & 1);
                                if (a < 0 || b < 0 || c < 0 || a >= cells || b >= cells ||
                                    c >= cells)
                                    continue;
                                all = band[static_cast<std::size_t>((c * cells + b) * cells + a)] !=
                                      0;
                            }
                            is_free[static_cast<std::size_t>(level.index(i, j, k))] = all ? 1 : 0;
                            count += all ? 1 : 0;
                        }
                    }
                    plane_start[static_cast<std::size_t>(k) + 1] = count;
                },
                {.threads = threads, .grain = 1});
            for (int64_t k = 0; k < n; ++k)
                plane_start[static_cast<std::size_t>(k) + 1] +=
                    plane_start[static_cast<std::size_t>(k)];
            free_list.resize(static_cast<std::size_t>(plane_start.back()));
            parallel_for(0, n,
                         [&](int64_t k) {
                             int64_t next = plane_start[static_cast<std::size_t>(k)];
                             for (int64_t id = k * n * n; id < (k + 1) * n * n; ++id) {
                                 const auto u = static_cast<std::size_t>(id);
                                 if (is_free[u] != 0) {
                                     free_node[u] = static_cast<int32_t>(next);
                                     free_list[static_cast<std::size_t>(next++)] = id;
                                 } else {
                                     free_node[u] = -1;
                                 }
                             }
                         },
                         {.threads = threads, .grain = 1});
        }
        res.cg_iterations +=
            solve_level(level, samples, free_node, free_list, area_per_sample, alpha, params);
        res.band_nodes = free_list.size();
        g = std::move(level);
        report(0.1 + 0.6 * static_cast<double>(d - d0 + 1) /
                         static_cast<double>(params.depth - d0 + 1),
               "poisson: solve");
    }

    // Iso-value: mean of chi at the samples (the paper's weighted average, unit weights).
    const double iso = reduce_sum(
                           static_cast<int64_t>(samples.size()),
                           [&](int64_t s) {
                               const SampleCell c =
                                   locate(samples[static_cast<std::size_t>(s)].p, g);
                               double a = 0.0;
                               for (int q = 0; q < 8; ++q)
                                   a += c.w[static_cast<std::size_t>(q)] *
                                        g.x[static_cast<std::size_t>(corner_index(g, c, q))];
                               return a;
                           },
                           threads) /
                       static_cast<double>(samples.size());
    res.iso_value = static_cast<float>(iso);
    std::vector<int32_t> scratch;
    scratch.swap(free_node);
    res.mesh = surface_detail::marching_tetrahedra(g.x, static_cast<int>(g.n), res.iso_value,
                                                   origin, side * g.h, threads, scratch);
    report(0.85, "poisson: iso-surface");

    // Densities: samples splatted on the nodes of level depth - 2, trilinear at each vertex.
    {
        Grid w;
        w.d = std::max(params.depth - 2, 1);
        w.n = (static_cast<int64_t>(1) << w.d) + 1;
        w.h = 1.0 / static_cast<double>(w.n - 1);
        w.x.assign(static_cast<std::size_t>(w.n * w.n * w.n), 0.0f);
        for (const auto& s : samples) {
            const SampleCell c = locate(s.p, w);
            for (int q = 0; q < 8; ++q)
                w.x[static_cast<std::size_t>(corner_index(w, c, q))] +=
                    static_cast<float>(c.w[static_cast<std::size_t>(q)]);
        }
        res.densities.resize(res.mesh.vertices.size());
        parallel_for(
            0, static_cast<int64_t>(res.mesh.vertices.size()),
            [&](int64_t v) {
                const Eigen::Vector3d p =
                    (res.mesh.vertices[static_cast<std::size_t>(v)].cast<double>() - origin) / side;
                const SampleCell c = locate(p, w);
                double a = 0.0;
                for (int q = 0; q < 8; ++q)
                    a += c.w[static_cast<std::size_t>(q)] *
                         w.x[static_cast<std::size_t>(corner_index(w, c, q))];
                res.densities[static_cast<std::size_t>(v)] = static_cast<float>(a);
            },
            {.threads = threads, .grain = 4096});
    }
    if (params.trim_quantile > 0.0f) trim(res, params.trim_quantile);
    report(1.0, "poisson: done");
    return res;
}

}  // namespace pointkit
