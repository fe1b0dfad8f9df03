// SPDX-License-Identifier: BSD-3-Clause
// pointkit convert IN OUT: between PCD encodings, PLY, and mesh formats (format from extension).

#include <algorithm>
#include <memory>
#include <string>

#include <fmt/core.h>

#include "cli_common.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/io/point_cloud_io.hpp"

namespace pointkit::cli {

namespace {

std::string lower_ext(const std::filesystem::path& p) {
    std::string e = p.extension().string();
    std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
    return e;
}

bool is_mesh_only(const std::string& ext) {
    return ext == ".obj" || ext == ".off" || ext == ".stl";
}

struct ConvertOptions {
    std::string input;
    std::string output;
    std::string encoding = "binary";
};

void run_convert(const ConvertOptions& opt) {
    const std::string in_ext = lower_ext(opt.input);
    const std::string out_ext = lower_ext(opt.output);
    const bool ascii = opt.encoding == "ascii";
    if (is_mesh_only(out_ext) || (out_ext == ".ply" && (is_mesh_only(in_ext)))) {
        const Mesh mesh = read_mesh(opt.input);
        write_mesh(opt.output, mesh, {.binary = !ascii});
        say(fmt::format("{}: {} vertices, {} triangles -> {}", opt.input, mesh.num_vertices(),
                        mesh.num_triangles(), opt.output));
        return;
    }
    if (out_ext == ".ply" && in_ext == ".ply") {
        // Keep faces when a PLY mesh is converted to another PLY encoding.
        const Mesh mesh = read_mesh(opt.input);
        if (!mesh.triangles.empty()) {
            write_mesh(opt.output, mesh, {.binary = !ascii});
            say(fmt::format("{}: {} vertices, {} triangles -> {}", opt.input, mesh.num_vertices(),
                            mesh.num_triangles(), opt.output));
            return;
        }
    }
    PointCloud cloud;
    if (is_mesh_only(in_ext)) {
        const Mesh mesh = read_mesh(opt.input);
        cloud.positions = mesh.vertices;
        cloud.normals = mesh.normals;
        cloud.colors = mesh.colors;
        cloud.width = static_cast<uint32_t>(cloud.positions.size());
    } else {
        cloud = read_point_cloud(opt.input);
    }
    CloudWriteOptions w;
    w.pcd_encoding = opt.encoding == "ascii"        ? PcdEncoding::kAscii
                     : opt.encoding == "compressed" ? PcdEncoding::kBinaryCompressed
                                                    : PcdEncoding::kBinary;
    w.ply_binary = !ascii;
    if (out_ext == ".ply" && opt.encoding == "compressed")
        throw InvalidArgument(opt.output +
                              ": PLY has no compressed encoding (use ascii or binary)");
    write_point_cloud(opt.output, cloud, w);
    say(fmt::format("{}: {} points -> {} ({})", opt.input, cloud.size(), opt.output, opt.encoding));
}

}  // namespace

void add_convert_command(CLI::App& app) {
    auto opt = std::make_shared<ConvertOptions>();
    auto* sub = app.add_subcommand(
        "convert", "Convert between .pcd, .ply, .obj, .off and .stl (format from the extension)");
    sub->add_option("input", opt->input, "Input file")->required()->check(CLI::ExistingFile);
    sub->add_option("output", opt->output, "Output file (written atomically)")->required();
    sub->add_option("-e,--encoding", opt->encoding,
                    "ascii | binary | compressed (PCD binary_compressed); default binary")
        ->check(CLI::IsMember({"ascii", "binary", "compressed"}));
    sub->callback([opt] { run_convert(*opt); });
}

}  // namespace pointkit::cli
