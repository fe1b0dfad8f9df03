// SPDX-License-Identifier: BSD-3-Clause
// Dominant plane + objects above its convex hull + Euclidean clusters (Aldoma et al. 2012).
#include "pointkit/segmentation/tabletop.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/search/kdtree.hpp"
#include "pointkit/segmentation/euclidean_cluster_extraction.hpp"
#include "pointkit/segmentation/sac_plane.hpp"

namespace pointkit {

namespace {

constexpr int64_t kGrain = 4096;

void validate(const TabletopParams& p) {
    const std::string who = "segment_tabletop: ";
    if (!(p.min_height >= 0.0f) || !std::isfinite(p.min_height))
        throw InvalidArgument(who + "min_height must be finite and >= 0, got " +
                              std::to_string(p.min_height));
    if (!(p.max_height > p.min_height) || !std::isfinite(p.max_height))
        throw InvalidArgument(who + "max_height must be finite and > min_height, got " +
                              std::to_string(p.max_height));
    if (p.viewpoint && !is_finite(*p.viewpoint))
        throw InvalidArgument(who + "viewpoint must be finite");
}

double cross(const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}

}  // namespace

std::vector<int> convex_hull_2d(std::span<const Eigen::Vector2d> points) {
    std::vector<int> order(points.size());
    std::iota(order.begin(), order.end(), 0);
    const auto less = [&](int a, int b) {
        const auto& p = points[static_cast<std::size_t>(a)];
        const auto& q = points[static_cast<std::size_t>(b)];
        return p.x() < q.x() || (p.x() == q.x() && (p.y() < q.y() || (p.y() == q.y() && a < b)));
    };
    std::sort(order.begin(), order.end(), less);
    order.erase(std::unique(order.begin(), order.end(),
                            [&](int a, int b) {
                                return points[static_cast<std::size_t>(a)] ==
                                       points[static_cast<std::size_t>(b)];
                            }),
                order.end());
    if (order.size() < 3) return order;
    const auto at = [&](int i) -> const Eigen::Vector2d& {
        return points[static_cast<std::size_t>(i)];
    };
    std::vector<int> hull(2 * order.size());
    std::size_t k = 0;
    // Lower chain left to right, then upper chain right to left; pops on non-left turns drop
    // collinear vertices.
    for (const int i : order) {
        while (k >= 2 && cross(at(hull[k - 2]), at(hull[k - 1]), at(i)) <= 0.0) --k;
        hull[k++] = i;
    }
    const std::size_t lower = k + 1;
    for (auto it = order.rbegin() + 1; it != order.rend(); ++it) {
        while (k >= lower && cross(at(hull[k - 2]), at(hull[k - 1]), at(*it)) <= 0.0) --k;
        hull[k++] = *it;
    }
    hull.resize(k - 1);  // the last vertex repeats the first
    return hull;
}

TabletopResult segment_tabletop(const PointCloud& cloud, const TabletopParams& params) {
    validate(params);
    const bool report = params.progress != nullptr && *params.progress;
    TabletopResult result;

    SacParams sac;
    sac.distance_threshold = params.plane_threshold;
    sac.max_iterations = params.plane_max_iterations;
    sac.probability = params.plane_probability;
    sac.refine = true;
    sac.seed = params.seed;
    sac.threads = params.threads;
    result.plane = fit_plane(cloud, sac);
    if (!result.plane.success) return result;
    if (report) report_progress(*params.progress, 0.3, "tabletop: plane");

    // Orient the plane so the viewpoint is above it.
    Eigen::Vector3f n = result.plane.coefficients.head<3>();
    float d = result.plane.coefficients[3];
    const Eigen::Vector3f vp = params.viewpoint.value_or(cloud.sensor_origin);
    if (n.dot(vp) + d < 0.0f) {
        n = -n;
        d = -d;
        result.plane.coefficients = -result.plane.coefficients;
        result.plane.unrefined_coefficients = -result.plane.unrefined_coefficients;
    }

    // 2-D coordinates in the plane (double: the hull test is sign-sensitive).
    const Eigen::Vector3d nd = n.cast<double>();
    const Eigen::Vector3d u = nd.unitOrthogonal();
    const Eigen::Vector3d v = nd.cross(u);
    const auto to_2d = [&](const Eigen::Vector3f& p) {
        const Eigen::Vector3d q = p.cast<double>();
        return Eigen::Vector2d(q.dot(u), q.dot(v));
    };
    const Indices& inliers = result.plane.inliers;
    std::vector<Eigen::Vector2d> flat(inliers.size());
    for (std::size_t i = 0; i < inliers.size(); ++i)
        flat[i] = to_2d(cloud.positions[static_cast<std::size_t>(inliers[i])]);
    const std::vector<int> hull = convex_hull_2d(flat);
    result.hull.reserve(hull.size());
    for (const int h : hull) result.hull.push_back(inliers[static_cast<std::size_t>(h)]);
    result.success = true;
    if (hull.size() < 3) return result;  // a degenerate table holds nothing

    std::vector<Eigen::Vector2d> polygon(hull.size());
    for (std::size_t i = 0; i < hull.size(); ++i)
        polygon[i] = flat[static_cast<std::size_t>(hull[i])];

    // Prism test per point (PCL's ExtractPolygonalPrismData): height in [min, max] above the
    // plane, projection inside the convex polygon (left of every counter-clockwise edge).
    std::vector<uint8_t> in_plane(cloud.size(), 0);
    for (const int i : inliers) in_plane[static_cast<std::size_t>(i)] = 1;
    std::vector<uint8_t> above(cloud.size(), 0);
    ParallelOptions popt;
    popt.threads = params.threads;
    popt.grain = kGrain;
    parallel_for(
        0, static_cast<int64_t>(cloud.size()),
        [&](int64_t i) {
            const auto idx = static_cast<std::size_t>(i);
            const Eigen::Vector3f& p = cloud.positions[idx];
            if (in_plane[idx] != 0 || !is_finite(p)) return;
            const float h = n.dot(p) + d;
            if (h < params.min_height || h > params.max_height) return;
            const Eigen::Vector2d q = to_2d(p);
            for (std::size_t e = 0; e < polygon.size(); ++e) {
                const auto& a = polygon[e];
                const auto& b = polygon[(e + 1) % polygon.size()];
                if (cross(a, b, q) < 0.0) return;
            }
            above[idx] = 1;
        },
        popt);
    for (std::size_t i = 0; i < cloud.size(); ++i)
        if (above[i] != 0) result.object_points.push_back(static_cast<int>(i));
    if (report) report_progress(*params.progress, 0.6, "tabletop: objects");
    if (result.object_points.empty()) return result;

    // Cluster the object points in a cloud of their own (a small tree, and no bridges through
    // the table, as PCL's tutorial pipeline).
    PointCloud objects;
    objects.positions.reserve(result.object_points.size());
    for (const int i : result.object_points)
        objects.positions.push_back(cloud.positions[static_cast<std::size_t>(i)]);
    objects.width = static_cast<uint32_t>(objects.positions.size());
    const KdTree tree(objects);
    EuclideanClusterParams ec;
    ec.tolerance = params.cluster_tolerance;
    ec.min_cluster_size = params.min_cluster_size;
    ec.max_cluster_size = params.max_cluster_size;
    ec.threads = params.threads;
    ClusterResult clusters = extract_euclidean_clusters(objects, tree, ec);
    result.clusters.reserve(clusters.clusters.size());
    for (auto& c : clusters.clusters) {
        for (int& i : c) i = result.object_points[static_cast<std::size_t>(i)];
        result.clusters.push_back(std::move(c));
    }
    if (report) report_progress(*params.progress, 1.0, "tabletop");
    return result;
}

}  // namespace pointkit
