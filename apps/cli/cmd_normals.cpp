// SPDX-License-Identifier: BSD-3-Clause
// pointkit normals IN -o OUT: PCA normals (or, with --integral, integral-image normals of an
// organized cloud) and curvature, written in PCL's PointNormal layout.

#include <memory>
#include <optional>
#include <string>

#include <fmt/core.h>

#include "cli_common.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/features/integral_image_normals.hpp"
#include "pointkit/features/normals.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit::cli {

namespace {

struct NormalsOptions {
    std::string input;
    std::string output;
    float radius = 0.0f;
    int k = 0;
    std::string viewpoint;
    int threads = 0;
    std::string encoding = "binary";
    std::string integral;  // covariance | gradient | depth | simple; empty = PCA normals
    float smoothing = 10.0f;
    float max_depth_change = 0.02f;
};

IntegralNormalMethod integral_method(const std::string& name) {
    if (name == "covariance") return IntegralNormalMethod::kCovarianceMatrix;
    if (name == "gradient") return IntegralNormalMethod::kAverage3dGradient;
    if (name == "depth") return IntegralNormalMethod::kAverageDepthChange;
    return IntegralNormalMethod::kSimple3dGradient;
}

void run_normals(const NormalsOptions& opt) {
    std::optional<Eigen::Vector3f> viewpoint;
    if (!opt.viewpoint.empty()) viewpoint = parse_vector3(opt.viewpoint, "--viewpoint");
    Stopwatch total;
    const PointCloud cloud = read_point_cloud(opt.input);
    if (cloud.empty()) throw InvalidArgument(opt.input + ": the cloud has no points");
    const double t_read = total.seconds();

    ProgressBar bar;
    Stopwatch sw;
    const auto cb = bar.callback();
    NormalResult result;
    std::string method;
    if (!opt.integral.empty()) {
        if (!cloud.is_organized()) {
            throw InvalidArgument(opt.input +
                                  ": --integral needs an organized cloud (height > 1), "
                                  "this one is " +
                                  std::to_string(cloud.width) + " x " +
                                  std::to_string(cloud.height));
        }
        IntegralImageNormalParams params;
        params.method = integral_method(opt.integral);
        params.smoothing_size = opt.smoothing;
        params.max_depth_change_factor = opt.max_depth_change;
        params.viewpoint = viewpoint;
        params.threads = opt.threads;
        params.progress = &cb;
        result = compute_integral_image_normals(cloud, params);
        method = fmt::format("integral images ({}, smoothing {}, max depth change {})",
                             opt.integral, opt.smoothing, opt.max_depth_change);
    } else {
        const KdTree tree(cloud);
        NormalParams params;
        params.radius = opt.radius;
        params.k = opt.k;
        params.viewpoint = viewpoint;
        params.threads = opt.threads;
        params.progress = &cb;
        result = compute_normals(cloud, tree, params);
        method = opt.radius > 0 ? fmt::format("radius {}", opt.radius) : fmt::format("k {}", opt.k);
    }
    bar.finish();
    const double t_normals = sw.seconds();

    // PCL's PointNormal layout: x y z normal_x normal_y normal_z curvature.
    PointCloud out;
    out.positions = cloud.positions;
    out.normals = result.normals;
    out.curvatures = result.curvatures;
    out.width = cloud.width;
    out.height = cloud.height;
    out.sensor_origin = cloud.sensor_origin;
    out.sensor_orientation = cloud.sensor_orientation;
    CloudWriteOptions w;
    w.pcd_encoding = opt.encoding == "ascii"        ? PcdEncoding::kAscii
                     : opt.encoding == "compressed" ? PcdEncoding::kBinaryCompressed
                                                    : PcdEncoding::kBinary;
    w.ply_binary = opt.encoding != "ascii";
    write_point_cloud(opt.output, out, w);
    say(
        fmt::format("{}: {} points, normals by {} ({} threads): {} valid, {} without a normal; "
                    "read {:.3f} s, normals {:.3f} s -> {}",
                    opt.input, cloud.size(), method, resolve_threads(opt.threads),
                    cloud.size() - result.invalid, result.invalid, t_read, t_normals, opt.output));
}

}  // namespace

void add_normals_command(CLI::App& app) {
    auto opt = std::make_shared<NormalsOptions>();
    auto* sub = app.add_subcommand(
        "normals",
        "Estimate PCA normals and curvature (as pcl::NormalEstimation) and write "
        "x y z normal_x normal_y normal_z curvature");
    sub->add_option("input", opt->input, "Input cloud (.pcd, .ply)")
        ->required()
        ->check(CLI::ExistingFile);
    sub->add_option("-o,--output", opt->output, "Output cloud (.pcd, .ply)")->required();
    auto* r = sub->add_option("-r,--radius", opt->radius, "Neighbourhood radius [m]")
                  ->check(CLI::PositiveNumber);
    auto* k = sub->add_option("-k,--k", opt->k, "Number of nearest neighbours (>= 3)")
                  ->check(CLI::Range(3, 100000));
    r->excludes(k);
    k->excludes(r);
    auto* integral =
        sub->add_option("--integral", opt->integral,
                        "Integral-image normals of an organized cloud (as "
                        "pcl::IntegralImageNormalEstimation): covariance | gradient | depth | "
                        "simple")
            ->check(CLI::IsMember({"covariance", "gradient", "depth", "simple"}));
    integral->excludes(r);
    integral->excludes(k);
    sub->add_option("--smoothing", opt->smoothing,
                    "With --integral: smoothing window side [pixels] (default 10)")
        ->check(CLI::PositiveNumber)
        ->needs(integral);
    sub->add_option("--max-depth-change", opt->max_depth_change,
                    "With --integral: depth-discontinuity factor (default 0.02)")
        ->check(CLI::PositiveNumber)
        ->needs(integral);
    sub->add_option("--viewpoint", opt->viewpoint,
                    "Orient normals toward X,Y,Z [m] (default: the cloud's sensor origin)");
    sub->add_option("-j,--threads", opt->threads, "Threads (0 = all cores)")
        ->check(CLI::NonNegativeNumber);
    sub->add_option("-e,--encoding", opt->encoding, "ascii | binary | compressed; default binary")
        ->check(CLI::IsMember({"ascii", "binary", "compressed"}));
    sub->callback([opt, sub] {
        if (opt->radius <= 0.0f && opt->k <= 0 && opt->integral.empty())
            throw CLI::RequiredError("one of --radius, --k or --integral");
        (void)sub;
        run_normals(*opt);
    });
}

}  // namespace pointkit::cli
