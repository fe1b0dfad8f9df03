// SPDX-License-Identifier: BSD-3-Clause
// Moving least squares (Alexa et al., TVCG 2003) with the conventions of pcl::MovingLeastSquares
// (PCL 1.13, pcl/surface/impl/mls.hpp): the same frame, weights, monomial order, projections and
// upsampling rules, written independently.
#include "pointkit/filters/moving_least_squares.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include <fmt/core.h>
#include <Eigen/Cholesky>

// The header-only eigen solver shared with compute_normals (same construction as PCL's eigen33).
#include "core/detail/symmetric_eigen3.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"

namespace pointkit {

namespace {

constexpr int kMinNeighbors = 3;  ///< fewest neighbours that define a plane (PCL's rule)
constexpr int kMaxOrder = 3;
constexpr int kMaxCoeffs = (kMaxOrder + 1) * (kMaxOrder + 2) / 2;
/// Random and voxel samples are lifted onto the polynomial only when the fit has at least this
/// many neighbours per coefficient (PCL's 5 * nr_coeff_), else they stay on the plane.
constexpr int kSampleNeighborsPerCoeff = 5;
constexpr double kNewtonTolerance = 1e-8;  ///< PCL's stopping residual of the orthogonal Newton
constexpr int kMaxNewtonIterations = 100;  ///< safety cap (PCL has none)
constexpr int64_t kBlock = 64;             ///< points per task; each block reuses its buffers
constexpr float kNaNf = std::numeric_limits<float>::quiet_NaN();

using Coeffs = std::array<double, kMaxCoeffs>;

int num_coeffs(int order) { return (order + 1) * (order + 2) / 2; }

enum class FitStatus : uint8_t { skipped, too_few, degenerate, plane, polynomial };

/// The local surface of one input point (PCL's MLSResult).
struct Fit {
    Eigen::Vector3d query;
    Eigen::Vector3d mean;  ///< query projected onto the PCA plane: the frame's origin
    Eigen::Vector3d normal;
    Eigen::Vector3d u_axis;
    Eigen::Vector3d v_axis;
    Coeffs c{};  ///< c[j] multiplies u^i v^k in PCL's order (i outer, k inner, i + k <= order)
    int num_neighbors = 0;
    float curvature = 0.0f;
    FitStatus status = FitStatus::skipped;

    [[nodiscard]] bool valid() const {
        return status == FitStatus::plane || status == FitStatus::polynomial;
    }
};

struct Projection {
    Eigen::Vector3d point;
    Eigen::Vector3d normal;
};

/// The polynomial's value and first and second partial derivatives at (u, v).
struct Derivatives {
    double z = 0, z_u = 0, z_v = 0, z_uu = 0, z_vv = 0, z_uv = 0;
};

Derivatives derivatives(const Coeffs& c, int order, double u, double v) {
    std::array<double, kMaxOrder + 2> up{};
    std::array<double, kMaxOrder + 2> vp{};
    up[0] = vp[0] = 1.0;
    for (int k = 0; k <= order; ++k) {
        up[static_cast<std::size_t>(k) + 1] = up[static_cast<std::size_t>(k)] * u;
        vp[static_cast<std::size_t>(k) + 1] = vp[static_cast<std::size_t>(k)] * v;
    }
    Derivatives d;
    std::size_t j = 0;
    for (int ui = 0; ui <= order; ++ui) {
        const auto i = static_cast<std::size_t>(ui);
        for (int vi = 0; vi <= order - ui; ++vi, ++j) {
            const auto k = static_cast<std::size_t>(vi);
            const double cj = c[j];
            d.z += cj * up[i] * vp[k];
            if (ui >= 1) d.z_u += cj * ui * up[i - 1] * vp[k];
            if (vi >= 1) d.z_v += cj * vi * up[i] * vp[k - 1];
            if (ui >= 1 && vi >= 1) d.z_uv += cj * ui * vi * up[i - 1] * vp[k - 1];
            if (ui >= 2) d.z_uu += cj * ui * (ui - 1) * up[i - 2] * vp[k];
            if (vi >= 2) d.z_vv += cj * vi * (vi - 1) * up[i] * vp[k - 2];
        }
    }
    return d;
}

Projection onto_plane(const Fit& f, double u, double v) {
    return {f.mean + u * f.u_axis + v * f.v_axis, f.normal};
}

/// Along the plane normal onto the polynomial (PCL's projectPointSimpleToPolynomialSurface).
Projection onto_polynomial_simple(const Fit& f, int order, double u, double v) {
    if (f.status != FitStatus::polynomial) return onto_plane(f, u, v);
    const Derivatives d = derivatives(f.c, order, u, v);
    return {f.mean + u * f.u_axis + v * f.v_axis + d.z * f.normal,
            (f.normal - d.z_u * f.u_axis - d.z_v * f.v_axis).normalized()};
}

/// Closest point of the graph w = z(u, v) to (u, v, w): Newton on the two stationarity
/// conditions (PCL's projectPointOrthogonalToPolynomialSurface), stopped when the residual is
/// below kNewtonTolerance or the distance stops decreasing; a diverging iteration falls back to
/// the simple projection.
Projection onto_polynomial_orthogonal(const Fit& f, int order, double u, double v, double w) {
    if (f.status != FitStatus::polynomial) return onto_plane(f, u, v);
    double gu = u;
    double gv = v;
    Derivatives d = derivatives(f.c, order, gu, gv);
    double gw = d.z;
    const double dist1 = std::abs(gw - w);
    double dist2 = 0.0;
    double err_total = 0.0;
    int iterations = 0;
    do {
        const double e1 = (gu - u) + d.z_u * gw - d.z_u * w;
        const double e2 = (gv - v) + d.z_v * gw - d.z_v * w;
        const double f1u = 1 + d.z_uu * gw + d.z_u * d.z_u - d.z_uu * w;
        const double f1v = d.z_uv * gw + d.z_u * d.z_v - d.z_uv * w;
        const double f2u = d.z_uv * gw + d.z_v * d.z_u - d.z_uv * w;
        const double f2v = 1 + d.z_vv * gw + d.z_v * d.z_v - d.z_vv * w;
        const double det = f1u * f2v - f1v * f2u;
        gu -= (f2v * e1 - f1v * e2) / det;
        gv -= (-f2u * e1 + f1u * e2) / det;
        d = derivatives(f.c, order, gu, gv);
        gw = d.z;
        dist2 = std::sqrt((gu - u) * (gu - u) + (gv - v) * (gv - v) + (gw - w) * (gw - w));
        err_total = std::sqrt(e1 * e1 + e2 * e2);
    } while (err_total > kNewtonTolerance && dist2 < dist1 && ++iterations < kMaxNewtonIterations);
    if (dist2 > dist1 || !std::isfinite(dist2)) {
        gu = u;
        gv = v;
        d = derivatives(f.c, order, u, v);
        gw = d.z;
    }
    return {f.mean + gu * f.u_axis + gv * f.v_axis + gw * f.normal,
            (f.normal - d.z_u * f.u_axis - d.z_v * f.v_axis).normalized()};
}

/// A point near the fit (PCL's MLSResult::projectPoint); the polynomial is used only when it was
/// fitted to at least `required` neighbours.
Projection project_point(const Fit& f, int order, const Eigen::Vector3d& p, MlsProjection method,
                         int required) {
    const Eigen::Vector3d delta = p - f.mean;
    const double u = delta.dot(f.u_axis);
    const double v = delta.dot(f.v_axis);
    if (f.status == FitStatus::polynomial && f.num_neighbors >= required &&
        method != MlsProjection::none) {
        if (method == MlsProjection::orthogonal)
            return onto_polynomial_orthogonal(f, order, u, v, delta.dot(f.normal));
        return onto_polynomial_simple(f, order, u, v);
    }
    return onto_plane(f, u, v);
}

/// The fit's own query point (PCL's projectQueryPoint). Simple projection evaluates the
/// polynomial at the origin: height c[0], slopes c[order + 1] (u) and c[1] (v).
Projection project_query(const Fit& f, int order, MlsProjection method) {
    if (f.status != FitStatus::polynomial || method == MlsProjection::none)
        return {f.mean, f.normal};
    if (method == MlsProjection::orthogonal) {
        return project_point(f, order, f.query, method, 0);
    }
    return {f.mean + f.c[0] * f.normal,
            (f.normal - f.c[static_cast<std::size_t>(order) + 1] * f.u_axis - f.c[1] * f.v_axis)
                .normalized()};
}

/// Per-thread scratch of the neighbourhood search.
struct Scratch {
    Indices nn;
    std::vector<float> d2;
};

/// Weighted least squares of the heights above the plane: minimise sum w_k (h_k - z(u_k, v_k))^2
/// with w_k = exp(-|p_k - mean|^2 / h^2) (Alexa et al. eq. (3); PCL's computeMLSWeight), by the
/// normal equations and a Cholesky factorisation, as PCL. The local coordinates are divided by
/// the radius so the equations stay well scaled for any unit; the coefficients are scaled back.
/// Fixed sizes per order keep the accumulation in registers.
template <int Order>
void fit_polynomial(const PointCloud& cloud, const Indices& nn, int found, float radius,
                    double sqr_gauss, Fit& f) {
    constexpr int kN = (Order + 1) * (Order + 2) / 2;
    using Mat = Eigen::Matrix<double, kN, kN>;
    using Vec = Eigen::Matrix<double, kN, 1>;
    Mat a = Mat::Zero();
    Vec b = Vec::Zero();
    const double inv_r = 1.0 / static_cast<double>(radius);
    const double inv_h2 = -1.0 / sqr_gauss;
    for (int k = 0; k < found; ++k) {
        const Eigen::Vector3d d =
            cloud.positions[static_cast<std::size_t>(nn[static_cast<std::size_t>(k)])]
                .cast<double>() -
            f.mean;
        const double w = std::exp(d.squaredNorm() * inv_h2);
        const double u = d.dot(f.u_axis) * inv_r;
        const double v = d.dot(f.v_axis) * inv_r;
        const double h = d.dot(f.normal) * inv_r;
        Vec m;
        int j = 0;
        double u_pow = 1.0;
        for (int ui = 0; ui <= Order; ++ui) {
            double v_pow = 1.0;
            for (int vi = 0; vi <= Order - ui; ++vi) {
                m(j++) = u_pow * v_pow;
                v_pow *= v;
            }
            u_pow *= u;
        }
        const Vec wm = w * m;
        for (int c = 0; c < kN; ++c)
            for (int r = c; r < kN; ++r) a(r, c) += wm(r) * m(c);
        b.noalias() += h * wm;
    }
    const Eigen::LLT<Mat, Eigen::Lower> llt(a);
    if (llt.info() != Eigen::Success) return;
    const Vec c = llt.solve(b);
    if (!c.allFinite()) return;
    // z = r * sum c'_ij (u/r)^i (v/r)^j, so c_ij = c'_ij * r^(1 - i - j).
    const double r = static_cast<double>(radius);
    const double inv = 1.0 / r;
    int j = 0;
    double scale_u = r;
    for (int ui = 0; ui <= Order; ++ui, scale_u *= inv) {
        double scale = scale_u;
        for (int vi = 0; vi <= Order - ui; ++vi, ++j, scale *= inv)
            f.c[static_cast<std::size_t>(j)] = c(j) * scale;
    }
    f.status = FitStatus::polynomial;
}

/// Computes the local surface of point `index` (PCL's MLSResult::computeMLSSurface): the PCA
/// plane of the neighbourhood, and for order >= 2 the weighted least-squares polynomial.
Fit fit_point(const PointCloud& cloud, const KdTree& tree, int index, const MlsParams& params,
              double sqr_gauss, Scratch& s) {
    Fit f;
    const Eigen::Vector3f& qf = cloud.positions[static_cast<std::size_t>(index)];
    if (!is_finite(qf)) return f;
    const int found = tree.radius(qf, params.radius, s.nn, s.d2, {.sorted = false});
    f.num_neighbors = found;
    if (found < kMinNeighbors) {
        f.status = FitStatus::too_few;
        return f;
    }
    const Eigen::Vector3d q = qf.cast<double>();
    f.query = q;
    f.mean = q;
    // Centroid and covariance about the query (double, one pass; offsets are below the radius,
    // so no cancellation). The covariance is normalised by the count; PCL's is not, which
    // changes neither the eigenvectors nor the curvature ratio.
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Matrix3d sum_outer = Eigen::Matrix3d::Zero();
    for (int k = 0; k < found; ++k) {
        const Eigen::Vector3d d =
            cloud.positions[static_cast<std::size_t>(s.nn[static_cast<std::size_t>(k)])]
                .cast<double>() -
            q;
        sum += d;
        sum_outer.noalias() += d * d.transpose();
    }
    const Eigen::Vector3d centroid = sum / found;
    const Eigen::Matrix3d cov = sum_outer / found - centroid * centroid.transpose();
    const detail::SmallestEigen eig = detail::smallest_eigen(cov);
    const double trace = cov.trace();
    f.curvature = trace != 0.0 ? static_cast<float>(std::abs(eig.value / trace)) : 0.0f;
    if (!eig.defined) {
        f.status = FitStatus::degenerate;
        return f;
    }
    f.normal = eig.vector;
    // The query projected onto the plane through the centroid.
    f.mean = q + centroid.dot(f.normal) * f.normal;
    f.v_axis = f.normal.unitOrthogonal();
    f.u_axis = f.normal.cross(f.v_axis);
    f.status = FitStatus::plane;

    const int order = params.order;
    const int nc = num_coeffs(order);
    if (order < 2 || found < nc) return f;

    if (order == 2) {
        fit_polynomial<2>(cloud, s.nn, found, params.radius, sqr_gauss, f);
    } else {
        fit_polynomial<3>(cloud, s.nn, found, params.radius, sqr_gauss, f);
    }
    return f;
}

/// splitmix64 (Steele, Lea, Flood 2014): a small, well-mixed generator, seeded per point.
struct SplitMix64 {
    uint64_t state;
    uint64_t next() {
        uint64_t z = (state += 0x9E3779B97F4A7C15ULL);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
        return z ^ (z >> 31);
    }
    /// Uniform in [0, 1) with 53 random bits.
    double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
};

/// The (u, v) grid of sample_local_plane: PCL's float loop from -radius by `step` while
/// <= radius, kept strictly inside the disc.
std::vector<std::array<float, 2>> local_plane_grid(float radius, float step) {
    std::vector<std::array<float, 2>> grid;
    const auto r = static_cast<double>(radius);
    for (float u = -radius; u <= radius; u += step)
        for (float v = -radius; v <= radius; v += step)
            if (static_cast<double>(u * u + v * v) < r * r) grid.push_back({u, v});
    return grid;
}

void validate(const MlsParams& p) {
    auto fail = [](const std::string& what) {
        throw InvalidArgument("moving_least_squares: " + what);
    };
    if (!(p.radius > 0.0f) || !std::isfinite(p.radius))
        fail(fmt::format("radius {} must be finite and > 0", p.radius));
    if (p.order < 0 || p.order > kMaxOrder)
        fail(fmt::format("order {} must be in 0..{}", p.order, kMaxOrder));
    if (!(p.sqr_gauss_param >= 0.0) || !std::isfinite(p.sqr_gauss_param))
        fail(fmt::format("sqr_gauss_param {} must be finite and >= 0", p.sqr_gauss_param));
    switch (p.upsampling) {
        case MlsUpsampling::none:
            break;
        case MlsUpsampling::sample_local_plane:
            if (!(p.upsampling_radius > 0.0f) || !std::isfinite(p.upsampling_radius))
                fail(fmt::format("upsampling_radius {} must be finite and > 0",
                                 p.upsampling_radius));
            if (!(p.upsampling_step > 0.0f) || !std::isfinite(p.upsampling_step))
                fail(fmt::format("upsampling_step {} must be finite and > 0", p.upsampling_step));
            break;
        case MlsUpsampling::random_uniform_density:
            if (p.point_density < 0)
                fail(fmt::format("point_density {} must be >= 0", p.point_density));
            break;
        case MlsUpsampling::voxel_grid_dilation:
            if (!(p.dilation_voxel_size > 0.0f) || !std::isfinite(p.dilation_voxel_size))
                fail(fmt::format("dilation_voxel_size {} must be finite and > 0",
                                 p.dilation_voxel_size));
            if (p.dilation_iterations < 0)
                fail(fmt::format("dilation_iterations {} must be >= 0", p.dilation_iterations));
            break;
    }
}

/// PCL's MLSVoxelGrid: a cubic lattice of `data_size`^3 voxels of edge `voxel` from `min`
/// (the bounds padded by iterations + 1 voxels), keys x-major, cells and positions in float.
struct DilationGrid {
    Eigen::Vector3f min;
    float voxel = 1.0f;
    uint64_t data_size = 0;

    [[nodiscard]] uint64_t key(const Eigen::Vector3i& c) const {
        return static_cast<uint64_t>(c.x()) * data_size * data_size +
               static_cast<uint64_t>(c.y()) * data_size + static_cast<uint64_t>(c.z());
    }
    [[nodiscard]] Eigen::Vector3i cell(uint64_t key) const {
        const auto x = key / (data_size * data_size);
        key -= x * data_size * data_size;
        const auto y = key / data_size;
        return {static_cast<int>(x), static_cast<int>(y), static_cast<int>(key - y * data_size)};
    }
    /// The voxel's minimum corner (PCL places dilation samples there, not at the centre).
    [[nodiscard]] Eigen::Vector3f position(uint64_t key) const {
        const Eigen::Vector3i c = cell(key);
        return {static_cast<float>(c.x()) * voxel + min.x(),
                static_cast<float>(c.y()) * voxel + min.y(),
                static_cast<float>(c.z()) * voxel + min.z()};
    }
};

/// Keys of the occupied voxels after `iterations` 26-neighbour dilations, ascending (the order
/// of PCL's std::map).
std::vector<uint64_t> dilated_voxels(const PointCloud& cloud, const MlsParams& params,
                                     DilationGrid& grid) {
    const Bounds bounds = compute_bounds(cloud);
    grid.voxel = params.dilation_voxel_size;
    const float pad = grid.voxel * static_cast<float>(params.dilation_iterations + 1);
    grid.min = bounds.min.array() - pad;
    const Eigen::Vector3f max = bounds.max.array() + pad;
    const Eigen::Vector3f size = max - grid.min;
    const double max_size = static_cast<double>(size.maxCoeff());
    const double cells = std::ceil(max_size / static_cast<double>(grid.voxel));
    // data_size^3 keys must fit in 64 bits (PCL overflows silently).
    if (!(cells < 2.0e6)) {
        throw InvalidArgument(
            fmt::format("moving_least_squares: dilation_voxel_size {} gives {} voxels per side "
                        "over the cloud's extent {} m; the voxel index would overflow",
                        grid.voxel, cells, max_size));
    }
    grid.data_size = static_cast<uint64_t>(cells);
    std::vector<uint64_t> keys;
    keys.reserve(cloud.size());
    for (const Eigen::Vector3f& p : cloud.positions) {
        if (!is_finite(p)) continue;
        const Eigen::Vector3f rel = (p - grid.min) / grid.voxel;
        keys.push_back(grid.key(rel.cast<int>()));
    }
    std::sort(keys.begin(), keys.end());
    keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
    for (int it = 0; it < params.dilation_iterations; ++it) {
        std::vector<uint64_t> grown;
        grown.reserve(keys.size() * 27);
        for (const uint64_t k : keys) {
            const Eigen::Vector3i c = grid.cell(k);
            for (int dx = -1; dx <= 1; ++dx)
                for (int dy = -1; dy <= 1; ++dy)
                    for (int dz = -1; dz <= 1; ++dz)
                        grown.push_back(grid.key(c + Eigen::Vector3i(dx, dy, dz)));
        }
        std::sort(grown.begin(), grown.end());
        grown.erase(std::unique(grown.begin(), grown.end()), grown.end());
        keys = std::move(grown);
    }
    return keys;
}

/// Output buffers filled by slot.
struct Output {
    std::vector<Eigen::Vector3f> positions;
    std::vector<Eigen::Vector3f> normals;
    std::vector<float> curvatures;
    Indices sources;

    void resize(std::size_t n, bool with_normals) {
        positions.resize(n);
        sources.resize(n);
        if (with_normals) {
            normals.resize(n);
            curvatures.resize(n);
        }
    }
    void set(std::size_t slot, int source, const Projection& p, float curvature) {
        positions[slot] = p.point.cast<float>();
        sources[slot] = source;
        if (!normals.empty()) {
            normals[slot] = p.normal.cast<float>();
            curvatures[slot] = curvature;
        }
    }
    void set_unchanged(std::size_t slot, int source, const Fit& f) {
        positions[slot] = f.query.cast<float>();
        sources[slot] = source;
        if (!normals.empty()) {
            normals[slot] = Eigen::Vector3f::Constant(kNaNf);
            curvatures[slot] = f.curvature;
        }
    }
};

}  // namespace

MlsResult moving_least_squares(const PointCloud& cloud, const KdTree& tree,
                               const MlsParams& params) {
    validate(params);
    if (tree.source_size() != cloud.size()) {
        throw InvalidArgument(fmt::format(
            "moving_least_squares: the k-d tree was built over {} points, the cloud has {}",
            tree.source_size(), cloud.size()));
    }
    const auto n = static_cast<int64_t>(cloud.size());
    const double sqr_gauss = params.sqr_gauss_param > 0.0 ? params.sqr_gauss_param
                                                          : static_cast<double>(params.radius) *
                                                                static_cast<double>(params.radius);
    const int order = params.order;
    const int sample_required = kSampleNeighborsPerCoeff * num_coeffs(order);
    const auto blocks = (n + kBlock - 1) / kBlock;

    // Pass 1: one local surface per input point.
    std::vector<Fit> fits(static_cast<std::size_t>(n));
    parallel_for(0, blocks,
                 [&](int64_t blk) {
                     Scratch s;
                     const int64_t e = std::min(n, (blk + 1) * kBlock);
                     for (int64_t i = blk * kBlock; i < e; ++i) {
                         fits[static_cast<std::size_t>(i)] =
                             fit_point(cloud, tree, static_cast<int>(i), params, sqr_gauss, s);
                     }
                 },
                 {.threads = params.threads,
                  .grain = 1,
                  .progress = params.progress,
                  .stage = "moving least squares"});

    MlsResult result;
    for (const Fit& f : fits) {
        switch (f.status) {
            case FitStatus::skipped:
                ++result.nonfinite;
                break;
            case FitStatus::too_few:
                ++result.too_few_neighbors;
                break;
            case FitStatus::degenerate:
                ++result.degenerate;
                break;
            case FitStatus::plane:
                if (order >= 2) ++result.plane_only;
                break;
            case FitStatus::polynomial:
                break;
        }
    }

    Output out;
    if (params.upsampling == MlsUpsampling::voxel_grid_dilation) {
        // Every voxel of the dilated grid, projected onto the fit of its nearest input point
        // (PCL's performUpsampling); voxels whose nearest point has no valid fit are dropped.
        DilationGrid grid;
        const std::vector<uint64_t> keys =
            tree.size() == 0 ? std::vector<uint64_t>{} : dilated_voxels(cloud, params, grid);
        const auto nv = static_cast<int64_t>(keys.size());
        std::vector<Projection> proj(keys.size());
        Indices source(keys.size(), -1);
        parallel_for(0, (nv + kBlock - 1) / kBlock,
                     [&](int64_t blk) {
                         Scratch s;
                         const int64_t e = std::min(nv, (blk + 1) * kBlock);
                         for (int64_t i = blk * kBlock; i < e; ++i) {
                             const auto slot = static_cast<std::size_t>(i);
                             const Eigen::Vector3f pos = grid.position(keys[slot]);
                             if (tree.knn(pos, 1, s.nn, s.d2) < 1) continue;
                             const Fit& f = fits[static_cast<std::size_t>(s.nn[0])];
                             if (!f.valid()) continue;
                             source[slot] = s.nn[0];
                             proj[slot] = project_point(f, order, pos.cast<double>(),
                                                        params.projection, sample_required);
                         }
                     },
                     {.threads = params.threads, .grain = 1});
        const auto kept = static_cast<std::size_t>(
            std::count_if(source.begin(), source.end(), [](int s) { return s >= 0; }));
        out.resize(kept, params.compute_normals);
        std::size_t slot = 0;
        for (std::size_t i = 0; i < keys.size(); ++i) {
            if (source[i] < 0) continue;
            out.set(slot++, source[i], proj[i],
                    fits[static_cast<std::size_t>(source[i])].curvature);
        }
    } else {
        // Pass 2: outputs per input point, at offsets known in advance.
        const std::vector<std::array<float, 2>> grid =
            params.upsampling == MlsUpsampling::sample_local_plane
                ? local_plane_grid(params.upsampling_radius, params.upsampling_step)
                : std::vector<std::array<float, 2>>{};
        auto random_count = [&](const Fit& f) {
            return static_cast<int64_t>(std::floor(static_cast<double>(params.point_density) / 2.0 /
                                                   static_cast<double>(f.num_neighbors)));
        };
        std::vector<int64_t> offsets(static_cast<std::size_t>(n) + 1, 0);
        for (int64_t i = 0; i < n; ++i) {
            const Fit& f = fits[static_cast<std::size_t>(i)];
            int64_t count = 0;
            if (f.status == FitStatus::degenerate) {
                count = 1;
            } else if (f.valid()) {
                switch (params.upsampling) {
                    case MlsUpsampling::sample_local_plane:
                        count = static_cast<int64_t>(grid.size());
                        break;
                    case MlsUpsampling::random_uniform_density:
                        count = std::max<int64_t>(1, random_count(f));
                        break;
                    default:
                        count = 1;
                        break;
                }
            }
            offsets[static_cast<std::size_t>(i) + 1] = offsets[static_cast<std::size_t>(i)] + count;
        }
        out.resize(static_cast<std::size_t>(offsets.back()), params.compute_normals);
        const double half = static_cast<double>(params.radius) / 2.0;
        parallel_for(
            0, blocks,
            [&](int64_t blk) {
                const int64_t e = std::min(n, (blk + 1) * kBlock);
                for (int64_t i = blk * kBlock; i < e; ++i) {
                    const Fit& f = fits[static_cast<std::size_t>(i)];
                    auto slot = static_cast<std::size_t>(offsets[static_cast<std::size_t>(i)]);
                    const int src = static_cast<int>(i);
                    if (f.status == FitStatus::degenerate) {
                        out.set_unchanged(slot, src, f);
                        continue;
                    }
                    if (!f.valid()) continue;
                    if (params.upsampling == MlsUpsampling::sample_local_plane) {
                        for (const auto& uv : grid) {
                            out.set(slot++, src,
                                    onto_polynomial_simple(f, order, static_cast<double>(uv[0]),
                                                           static_cast<double>(uv[1])),
                                    f.curvature);
                        }
                        continue;
                    }
                    const int64_t to_add =
                        params.upsampling == MlsUpsampling::random_uniform_density ? random_count(f)
                                                                                   : 0;
                    if (to_add <= 0) {
                        out.set(slot, src, project_query(f, order, params.projection), f.curvature);
                        continue;
                    }
                    // Uniform samples of the disc of radius r/2 by rejection from its square.
                    SplitMix64 rng{params.seed ^
                                   (0xD1B54A32D192ED03ULL * static_cast<uint64_t>(i + 1))};
                    const bool lift = f.num_neighbors >= sample_required;
                    for (int64_t added = 0; added < to_add;) {
                        const double u = -half + 2.0 * half * rng.uniform();
                        const double v = -half + 2.0 * half * rng.uniform();
                        if (u * u + v * v > half * half) continue;
                        out.set(slot++, src,
                                lift ? onto_polynomial_simple(f, order, u, v) : onto_plane(f, u, v),
                                f.curvature);
                        ++added;
                    }
                }
            },
            {.threads = params.threads, .grain = 1});
    }

    PointCloud& oc = result.cloud;
    oc.positions = std::move(out.positions);
    oc.normals = std::move(out.normals);
    oc.curvatures = std::move(out.curvatures);
    result.source_indices = std::move(out.sources);
    const std::size_t m = oc.positions.size();
    const auto& src = result.source_indices;
    auto copy_attr = [&](const auto& in, auto& dst) {
        if (in.empty()) return;
        dst.resize(m);
        for (std::size_t k = 0; k < m; ++k) dst[k] = in[static_cast<std::size_t>(src[k])];
    };
    copy_attr(cloud.colors, oc.colors);
    copy_attr(cloud.intensities, oc.intensities);
    copy_attr(cloud.labels, oc.labels);
    oc.width = static_cast<uint32_t>(m);
    oc.height = 1;
    oc.sensor_origin = cloud.sensor_origin;
    oc.sensor_orientation = cloud.sensor_orientation;
    return result;
}

MlsResult moving_least_squares(const PointCloud& cloud, const MlsParams& params) {
    validate(params);
    const KdTree tree(cloud);
    return moving_least_squares(cloud, tree, params);
}

}  // namespace pointkit
