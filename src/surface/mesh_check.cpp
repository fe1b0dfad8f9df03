// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/surface/mesh_check.hpp"

#include <algorithm>
#include <array>

#include "surface/detail/corner_fans.hpp"
#include "surface/detail/edge_table.hpp"

namespace pointkit {

using surface_detail::DisjointSets;
using surface_detail::EdgeTable;

MeshCheckResult check_mesh(const Mesh& mesh) {
    mesh.validate();
    MeshCheckResult r;
    r.vertices = mesh.vertices.size();
    r.triangles = mesh.triangles.size();

    std::vector<char> used(mesh.vertices.size(), 0);
    std::vector<std::array<int, 3>> sorted_tris;
    sorted_tris.reserve(mesh.triangles.size());
    for (const auto& t : mesh.triangles) {
        for (int c = 0; c < 3; ++c) used[static_cast<std::size_t>(t[c])] = 1;
        const bool repeated = t[0] == t[1] || t[1] == t[2] || t[0] == t[2];
        if (repeated || surface_detail::triangle_area(mesh, t) <= 0.0) ++r.degenerate_triangles;
        std::array<int, 3> s{t[0], t[1], t[2]};
        std::sort(s.begin(), s.end());
        sorted_tris.push_back(s);
    }
    r.unreferenced_vertices =
        static_cast<std::size_t>(std::count(used.begin(), used.end(), char{0}));
    std::sort(sorted_tris.begin(), sorted_tris.end());
    for (std::size_t i = 1; i < sorted_tris.size(); ++i)
        if (sorted_tris[i] == sorted_tris[i - 1]) ++r.duplicate_triangles;

    const EdgeTable edges(mesh);
    r.edges = edges.num_edges();
    std::vector<int> comp;
    const int ncomp = surface_detail::triangle_components(mesh, comp);
    r.components.resize(static_cast<std::size_t>(ncomp));
    // Boundary loops: connected groups of boundary edges (union over their vertices).
    DisjointSets boundary(mesh.vertices.size());
    std::vector<char> on_boundary(mesh.vertices.size(), 0);
    std::vector<char> comp_bad(static_cast<std::size_t>(ncomp), 0);
    for (std::size_t g = 0; g < edges.num_edges(); ++g) {
        const std::size_t b = edges.group_begin[g];
        const std::size_t n = edges.group_begin[g + 1] - b;
        const auto& h = edges.half_edges[b];
        auto& ci = r.components[static_cast<std::size_t>(comp[static_cast<std::size_t>(h.tri)])];
        ++ci.edges;
        if (n == 1) {
            ++r.boundary_edges;
            ++ci.boundary_edges;
            const auto& t = mesh.triangles[static_cast<std::size_t>(h.tri)];
            const int a = t[h.corner];
            const int c = t[(h.corner + 1) % 3];
            boundary.unite(a, c);
            on_boundary[static_cast<std::size_t>(a)] = 1;
            on_boundary[static_cast<std::size_t>(c)] = 1;
        } else if (n == 2) {
            if (h.forward(mesh) == edges.half_edges[b + 1].forward(mesh)) {
                ++r.inconsistent_edges;
                comp_bad[static_cast<std::size_t>(comp[static_cast<std::size_t>(h.tri)])] = 1;
            }
        } else {
            ++r.non_manifold_edges;
            comp_bad[static_cast<std::size_t>(comp[static_cast<std::size_t>(h.tri)])] = 1;
        }
    }
    std::vector<int> fans_per_vertex;
    (void)surface_detail::corner_fans(mesh, edges, fans_per_vertex);
    for (int f : fans_per_vertex)
        if (f > 1) ++r.non_manifold_vertices;

    // Per-component vertices, loops, area, volume.
    std::vector<int> vertex_comp(mesh.vertices.size(), -1);
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
        auto& ci = r.components[static_cast<std::size_t>(comp[t])];
        ++ci.triangles;
        ci.area += surface_detail::triangle_area(mesh, mesh.triangles[t]);
        ci.volume += surface_detail::triangle_signed_volume(mesh, mesh.triangles[t]);
        for (int c = 0; c < 3; ++c)
            vertex_comp[static_cast<std::size_t>(mesh.triangles[t][c])] = comp[t];
    }
    std::vector<char> loop_counted(mesh.vertices.size(), 0);
    for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
        if (vertex_comp[v] < 0) continue;
        auto& ci = r.components[static_cast<std::size_t>(vertex_comp[v])];
        ++ci.vertices;
        if (on_boundary[v]) {
            const auto root = static_cast<std::size_t>(boundary.find(static_cast<int>(v)));
            if (!loop_counted[root]) {
                loop_counted[root] = 1;
                ++ci.boundary_loops;
                ++r.boundary_loops;
            }
        }
    }
    long genus_sum = 0;
    bool genus_defined = true;
    for (std::size_t c = 0; c < r.components.size(); ++c) {
        auto& ci = r.components[c];
        ci.euler_characteristic = static_cast<long>(ci.vertices) - static_cast<long>(ci.edges) +
                                  static_cast<long>(ci.triangles);
        ci.closed = ci.boundary_edges == 0 && !comp_bad[c];
        if (!comp_bad[c]) {
            const long twice = 2 - ci.euler_characteristic - static_cast<long>(ci.boundary_loops);
            ci.genus = twice >= 0 && twice % 2 == 0 ? twice / 2 : -1;
        }
        if (ci.genus < 0) genus_defined = false;
        genus_sum += ci.genus;
        r.euler_characteristic += ci.euler_characteristic;
        r.volume += ci.volume;
        r.area += ci.area;
    }
    r.genus = genus_defined ? genus_sum : -1;
    std::stable_sort(r.components.begin(), r.components.end(),
                     [](const MeshComponentInfo& a, const MeshComponentInfo& b) {
                         return a.triangles > b.triangles;
                     });
    r.edge_manifold = r.non_manifold_edges == 0;
    r.vertex_manifold = r.non_manifold_vertices == 0;
    r.closed = r.edge_manifold && r.boundary_edges == 0;
    r.oriented = r.edge_manifold && r.inconsistent_edges == 0;
    r.watertight = r.closed && r.oriented && r.vertex_manifold && r.degenerate_triangles == 0 &&
                   !mesh.triangles.empty();
    return r;
}

}  // namespace pointkit
