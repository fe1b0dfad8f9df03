// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/features/rsd.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "detail/rsd_core.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"

namespace pointkit {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

}  // namespace

RsdResult compute_rsd(const PointCloud& cloud, const PointCloud& surface,
                      const KdTree& surface_tree, const RsdParams& params,
                      std::span<const int> queries) {
    detail::check_rsd_params("compute_rsd", "radius", params.radius, params.subdivisions,
                             params.plane_radius);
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
    parallel_for(0, static_cast<int64_t>(n),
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
                     thread_local Indices nn;
                     thread_local std::vector<float> d2;
                     // Unsorted (faster): the core's result does not depend on the order.
                     surface_tree.radius(cloud.positions[index], params.radius, nn, d2,
                                         {.sorted = false});
                     std::span<float> hist;
                     if (params.save_histograms) hist = result.histograms.row(slot);
                     detail::rsd_radii(nn, d2, surface.normals, nb, max_dist, params.plane_radius,
                                       out.data(), hist);
                 },
                 {.threads = params.threads, .grain = 64});
    result.invalid = result.radii.count_invalid();
    return result;
}

}  // namespace pointkit
