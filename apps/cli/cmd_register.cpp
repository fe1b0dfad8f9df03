// SPDX-License-Identifier: BSD-3-Clause
// pointkit register SOURCE TARGET -o ALIGNED: pairwise ICP (point-to-point or point-to-plane,
// optionally two-stage), writing the aligned source and printing T_target_source, fitness, inlier
// RMSE and the criterion that stopped it.

#include <cmath>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "cli_common.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/core/transforms.hpp"
#include "pointkit/features/normals.hpp"
#include "pointkit/io/atomic_file.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/registration/gicp.hpp"
#include "pointkit/registration/icp.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit::cli {

namespace {

struct RegisterOptions {
    std::string source;
    std::string target;
    std::string output;
    std::string method = "point-to-point";
    float max_distance = 0.05f;
    float fine_distance = 0.0f;  // two-stage: 0 = max_distance / 5
    int max_iterations = 50;
    std::string init;
    std::string transform_out;
    bool two_stage = false;
    int normals_k = 20;
    int threads = 0;
    bool json = false;
};

/// Reads 16 whitespace-separated numbers (a row-major 4x4 matrix) with a rigid upper-left block.
Isometry3d read_matrix(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw IoError(path + ": cannot open the --init matrix");
    Eigen::Matrix4d m;
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c)
            if (!(in >> m(r, c)))
                throw ParseError(path + ": expected 16 numbers (a 4x4 matrix, row by row)");
    if (!m.allFinite()) throw ParseError(path + ": the matrix has a non-finite entry");
    const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
    if ((R * R.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-4 ||
        R.determinant() < 0.0 || m.row(3).cwiseAbs().sum() - std::abs(m(3, 3)) > 1e-9 ||
        std::abs(m(3, 3) - 1.0) > 1e-9)
        throw ParseError(path +
                         ": not a rigid transform (rotation block not orthonormal or "
                         "last row not 0 0 0 1)");
    Isometry3d T;
    T.matrix() = m;
    return T;
}

std::string matrix_text(const Isometry3d& T) {
    std::string s;
    for (int r = 0; r < 4; ++r)
        s += fmt::format("{:.9g} {:.9g} {:.9g} {:.9g}\n", T(r, 0), T(r, 1), T(r, 2), T(r, 3));
    return s;
}

void run_register(const RegisterOptions& opt) {
    Stopwatch total;
    const PointCloud source = read_point_cloud(opt.source);
    PointCloud target = read_point_cloud(opt.target);
    if (source.empty()) throw InvalidArgument(opt.source + ": the cloud has no points");
    if (target.empty()) throw InvalidArgument(opt.target + ": the cloud has no points");
    const bool generalized = opt.method == "gicp";
    const IcpMethod method =
        opt.method == "point-to-plane" ? IcpMethod::kPointToPlane : IcpMethod::kPointToPoint;
    const std::string method_name = generalized ? "generalized" : std::string(to_string(method));
    const Isometry3d T_init = opt.init.empty() ? Isometry3d::Identity() : read_matrix(opt.init);
    bool estimated_normals = false;
    const KdTree tree(target);
    if (method == IcpMethod::kPointToPlane && !target.has_normals()) {
        const NormalResult n =
            compute_normals(target, tree, {.k = opt.normals_k, .threads = opt.threads});
        target.normals = n.normals;
        target.curvatures = n.curvatures;
        estimated_normals = true;
    }
    ProgressBar bar;
    const auto cb = bar.callback();
    IcpParams params{.method = method,
                     .max_correspondence_distance = opt.max_distance,
                     .criteria = {.max_iterations = opt.max_iterations},
                     .threads = opt.threads,
                     .progress = &cb};
    Stopwatch sw;
    IcpResult r;
    if (generalized) {
        GicpParams g{.max_correspondence_distance = opt.max_distance,
                     .criteria = {.max_iterations = opt.max_iterations},
                     .threads = opt.threads,
                     .progress = &cb};
        if (opt.two_stage) {
            r = gicp(source, target, tree, g, T_init);
            const int coarse_iterations = r.iterations;
            g.max_correspondence_distance =
                opt.fine_distance > 0.0f ? opt.fine_distance : opt.max_distance / 5.0f;
            r = gicp(source, target, tree, g, r.T_target_source);
            r.iterations += coarse_iterations;
        } else {
            r = gicp(source, target, tree, g, T_init);
        }
    } else if (opt.two_stage) {
        IcpParams fine = params;
        fine.max_correspondence_distance =
            opt.fine_distance > 0.0f ? opt.fine_distance : opt.max_distance / 5.0f;
        r = icp_two_stage(source, target, tree, {.coarse = params, .fine = fine}, T_init);
    } else {
        r = icp(source, target, tree, params, T_init);
    }
    bar.finish();
    const double t_icp = sw.seconds();
    if (!opt.output.empty())
        write_point_cloud(opt.output, transform_cloud(source, r.T_target_source.cast<float>()));
    if (!opt.transform_out.empty())
        write_file_atomically(opt.transform_out, matrix_text(r.T_target_source));
    if (opt.json) {
        nlohmann::ordered_json j;
        j["source"] = opt.source;
        j["target"] = opt.target;
        j["method"] = method_name;
        j["two_stage"] = opt.two_stage;
        j["max_distance"] = opt.max_distance;
        nlohmann::ordered_json m = nlohmann::json::array();
        for (int row = 0; row < 4; ++row)
            m.push_back({r.T_target_source(row, 0), r.T_target_source(row, 1),
                         r.T_target_source(row, 2), r.T_target_source(row, 3)});
        j["T_target_source"] = m;
        j["converged"] = r.converged;
        j["stop"] = std::string(to_string(r.stop));
        j["iterations"] = r.iterations;
        j["fitness"] = r.fitness;
        j["inliers"] = r.inliers;
        j["inlier_rmse"] = r.inlier_rmse;
        j["seconds"] = t_icp;
        if (!opt.output.empty()) j["output"] = opt.output;
        if (!global_options().quiet) std::cout << j.dump(2) << "\n";
        return;
    }
    say(fmt::format("{} -> {}: {} ICP{}{} ({} threads), max distance {} m", opt.source, opt.target,
                    method_name, opt.two_stage ? " (two-stage)" : "",
                    estimated_normals ? fmt::format(", target normals k={}", opt.normals_k) : "",
                    resolve_threads(opt.threads), opt.max_distance));
    say(fmt::format("T_target_source:\n{}", matrix_text(r.T_target_source)));
    say(
        fmt::format("{} after {} iterations (stopped by {}); fitness {:.4f} ({} inliers), inlier "
                    "RMSE {:.6g} m; ICP {:.3f} s, total {:.3f} s{}",
                    r.converged ? "converged" : "not converged", r.iterations, to_string(r.stop),
                    r.fitness, r.inliers, r.inlier_rmse, t_icp, total.seconds(),
                    opt.output.empty() ? "" : " -> " + opt.output));
}

void add_register_command(CLI::App& app) {
    auto opt = std::make_shared<RegisterOptions>();
    auto* sub = app.add_subcommand(
        "register",
        "Align SOURCE to TARGET by ICP (as pcl::IterativeClosestPoint / ...WithNormals) and write "
        "the aligned source");
    sub->add_option("source", opt->source, "Source cloud (.pcd, .ply): the one that moves")
        ->required()
        ->check(CLI::ExistingFile);
    sub->add_option("target", opt->target, "Target cloud (.pcd, .ply)")
        ->required()
        ->check(CLI::ExistingFile);
    sub->add_option("-o,--output", opt->output, "Aligned source cloud (.pcd, .ply)");
    sub->add_option("--method", opt->method,
                    "point-to-point | point-to-plane (target normals from the file, else "
                    "estimated with --normals-k) | gicp (generalized ICP, plane-to-plane); "
                    "default point-to-point")
        ->check(CLI::IsMember({"point-to-point", "point-to-plane", "gicp"}));
    sub->add_option("-d,--max-distance", opt->max_distance,
                    "Max correspondence distance [m] (default 0.05)")
        ->check(CLI::PositiveNumber);
    sub->add_option("-n,--max-iterations", opt->max_iterations, "Max iterations (default 50)")
        ->check(CLI::Range(1, 100000));
    sub->add_option("--init", opt->init, "Initial T_target_source: file with a 4x4 matrix")
        ->check(CLI::ExistingFile);
    sub->add_option("--transform-out", opt->transform_out,
                    "Write the final T_target_source (4x4, row by row) to this file");
    auto* two = sub->add_flag("--two-stage", opt->two_stage,
                              "Coarse pass at --max-distance, then a fine pass at --fine-distance");
    sub->add_option("--fine-distance", opt->fine_distance,
                    "Fine pass distance [m] (default max-distance / 5)")
        ->check(CLI::PositiveNumber)
        ->needs(two);
    sub->add_option("--normals-k", opt->normals_k,
                    "Neighbours for target normals when point-to-plane needs them (default 20)")
        ->check(CLI::Range(3, 10000));
    sub->add_option("-j,--threads", opt->threads, "Threads (0 = all cores)")
        ->check(CLI::NonNegativeNumber);
    sub->add_flag("--json", opt->json, "Print the result as JSON");
    sub->callback([opt] {
        if (opt->output.empty() && opt->transform_out.empty() && !opt->json)
            throw CLI::RequiredError("one of -o, --transform-out or --json");
        run_register(*opt);
    });
}

const CommandRegistration kRegistration{80, &add_register_command};

}  // namespace

}  // namespace pointkit::cli
