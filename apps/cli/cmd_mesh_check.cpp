// SPDX-License-Identifier: BSD-3-Clause
// pointkit mesh-check MESH: is the mesh edge-manifold, closed, consistently oriented; its
// components, genus and volume.

#include <memory>
#include <string>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "cli_common.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/surface/mesh_check.hpp"

namespace pointkit::cli {

namespace {

struct MeshCheckOptions {
    std::string input;
    bool json = false;
    bool strict = false;
    int max_components = 10;
};

const char* yes_no(bool b) { return b ? "yes" : "no"; }

int run_mesh_check(const MeshCheckOptions& opt) {
    const Mesh mesh = read_mesh(opt.input);
    const MeshCheckResult r = check_mesh(mesh);
    if (opt.json) {
        nlohmann::ordered_json j;
        j["file"] = opt.input;
        j["vertices"] = r.vertices;
        j["triangles"] = r.triangles;
        j["edges"] = r.edges;
        j["watertight"] = r.watertight;
        j["edge_manifold"] = r.edge_manifold;
        j["vertex_manifold"] = r.vertex_manifold;
        j["closed"] = r.closed;
        j["oriented"] = r.oriented;
        j["boundary_edges"] = r.boundary_edges;
        j["boundary_loops"] = r.boundary_loops;
        j["non_manifold_edges"] = r.non_manifold_edges;
        j["non_manifold_vertices"] = r.non_manifold_vertices;
        j["inconsistent_edges"] = r.inconsistent_edges;
        j["degenerate_triangles"] = r.degenerate_triangles;
        j["duplicate_triangles"] = r.duplicate_triangles;
        j["unreferenced_vertices"] = r.unreferenced_vertices;
        j["euler_characteristic"] = r.euler_characteristic;
        j["genus"] = r.genus;
        j["volume"] = r.volume;
        j["area"] = r.area;
        nlohmann::ordered_json comps = nlohmann::json::array();
        for (const auto& c : r.components)
            comps.push_back({{"triangles", c.triangles},
                             {"vertices", c.vertices},
                             {"closed", c.closed},
                             {"boundary_loops", c.boundary_loops},
                             {"euler_characteristic", c.euler_characteristic},
                             {"genus", c.genus},
                             {"volume", c.volume},
                             {"area", c.area}});
        j["components"] = comps;
        fmt::print("{}\n", j.dump(2));
    } else {
        fmt::print("file:            {}\n", opt.input);
        fmt::print("size:            {} vertices, {} triangles, {} edges\n", r.vertices,
                   r.triangles, r.edges);
        fmt::print("watertight:      {}\n", yes_no(r.watertight));
        fmt::print("edge-manifold:   {} ({} edges with more than two triangles)\n",
                   yes_no(r.edge_manifold), r.non_manifold_edges);
        fmt::print("vertex-manifold: {} ({} vertices with several fans)\n",
                   yes_no(r.vertex_manifold), r.non_manifold_vertices);
        fmt::print("closed:          {} ({} boundary edges in {} loops)\n", yes_no(r.closed),
                   r.boundary_edges, r.boundary_loops);
        fmt::print("oriented:        {} ({} inconsistent edges)\n", yes_no(r.oriented),
                   r.inconsistent_edges);
        fmt::print("degenerate:      {} triangles, {} duplicates, {} unreferenced vertices\n",
                   r.degenerate_triangles, r.duplicate_triangles, r.unreferenced_vertices);
        fmt::print("euler / genus:   {} / {}\n", r.euler_characteristic,
                   r.genus < 0 ? std::string("undefined") : std::to_string(r.genus));
        fmt::print("volume / area:   {:.9g} m^3 / {:.9g} m^2\n", r.volume, r.area);
        fmt::print("components:      {}\n", r.components.size());
        for (std::size_t i = 0; i < r.components.size() && static_cast<int>(i) < opt.max_components;
             ++i) {
            const auto& c = r.components[i];
            fmt::print("  #{}: {} triangles, {}, genus {}, volume {:.9g} m^3\n", i, c.triangles,
                       c.closed ? "closed" : fmt::format("{} boundary loops", c.boundary_loops),
                       c.genus < 0 ? std::string("undefined") : std::to_string(c.genus), c.volume);
        }
        if (static_cast<int>(r.components.size()) > opt.max_components)
            fmt::print("  ... {} more\n",
                       r.components.size() - static_cast<std::size_t>(opt.max_components));
    }
    return opt.strict && !r.watertight ? 1 : 0;
}

void add_mesh_check_command(CLI::App& app) {
    auto opt = std::make_shared<MeshCheckOptions>();
    auto* sub = app.add_subcommand(
        "mesh-check",
        "Check a mesh: watertight, edge-/vertex-manifold, closed, oriented, genus, volume");
    sub->add_option("input", opt->input, "Mesh (.ply, .stl, .obj, .off)")
        ->required()
        ->check(CLI::ExistingFile);
    sub->add_flag("--json", opt->json, "Print the report as JSON");
    sub->add_flag("--strict", opt->strict, "Fail (exit 2) when the mesh is not watertight");
    sub->add_option("--components", opt->max_components,
                    "Components listed in the text report (default 10)")
        ->check(CLI::NonNegativeNumber);
    sub->callback([opt] {
        if (run_mesh_check(*opt) != 0)
            throw InvalidArgument(opt->input + ": the mesh is not watertight (--strict)");
    });
}

const CommandRegistration kRegistration{60, &add_mesh_check_command};

}  // namespace

}  // namespace pointkit::cli
