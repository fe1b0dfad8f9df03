// SPDX-License-Identifier: BSD-3-Clause
// pointkit mesh-decimate MESH -o OUT --target N | --ratio R: quadric error metric decimation
// (Garland-Heckbert, as Open3D's simplify_quadric_decimation) that keeps the mesh manifold.

#include <memory>
#include <string>

#include <fmt/core.h>

#include "cli_common.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/surface/mesh_check.hpp"
#include "pointkit/surface/quadric_decimation.hpp"

namespace pointkit::cli {

namespace {

struct MeshDecimateOptions {
    std::string input;
    std::string output;
    std::size_t target = 0;
    double ratio = 0.0;
    double max_error = -1.0;
    double boundary_weight = 1.0;
    bool ascii = false;
};

void run_mesh_decimate(const MeshDecimateOptions& opt) {
    Stopwatch total;
    const Mesh mesh = read_mesh(opt.input);
    if (opt.target == 0 && opt.ratio <= 0.0)
        throw InvalidArgument("mesh-decimate: give --target N or --ratio R");
    ProgressBar bar;
    const auto cb = bar.callback();
    QuadricDecimationParams p;
    p.target_triangles = opt.target;
    p.target_ratio = opt.ratio;
    if (opt.max_error >= 0.0) p.max_error = opt.max_error;
    p.boundary_weight = opt.boundary_weight;
    p.progress = &cb;
    Stopwatch sd;
    const QuadricDecimationResult r = decimate_quadric(mesh, p);
    const double t_decimate = sd.seconds();
    bar.finish();
    MeshWriteOptions w;
    w.binary = !opt.ascii;
    write_mesh(opt.output, r.mesh, w);
    const MeshCheckResult before = check_mesh(mesh);
    const MeshCheckResult after = check_mesh(r.mesh);
    say(fmt::format(
        "{}: {} -> {} triangles ({} collapses{}; refused: {} topology, {} flips), {} -> {}; "
        "decimate {:.3f} s, total {:.3f} s -> {}",
        opt.input, mesh.triangles.size(), r.mesh.triangles.size(), r.collapses,
        r.reached_target ? "" : ", target not reached", r.refused_topology, r.refused_flip,
        before.watertight ? "watertight" : (before.edge_manifold ? "manifold" : "non-manifold"),
        after.watertight ? "watertight" : (after.edge_manifold ? "manifold" : "non-manifold"),
        t_decimate, total.seconds(), opt.output));
}

void add_mesh_decimate_command(CLI::App& app) {
    auto opt = std::make_shared<MeshDecimateOptions>();
    auto* sub = app.add_subcommand(
        "mesh-decimate",
        "Decimate a mesh to a triangle count by quadric error metric edge collapses "
        "(boundaries kept, manifold kept)");
    sub->add_option("input", opt->input, "Mesh (.ply, .stl, .obj, .off)")
        ->required()
        ->check(CLI::ExistingFile);
    sub->add_option("-o,--output", opt->output, "Output mesh (.ply, .stl, .obj, .off)")->required();
    auto* target = sub->add_option("-t,--target", opt->target,
                                   "Target triangle count (the result may be one below)")
                       ->check(CLI::PositiveNumber);
    sub->add_option("-r,--ratio", opt->ratio, "Target as a fraction of the input's triangles")
        ->check(CLI::Range(1e-9, 1.0))
        ->excludes(target);
    sub->add_option("--max-error", opt->max_error,
                    "Do not make collapses costing more than this (default: no limit)")
        ->check(CLI::NonNegativeNumber);
    sub->add_option("--boundary-weight", opt->boundary_weight,
                    "Weight of the boundary-preserving planes (default 1, as Open3D)")
        ->check(CLI::NonNegativeNumber);
    sub->add_flag("--ascii", opt->ascii, "Write PLY/STL as text");
    sub->callback([opt] { run_mesh_decimate(*opt); });
}

const CommandRegistration kRegistration{62, &add_mesh_decimate_command};

}  // namespace

}  // namespace pointkit::cli
