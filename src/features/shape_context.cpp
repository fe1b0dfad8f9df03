// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/features/shape_context.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "detail/checks.hpp"
#include "detail/shot_frame.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"

namespace pointkit {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr int64_t kGrain = 16;
/// PCL's pcl::rad2deg(float) / pcl::deg2rad(float) constants (the bins are compared in degrees).
constexpr float kRadToDeg = 57.29578f;
constexpr float kDegToRad = 0.017453293f;

/// The bin edges and the volume look-up table of a shape context with the given bin counts, in
/// PCL's precision (ShapeContext3DEstimation::initCompute, UniqueShapeContext::initCompute).
struct Grid {
    int azimuth_bins = 0;
    int elevation_bins = 0;
    int radius_bins = 0;
    std::vector<float> radii;       ///< radius_bins + 1 shell radii (eq. (1) of Frome et al.)
    std::vector<float> theta;       ///< elevation_bins + 1 edges [deg]
    std::vector<float> phi;         ///< azimuth_bins + 1 edges [deg]
    std::vector<float> inv_cbrt_v;  ///< 1 / V^(1/3) per bin, indexed as the descriptor

    [[nodiscard]] int size() const { return azimuth_bins * elevation_bins * radius_bins; }
};

Grid make_grid(int azimuth_bins, int elevation_bins, int radius_bins, double min_radius,
               double radius) {
    Grid g;
    g.azimuth_bins = azimuth_bins;
    g.elevation_bins = elevation_bins;
    g.radius_bins = radius_bins;
    g.radii.resize(static_cast<std::size_t>(radius_bins) + 1);
    for (int j = 0; j <= radius_bins; ++j) {
        const float t = static_cast<float>(j) / static_cast<float>(radius_bins);
        g.radii[static_cast<std::size_t>(j)] = static_cast<float>(std::exp(
            std::log(min_radius) + static_cast<double>(t) * std::log(radius / min_radius)));
    }
    // Edges as PCL's partial sums of the float interval.
    const float elevation_step = 180.0f / static_cast<float>(elevation_bins);
    const float azimuth_step = 360.0f / static_cast<float>(azimuth_bins);
    g.theta.assign(static_cast<std::size_t>(elevation_bins) + 1, 0.0f);
    for (std::size_t k = 1; k < g.theta.size(); ++k) g.theta[k] = g.theta[k - 1] + elevation_step;
    g.phi.assign(static_cast<std::size_t>(azimuth_bins) + 1, 0.0f);
    for (std::size_t l = 1; l < g.phi.size(); ++l) g.phi[l] = g.phi[l - 1] + azimuth_step;

    g.inv_cbrt_v.resize(static_cast<std::size_t>(g.size()));
    const float integral_phi = g.phi[1] * kDegToRad - g.phi[0] * kDegToRad;
    for (int j = 0; j < radius_bins; ++j) {
        const float r0 = g.radii[static_cast<std::size_t>(j)];
        const float r1 = g.radii[static_cast<std::size_t>(j) + 1];
        const float integral_r = (r1 * r1 * r1 / 3.0f) - (r0 * r0 * r0 / 3.0f);
        for (int k = 0; k < elevation_bins; ++k) {
            const float integral_theta =
                std::cos(g.theta[static_cast<std::size_t>(k)] * kDegToRad) -
                std::cos(g.theta[static_cast<std::size_t>(k) + 1] * kDegToRad);
            const float v = integral_phi * integral_theta * integral_r;
            const float w = 1.0f / std::pow(v, 1.0f / 3.0f);
            for (int l = 0; l < azimuth_bins; ++l)
                g.inv_cbrt_v[static_cast<std::size_t>((l * elevation_bins + k) * radius_bins + j)] =
                    w;
        }
    }
    return g;
}

/// Index of the bin [edges[i], edges[i + 1]] holding v as PCL's lower_bound over edges[1..]
/// (an upper edge belongs to the lower bin); edges.size() - 1 when v is beyond the last edge.
inline int bin_of(const std::vector<float>& edges, float v) {
    return static_cast<int>(std::lower_bound(edges.begin() + 1, edges.end(), v) - edges.begin()) -
           1;
}

/// Number of cloud points within `radius` of each surface point, computed on first use (the
/// value is deterministic, so a race only repeats the work).
class DensityCache {
  public:
    DensityCache(const PointCloud& cloud, const KdTree& tree, float radius)
        : cloud_(cloud), tree_(tree), radius_(radius), counts_(cloud.size()) {
        for (auto& c : counts_) c.store(-1, std::memory_order_relaxed);
    }
    int operator()(int index, Indices& scratch, std::vector<float>& d2) {
        auto& slot = counts_[static_cast<std::size_t>(index)];
        int n = slot.load(std::memory_order_relaxed);
        if (n < 0) {
            n = tree_.radius(cloud_.positions[static_cast<std::size_t>(index)], radius_, scratch,
                             d2, {.sorted = false});
            slot.store(n, std::memory_order_relaxed);
        }
        return n;
    }

  private:
    const PointCloud& cloud_;
    const KdTree& tree_;
    float radius_;
    std::vector<std::atomic<int>> counts_;
};

/// Adds the weighted votes of the neighbours (idx, d2) of `origin` to `out` (grid.size() values),
/// in the frame (x_axis, normal): PCL's computePoint / computePointDescriptor, in float.
void accumulate(const Grid& g, const PointCloud& cloud, const Eigen::Vector3f& origin,
                const Eigen::Vector3f& x_axis, const Eigen::Vector3f& normal, const Indices& idx,
                const std::vector<float>& d2, DensityCache& density, Indices& scratch,
                std::vector<float>& scratch_d2, float* out) {
    const int size = g.size();
    for (std::size_t k = 0; k < idx.size(); ++k) {
        // PCL's utils::equal(d2, 0): |d2| < FLT_MIN, i.e. the query itself and its duplicates.
        if (std::abs(d2[k]) < std::numeric_limits<float>::min()) continue;
        const Eigen::Vector3f& q = cloud.positions[static_cast<std::size_t>(idx[k])];
        const float r = std::sqrt(d2[k]);
        // Azimuth of the projection on the tangent plane, in [0, 360] deg about the normal.
        const Eigen::Vector3f po = q - origin;
        const float lambda = normal.dot(po);
        Eigen::Vector3f proj = q - lambda * normal;
        proj -= origin;
        proj.normalize();
        const Eigen::Vector3f cross = x_axis.cross(proj);
        float phi = std::atan2(cross.norm(), x_axis.dot(proj)) * kRadToDeg;
        phi = cross.dot(normal) < 0.0f ? (360.0f - phi) : phi;
        // Elevation: angle between q - p and the normal, in [0, 180] deg.
        Eigen::Vector3f dir = po;
        dir.normalize();
        const float theta = std::acos(std::min(1.0f, std::max(-1.0f, normal.dot(dir)))) * kRadToDeg;
        const int j = bin_of(g.radii, r);
        const int e = bin_of(g.theta, theta);
        const int a = bin_of(g.phi, phi);
        // PCL indexes without a range check; a shell or edge rounding past the last edge spills
        // into the next bin of the flat layout, which is kept, and past the end, which is not.
        const int bin = (a * g.elevation_bins + e) * g.radius_bins + j;
        if (bin < 0 || bin >= size) continue;
        const int rho = density(idx[k], scratch, scratch_d2);
        if (rho == 0) continue;
        out[bin] += (1.0f / static_cast<float>(rho)) * g.inv_cbrt_v[static_cast<std::size_t>(bin)];
    }
}

/// libstdc++'s std::uniform_real_distribution<float>(0, 1) on a std::mt19937 (one 32-bit draw
/// per value, std::generate_canonical), written out so that the x axes do not depend on the
/// standard library.
float uniform01(std::mt19937& g) {
    float u = static_cast<float>(g() - std::mt19937::min()) / 4294967296.0f;
    if (u >= 1.0f) u = std::nextafter(1.0f, 0.0f);
    return u;
}

/// PCL's random x axis orthogonal to `normal` from the draws u.
Eigen::Vector3f random_x_axis(const Eigen::Vector3f& normal, Eigen::Vector3f x) {
    if (std::abs(normal[2]) >= std::numeric_limits<float>::min())
        x[2] = -(normal[0] * x[0] + normal[1] * x[1]) / normal[2];
    else if (std::abs(normal[1]) >= std::numeric_limits<float>::min())
        x[1] = -(normal[0] * x[0] + normal[2] * x[2]) / normal[1];
    else if (std::abs(normal[0]) >= std::numeric_limits<float>::min())
        x[0] = -(normal[1] * x[1] + normal[2] * x[2]) / normal[0];
    x.normalize();
    return x;
}

/// The three radii of a shape context, defaults resolved.
struct Radii {
    float radius = 0.0f;
    float min = 0.0f;
    float density = 0.0f;
};

Radii check_radii(const std::string& fn, float radius, float min_radius, float density_radius) {
    detail::check_radius(fn, "radius", radius, false);
    detail::check_radius(fn, "min_radius", min_radius, true);
    detail::check_radius(fn, "point_density_radius", density_radius, true);
    Radii r{radius, min_radius > 0.0f ? min_radius : radius / 10.0f,
            density_radius > 0.0f ? density_radius : radius / 5.0f};
    if (!(r.min < radius))
        throw InvalidArgument(fn + ": min_radius must be < radius, got " + std::to_string(r.min) +
                              " >= " + std::to_string(radius));
    return r;
}

}  // namespace

DescriptorResult compute_3dsc(const PointCloud& cloud, const KdTree& tree,
                              const ShapeContextParams& params, std::span<const int> queries,
                              std::span<const Eigen::Vector3f> x_axes) {
    const std::string fn = "compute_3dsc";
    const Radii radii =
        check_radii(fn, params.radius, params.min_radius, params.point_density_radius);
    const float radius = radii.radius;
    detail::check_search_input(fn, cloud, tree, queries, true);
    const bool all = queries.empty();
    const std::size_t n = all ? cloud.size() : queries.size();
    if (!x_axes.empty() && x_axes.size() != n)
        throw InvalidArgument(fn + ": " + std::to_string(x_axes.size()) + " x axes for " +
                              std::to_string(n) + " queries");

    DescriptorResult result;
    result.descriptors = Descriptors("3dsc", k3dscSize, n);
    if (n == 0) return result;
    const Grid grid = make_grid(k3dscAzimuthBins, k3dscElevationBins, k3dscRadiusBins,
                                static_cast<double>(radii.min), static_cast<double>(radius));
    auto index_of = [&](std::size_t slot) {
        return all ? slot : static_cast<std::size_t>(queries[slot]);
    };

    // Pass 1: the frame's z axis, the normal of the nearest neighbour within R (PCL draws x only
    // for the queries that get this far, so the draws must be known before the parallel pass).
    const float r2 = radius * radius;
    std::vector<Eigen::Vector3f> z_axes(n, Eigen::Vector3f::Constant(kNaN));
    parallel_for(0, static_cast<int64_t>(n),
                 [&](int64_t row) {
                     thread_local Indices nn;
                     thread_local std::vector<float> nn_d2;
                     const auto slot = static_cast<std::size_t>(row);
                     const Eigen::Vector3f& p = cloud.positions[index_of(slot)];
                     if (!is_finite(p)) return;
                     if (tree.knn(p, 1, nn, nn_d2) < 1 || !(nn_d2[0] < r2)) return;
                     const Eigen::Vector3f& normal = cloud.normals[static_cast<std::size_t>(nn[0])];
                     if (is_finite(normal)) z_axes[slot] = normal;
                 },
                 {.threads = params.threads, .grain = 256});

    // Pass 2 (sequential): PCL's random x axes, three draws per valid query in order.
    std::vector<Eigen::Vector3f> x(n, Eigen::Vector3f::Constant(kNaN));
    if (x_axes.empty()) {
        std::mt19937 rng(params.seed);
        for (std::size_t slot = 0; slot < n; ++slot) {
            if (!std::isfinite(z_axes[slot][0])) continue;
            Eigen::Vector3f u;
            u[0] = uniform01(rng);
            u[1] = uniform01(rng);
            u[2] = uniform01(rng);
            x[slot] = random_x_axis(z_axes[slot], u);
        }
    } else {
        x.assign(x_axes.begin(), x_axes.end());
    }

    // Pass 3: the histograms.
    DensityCache density(cloud, tree, radii.density);
    parallel_for(
        0, static_cast<int64_t>(n),
        [&](int64_t row) {
            thread_local Indices idx;
            thread_local std::vector<float> d2;
            thread_local Indices scratch;
            thread_local std::vector<float> scratch_d2;
            const auto slot = static_cast<std::size_t>(row);
            std::span<float> out = result.descriptors.row(slot);
            const Eigen::Vector3f& normal = z_axes[slot];
            if (!std::isfinite(normal[0])) {
                std::fill(out.begin(), out.end(), kNaN);
                return;
            }
            const Eigen::Vector3f& p = cloud.positions[index_of(slot)];
            tree.radius(p, radius, idx, d2, {.sorted = false});
            accumulate(grid, cloud, p, x[slot], normal, idx, d2, density, scratch, scratch_d2,
                       out.data());
        },
        {.threads = params.threads, .grain = kGrain, .progress = params.progress, .stage = "3dsc"});
    result.invalid = result.descriptors.count_invalid();
    return result;
}

DescriptorResult compute_usc(const PointCloud& cloud, const KdTree& tree,
                             const UniqueShapeContextParams& params, std::span<const int> queries,
                             std::span<const Eigen::Matrix3f> frames) {
    const std::string fn = "compute_usc";
    const Radii radii =
        check_radii(fn, params.radius, params.min_radius, params.point_density_radius);
    detail::check_radius(fn, "lrf_radius", params.lrf_radius, true);
    detail::check_search_input(fn, cloud, tree, queries, false);
    const bool all = queries.empty();
    const std::size_t n = all ? cloud.size() : queries.size();
    if (!frames.empty() && frames.size() != n)
        throw InvalidArgument(fn + ": " + std::to_string(frames.size()) + " frames for " +
                              std::to_string(n) + " queries");

    DescriptorResult result;
    result.descriptors = Descriptors("usc", kUscSize, n);
    result.descriptors.frames.assign(n * Descriptors::kFrameValues, kNaN);
    if (n == 0) return result;
    const float radius = radii.radius;
    const float lrf_radius = params.lrf_radius > 0.0f ? params.lrf_radius : radius;
    const Grid grid = make_grid(kUscAzimuthBins, kUscElevationBins, kUscRadiusBins,
                                static_cast<double>(radii.min), static_cast<double>(radius));
    DensityCache density(cloud, tree, radii.density);
    parallel_for(
        0, static_cast<int64_t>(n),
        [&](int64_t row) {
            thread_local detail::ShotSupportScratch support;
            thread_local Indices scratch;
            thread_local std::vector<float> scratch_d2;
            const auto slot = static_cast<std::size_t>(row);
            const auto index = all ? slot : static_cast<std::size_t>(queries[slot]);
            std::span<float> out = result.descriptors.row(slot);
            const auto invalid = [&] { std::fill(out.begin(), out.end(), kNaN); };
            const Eigen::Vector3f& p = cloud.positions[index];
            if (!is_finite(p)) return invalid();
            Eigen::Matrix3f axes;
            if (!detail::shot_support(tree, cloud.positions, p, radius, lrf_radius,
                                      frames.empty() ? nullptr : &frames[slot], axes,
                                      result.descriptors.frame(slot), support))
                return invalid();
            const Indices& idx = support.indices;
            const std::vector<float>& d2 = support.sq_distances;
            const Eigen::Vector3f x_axis = axes.row(0).transpose();
            const Eigen::Vector3f normal = axes.row(2).transpose();
            accumulate(grid, cloud, p, x_axis, normal, idx, d2, density, scratch, scratch_d2,
                       out.data());
        },
        {.threads = params.threads, .grain = kGrain, .progress = params.progress, .stage = "usc"});
    result.invalid = result.descriptors.count_invalid();
    return result;
}

}  // namespace pointkit
