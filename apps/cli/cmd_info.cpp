// SPDX-License-Identifier: BSD-3-Clause
// pointkit info FILE: what a cloud or mesh file holds.

#include <algorithm>
#include <memory>
#include <string>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "cli_common.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/io/point_cloud_io.hpp"

namespace pointkit::cli {

namespace {

std::string type_code(ScalarType t) {
    switch (t) {
        case ScalarType::kInt8:
            return "I1";
        case ScalarType::kUint8:
            return "U1";
        case ScalarType::kInt16:
            return "I2";
        case ScalarType::kUint16:
            return "U2";
        case ScalarType::kInt32:
            return "I4";
        case ScalarType::kUint32:
            return "U4";
        case ScalarType::kInt64:
            return "I8";
        case ScalarType::kUint64:
            return "U8";
        case ScalarType::kFloat32:
            return "F4";
        case ScalarType::kFloat64:
            return "F8";
    }
    return "?";
}

std::string lower_extension(const std::filesystem::path& p) {
    std::string e = p.extension().string();
    std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
    return e;
}

struct InfoOptions {
    std::string file;
    bool json = false;
};

void run_info(const InfoOptions& opt) {
    const std::filesystem::path path(opt.file);
    const std::string ext = lower_extension(path);
    nlohmann::ordered_json j;
    j["file"] = opt.file;
    const bool mesh_only = ext == ".obj" || ext == ".off" || ext == ".stl";
    if (!mesh_only) {
        const CloudFileInfo info = inspect_cloud_file(path);
        const PointCloud cloud = read_point_cloud(path);
        const std::size_t invalid = cloud.count_invalid();
        const Bounds b = compute_bounds(cloud);
        j["format"] = info.format;
        j["encoding"] = info.encoding;
        j["points"] = cloud.size();
        j["width"] = cloud.width;
        j["height"] = cloud.height;
        j["organized"] = cloud.is_organized();
        j["nan_points"] = invalid;
        nlohmann::ordered_json fields = nlohmann::json::array();
        for (const auto& f : info.fields)
            fields.push_back({{"name", f.name}, {"type", type_code(f.type)}, {"count", f.count}});
        j["fields"] = fields;
        if (!b.empty()) {
            j["bounds"] = {{"min", {b.min.x(), b.min.y(), b.min.z()}},
                           {"max", {b.max.x(), b.max.y(), b.max.z()}}};
        }
        const auto& o = cloud.sensor_origin;
        const auto& q = cloud.sensor_orientation;
        j["viewpoint"] = {o.x(), o.y(), o.z(), q.w(), q.x(), q.y(), q.z()};
    }
    if (mesh_only || ext == ".ply") {
        // A PLY may hold faces too; report them when it does.
        try {
            const Mesh mesh = read_mesh(path);
            j["vertices"] = mesh.num_vertices();
            j["triangles"] = mesh.num_triangles();
            if (mesh_only) j["format"] = ext.substr(1);
        } catch (const pointkit::ParseError&) {
            if (mesh_only) throw;
        }
    }
    if (opt.json) {
        fmt::print("{}\n", j.dump(2));
        return;
    }
    fmt::print("file:      {}\n", opt.file);
    if (j.contains("encoding"))
        fmt::print("format:    {} {}\n", j["format"].get<std::string>(),
                   j["encoding"].get<std::string>());
    else
        fmt::print("format:    {}\n", j["format"].get<std::string>());
    if (j.contains("points")) {
        const auto n = j["points"].get<std::size_t>();
        if (j["organized"].get<bool>())
            fmt::print("points:    {} ({} x {}, organized)\n", n, j["width"].get<uint32_t>(),
                       j["height"].get<uint32_t>());
        else
            fmt::print("points:    {} (unorganized)\n", n);
        fmt::print("NaN:       {} points without a finite position\n",
                   j["nan_points"].get<std::size_t>());
        std::string fl;
        for (const auto& f : j["fields"]) {
            fl += fmt::format("{}{}:{}", fl.empty() ? "" : " ", f["name"].get<std::string>(),
                              f["type"].get<std::string>());
            if (f["count"].get<int>() != 1) fl += fmt::format("x{}", f["count"].get<int>());
        }
        fmt::print("fields:    {}\n", fl);
        if (j.contains("bounds")) {
            const auto& mn = j["bounds"]["min"];
            const auto& mx = j["bounds"]["max"];
            fmt::print("bounds:    min ({:.6g}, {:.6g}, {:.6g})  max ({:.6g}, {:.6g}, {:.6g})\n",
                       mn[0].get<float>(), mn[1].get<float>(), mn[2].get<float>(),
                       mx[0].get<float>(), mx[1].get<float>(), mx[2].get<float>());
        } else {
            fmt::print("bounds:    none (no finite points)\n");
        }
        const auto& v = j["viewpoint"];
        fmt::print(
            "viewpoint: origin ({:.6g}, {:.6g}, {:.6g})  orientation (w {:.6g}, x {:.6g}, "
            "y {:.6g}, z {:.6g})\n",
            v[0].get<float>(), v[1].get<float>(), v[2].get<float>(), v[3].get<float>(),
            v[4].get<float>(), v[5].get<float>(), v[6].get<float>());
    }
    if (j.contains("triangles"))
        fmt::print("mesh:      {} vertices, {} triangles\n", j["vertices"].get<std::size_t>(),
                   j["triangles"].get<std::size_t>());
}

}  // namespace

void add_info_command(CLI::App& app) {
    auto opt = std::make_shared<InfoOptions>();
    auto* sub = app.add_subcommand("info",
                                   "Show what a cloud or mesh file holds: point count, "
                                   "fields, bounds, organized or not, NaN count");
    sub->add_option("file", opt->file, "Cloud (.pcd, .ply) or mesh (.ply, .obj, .off, .stl)")
        ->required();
    sub->add_flag("--json", opt->json, "Print the report as JSON");
    sub->callback([opt] { run_info(*opt); });
}

}  // namespace pointkit::cli
