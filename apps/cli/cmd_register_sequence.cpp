// SPDX-License-Identifier: BSD-3-Clause
// pointkit register-sequence FRAMES... -o FUSED [--poses POSES]: multi-view registration of a
// frame sequence (global alignment and/or a motion prior, ICP, loop closure by pose graph), writing
// the fused cloud and every frame's pose in the first frame's coordinates.

#include <cmath>
#include <memory>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "cli_common.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/io/atomic_file.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/registration/sequence_registration.hpp"

namespace pointkit::cli {

namespace {

struct RegisterSequenceOptions {
    std::vector<std::string> frames;
    std::string output;
    std::string poses;
    float voxel = 0.003f;
    float fine_voxel = 0.001f;
    float fuse_voxel = 0.0f;
    std::string viewpoint;
    std::string target = "model";
    bool no_global = false;
    bool no_loop_closure = false;
    std::string prior;
    int iterations = 20000;
    float min_overlap = 0.3f;
    uint64_t seed = 0;
    int threads = 0;
};

/// --prior turntable:AX,AY,AZ:PX,PY,PZ:DEG (axis, a point on it [m], step [deg]).
Isometry3d parse_prior(const std::string& text) {
    const std::string bad = "--prior: expected turntable:AX,AY,AZ:PX,PY,PZ:DEG, got '" + text + "'";
    if (text.rfind("turntable:", 0) != 0) throw InvalidArgument(bad);
    std::vector<std::string> parts;
    std::stringstream s(text.substr(10));
    std::string part;
    while (std::getline(s, part, ':')) parts.push_back(part);
    if (parts.size() != 3) throw InvalidArgument(bad);
    const Eigen::Vector3f axis = parse_vector3(parts[0], "--prior axis");
    const Eigen::Vector3f point = parse_vector3(parts[1], "--prior point");
    const std::vector<float> deg = parse_floats(parts[2], "--prior step");
    if (deg.size() != 1 || !std::isfinite(deg[0])) throw InvalidArgument(bad);
    return turntable_step(axis.cast<double>(), point.cast<double>(),
                          static_cast<double>(deg[0]) * std::numbers::pi / 180.0);
}

void run_register_sequence(const RegisterSequenceOptions& opt) {
    SequenceRegistrationParams params;
    params.voxel_size = opt.voxel;
    params.fine_voxel_size = opt.fine_voxel;
    if (!opt.viewpoint.empty()) params.viewpoint = parse_vector3(opt.viewpoint, "--viewpoint");
    params.target = opt.target == "previous" ? SequenceTarget::kPrevious : SequenceTarget::kModel;
    params.global_alignment = !opt.no_global;
    params.loop_closure = !opt.no_loop_closure;
    if (!opt.prior.empty()) params.motion_prior = parse_prior(opt.prior);
    params.global.max_iterations = opt.iterations;
    params.global.seed = opt.seed;
    params.min_overlap = opt.min_overlap;
    params.threads = opt.threads;
    if (!params.global_alignment && !params.motion_prior && params.target == SequenceTarget::kModel)
        say("note: no global alignment and no prior: each frame starts at the previous pose");

    Stopwatch total;
    std::vector<PointCloud> frames;
    for (const auto& f : opt.frames) {
        frames.push_back(read_point_cloud(f));
        if (frames.back().count_invalid() == frames.back().size())
            throw InvalidArgument(f + ": the cloud has no finite points");
    }
    const double t_read = total.seconds();
    ProgressBar bar;
    const auto cb = bar.callback();
    params.progress = &cb;
    Stopwatch sw;
    const SequenceRegistrationResult r = register_sequence(frames, params);
    bar.finish();
    const double t_reg = sw.seconds();

    for (std::size_t k = 0; k < frames.size(); ++k) {
        const auto& f = r.frames[k];
        say(fmt::format(
            "{}: {} ({}), fitness {:.3f}, rmse {:.2f} mm{}", opt.frames[k],
            f.registered ? "registered" : "NOT registered", f.method, f.fitness, 1000.0 * f.rmse,
            f.global_converged ? fmt::format(", global fitness {:.3f}", f.global_fitness)
                               : std::string()));
    }
    if (params.loop_closure && frames.size() > 1)
        say(fmt::format("loop closure: {} edges ({} pruned), pose graph {} after {} iterations",
                        r.graph.edges.size(), r.graph_result.pruned_edges,
                        to_string(r.graph_result.stop), r.graph_result.iterations));

    if (!opt.poses.empty()) {
        // One line per frame: file tx ty tz qx qy qz qw, T_first_frame (p_first = R p + t).
        std::string text =
            "# file tx ty tz qx qy qz qw  (T_first_frame: p_first = R p_frame + t)\n";
        for (std::size_t k = 0; k < frames.size(); ++k) {
            const Eigen::Quaterniond q(r.poses[k].linear());
            const Eigen::Vector3d t = r.poses[k].translation();
            text += fmt::format("{} {:.9g} {:.9g} {:.9g} {:.9g} {:.9g} {:.9g} {:.9g}\n",
                                opt.frames[k], t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
        }
        write_file_atomically(opt.poses, text);
    }
    const PointCloud fused = fuse_frames(frames, r.poses, opt.fuse_voxel);
    write_point_cloud(opt.output, fused);
    say(fmt::format("{} frames{}: read {:.2f} s, registration {:.2f} s -> {} ({} points){}",
                    frames.size(), r.all_registered ? "" : " (some NOT registered)", t_read, t_reg,
                    opt.output, fused.size(), opt.poses.empty() ? "" : ", poses " + opt.poses));
    if (!r.all_registered)
        throw Error("register-sequence: some frames could not be registered (see above)");
}

void add_register_sequence_command(CLI::App& app) {
    auto opt = std::make_shared<RegisterSequenceOptions>();
    auto* sub = app.add_subcommand(
        "register-sequence",
        "Register a frame sequence into the first frame (FPFH + RANSAC global alignment "
        "and/or a turntable prior, ICP, loop closure by pose graph); write the fused cloud and "
        "the poses");
    sub->add_option("frames", opt->frames, "Frames in sequence order (.pcd, .ply)")
        ->required()
        ->check(CLI::ExistingFile);
    sub->add_option("-o,--output", opt->output, "Fused cloud (.pcd, .ply)")->required();
    sub->add_option("--poses", opt->poses,
                    "Write one line per frame: file tx ty tz qx qy qz qw (T_first_frame)");
    sub->add_option("--voxel", opt->voxel, "Resolution of the global alignment [m] (0.003)")
        ->check(CLI::PositiveNumber);
    sub->add_option("--fine-voxel", opt->fine_voxel,
                    "Resolution of ICP and loop closure [m] (0.001; 0 = all points)")
        ->check(CLI::NonNegativeNumber);
    sub->add_option("--fuse-voxel", opt->fuse_voxel,
                    "Voxel-downsample the fused cloud [m] (0 = keep every point)")
        ->check(CLI::NonNegativeNumber);
    sub->add_option("--viewpoint", opt->viewpoint,
                    "Normals face X,Y,Z in each frame [m] (default: each frame's sensor origin)");
    sub->add_option("--to", opt->target,
                    "Register each frame to the growing model or the previous frame")
        ->check(CLI::IsMember({"model", "previous"}));
    sub->add_flag("--no-global", opt->no_global, "No feature-based global alignment");
    sub->add_flag("--no-loop-closure", opt->no_loop_closure, "Skip the pose-graph loop closure");
    sub->add_option("--prior", opt->prior,
                    "Motion prior between frames: turntable:AX,AY,AZ:PX,PY,PZ:DEG (axis, point "
                    "on it [m], step [deg])");
    sub->add_option("--iterations", opt->iterations, "RANSAC hypotheses per frame (20000)")
        ->check(CLI::Range(1, 100000000));
    sub->add_option("--min-overlap", opt->min_overlap,
                    "Fitness a frame (and a loop-closure edge) needs (0.3)")
        ->check(CLI::Range(0.0, 1.0));
    sub->add_option("--seed", opt->seed, "Random seed of the global alignment");
    sub->add_option("-j,--threads", opt->threads, "Threads (0 = all cores)")
        ->check(CLI::NonNegativeNumber);
    sub->callback([opt] { run_register_sequence(*opt); });
}

const CommandRegistration kRegistration{80, &add_register_sequence_command};

}  // namespace

}  // namespace pointkit::cli
