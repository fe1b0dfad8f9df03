// SPDX-License-Identifier: BSD-3-Clause
// pointkit mesh poisson|greedy|grid IN -o OUT: surface reconstruction from an oriented cloud
// (normals are estimated when the cloud has none), written as PLY, STL, OBJ or OFF.

#include <memory>
#include <optional>
#include <string>

#include <fmt/core.h>

#include "cli_common.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/features/normals.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/search/kdtree.hpp"
#include "pointkit/surface/greedy_triangulation.hpp"
#include "pointkit/surface/grid_projection.hpp"
#include "pointkit/surface/mesh_check.hpp"
#include "pointkit/surface/poisson.hpp"

namespace pointkit::cli {

namespace {

/// The options every reconstruction shares: files, normals for a cloud without them, output format
/// and threads.
struct CommonOptions {
    std::string input;
    std::string output;
    int normal_k = 16;
    std::string viewpoint;
    bool ascii = false;
    int threads = 0;
};

struct PoissonOptions {
    CommonOptions io;
    int depth = 8;
    float point_weight = 4.0f;
    float samples_per_node = 1.5f;
    float scale = 1.1f;
    float trim = 0.0f;
};

/// Normals for a cloud that has none: PCA over k neighbours, facing `viewpoint` when given,
/// else away from the centroid (outward for a closed, roughly star-shaped object).
void estimate_normals(PointCloud& cloud, int normal_k, const std::string& viewpoint, int threads,
                      const ProgressCallback& cb) {
    const KdTree tree(cloud);
    NormalParams np;
    np.k = normal_k;
    np.threads = threads;
    np.progress = &cb;
    if (!viewpoint.empty()) np.viewpoint = parse_vector3(viewpoint, "--viewpoint");
    NormalResult nr = compute_normals(cloud, tree, np);
    if (viewpoint.empty()) {
        Eigen::Vector3d c = Eigen::Vector3d::Zero();
        std::size_t n = 0;
        for (const auto& p : cloud.positions) {
            if (!p.allFinite()) continue;
            c += p.cast<double>();
            ++n;
        }
        if (n > 0) c /= static_cast<double>(n);
        const Eigen::Vector3f cf = c.cast<float>();
        for (std::size_t i = 0; i < cloud.size(); ++i)
            if (nr.normals[i].allFinite() && nr.normals[i].dot(cloud.positions[i] - cf) < 0.0f)
                nr.normals[i] = -nr.normals[i];
    }
    cloud.normals = std::move(nr.normals);
}

/// The input cloud, with normals estimated when it has none.
struct OrientedCloud {
    PointCloud cloud;
    bool had_normals = false;
    double normals_seconds = 0.0;
};

OrientedCloud read_oriented_cloud(const CommonOptions& io, const ProgressCallback& cb) {
    OrientedCloud r;
    r.cloud = read_point_cloud(io.input);
    if (r.cloud.empty()) throw InvalidArgument(io.input + ": the cloud has no points");
    r.had_normals = r.cloud.has_normals();
    Stopwatch sw;
    if (!r.had_normals) estimate_normals(r.cloud, io.normal_k, io.viewpoint, io.threads, cb);
    r.normals_seconds = sw.seconds();
    return r;
}

/// Writes the mesh (atomically, binary unless --ascii) and returns its checks for the summary.
MeshCheckResult write_checked(const CommonOptions& io, const Mesh& mesh) {
    MeshWriteOptions w;
    w.binary = !io.ascii;
    write_mesh(io.output, mesh, w);
    return check_mesh(mesh);
}

/// The positional input and -o, first in --help.
void add_file_options(CLI::App& sub, CommonOptions& io) {
    sub.add_option("input", io.input, "Input cloud (.pcd, .ply); normals are estimated when absent")
        ->required()
        ->check(CLI::ExistingFile);
    sub.add_option("-o,--output", io.output, "Output mesh (.ply, .stl, .obj, .off)")->required();
}

/// Normal estimation, output format and threads, last in --help.
void add_common_tail(CLI::App& sub, CommonOptions& io) {
    sub.add_option("--normal-k", io.normal_k,
                   "Neighbours for normals when the cloud has none (default 16)")
        ->check(CLI::Range(3, 1000));
    sub.add_option("--viewpoint", io.viewpoint,
                   "Estimated normals face X,Y,Z [m] (default: away from the centroid)");
    sub.add_flag("--ascii", io.ascii, "Write PLY/STL as text");
    sub.add_option("-j,--threads", io.threads, "Threads (0 = all cores)")
        ->check(CLI::NonNegativeNumber);
}

void run_poisson(const PoissonOptions& opt) {
    Stopwatch total;
    ProgressBar bar;
    const auto cb = bar.callback();
    const auto [cloud, had_normals, t_normals] = read_oriented_cloud(opt.io, cb);
    PoissonParams p;
    p.depth = opt.depth;
    p.point_weight = opt.point_weight;
    p.samples_per_node = opt.samples_per_node;
    p.scale = opt.scale;
    p.trim_quantile = opt.trim;
    p.threads = opt.io.threads;
    p.progress = &cb;
    Stopwatch sp;
    const PoissonResult r = reconstruct_poisson(cloud, p);
    const double t_poisson = sp.seconds();
    bar.finish();
    const MeshCheckResult chk = write_checked(opt.io, r.mesh);
    say(fmt::format(
        "{}: {} points ({} used{}), Poisson depth {} ({} threads): {} vertices, {} triangles, {}"
        "{}; normals {:.3f} s, poisson {:.3f} s, total {:.3f} s -> {}",
        opt.io.input, cloud.size(), r.samples, had_normals ? "" : ", normals estimated", opt.depth,
        resolve_threads(opt.io.threads), r.mesh.vertices.size(), r.mesh.triangles.size(),
        chk.watertight ? "watertight" : "NOT watertight",
        opt.trim > 0.0f ? fmt::format(", trimmed {} triangles, filled {} holes",
                                      r.trimmed_triangles, r.holes_filled)
                        : std::string(),
        t_normals, t_poisson, total.seconds(), opt.io.output));
}

void add_poisson(CLI::App& mesh) {
    auto opt = std::make_shared<PoissonOptions>();
    auto* sub = mesh.add_subcommand(
        "poisson",
        "Screened Poisson reconstruction (as pcl::Poisson / Open3D's "
        "create_from_point_cloud_poisson): a watertight mesh from an oriented cloud");
    add_file_options(*sub, opt->io);
    sub->add_option("-d,--depth", opt->depth, "Octree depth: 2^depth cells per side (default 8)")
        ->check(CLI::Range(1, 10));
    sub->add_option("--point-weight", opt->point_weight,
                    "Screening weight (default 4; 0 = unscreened)")
        ->check(CLI::NonNegativeNumber);
    sub->add_option("--samples-per-node", opt->samples_per_node,
                    "Minimum samples in a parent cell for refinement (default 1.5)")
        ->check(CLI::NonNegativeNumber);
    sub->add_option("--scale", opt->scale, "Domain cube / bounding cube (default 1.1)")
        ->check(CLI::Range(1.0001f, 100.0f));
    sub->add_option("--trim", opt->trim,
                    "Remove surface below this density quantile (e.g. 0.01) and fill the holes")
        ->check(CLI::Range(0.0f, 0.99f));
    add_common_tail(*sub, opt->io);
    sub->callback([opt] { run_poisson(*opt); });
}

struct GreedyOptions {
    CommonOptions io;
    float radius = 0.025f;
    float mu = 2.5f;
    int max_neighbors = 100;
    float max_surface_angle = 45.0f;
    float min_angle = 10.0f;
    float max_angle = 120.0f;
    bool consistent_normals = false;
    bool raw = false;
};

void run_greedy(const GreedyOptions& opt) {
    Stopwatch total;
    ProgressBar bar;
    const auto cb = bar.callback();
    const auto [cloud, had_normals, t_normals] = read_oriented_cloud(opt.io, cb);
    constexpr float kDeg = 3.14159265358979323846f / 180.0f;
    GreedyTriangulationParams p;
    p.search_radius = opt.radius;
    p.mu = opt.mu;
    p.max_nearest_neighbors = opt.max_neighbors;
    p.max_surface_angle = opt.max_surface_angle * kDeg;
    p.min_angle = opt.min_angle * kDeg;
    p.max_angle = opt.max_angle * kDeg;
    p.normal_consistency = opt.consistent_normals;
    p.orient = !opt.raw;
    p.threads = opt.io.threads;
    p.progress = &cb;
    Stopwatch sg;
    const GreedyTriangulationResult r = greedy_triangulation(cloud, p);
    const double t_greedy = sg.seconds();
    bar.finish();
    if (r.mesh.triangles.empty())
        throw InvalidArgument(fmt::format(
            "{}: no triangle formed from {} usable points (try a larger --radius or --mu)",
            opt.io.input, r.mesh.vertices.size()));
    const MeshCheckResult chk = write_checked(opt.io, r.mesh);
    say(fmt::format(
        "{}: {} points ({} used{}), greedy projection r {} m mu {}: {} triangles in {} parts, "
        "{} boundary edges, {}; greedy {:.3f} s, total {:.3f} s -> {}",
        opt.io.input, cloud.size(), r.mesh.vertices.size(),
        had_normals ? "" : ", normals estimated", opt.radius, opt.mu, r.mesh.triangles.size(),
        r.seeds, chk.boundary_edges, chk.oriented ? "oriented" : "NOT oriented", t_greedy,
        total.seconds(), opt.io.output));
}

void add_greedy(CLI::App& mesh) {
    auto opt = std::make_shared<GreedyOptions>();
    auto* sub = mesh.add_subcommand(
        "greedy",
        "Greedy projection triangulation (as pcl::GreedyProjectionTriangulation): an open mesh "
        "through the points of a cloud with normals");
    add_file_options(*sub, opt->io);
    sub->add_option("-r,--radius", opt->radius,
                    "Search radius and maximum edge length [m] (default 0.025)")
        ->check(CLI::PositiveNumber);
    sub->add_option("--mu", opt->mu,
                    "Neighbours within mu x the nearest neighbour's distance (default 2.5)")
        ->check(CLI::PositiveNumber);
    sub->add_option("-k,--max-neighbors", opt->max_neighbors,
                    "Nearest neighbours searched per point (default 100)")
        ->check(CLI::Range(3, 10000));
    sub->add_option("--max-surface-angle", opt->max_surface_angle,
                    "Ignore neighbours whose normal deviates more [deg] (default 45)")
        ->check(CLI::Range(0.0f, 180.0f));
    sub->add_option("--min-angle", opt->min_angle,
                    "Preferred minimum triangle angle [deg] (default 10)")
        ->check(CLI::Range(0.0f, 59.9f));
    sub->add_option("--max-angle", opt->max_angle, "Maximum triangle angle [deg] (default 120)")
        ->check(CLI::Range(1.0f, 180.0f));
    sub->add_flag("--consistent-normals", opt->consistent_normals,
                  "The normals are consistently oriented (n and -n differ)");
    sub->add_flag("--raw", opt->raw,
                  "PCL's raw triangles: no orientation fix, non-manifold edges kept");
    add_common_tail(*sub, opt->io);
    sub->callback([opt] { run_greedy(*opt); });
}

struct GridOptions {
    CommonOptions io;
    double resolution = 0.001;
    int padding = 3;
    int nearest_neighbors = 50;
    int max_binary_search_level = 10;
    bool no_unit_box = false;
    bool raw = false;
};

void run_grid(const GridOptions& opt) {
    Stopwatch total;
    ProgressBar bar;
    const auto cb = bar.callback();
    const auto [cloud, had_normals, t_normals] = read_oriented_cloud(opt.io, cb);
    GridProjectionParams p;
    p.resolution = opt.resolution;
    p.padding_size = opt.padding;
    p.nearest_neighbors = opt.nearest_neighbors;
    p.max_binary_search_level = opt.max_binary_search_level;
    p.scale_to_unit_box = !opt.no_unit_box;
    p.orient = !opt.raw;
    p.threads = opt.io.threads;
    p.progress = &cb;
    Stopwatch sg;
    const GridProjectionResult r = grid_projection(cloud, p);
    const double t_grid = sg.seconds();
    bar.finish();
    if (r.mesh.triangles.empty())
        throw InvalidArgument(fmt::format(
            "{}: no quad formed from {} points (try a larger --resolution or --padding)",
            opt.io.input, cloud.size()));
    const MeshCheckResult chk = write_checked(opt.io, r.mesh);
    say(fmt::format(
        "{}: {} points{}, grid projection {} m{} padding {}: {} quads ({} removed), {} vertices, "
        "{} boundary edges, {}; grid {:.3f} s, total {:.3f} s -> {}",
        opt.io.input, cloud.size(), had_normals ? "" : " (normals estimated)", opt.resolution,
        r.scale_factor != 1.0 ? fmt::format(" (cloud scaled by 1/{:.4g})", r.scale_factor)
                              : std::string(),
        opt.padding, r.quads.size(), r.removed, r.mesh.vertices.size(), chk.boundary_edges,
        chk.oriented ? "oriented" : "NOT oriented", t_grid, total.seconds(), opt.io.output));
}

void add_grid(CLI::App& mesh) {
    auto opt = std::make_shared<GridOptions>();
    auto* sub = mesh.add_subcommand(
        "grid",
        "Grid projection (as pcl::GridProjection): quads through the projected centres of the "
        "cells around the surface, two triangles each");
    add_file_options(*sub, opt->io);
    sub->add_option("--resolution", opt->resolution,
                    "Cell size [m] (default 0.001; a fraction of the largest side for clouds "
                    "larger than the unit box, as in PCL, unless --no-unit-box)")
        ->check(CLI::PositiveNumber);
    sub->add_option("--padding", opt->padding, "Neighbourhood half-width in cells (default 3)")
        ->check(CLI::Range(1, 20));
    sub->add_option("-k,--nearest-neighbors", opt->nearest_neighbors,
                    "PCL's setNearestNeighborNum (default 50; no effect, as in PCL 1.13)")
        ->check(CLI::Range(1, 10000));
    sub->add_option("--max-binary-search-level", opt->max_binary_search_level,
                    "Maximum bisection depth of the surface search (default 10)")
        ->check(CLI::Range(0, 64));
    sub->add_flag("--no-unit-box", opt->no_unit_box,
                  "Keep the resolution in metres for clouds larger than the unit box");
    sub->add_flag("--raw", opt->raw, "PCL's quads and vertex order: no orientation fix");
    add_common_tail(*sub, opt->io);
    sub->callback([opt] { run_grid(*opt); });
}

void add_mesh_command(CLI::App& app) {
    auto* mesh = app.add_subcommand("mesh", "Surface reconstruction: mesh poisson|greedy|grid");
    mesh->require_subcommand(1);
    add_poisson(*mesh);
    add_greedy(*mesh);
    add_grid(*mesh);
}

const CommandRegistration kRegistration{55, &add_mesh_command};

}  // namespace

}  // namespace pointkit::cli
