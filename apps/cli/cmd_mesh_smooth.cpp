// SPDX-License-Identifier: BSD-3-Clause
// pointkit mesh-smooth MESH -o OUT: Taubin (default, keeps the volume) or Laplacian smoothing.

#include <memory>
#include <string>

#include <fmt/core.h>

#include "cli_common.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/surface/mesh_check.hpp"
#include "pointkit/surface/mesh_smoothing.hpp"

namespace pointkit::cli {

namespace {

struct MeshSmoothOptions {
    std::string input;
    std::string output;
    std::string method = "taubin";
    int iterations = 10;
    float lambda = 0.5f;
    float mu = -0.53f;
    bool fix_boundary = false;
    bool ascii = false;
    int threads = 0;
};

void run_mesh_smooth(const MeshSmoothOptions& opt) {
    Stopwatch total;
    const Mesh mesh = read_mesh(opt.input);
    MeshSmoothingParams p;
    p.iterations = opt.iterations;
    p.lambda = opt.lambda;
    p.mu = opt.mu;
    p.fix_boundary = opt.fix_boundary;
    p.threads = opt.threads;
    const Mesh out = opt.method == "laplacian" ? smooth_laplacian(mesh, p) : smooth_taubin(mesh, p);
    MeshWriteOptions w;
    w.binary = !opt.ascii;
    write_mesh(opt.output, out, w);
    const double v0 = check_mesh(mesh).volume;
    const double v1 = check_mesh(out).volume;
    say(fmt::format(
        "{}: {} vertices, {} triangles, {} x {} (lambda {}{}): volume {:.6g} -> {:.6g} "
        "m^3 ({:+.2f}%), {:.3f} s -> {}",
        opt.input, mesh.vertices.size(), mesh.triangles.size(), opt.iterations, opt.method,
        opt.lambda, opt.method == "taubin" ? fmt::format(", mu {}", opt.mu) : std::string(), v0, v1,
        v0 != 0.0 ? 100.0 * (v1 - v0) / v0 : 0.0, total.seconds(), opt.output));
}

void add_mesh_smooth_command(CLI::App& app) {
    auto opt = std::make_shared<MeshSmoothOptions>();
    auto* sub = app.add_subcommand(
        "mesh-smooth",
        "Smooth a mesh: Taubin lambda|mu (keeps the volume) or umbrella Laplacian (shrinks)");
    sub->add_option("input", opt->input, "Mesh (.ply, .stl, .obj, .off)")
        ->required()
        ->check(CLI::ExistingFile);
    sub->add_option("-o,--output", opt->output, "Output mesh (.ply, .stl, .obj, .off)")->required();
    sub->add_option("-m,--method", opt->method, "taubin (default) | laplacian")
        ->check(CLI::IsMember({"taubin", "laplacian"}));
    sub->add_option("-n,--iterations", opt->iterations,
                    "Steps (Taubin: lambda/mu pairs; default 10)")
        ->check(CLI::Range(0, 100000));
    sub->add_option("--lambda", opt->lambda, "Shrinking step in (0, 1] (default 0.5)");
    sub->add_option("--mu", opt->mu, "Taubin's inflating step, < -lambda (default -0.53)");
    sub->add_flag("--fix-boundary", opt->fix_boundary, "Boundary vertices do not move");
    sub->add_flag("--ascii", opt->ascii, "Write PLY/STL as text");
    sub->add_option("-j,--threads", opt->threads, "Threads (0 = all cores)")
        ->check(CLI::NonNegativeNumber);
    sub->callback([opt] { run_mesh_smooth(*opt); });
}

const CommandRegistration kRegistration{61, &add_mesh_smooth_command};

}  // namespace

}  // namespace pointkit::cli
