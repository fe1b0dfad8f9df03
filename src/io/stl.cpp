// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/io/stl.hpp"

#include <array>
#include <cstring>
#include <limits>
#include <string>
#include <unordered_map>
#include <vector>

#include "io/detail/common.hpp"
#include "pointkit/io/atomic_file.hpp"

namespace pointkit {

using io_detail::fail;

namespace {

constexpr std::size_t kHeaderBytes = 80;
constexpr std::size_t kTriangleBytes = 50;  // normal, 3 vertices (12 floats), uint16 attribute

struct BitsHash {
    std::size_t operator()(const std::array<uint32_t, 3>& k) const {
        uint64_t h = 1469598103934665603ull;
        for (uint32_t v : k) h = (h ^ v) * 1099511628211ull;
        return static_cast<std::size_t>(h);
    }
};

// Merges bit-identical vertices so the mesh is indexed.
class VertexMerger {
  public:
    int add(const Eigen::Vector3f& p) {
        std::array<uint32_t, 3> key;
        std::memcpy(key.data(), p.data(), sizeof(key));
        const auto [it, inserted] = index_.try_emplace(key, static_cast<int>(mesh.vertices.size()));
        if (inserted) mesh.vertices.push_back(p);
        return it->second;
    }
    Mesh mesh;

  private:
    std::unordered_map<std::array<uint32_t, 3>, int, BitsHash> index_;
};

bool starts_with_solid(std::string_view bytes) {
    const auto t = io_detail::trim(bytes.substr(0, 512));
    return t.starts_with("solid");
}

}  // namespace

Mesh read_stl_from_memory(std::string_view bytes, std::string_view name) {
    bool binary = false;
    uint32_t count = 0;
    if (bytes.size() >= kHeaderBytes + 4) {
        std::memcpy(&count, bytes.data() + kHeaderBytes, 4);
        binary = bytes.size() == kHeaderBytes + 4 + uint64_t{count} * kTriangleBytes;
    }
    if (!binary && !starts_with_solid(bytes)) {
        if (bytes.size() < kHeaderBytes + 4) fail(name, "too short for a binary STL and not ascii");
        fail(name, "truncated binary STL: header says " + std::to_string(count) + " triangles (" +
                       std::to_string(kHeaderBytes + 4 + uint64_t{count} * kTriangleBytes) +
                       " bytes), file has " + std::to_string(bytes.size()));
    }
    VertexMerger merger;
    if (binary) {
        merger.mesh.triangles.reserve(count);
        const char* p = bytes.data() + kHeaderBytes + 4;
        for (uint32_t t = 0; t < count; ++t, p += kTriangleBytes) {
            Eigen::Vector3i tri;
            for (int k = 0; k < 3; ++k) {
                Eigen::Vector3f v;
                std::memcpy(v.data(), p + 12 + 12 * k, 12);
                tri[k] = merger.add(v);
            }
            merger.mesh.triangles.push_back(tri);
        }
        return std::move(merger.mesh);
    }
    io_detail::Tokenizer tok(bytes);
    std::vector<int> corners;
    for (auto t = tok.next(); !t.empty(); t = tok.next()) {
        if (t != "vertex") continue;
        Eigen::Vector3f v;
        for (int k = 0; k < 3; ++k) {
            const auto s = tok.next();
            const auto d = io_detail::parse_scalar(ScalarType::kFloat32, s);
            if (!d)
                fail(name, "line " + std::to_string(tok.line()) + ": bad vertex coordinate '" +
                               std::string(s.substr(0, 40)) + "'");
            v[k] = d->as_float();
        }
        corners.push_back(merger.add(v));
        if (corners.size() == 3) {
            merger.mesh.triangles.emplace_back(corners[0], corners[1], corners[2]);
            corners.clear();
        }
    }
    if (!corners.empty())
        fail(name, "ascii STL: vertex count is not a multiple of 3 (truncated facet)");
    return std::move(merger.mesh);
}

Mesh read_stl(const std::filesystem::path& path) {
    return read_stl_from_memory(io_detail::read_file(path), io_detail::display_name(path));
}

std::string write_stl_to_memory(const Mesh& mesh, bool binary) {
    mesh.validate();
    auto normal_of = [&mesh](const Eigen::Vector3i& t) {
        const Eigen::Vector3f& a = mesh.vertices[static_cast<std::size_t>(t[0])];
        const Eigen::Vector3f& b = mesh.vertices[static_cast<std::size_t>(t[1])];
        const Eigen::Vector3f& c = mesh.vertices[static_cast<std::size_t>(t[2])];
        Eigen::Vector3f n = (b - a).cross(c - a);
        const float len = n.norm();
        return len > 0 ? Eigen::Vector3f(n / len) : Eigen::Vector3f::Zero();
    };
    std::string out;
    if (binary) {
        if (mesh.triangles.size() > std::numeric_limits<uint32_t>::max())
            throw InvalidArgument("write_stl: too many triangles for binary STL");
        // The header must not start with "solid", or readers take the file for ascii.
        std::string header = "binary STL written by pointkit";
        header.resize(kHeaderBytes, ' ');
        out += header;
        const auto n = static_cast<uint32_t>(mesh.triangles.size());
        out.append(reinterpret_cast<const char*>(&n), 4);
        for (const auto& t : mesh.triangles) {
            const Eigen::Vector3f nrm = normal_of(t);
            out.append(reinterpret_cast<const char*>(nrm.data()), 12);
            for (int k = 0; k < 3; ++k)
                out.append(reinterpret_cast<const char*>(
                               mesh.vertices[static_cast<std::size_t>(t[k])].data()),
                           12);
            out.append(2, '\0');
        }
        return out;
    }
    auto vec = [&out](const Eigen::Vector3f& v) {
        for (int k = 0; k < 3; ++k) {
            out += ' ';
            io_detail::format_float(v[k], out);
        }
    };
    out += "solid pointkit\n";
    for (const auto& t : mesh.triangles) {
        out += "  facet normal";
        vec(normal_of(t));
        out += "\n    outer loop\n";
        for (int k = 0; k < 3; ++k) {
            out += "      vertex";
            vec(mesh.vertices[static_cast<std::size_t>(t[k])]);
            out += '\n';
        }
        out += "    endloop\n  endfacet\n";
    }
    out += "endsolid pointkit\n";
    return out;
}

void write_stl(const std::filesystem::path& path, const Mesh& mesh, bool binary) {
    write_file_atomically(path, write_stl_to_memory(mesh, binary));
}

}  // namespace pointkit
