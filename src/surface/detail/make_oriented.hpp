// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Edge-manifold, consistent orientation of a face list (greedy triangulation's triangles, grid
// projection's quads).

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "surface/detail/edge_table.hpp"
#include "surface/detail/large_buffer.hpp"

namespace pointkit::surface_detail {

/// Makes the faces (triangles or quads) an edge-manifold, consistently oriented mesh in one pass
/// over the sorted half-edges: on an edge with more than two triangles only the first two (by
/// index) are kept; triangles are then flipped breadth-first across two-triangle edges, each piece
/// keeping the orientation of the majority of its triangles (which follow the normals); a triangle
/// that would contradict an already oriented neighbour (where the front folded over itself) is
/// removed. Returns {flipped, removed}; `kept`, when given, receives the input index of every
/// output face.
template <int N>
inline std::pair<std::size_t, std::size_t> make_oriented(
    std::vector<Eigen::Matrix<int, N, 1>>& tris, std::vector<int>* kept = nullptr) {
    const std::size_t nt = tris.size();
    struct Half {
        uint64_t key;
        int tri;
        bool forward;  // from the smaller vertex index to the larger
    };
    // 16 bytes per half-edge (7.5 MB for greedy triangulation's bunny): huge-page storage.
    LargeBuffer<Half> half_buffer(nt * N);
    const std::span<Half> half(half_buffer.data(), half_buffer.size());
    for (std::size_t t = 0; t < nt; ++t)
        for (int c = 0; c < N; ++c) {
            const int a = tris[t][c];
            const int b = tris[t][(c + 1) % N];
            half[t * N + static_cast<std::size_t>(c)] = {edge_key(a, b), static_cast<int>(t),
                                                         a < b};
        }
    std::sort(half.begin(), half.end(), [](const Half& x, const Half& y) {
        return x.key != y.key ? x.key < y.key : x.tri < y.tri;
    });
    std::vector<char> removed(nt, 0);
    // Drop the extra triangles of non-manifold edges (dropping can repeat on later edges).
    for (std::size_t i = 0; i < half.size();) {
        std::size_t j = i;
        while (j < half.size() && half[j].key == half[i].key) ++j;
        int live = 0;
        for (std::size_t h = i; h < j; ++h) {
            if (removed[static_cast<std::size_t>(half[h].tri)]) continue;
            if (++live > 2) removed[static_cast<std::size_t>(half[h].tri)] = 1;
        }
        i = j;
    }
    // Neighbour across each corner's edge when the edge has exactly two live triangles.
    std::vector<int> across(nt * N, -1);
    std::vector<char> same_dir(nt * N, 0);
    for (std::size_t i = 0; i < half.size();) {
        std::size_t j = i;
        std::size_t live[3];
        int n_live = 0;
        while (j < half.size() && half[j].key == half[i].key) {
            if (!removed[static_cast<std::size_t>(half[j].tri)] && n_live < 3) live[n_live++] = j;
            ++j;
        }
        if (n_live == 2) {
            const Half& x = half[live[0]];
            const Half& y = half[live[1]];
            auto corner_slot = [&](const Half& h) {
                const auto t = static_cast<std::size_t>(h.tri);
                for (int c = 0; c < N; ++c)
                    if (edge_key(tris[t][c], tris[t][(c + 1) % N]) == h.key)
                        return t * N + static_cast<std::size_t>(c);
                return t * N;
            };
            const std::size_t sx = corner_slot(x);
            const std::size_t sy = corner_slot(y);
            across[sx] = y.tri;
            across[sy] = x.tri;
            same_dir[sx] = same_dir[sy] = static_cast<char>(x.forward == y.forward);
        }
        i = j;
    }
    std::vector<char> flip(nt, 0);
    std::vector<int> comp(nt, -1);
    std::vector<int> members;
    std::size_t flipped = 0;
    std::size_t dropped = 0;
    int ncomp = 0;
    for (std::size_t seed = 0; seed < nt; ++seed) {
        if (removed[seed] || comp[seed] >= 0) continue;
        members.clear();
        comp[seed] = ncomp;
        members.push_back(static_cast<int>(seed));
        for (std::size_t m = 0; m < members.size(); ++m) {
            const auto t = static_cast<std::size_t>(members[m]);
            if (removed[t]) continue;
            for (int c = 0; c < N; ++c) {
                const std::size_t slot = t * N + static_cast<std::size_t>(c);
                const int o = across[slot];
                if (o < 0 || removed[static_cast<std::size_t>(o)]) continue;
                // Consistent when the two traverse the edge in opposite directions.
                const char want = static_cast<char>(same_dir[slot] != flip[t]);
                const auto ou = static_cast<std::size_t>(o);
                if (comp[ou] < 0) {
                    comp[ou] = ncomp;
                    flip[ou] = want;
                    members.push_back(o);
                } else if (flip[ou] != want) {
                    removed[std::max(t, ou)] = 1;
                    ++dropped;
                    if (std::max(t, ou) == t) break;
                }
            }
        }
        std::size_t nflip = 0;
        std::size_t nlive = 0;
        for (const int t : members) {
            if (removed[static_cast<std::size_t>(t)]) continue;
            ++nlive;
            nflip += flip[static_cast<std::size_t>(t)] ? 1 : 0;
        }
        const bool invert = 2 * nflip > nlive;
        for (const int t : members) flip[static_cast<std::size_t>(t)] ^= static_cast<char>(invert);
        ++ncomp;
    }
    std::size_t w = 0;
    std::size_t removed_total = 0;
    if (kept != nullptr) kept->clear();
    for (std::size_t t = 0; t < nt; ++t) {
        if (removed[t]) {
            ++removed_total;
            continue;
        }
        Eigen::Matrix<int, N, 1> tri = tris[t];
        if (flip[t]) {
            std::reverse(tri.data() + 1, tri.data() + N);  // the same first vertex
            ++flipped;
        }
        if (kept != nullptr) kept->push_back(static_cast<int>(t));
        tris[w++] = tri;
    }
    tris.resize(w);
    (void)dropped;
    return {flipped, removed_total};
}

}  // namespace pointkit::surface_detail
