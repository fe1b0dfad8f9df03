// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Fans around vertices: triangle corners at the same vertex are joined when their triangles
// share an edge of exactly two triangles through that vertex. A manifold vertex has one fan.

#include <vector>

#include "surface/detail/edge_table.hpp"

namespace pointkit::surface_detail {

/// Returns, per corner slot tri * 3 + c, a fan id; fans are numbered 0..n-1 in order of their
/// first corner. `fans_per_vertex` receives the count per vertex.
inline std::vector<int> corner_fans(const Mesh& m, const EdgeTable& edges,
                                    std::vector<int>& fans_per_vertex) {
    const std::size_t nc = m.triangles.size() * 3;
    DisjointSets ds(nc);
    auto corner_of = [&](int tri, int vertex) {
        const auto& t = m.triangles[static_cast<std::size_t>(tri)];
        for (int c = 0; c < 3; ++c)
            if (t[c] == vertex) return tri * 3 + c;
        return -1;
    };
    for (std::size_t g = 0; g + 1 < edges.group_begin.size(); ++g) {
        if (edges.group_begin[g + 1] - edges.group_begin[g] != 2) continue;
        const HalfEdge& h0 = edges.half_edges[edges.group_begin[g]];
        const HalfEdge& h1 = edges.half_edges[edges.group_begin[g] + 1];
        const auto& t0 = m.triangles[static_cast<std::size_t>(h0.tri)];
        const int a = t0[h0.corner];
        const int b = t0[(h0.corner + 1) % 3];
        for (int v : {a, b}) {
            const int c0 = corner_of(h0.tri, v);
            const int c1 = corner_of(h1.tri, v);
            if (c0 >= 0 && c1 >= 0) ds.unite(c0, c1);
        }
    }
    std::vector<int> fan(nc, -1);
    std::vector<int> root_fan(nc, -1);
    fans_per_vertex.assign(m.vertices.size(), 0);
    int n = 0;
    for (std::size_t c = 0; c < nc; ++c) {
        const int r = ds.find(static_cast<int>(c));
        if (root_fan[static_cast<std::size_t>(r)] < 0) {
            root_fan[static_cast<std::size_t>(r)] = n++;
            ++fans_per_vertex[static_cast<std::size_t>(
                m.triangles[c / 3][static_cast<int>(c % 3)])];
        }
        fan[c] = root_fan[static_cast<std::size_t>(r)];
    }
    return fan;
}

}  // namespace pointkit::surface_detail
