// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/surface/mesh_cleanup.hpp"

#include <algorithm>
#include <array>
#include <deque>

#include "surface/detail/corner_fans.hpp"
#include "surface/detail/edge_table.hpp"

namespace pointkit {

using surface_detail::EdgeTable;

namespace {

/// The mesh with only the triangles where keep[t] is set (vertices untouched).
Mesh keep_triangles(const Mesh& mesh, const std::vector<char>& keep) {
    Mesh out;
    out.vertices = mesh.vertices;
    out.normals = mesh.normals;
    out.colors = mesh.colors;
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
        if (keep[t]) out.triangles.push_back(mesh.triangles[t]);
    return out;
}

}  // namespace

Mesh remove_degenerate_triangles(const Mesh& mesh, const DegenerateTriangleParams& params,
                                 std::size_t* removed) {
    mesh.validate();
    std::vector<char> keep(mesh.triangles.size(), 1);
    std::vector<std::pair<std::array<int, 3>, std::size_t>> sorted;
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
        const auto& tri = mesh.triangles[t];
        if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] ||
            surface_detail::triangle_area(mesh, tri) <= params.min_area) {
            keep[t] = 0;
            continue;
        }
        if (params.remove_duplicates) {
            std::array<int, 3> s{tri[0], tri[1], tri[2]};
            std::sort(s.begin(), s.end());
            sorted.emplace_back(s, t);
        }
    }
    std::sort(sorted.begin(), sorted.end());
    for (std::size_t i = 1; i < sorted.size(); ++i)
        if (sorted[i].first == sorted[i - 1].first) keep[sorted[i].second] = 0;
    if (removed != nullptr)
        *removed = static_cast<std::size_t>(std::count(keep.begin(), keep.end(), char{0}));
    return keep_triangles(mesh, keep);
}

Mesh remove_unreferenced_vertices(const Mesh& mesh) {
    mesh.validate();
    std::vector<int> remap(mesh.vertices.size(), -1);
    for (const auto& t : mesh.triangles)
        for (int c = 0; c < 3; ++c) remap[static_cast<std::size_t>(t[c])] = 0;
    Mesh out;
    int next = 0;
    for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
        if (remap[v] < 0) continue;
        remap[v] = next++;
        out.vertices.push_back(mesh.vertices[v]);
        if (!mesh.normals.empty()) out.normals.push_back(mesh.normals[v]);
        if (!mesh.colors.empty()) out.colors.push_back(mesh.colors[v]);
    }
    out.triangles.reserve(mesh.triangles.size());
    for (const auto& t : mesh.triangles)
        out.triangles.emplace_back(remap[static_cast<std::size_t>(t[0])],
                                   remap[static_cast<std::size_t>(t[1])],
                                   remap[static_cast<std::size_t>(t[2])]);
    return out;
}

Mesh remove_small_components(const Mesh& mesh, const SmallComponentParams& params,
                             std::size_t* removed) {
    mesh.validate();
    std::vector<int> label;
    const int k = surface_detail::triangle_components(mesh, label);
    std::vector<std::size_t> count(static_cast<std::size_t>(k), 0);
    std::vector<double> area(static_cast<std::size_t>(k), 0.0);
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
        ++count[static_cast<std::size_t>(label[t])];
        area[static_cast<std::size_t>(label[t])] +=
            surface_detail::triangle_area(mesh, mesh.triangles[t]);
    }
    std::size_t largest = 0;
    for (std::size_t c = 1; c < count.size(); ++c)
        if (count[c] > count[largest]) largest = c;
    const double max_area = k > 0 ? area[largest] : 0.0;
    std::vector<char> keep_comp(static_cast<std::size_t>(k), 1);
    std::size_t n_removed = 0;
    for (std::size_t c = 0; c < count.size(); ++c) {
        const bool drop = (params.keep_largest_only && c != largest) ||
                          count[c] < params.min_triangles ||
                          area[c] < params.min_area_fraction * max_area;
        if (drop) {
            keep_comp[c] = 0;
            ++n_removed;
        }
    }
    if (removed != nullptr) *removed = n_removed;
    std::vector<char> keep(mesh.triangles.size());
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
        keep[t] = keep_comp[static_cast<std::size_t>(label[t])];
    return remove_unreferenced_vertices(keep_triangles(mesh, keep));
}

OrientationResult orient_consistently(const Mesh& mesh) {
    mesh.validate();
    OrientationResult r;
    r.mesh = mesh;
    const std::size_t nt = mesh.triangles.size();
    if (nt == 0) return r;
    const EdgeTable edges(mesh);
    std::vector<char> flip(nt, 0);
    std::vector<int> comp(nt, -1);
    std::vector<char> comp_open;
    std::deque<int> queue;
    int ncomp = 0;
    for (std::size_t seed = 0; seed < nt; ++seed) {
        if (comp[seed] >= 0) continue;
        comp[seed] = ncomp;
        comp_open.push_back(0);
        queue.push_back(static_cast<int>(seed));
        while (!queue.empty()) {
            const int t = queue.front();
            queue.pop_front();
            for (int c = 0; c < 3; ++c) {
                const int64_t h =
                    edges.slot[static_cast<std::size_t>(t) * 3 + static_cast<std::size_t>(c)];
                if (h < 0) continue;
                const auto [first, n] = edges.group_of(static_cast<std::size_t>(h));
                if (n != 2) {
                    comp_open[static_cast<std::size_t>(ncomp)] = 1;
                    if (n > 2) r.orientable = false;
                    continue;
                }
                const std::size_t other_h =
                    first == static_cast<std::size_t>(h) ? first + 1 : first;
                const auto& he = edges.half_edges[static_cast<std::size_t>(h)];
                const auto& ho = edges.half_edges[other_h];
                const bool fwd_t =
                    he.forward(mesh) != static_cast<bool>(flip[static_cast<std::size_t>(t)]);
                const bool fwd_o_orig = ho.forward(mesh);
                const auto o = static_cast<std::size_t>(ho.tri);
                // Consistent when the two triangles traverse the edge in opposite directions.
                const char want = static_cast<char>(fwd_o_orig == fwd_t);
                if (comp[o] < 0) {
                    comp[o] = ncomp;
                    flip[o] = want;
                    queue.push_back(ho.tri);
                } else if (flip[o] != want) {
                    r.orientable = false;
                }
            }
        }
        ++ncomp;
    }
    // Outward for closed components, majority orientation for open ones.
    std::vector<double> volume(static_cast<std::size_t>(ncomp), 0.0);
    std::vector<std::size_t> flipped(static_cast<std::size_t>(ncomp), 0);
    std::vector<std::size_t> size(static_cast<std::size_t>(ncomp), 0);
    for (std::size_t t = 0; t < nt; ++t) {
        auto tri = mesh.triangles[t];
        if (flip[t]) std::swap(tri[1], tri[2]);
        const auto c = static_cast<std::size_t>(comp[t]);
        volume[c] += surface_detail::triangle_signed_volume(mesh, tri);
        flipped[c] += flip[t] ? 1 : 0;
        ++size[c];
    }
    for (std::size_t t = 0; t < nt; ++t) {
        const auto c = static_cast<std::size_t>(comp[t]);
        const bool invert = comp_open[c] ? 2 * flipped[c] > size[c] : volume[c] < 0.0;
        if (invert) flip[t] = static_cast<char>(!flip[t]);
        if (flip[t]) {
            std::swap(r.mesh.triangles[t][1], r.mesh.triangles[t][2]);
            ++r.flipped;
        }
    }
    return r;
}

Mesh split_non_manifold_vertices(const Mesh& mesh, std::size_t* split) {
    mesh.validate();
    const EdgeTable edges(mesh);
    std::vector<int> fans_per_vertex;
    const std::vector<int> fan = surface_detail::corner_fans(mesh, edges, fans_per_vertex);
    Mesh out = mesh;
    // The first fan (in corner order) of a vertex keeps it; every other fan gets a copy.
    std::vector<int> fan_vertex(fan.empty() ? 0 : *std::max_element(fan.begin(), fan.end()) + 1,
                                -1);
    std::vector<char> vertex_taken(mesh.vertices.size(), 0);
    std::size_t added = 0;
    for (std::size_t c = 0; c < fan.size(); ++c) {
        const int v = mesh.triangles[c / 3][static_cast<int>(c % 3)];
        auto& fv = fan_vertex[static_cast<std::size_t>(fan[c])];
        if (fv < 0) {
            if (!vertex_taken[static_cast<std::size_t>(v)]) {
                vertex_taken[static_cast<std::size_t>(v)] = 1;
                fv = v;
            } else {
                fv = static_cast<int>(out.vertices.size());
                out.vertices.push_back(mesh.vertices[static_cast<std::size_t>(v)]);
                if (!mesh.normals.empty())
                    out.normals.push_back(mesh.normals[static_cast<std::size_t>(v)]);
                if (!mesh.colors.empty())
                    out.colors.push_back(mesh.colors[static_cast<std::size_t>(v)]);
                ++added;
            }
        }
        out.triangles[c / 3][static_cast<int>(c % 3)] = fv;
    }
    if (split != nullptr) *split = added;
    return out;
}

Mesh with_vertex_normals(const Mesh& mesh) {
    mesh.validate();
    Mesh out = mesh;
    std::vector<Eigen::Vector3d> acc(mesh.vertices.size(), Eigen::Vector3d::Zero());
    for (const auto& t : mesh.triangles) {
        const Eigen::Vector3d a = mesh.vertices[static_cast<std::size_t>(t[0])].cast<double>();
        const Eigen::Vector3d b = mesh.vertices[static_cast<std::size_t>(t[1])].cast<double>();
        const Eigen::Vector3d c = mesh.vertices[static_cast<std::size_t>(t[2])].cast<double>();
        const Eigen::Vector3d n = (b - a).cross(c - a);  // length = 2 * area: area weighting
        for (int k = 0; k < 3; ++k) acc[static_cast<std::size_t>(t[k])] += n;
    }
    out.normals.resize(mesh.vertices.size());
    for (std::size_t v = 0; v < acc.size(); ++v) {
        const double len = acc[v].norm();
        out.normals[v] =
            len > 0.0 ? Eigen::Vector3f((acc[v] / len).cast<float>()) : Eigen::Vector3f::Zero();
    }
    return out;
}

}  // namespace pointkit
