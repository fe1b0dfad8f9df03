// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/surface/mesh_smoothing.hpp"

#include <algorithm>
#include <string>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/surface/mesh_cleanup.hpp"
#include "surface/detail/edge_table.hpp"

namespace pointkit {

namespace {

/// Vertex adjacency (CSR) over the mesh's undirected edges, and which vertices are on a boundary.
struct Adjacency {
    std::vector<int64_t> offsets;
    std::vector<int> neighbors;
    std::vector<char> boundary;
};

Adjacency adjacency(const Mesh& mesh) {
    const surface_detail::EdgeTable edges(mesh);
    const std::size_t nv = mesh.vertices.size();
    Adjacency a;
    a.offsets.assign(nv + 1, 0);
    a.boundary.assign(nv, 0);
    for (std::size_t g = 0; g + 1 < edges.group_begin.size(); ++g) {
        const uint64_t key = edges.half_edges[edges.group_begin[g]].key;
        const auto lo = static_cast<std::size_t>(key >> 32);
        const auto hi = static_cast<std::size_t>(key & 0xffffffffu);
        ++a.offsets[lo + 1];
        ++a.offsets[hi + 1];
        if (edges.group_begin[g + 1] - edges.group_begin[g] == 1)
            a.boundary[lo] = a.boundary[hi] = 1;
    }
    for (std::size_t v = 0; v < nv; ++v) a.offsets[v + 1] += a.offsets[v];
    a.neighbors.resize(static_cast<std::size_t>(a.offsets[nv]));
    std::vector<int64_t> fill(a.offsets.begin(), a.offsets.end() - 1);
    for (std::size_t g = 0; g + 1 < edges.group_begin.size(); ++g) {
        const uint64_t key = edges.half_edges[edges.group_begin[g]].key;
        const auto lo = static_cast<int>(key >> 32);
        const auto hi = static_cast<int>(key & 0xffffffffu);
        a.neighbors[static_cast<std::size_t>(fill[static_cast<std::size_t>(lo)]++)] = hi;
        a.neighbors[static_cast<std::size_t>(fill[static_cast<std::size_t>(hi)]++)] = lo;
    }
    return a;
}

/// One Jacobi step p <- p + w (mean of neighbours - p), from `in` to `out`.
void umbrella_step(const Adjacency& a, const std::vector<Eigen::Vector3f>& in,
                   std::vector<Eigen::Vector3f>& out, float w, bool fix_boundary, int threads) {
    parallel_for(0, static_cast<int64_t>(in.size()),
                 [&](int64_t vi) {
                     const auto v = static_cast<std::size_t>(vi);
                     const int64_t b = a.offsets[v];
                     const int64_t e = a.offsets[v + 1];
                     if (b == e || (fix_boundary && a.boundary[v])) {
                         out[v] = in[v];
                         return;
                     }
                     Eigen::Vector3d mean = Eigen::Vector3d::Zero();
                     for (int64_t j = b; j < e; ++j)
                         mean +=
                             in[static_cast<std::size_t>(a.neighbors[static_cast<std::size_t>(j)])]
                                 .cast<double>();
                     mean /= static_cast<double>(e - b);
                     const Eigen::Vector3d p = in[v].cast<double>();
                     out[v] = (p + static_cast<double>(w) * (mean - p)).cast<float>();
                 },
                 {.threads = threads, .grain = 1024});
}

void check(const Mesh& mesh, const MeshSmoothingParams& p, bool taubin) {
    mesh.validate();
    const std::string who = taubin ? "smooth_taubin" : "smooth_laplacian";
    if (p.iterations < 0)
        throw InvalidArgument(who + ": iterations must be >= 0 (got " +
                              std::to_string(p.iterations) + ")");
    if (!(p.lambda > 0.0f && p.lambda <= 1.0f))
        throw InvalidArgument(who + ": lambda must be in (0, 1] (got " + std::to_string(p.lambda) +
                              ")");
    if (taubin && !(p.mu < -p.lambda && p.mu >= -1.0f))
        throw InvalidArgument(who + ": mu must be in [-1, -lambda) (got " + std::to_string(p.mu) +
                              ")");
}

Mesh smooth(const Mesh& mesh, const MeshSmoothingParams& p, bool taubin) {
    check(mesh, p, taubin);
    Mesh out = mesh;
    if (mesh.triangles.empty() || p.iterations == 0) return out;
    const Adjacency a = adjacency(mesh);
    std::vector<Eigen::Vector3f> tmp(mesh.vertices.size());
    for (int it = 0; it < p.iterations; ++it) {
        umbrella_step(a, out.vertices, tmp, p.lambda, p.fix_boundary, p.threads);
        out.vertices.swap(tmp);
        if (taubin) {
            umbrella_step(a, out.vertices, tmp, p.mu, p.fix_boundary, p.threads);
            out.vertices.swap(tmp);
        }
    }
    if (!out.normals.empty()) out = with_vertex_normals(out);
    return out;
}

}  // namespace

Mesh smooth_laplacian(const Mesh& mesh, const MeshSmoothingParams& params) {
    return smooth(mesh, params, false);
}

Mesh smooth_taubin(const Mesh& mesh, const MeshSmoothingParams& params) {
    return smooth(mesh, params, true);
}

}  // namespace pointkit
