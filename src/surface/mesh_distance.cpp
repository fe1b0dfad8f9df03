// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/surface/mesh_distance.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit {

namespace {

ChamferResult combine(DistanceStats ab, DistanceStats ba) {
    ChamferResult r;
    r.a_to_b = ab;
    r.b_to_a = ba;
    r.chamfer = 0.5 * (ab.mean + ba.mean);
    r.hausdorff = std::max(ab.max, ba.max);
    return r;
}

void check(const MeshDistanceParams& p) {
    if (!(p.sample_spacing >= 0.0) || !std::isfinite(p.sample_spacing))
        throw InvalidArgument("mesh distance: sample_spacing must be >= 0, got " +
                              std::to_string(p.sample_spacing));
}

}  // namespace

DistanceStats nearest_distances(std::span<const Eigen::Vector3f> from,
                                std::span<const Eigen::Vector3f> to, int threads) {
    DistanceStats s;
    const KdTree tree(to);
    if (tree.size() == 0) return s;
    std::vector<double> d(from.size(), -1.0);
    parallel_for(0, static_cast<int64_t>(from.size()),
                 [&](int64_t i) {
                     const auto& p = from[static_cast<std::size_t>(i)];
                     if (!p.allFinite()) return;
                     Indices idx;
                     std::vector<float> sq;
                     if (tree.knn(p, 1, idx, sq) == 1)
                         d[static_cast<std::size_t>(i)] =
                             (p.cast<double>() - tree.point(idx[0]).cast<double>()).norm();
                 },
                 {.threads = threads, .grain = 1024});
    double sum = 0.0, sum_sq = 0.0;
    for (double v : d) {
        if (v < 0.0) continue;
        ++s.count;
        sum += v;
        sum_sq += v * v;
        s.max = std::max(s.max, v);
    }
    if (s.count > 0) {
        s.mean = sum / static_cast<double>(s.count);
        s.rms = std::sqrt(sum_sq / static_cast<double>(s.count));
    }
    return s;
}

std::vector<Eigen::Vector3f> mesh_sample_points(const Mesh& mesh, double sample_spacing) {
    mesh.validate();
    std::vector<Eigen::Vector3f> pts = mesh.vertices;
    if (!(sample_spacing > 0.0)) return pts;
    for (const auto& t : mesh.triangles) {
        const Eigen::Vector3d a = mesh.vertices[static_cast<std::size_t>(t[0])].cast<double>();
        const Eigen::Vector3d b = mesh.vertices[static_cast<std::size_t>(t[1])].cast<double>();
        const Eigen::Vector3d c = mesh.vertices[static_cast<std::size_t>(t[2])].cast<double>();
        const double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
        const int m = static_cast<int>(std::ceil(longest / sample_spacing));
        if (m < 2) continue;
        // Interior lattice points i + j + k = m with i, j, k >= 1 (edges are covered by the
        // vertices and neighbouring triangles only up to the spacing, which is the point).
        for (int i = 0; i <= m; ++i) {
            for (int j = 0; i + j <= m; ++j) {
                const int k = m - i - j;
                if ((i == m) || (j == m) || (k == m)) continue;  // the vertices
                const Eigen::Vector3d p = (i * a + j * b + k * c) / static_cast<double>(m);
                pts.push_back(p.cast<float>());
            }
        }
    }
    return pts;
}

ChamferResult chamfer_distance(const Mesh& mesh, const PointCloud& cloud,
                               const MeshDistanceParams& params) {
    check(params);
    const auto a = mesh_sample_points(mesh, params.sample_spacing);
    return combine(nearest_distances(a, cloud.positions, params.threads),
                   nearest_distances(cloud.positions, a, params.threads));
}

ChamferResult chamfer_distance(const Mesh& a, const Mesh& b, const MeshDistanceParams& params) {
    check(params);
    const auto pa = mesh_sample_points(a, params.sample_spacing);
    const auto pb = mesh_sample_points(b, params.sample_spacing);
    return combine(nearest_distances(pa, pb, params.threads),
                   nearest_distances(pb, pa, params.threads));
}

ChamferResult chamfer_distance(const PointCloud& a, const PointCloud& b,
                               const MeshDistanceParams& params) {
    check(params);
    return combine(nearest_distances(a.positions, b.positions, params.threads),
                   nearest_distances(b.positions, a.positions, params.threads));
}

}  // namespace pointkit
