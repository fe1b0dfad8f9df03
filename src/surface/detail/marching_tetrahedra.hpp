// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Iso-surface of a dense grid of values by marching tetrahedra on the Kuhn (Freudenthal)
// subdivision of every cell into six tetrahedra sharing the cell's main diagonal. Neighbouring
// cells subdivide their common face the same way, so the surface is watertight and manifold;
// every crossing edge gets exactly one vertex. Nodes on the grid's outer faces count as
// outside, so the surface is closed. Triangles are oriented from inside (value < iso) to outside.

#include <array>
#include <bit>
#include <cstdint>
#include <vector>

#include "pointkit/core/mesh.hpp"
#include "pointkit/core/parallel.hpp"

namespace pointkit::surface_detail {

/// Per tetrahedron of the Kuhn subdivision: its corners as cell-corner bit masks (bit 0 = +x,
/// 1 = +y, 2 = +z) and, per inside/outside case, up to two triangles as tet-edge indices.
struct KuhnTables {
    std::array<std::array<int, 4>, 6> corners{};
    // edge e of a tet joins corners kEdge[e][0] < kEdge[e][1]
    static constexpr std::array<std::array<int, 2>, 6> kEdge{
        {{0, 1}, {0, 2}, {0, 3}, {1, 2}, {1, 3}, {2, 3}}};
    // [tet][case] -> count and triangles (edge indices)
    std::array<std::array<int, 16>, 6> count{};
    std::array<std::array<std::array<std::array<int, 3>, 2>, 16>, 6> tris{};

    KuhnTables() {
        const std::array<std::array<int, 3>, 6> perms{
            {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}}};
        for (int t = 0; t < 6; ++t) {
            const int m1 = 1 << perms[t][0];
            const int m2 = m1 | (1 << perms[t][1]);
            corners[t] = {0, m1, m2, 7};
            auto pos = [&](int c) {
                const int m = corners[t][c];
                return Eigen::Vector3d(m & 1, (m >> 1) & 1, (m >> 2) & 1);
            };
            auto mid = [&](int e) -> Eigen::Vector3d {
                return 0.5 * (pos(kEdge[e][0]) + pos(kEdge[e][1]));
            };
            auto edge_of = [&](int a, int b) {
                for (int e = 0; e < 6; ++e)
                    if ((kEdge[e][0] == a && kEdge[e][1] == b) ||
                        (kEdge[e][0] == b && kEdge[e][1] == a))
                        return e;
                return -1;
            };
            for (int cs = 0; cs < 16; ++cs) {
                std::vector<int> in, out;
                for (int c = 0; c < 4; ++c) ((cs >> c) & 1 ? in : out).push_back(c);
                Eigen::Vector3d cin = Eigen::Vector3d::Zero(), cout = Eigen::Vector3d::Zero();
                for (int c : in) cin += pos(c) / static_cast<double>(in.size());
                for (int c : out) cout += pos(c) / static_cast<double>(out.size());
                auto add = [&](int e0, int e1, int e2) {
                    const Eigen::Vector3d nrm = (mid(e1) - mid(e0)).cross(mid(e2) - mid(e0));
                    auto& tri = tris[t][cs][static_cast<std::size_t>(count[t][cs]++)];
                    if (nrm.dot(cout - cin) > 0.0)
                        tri = {e0, e1, e2};
                    else
                        tri = {e0, e2, e1};
                };
                if (in.size() == 1 || in.size() == 3) {
                    const auto& lone = in.size() == 1 ? in : out;
                    const auto& rest = in.size() == 1 ? out : in;
                    add(edge_of(lone[0], rest[0]), edge_of(lone[0], rest[1]),
                        edge_of(lone[0], rest[2]));
                } else if (in.size() == 2) {
                    const int a = in[0], b = in[1], c = out[0], d = out[1];
                    // quad a-c, a-d, b-d, b-c
                    add(edge_of(a, c), edge_of(a, d), edge_of(b, d));
                    add(edge_of(a, c), edge_of(b, d), edge_of(b, c));
                }
            }
        }
    }
};

/// Extracts the iso-surface {f = iso} of `values` (n^3 nodes, x fastest, node (i, j, k) at
/// origin + spacing * (i, j, k)). Deterministic for any thread count.
inline Mesh marching_tetrahedra(const std::vector<float>& values, int n, float iso,
                                const Eigen::Vector3d& origin, double spacing, int threads,
                                std::vector<int32_t>& scratch_base) {
    static const KuhnTables tables;
    const auto nn = static_cast<int64_t>(n);
    const int64_t total = nn * nn * nn;
    std::vector<uint8_t> inside(static_cast<std::size_t>(total));
    parallel_for(0, nn,
                 [&](int64_t k) {
                     for (int64_t j = 0; j < nn; ++j) {
                         for (int64_t i = 0; i < nn; ++i) {
                             const int64_t id = (k * nn + j) * nn + i;
                             const bool border = i == 0 || j == 0 || k == 0 || i == nn - 1 ||
                                                 j == nn - 1 || k == nn - 1;
                             inside[static_cast<std::size_t>(id)] =
                                 !border && values[static_cast<std::size_t>(id)] < iso ? 1 : 0;
                         }
                     }
                 },
                 {.threads = threads, .grain = 1});
    // Crossing edges per node: bit (d - 1) for direction mask d in 1..7.
    std::vector<uint8_t> mask(static_cast<std::size_t>(total), 0);
    std::vector<int64_t> slice_count(static_cast<std::size_t>(nn) + 1, 0);
    parallel_for(0, nn,
                 [&](int64_t k) {
                     int64_t c = 0;
                     for (int64_t j = 0; j < nn; ++j) {
                         for (int64_t i = 0; i < nn; ++i) {
                             const int64_t id = (k * nn + j) * nn + i;
                             const uint8_t s = inside[static_cast<std::size_t>(id)];
                             uint8_t m = 0;
                             for (int d = 1; d < 8; ++d) {
                                 const int64_t di = d & 1, dj = (d >> 1) & 1, dk = (d >> 2) & 1;
                                 if (i + di >= nn || j + dj >= nn || k + dk >= nn) continue;
                                 const int64_t o = id + di + dj * nn + dk * nn * nn;
                                 if (inside[static_cast<std::size_t>(o)] != s)
                                     m = static_cast<uint8_t>(m | (1u << (d - 1)));
                             }
                             mask[static_cast<std::size_t>(id)] = m;
                             c += std::popcount(m);
                         }
                     }
                     slice_count[static_cast<std::size_t>(k) + 1] = c;
                 },
                 {.threads = threads, .grain = 1});
    for (std::size_t k = 1; k < slice_count.size(); ++k) slice_count[k] += slice_count[k - 1];
    Mesh mesh;
    mesh.vertices.resize(static_cast<std::size_t>(slice_count.back()));
    std::vector<int32_t>& base = scratch_base;
    base.resize(static_cast<std::size_t>(total));
    parallel_for(
        0, nn,
        [&](int64_t k) {
            int64_t next = slice_count[static_cast<std::size_t>(k)];
            for (int64_t j = 0; j < nn; ++j) {
                for (int64_t i = 0; i < nn; ++i) {
                    const int64_t id = (k * nn + j) * nn + i;
                    const uint8_t m = mask[static_cast<std::size_t>(id)];
                    base[static_cast<std::size_t>(id)] = static_cast<int32_t>(next);
                    if (m == 0) continue;
                    const float f0 = values[static_cast<std::size_t>(id)];
                    for (int d = 1; d < 8; ++d) {
                        if (!((m >> (d - 1)) & 1)) continue;
                        const int64_t di = d & 1, dj = (d >> 1) & 1, dk = (d >> 2) & 1;
                        const int64_t o = id + di + dj * nn + dk * nn * nn;
                        const float f1 = values[static_cast<std::size_t>(o)];
                        // Border nodes are outside whatever their value: put the vertex on the
                        // crossing as if the border value were just above iso.
                        const bool b0 = inside[static_cast<std::size_t>(id)] == 0 && f0 < iso;
                        const bool b1 = inside[static_cast<std::size_t>(o)] == 0 && f1 < iso;
                        double t;
                        if (b0)
                            t = 0.0;
                        else if (b1)
                            t = 1.0;
                        else
                            t = (static_cast<double>(iso) - f0) / (static_cast<double>(f1) - f0);
                        t = t < 1e-3 ? 1e-3 : (t > 1.0 - 1e-3 ? 1.0 - 1e-3 : t);
                        const Eigen::Vector3d p =
                            origin + spacing * Eigen::Vector3d(static_cast<double>(i) + t * di,
                                                               static_cast<double>(j) + t * dj,
                                                               static_cast<double>(k) + t * dk);
                        mesh.vertices[static_cast<std::size_t>(next++)] = p.cast<float>();
                    }
                }
            }
        },
        {.threads = threads, .grain = 1});
    auto vertex_id = [&](int64_t node, int dir) {
        const uint8_t m = mask[static_cast<std::size_t>(node)];
        return base[static_cast<std::size_t>(node)] +
               std::popcount(static_cast<unsigned>(m & ((1u << (dir - 1)) - 1u)));
    };
    std::vector<std::vector<Eigen::Vector3i>> slab(static_cast<std::size_t>(nn - 1));
    parallel_for(
        0, nn - 1,
        [&](int64_t k) {
            auto& out = slab[static_cast<std::size_t>(k)];
            for (int64_t j = 0; j + 1 < nn; ++j) {
                for (int64_t i = 0; i + 1 < nn; ++i) {
                    const int64_t id = (k * nn + j) * nn + i;
                    std::array<int64_t, 8> node{};
                    int sum = 0;
                    for (int c = 0; c < 8; ++c) {
                        node[c] = id + (c & 1) + ((c >> 1) & 1) * nn + ((c >> 2) & 1) * nn * nn;
                        sum += inside[static_cast<std::size_t>(node[c])];
                    }
                    if (sum == 0 || sum == 8) continue;
                    for (int t = 0; t < 6; ++t) {
                        const auto& tc = tables.corners[t];
                        int cs = 0;
                        for (int c = 0; c < 4; ++c)
                            cs |= inside[static_cast<std::size_t>(node[tc[c]])] << c;
                        const int nt = tables.count[t][cs];
                        for (int q = 0; q < nt; ++q) {
                            Eigen::Vector3i tri;
                            for (int v = 0; v < 3; ++v) {
                                const auto& e = KuhnTables::kEdge[tables.tris[t][cs][q][v]];
                                const int lo = tc[e[0]];
                                const int hi = tc[e[1]];
                                tri[v] = vertex_id(node[lo], hi & ~lo);
                            }
                            out.push_back(tri);
                        }
                    }
                }
            }
        },
        {.threads = threads, .grain = 1});
    std::size_t nt = 0;
    for (const auto& s : slab) nt += s.size();
    mesh.triangles.reserve(nt);
    for (const auto& s : slab) mesh.triangles.insert(mesh.triangles.end(), s.begin(), s.end());
    return mesh;
}

}  // namespace pointkit::surface_detail
