// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/io/obj.hpp"

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "io/detail/common.hpp"
#include "pointkit/io/atomic_file.hpp"

namespace pointkit {

using io_detail::fail;

namespace {

// Resolves an OBJ index (1-based, negative = from the end) against `count` elements.
std::optional<int> resolve(std::string_view tok, std::size_t count) {
    if (tok.empty()) return std::nullopt;
    const bool negative = tok.front() == '-';
    const auto v = io_detail::parse_uint(negative ? tok.substr(1) : tok);
    if (!v || *v == 0 || *v > count) return std::nullopt;
    return static_cast<int>(negative ? count - *v : *v - 1);
}

}  // namespace

Mesh read_obj_from_memory(std::string_view bytes, std::string_view name) {
    Mesh m;
    std::vector<Eigen::Vector3f> vn;
    std::vector<Color> colors;  // per v line; used when any vertex had a colour
    bool any_color = false;
    bool any_normal_ref = false;
    std::vector<int> normal_of;  // per vertex: index into vn, -1 for none
    io_detail::LineReader lines(bytes);
    std::string_view line;
    std::vector<int> poly;
    std::vector<int> poly_n;
    auto num = [&](std::string_view tok) {
        const auto v = io_detail::parse_double(tok);
        if (!v)
            fail(name, "line " + std::to_string(lines.line_number()) + ": bad number '" +
                           std::string(tok.substr(0, 40)) + "'");
        return static_cast<float>(*v);
    };
    while (lines.next(line)) {
        if (const auto hash = line.find('#'); hash != std::string_view::npos)
            line = line.substr(0, hash);
        const auto tok = io_detail::split_ws(line);
        if (tok.empty()) continue;
        if (tok[0] == "v") {
            if (tok.size() < 4)
                fail(name, "line " + std::to_string(lines.line_number()) +
                               ": vertex needs 3 coordinates");
            m.vertices.emplace_back(num(tok[1]), num(tok[2]), num(tok[3]));
            Color c{255, 255, 255, 255};
            if (tok.size() >= 7) {
                any_color = true;
                uint8_t ch[3];
                for (int k = 0; k < 3; ++k) {
                    ch[k] = io_detail::to_channel(
                        static_cast<double>(num(tok[4 + static_cast<std::size_t>(k)])) * 255.0);
                }
                c = Color{ch[0], ch[1], ch[2], 255};
            }
            colors.push_back(c);
            normal_of.push_back(-1);
        } else if (tok[0] == "vn") {
            if (tok.size() < 4)
                fail(name,
                     "line " + std::to_string(lines.line_number()) + ": normal needs 3 values");
            vn.emplace_back(num(tok[1]), num(tok[2]), num(tok[3]));
        } else if (tok[0] == "f") {
            poly.clear();
            poly_n.clear();
            for (std::size_t k = 1; k < tok.size(); ++k) {
                const std::string_view ref = tok[k];
                const auto s1 = ref.find('/');
                const auto vi = resolve(ref.substr(0, s1), m.vertices.size());
                if (!vi)
                    fail(name, "line " + std::to_string(lines.line_number()) +
                                   ": bad vertex reference '" + std::string(ref.substr(0, 40)) +
                                   "' (" + std::to_string(m.vertices.size()) + " vertices so far)");
                int ni = -1;
                if (s1 != std::string_view::npos) {
                    const auto s2 = ref.find('/', s1 + 1);
                    if (s2 != std::string_view::npos && s2 + 1 < ref.size()) {
                        const auto n = resolve(ref.substr(s2 + 1), vn.size());
                        if (!n)
                            fail(name, "line " + std::to_string(lines.line_number()) +
                                           ": bad normal reference '" +
                                           std::string(ref.substr(0, 40)) + "'");
                        ni = *n;
                    }
                }
                poly.push_back(*vi);
                poly_n.push_back(ni);
            }
            for (std::size_t k = 0; k < poly.size(); ++k) {
                if (poly_n[k] >= 0) {
                    normal_of[static_cast<std::size_t>(poly[k])] = poly_n[k];
                    any_normal_ref = true;
                }
            }
            for (std::size_t j = 2; j < poly.size(); ++j)
                m.triangles.emplace_back(poly[0], poly[j - 1], poly[j]);
        }
        // vt, o, g, s, usemtl, mtllib, l, p, ...: not part of a pointkit Mesh.
    }
    if (any_color) m.colors = std::move(colors);
    if (any_normal_ref) {
        const float nan = std::numeric_limits<float>::quiet_NaN();
        m.normals.assign(m.vertices.size(), Eigen::Vector3f::Constant(nan));
        for (std::size_t i = 0; i < normal_of.size(); ++i)
            if (normal_of[i] >= 0) m.normals[i] = vn[static_cast<std::size_t>(normal_of[i])];
    }
    return m;
}

Mesh read_obj(const std::filesystem::path& path) {
    return read_obj_from_memory(io_detail::read_file(path), io_detail::display_name(path));
}

std::string write_obj_to_memory(const Mesh& mesh) {
    mesh.validate();
    std::string out = "# pointkit\n";
    const bool colors = !mesh.colors.empty();
    const bool normals = !mesh.normals.empty();
    auto vec = [&out](const Eigen::Vector3f& v) {
        for (int k = 0; k < 3; ++k) {
            out += ' ';
            io_detail::format_float(v[k], out);
        }
    };
    for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
        out += 'v';
        vec(mesh.vertices[i]);
        if (colors) {
            const Color& c = mesh.colors[i];
            vec(Eigen::Vector3f(c.r / 255.0f, c.g / 255.0f, c.b / 255.0f));
        }
        out += '\n';
    }
    if (normals) {
        for (const auto& n : mesh.normals) {
            out += "vn";
            vec(n);
            out += '\n';
        }
    }
    for (const auto& t : mesh.triangles) {
        out += 'f';
        for (int k = 0; k < 3; ++k) {
            const std::string idx = std::to_string(t[k] + 1);
            out += ' ' + idx;
            if (normals) out += "//" + idx;
        }
        out += '\n';
    }
    return out;
}

void write_obj(const std::filesystem::path& path, const Mesh& mesh) {
    write_file_atomically(path, write_obj_to_memory(mesh));
}

}  // namespace pointkit
