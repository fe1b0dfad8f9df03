// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/io/off.hpp"

#include <cmath>
#include <string>
#include <vector>

#include "io/detail/common.hpp"
#include "pointkit/io/atomic_file.hpp"

namespace pointkit {

using io_detail::fail;

namespace {

// Next non-blank line with its `#` comment removed, split into tokens; false at end.
bool next_tokens(io_detail::LineReader& lines, std::vector<std::string_view>& tokens) {
    std::string_view line;
    while (lines.next(line)) {
        if (const auto hash = line.find('#'); hash != std::string_view::npos)
            line = line.substr(0, hash);
        tokens = io_detail::split_ws(line);
        if (!tokens.empty()) return true;
    }
    return false;
}

float number(std::string_view tok, std::string_view name, std::size_t line) {
    const auto v = io_detail::parse_double(tok);
    if (!v)
        fail(name, "line " + std::to_string(line) + ": bad number '" +
                       std::string(tok.substr(0, 40)) + "'");
    return static_cast<float>(*v);
}

}  // namespace

Mesh read_off_from_memory(std::string_view bytes, std::string_view name) {
    io_detail::LineReader lines(bytes);
    std::vector<std::string_view> tok;
    if (!next_tokens(lines, tok)) fail(name, "empty file");
    const std::string_view magic = tok[0];
    if (!magic.ends_with("OFF")) fail(name, "not an OFF file (no OFF keyword)");
    const std::string_view prefix = magic.substr(0, magic.size() - 3);
    if (prefix.find('4') != std::string_view::npos || prefix.find('n') != std::string_view::npos)
        fail(name, "4D / n-dimensional OFF is not supported");
    const bool has_st = prefix.find("ST") != std::string_view::npos;
    const bool has_color = prefix.find('C') != std::string_view::npos;
    const bool has_normal = prefix.find('N') != std::string_view::npos;
    std::vector<std::string_view> counts(tok.begin() + 1, tok.end());
    if (counts.empty()) {
        if (!next_tokens(lines, tok)) fail(name, "missing vertex/face counts");
        counts = tok;
    }
    if (counts.size() < 2) fail(name, "missing vertex/face counts");
    const auto nv = io_detail::parse_uint(counts[0]);
    const auto nf = io_detail::parse_uint(counts[1]);
    if (!nv || !nf) fail(name, "bad vertex/face counts");
    // Every vertex needs >= 6 bytes ("0 0 0\n"), every face >= 8 ("3 0 1 2\n").
    if (*nv > bytes.size() / 6 || *nf > bytes.size() / 8)
        fail(name, "truncated: header declares " + std::to_string(*nv) + " vertices and " +
                       std::to_string(*nf) + " faces, file has " + std::to_string(bytes.size()) +
                       " bytes");
    Mesh m;
    m.vertices.reserve(*nv);
    if (has_normal) m.normals.reserve(*nv);
    if (has_color) m.colors.reserve(*nv);
    for (uint64_t i = 0; i < *nv; ++i) {
        if (!next_tokens(lines, tok))
            fail(name, "truncated: expected " + std::to_string(*nv) + " vertices, found " +
                           std::to_string(i));
        const std::size_t ln = lines.line_number();
        const std::size_t need = 3 + (has_normal ? 3 : 0) + (has_color ? 3 : 0) + (has_st ? 2 : 0);
        if (tok.size() < need)
            fail(name, "line " + std::to_string(ln) + ": vertex needs " + std::to_string(need) +
                           " values");
        m.vertices.emplace_back(number(tok[0], name, ln), number(tok[1], name, ln),
                                number(tok[2], name, ln));
        std::size_t k = 3;
        if (has_normal) {
            m.normals.emplace_back(number(tok[3], name, ln), number(tok[4], name, ln),
                                   number(tok[5], name, ln));
            k = 6;
        }
        if (has_color) {
            const std::size_t nc = tok.size() - k - (has_st ? 2 : 0) >= 4 ? 4 : 3;
            bool is_float = false;
            for (std::size_t c = 0; c < nc; ++c)
                if (tok[k + c].find_first_of(".eE") != std::string_view::npos) is_float = true;
            uint8_t ch[4] = {0, 0, 0, 255};
            for (std::size_t c = 0; c < nc; ++c) {
                double v = number(tok[k + c], name, ln);
                if (is_float) v *= 255.0;
                ch[c] = io_detail::to_channel(v);
            }
            m.colors.push_back(Color{ch[0], ch[1], ch[2], ch[3]});
        }
    }
    std::vector<int> poly;
    for (uint64_t f = 0; f < *nf; ++f) {
        if (!next_tokens(lines, tok))
            fail(name, "truncated: expected " + std::to_string(*nf) + " faces, found " +
                           std::to_string(f));
        const auto n = io_detail::parse_uint(tok[0]);
        if (!n || *n + 1 > tok.size())
            fail(name, "line " + std::to_string(lines.line_number()) + ": bad face");
        poly.clear();
        for (std::size_t k = 1; k <= *n; ++k) {
            const auto idx = io_detail::parse_uint(tok[k]);
            if (!idx || *idx >= *nv)
                fail(name, "line " + std::to_string(lines.line_number()) + ": face index '" +
                               std::string(tok[k].substr(0, 20)) + "' out of range for " +
                               std::to_string(*nv) + " vertices");
            poly.push_back(static_cast<int>(*idx));
        }
        for (std::size_t j = 2; j < poly.size(); ++j)
            m.triangles.emplace_back(poly[0], poly[j - 1], poly[j]);
    }
    return m;
}

Mesh read_off(const std::filesystem::path& path) {
    return read_off_from_memory(io_detail::read_file(path), io_detail::display_name(path));
}

std::string write_off_to_memory(const Mesh& mesh) {
    mesh.validate();
    const bool normals = !mesh.normals.empty();
    const bool colors = !mesh.colors.empty();
    std::string out = std::string(colors ? "C" : "") + (normals ? "N" : "") + "OFF\n";
    out +=
        std::to_string(mesh.vertices.size()) + " " + std::to_string(mesh.triangles.size()) + " 0\n";
    for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
        auto vec = [&out](const Eigen::Vector3f& v) {
            for (int k = 0; k < 3; ++k) {
                if (k > 0) out += ' ';
                io_detail::format_float(v[k], out);
            }
        };
        vec(mesh.vertices[i]);
        if (normals) {
            out += ' ';
            vec(mesh.normals[i]);
        }
        if (colors) {
            const Color& c = mesh.colors[i];
            for (const uint8_t ch : {c.r, c.g, c.b, c.a}) (out += ' ') += std::to_string(ch);
        }
        out += '\n';
    }
    for (const auto& t : mesh.triangles)
        out += "3 " + std::to_string(t[0]) + " " + std::to_string(t[1]) + " " +
               std::to_string(t[2]) + "\n";
    return out;
}

void write_off(const std::filesystem::path& path, const Mesh& mesh) {
    write_file_atomically(path, write_off_to_memory(mesh));
}

}  // namespace pointkit
