// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/core/mesh.hpp"

#include <string>

#include "pointkit/core/error.hpp"

namespace pointkit {

void Mesh::validate() const {
    const std::size_t n = vertices.size();
    if (!normals.empty() && normals.size() != n)
        throw InvalidArgument("mesh: " + std::to_string(normals.size()) + " normals for " +
                              std::to_string(n) + " vertices");
    if (!colors.empty() && colors.size() != n)
        throw InvalidArgument("mesh: " + std::to_string(colors.size()) + " colours for " +
                              std::to_string(n) + " vertices");
    for (std::size_t t = 0; t < triangles.size(); ++t) {
        for (int k = 0; k < 3; ++k) {
            const int v = triangles[t][k];
            if (v < 0 || static_cast<std::size_t>(v) >= n)
                throw InvalidArgument("mesh: triangle " + std::to_string(t) + " refers to vertex " +
                                      std::to_string(v) + " of " + std::to_string(n));
        }
    }
}

}  // namespace pointkit
