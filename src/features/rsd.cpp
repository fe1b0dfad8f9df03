// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/features/rsd.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"

namespace pointkit {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

}  // namespace

RsdResult compute_rsd(const PointCloud& cloud, const PointCloud& surface,
                      const KdTree& surface_tree, const RsdParams& params,
                      std::span<const int> queries) {
    if (!(params.radius > 0.0f && std::isfinite(params.radius)))
        throw InvalidArgument("compute_rsd: radius must be finite and > 0, got " +
                              std::to_string(params.radius));
    if (params.subdivisions < 1)
        throw InvalidArgument("compute_rsd: subdivisions must be >= 1, got " +
                              std::to_string(params.subdivisions));
    if (!(params.plane_radius > 0.0 && std::isfinite(params.plane_radius)))
        throw InvalidArgument("compute_rsd: plane_radius must be finite and > 0, got " +
                              std::to_string(params.plane_radius));
    if (!surface.empty() && !surface.has_normals())
        throw InvalidArgument("compute_rsd: the surface has no normals");
    if (surface_tree.source_size() != surface.size())
        throw InvalidArgument("compute_rsd: the k-d tree is over " +
                              std::to_string(surface_tree.source_size()) +
                              " points, the surface has " + std::to_string(surface.size()));
    for (const int q : queries)
        if (q < 0 || static_cast<std::size_t>(q) >= cloud.size())
            throw InvalidArgument("compute_rsd: query index " + std::to_string(q) +
                                  " out of range for " + std::to_string(cloud.size()) + " points");

    const bool all = queries.empty();
    const std::size_t n = all ? cloud.size() : queries.size();
    const int nb = params.subdivisions;
    const auto nb2 = static_cast<std::size_t>(nb) * static_cast<std::size_t>(nb);
    RsdResult result;
    result.radii = Descriptors("rsd", kRsdSize, n);
    if (params.save_histograms)
        result.histograms = Descriptors("rsd_histogram", static_cast<int>(nb2), n);
    const double max_dist = params.radius;
    parallel_for(
        0, static_cast<int64_t>(n),
        [&](int64_t row) {
            const auto slot = static_cast<std::size_t>(row);
            const auto index = all ? slot : static_cast<std::size_t>(queries[slot]);
            std::span<float> out = result.radii.row(slot);
            if (!is_finite(cloud.positions[index])) {
                out[0] = out[1] = kNaN;
                if (params.save_histograms)
                    for (float& v : result.histograms.row(slot)) v = kNaN;
                return;
            }
            Indices nn;
            std::vector<float> d2;
            // Unsorted (faster); the reference is the nearest neighbour, ties broken by index,
            // which is what a sorted search puts first.
            surface_tree.radius(cloud.positions[index], params.radius, nn, d2, {.sorted = false});
            if (nn.size() < 2) {
                out[0] = out[1] = 0.0f;
                return;
            }
            std::size_t ref = 0;
            for (std::size_t k = 1; k < nn.size(); ++k)
                if (d2[k] < d2[ref] || (d2[k] == d2[ref] && nn[k] < nn[ref])) ref = k;
            // The folded angle of PCL (orientation ignored): acos(c), mirrored above pi/2.
            const auto folded = [](double c) {
                double angle = std::acos(c);
                if (angle > std::numbers::pi / 2) angle = std::numbers::pi - angle;
                return angle;
            };
            // Per distance bin the smallest and largest folded angle, tracked as the largest
            // and smallest |cosine| (the folded angle decreases with |c|), so acos runs twice
            // per bin instead of once per neighbour; bin 0 starts at angle 0.
            std::vector<double> cmax(static_cast<std::size_t>(nb), -1.0);  // -> smallest angle
            std::vector<double> cmin(static_cast<std::size_t>(nb), 2.0);   // -> largest angle
            std::vector<double> cmax_value(static_cast<std::size_t>(nb), 0.0);
            std::vector<double> cmin_value(static_cast<std::size_t>(nb), 0.0);
            const Eigen::Vector3f& nref = surface.normals[static_cast<std::size_t>(nn[ref])];
            std::span<float> hist;
            if (params.save_histograms) hist = result.histograms.row(slot);
            for (std::size_t k = 0; k < nn.size(); ++k) {
                if (k == ref) continue;
                const Eigen::Vector3f& nk = surface.normals[static_cast<std::size_t>(nn[k])];
                if (!is_finite(nk) || !is_finite(nref)) continue;
                // Float products and sums, as PCL's expression.
                double cosine = nk.x() * nref.x() + nk.y() * nref.y() + nk.z() * nref.z();
                cosine = std::clamp(cosine, -1.0, 1.0);
                const double dist = std::sqrt(static_cast<double>(d2[k]));
                if (dist > max_dist) continue;
                const int bin_d = static_cast<int>(std::floor(nb * dist / max_dist));
                const auto u = static_cast<std::size_t>(bin_d);
                if (params.save_histograms) {
                    const int bin_a = std::min(
                        nb - 1,
                        static_cast<int>(std::floor(nb * folded(cosine) / (std::numbers::pi / 2))));
                    hist[static_cast<std::size_t>(bin_a * nb + bin_d)] += 1.0f;
                }
                const double ac = std::fabs(cosine);
                if (ac > cmax[u]) {
                    cmax[u] = ac;
                    cmax_value[u] = cosine;
                }
                if (ac < cmin[u]) {
                    cmin[u] = ac;
                    cmin_value[u] = cosine;
                }
            }
            std::vector<double> lo(static_cast<std::size_t>(nb));
            std::vector<double> hi(static_cast<std::size_t>(nb));
            for (std::size_t di = 0; di < lo.size(); ++di) {
                const bool seen = cmin[di] <= 1.0;
                if (di == 0) {
                    lo[di] = 0.0;
                    hi[di] = seen ? std::max(0.0, folded(cmin_value[di])) : 0.0;
                } else {
                    lo[di] = seen ? folded(cmax_value[di]) : std::numeric_limits<double>::max();
                    hi[di] = seen ? folded(cmin_value[di]) : std::numeric_limits<double>::lowest();
                }
            }
            // Least-squares slopes of d = r a through the bins' extreme angles.
            double amin2 = 0, amin_d = 0, amax2 = 0, amax_d = 0;
            for (int di = 0; di < nb; ++di) {
                const auto u = static_cast<std::size_t>(di);
                if (!(hi[u] >= 0)) continue;
                const double f = (di + 0.5) * max_dist / nb;
                amin2 += lo[u] * lo[u];
                amin_d += lo[u] * f;
                amax2 += hi[u] * hi[u];
                amax_d += hi[u] * f;
            }
            float rmin = amin2 == 0.0
                             ? static_cast<float>(params.plane_radius)
                             : static_cast<float>(std::min(amin_d / amin2, params.plane_radius));
            float rmax = amax2 == 0.0
                             ? static_cast<float>(params.plane_radius)
                             : static_cast<float>(std::min(amax_d / amax2, params.plane_radius));
            rmin *= 1.1f;  // PCL's correction of the estimate's systematic error
            rmax *= 0.9f;
            out[0] = std::min(rmin, rmax);
            out[1] = std::max(rmin, rmax);
        },
        {.threads = params.threads, .grain = 64});
    result.invalid = result.radii.count_invalid();
    return result;
}

}  // namespace pointkit
