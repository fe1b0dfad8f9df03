// SPDX-License-Identifier: BSD-3-Clause
// pointkit filter <voxel|uniform|sor|ror|mls|crop|passthrough|nan> IN -o OUT [options]: the
// filters module on a file. Each subcommand reads IN, filters, writes OUT and prints one line.

#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "cli_common.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/filters/crop_box.hpp"
#include "pointkit/filters/moving_least_squares.hpp"
#include "pointkit/filters/pass_through.hpp"
#include "pointkit/filters/radius_outlier_removal.hpp"
#include "pointkit/filters/remove_nan.hpp"
#include "pointkit/filters/statistical_outlier_removal.hpp"
#include "pointkit/filters/uniform_sampling.hpp"
#include "pointkit/filters/voxel_grid.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit::cli {

namespace {

struct FilterOptions {
    std::string input;
    std::string output;
    int threads = 0;
    std::string encoding = "binary";
    // voxel / uniform
    std::string leaf = "0.01";
    int min_points = 1;
    // sor / ror
    int k = 50;
    double stddev = 1.0;
    float radius = 0.05f;
    int min_neighbors = 2;
    // crop
    std::string min, max, center, size, rpy = "0,0,0";
    // passthrough
    std::string field = "z";
    std::string limits;
    bool negative = false;
    // mls
    int order = 2;
    std::string projection = "simple";
    bool normals = false;
    std::string upsample = "none";
    float upsampling_radius = 0.0f;
    float upsampling_step = 0.0f;
    int point_density = 0;
    uint64_t seed = 0;
    float voxel = 0.0f;
    int iterations = 0;
};

PointCloud read_input(const FilterOptions& opt) {
    PointCloud cloud = read_point_cloud(opt.input);
    if (cloud.empty()) throw InvalidArgument(opt.input + ": the cloud has no points");
    return cloud;
}

void write_output(const FilterOptions& opt, const PointCloud& cloud) {
    CloudWriteOptions w;
    w.pcd_encoding = opt.encoding == "ascii"        ? PcdEncoding::kAscii
                     : opt.encoding == "compressed" ? PcdEncoding::kBinaryCompressed
                                                    : PcdEncoding::kBinary;
    w.ply_binary = opt.encoding != "ascii";
    write_point_cloud(opt.output, cloud, w);
}

void report(const FilterOptions& opt, std::string_view what, std::size_t in, std::size_t out,
            double seconds) {
    say(fmt::format("{}: {} points, {} -> {} points ({} threads, {:.3f} s) -> {}", opt.input, in,
                    what, out, resolve_threads(opt.threads), seconds, opt.output));
}

// Adds the options every subcommand has and returns the subcommand.
CLI::App* add_common(CLI::App& parent, const std::string& name, const std::string& help,
                     const std::shared_ptr<FilterOptions>& opt) {
    auto* sub = parent.add_subcommand(name, help);
    sub->add_option("input", opt->input, "Input cloud (.pcd, .ply)")
        ->required()
        ->check(CLI::ExistingFile);
    sub->add_option("-o,--output", opt->output, "Output cloud (.pcd, .ply)")->required();
    sub->add_option("-j,--threads", opt->threads, "Threads (0 = all cores)")
        ->check(CLI::NonNegativeNumber);
    sub->add_option("-e,--encoding", opt->encoding, "ascii | binary | compressed; default binary")
        ->check(CLI::IsMember({"ascii", "binary", "compressed"}));
    return sub;
}

void run_voxel(const FilterOptions& opt) {
    const std::vector<float> l = parse_floats(opt.leaf, "--leaf");
    if (l.size() != 1 && l.size() != 3)
        throw CLI::ValidationError("--leaf", "expected L or LX,LY,LZ, got '" + opt.leaf + "'");
    const Eigen::Vector3f leaf =
        l.size() == 1 ? Eigen::Vector3f::Constant(l[0]) : Eigen::Vector3f(l[0], l[1], l[2]);
    const PointCloud cloud = read_input(opt);
    Stopwatch sw;
    const PointCloud out = voxel_grid(
        cloud, {.leaf_size = leaf, .min_points_per_voxel = opt.min_points, .threads = opt.threads});
    const double t = sw.seconds();
    write_output(opt, out);
    report(opt, fmt::format("voxel grid {}", opt.leaf), cloud.size(), out.size(), t);
}

void run_uniform(const FilterOptions& opt) {
    const std::vector<float> l = parse_floats(opt.leaf, "--leaf");
    if (l.size() != 1)
        throw CLI::ValidationError("--leaf", "expected one size, got '" + opt.leaf + "'");
    const PointCloud cloud = read_input(opt);
    Stopwatch sw;
    const Indices kept = uniform_sampling(cloud, {.leaf_size = l[0], .threads = opt.threads});
    const double t = sw.seconds();
    write_output(opt, select(cloud, kept));
    report(opt, fmt::format("uniform sampling {}", opt.leaf), cloud.size(), kept.size(), t);
}

void run_sor(const FilterOptions& opt) {
    const PointCloud cloud = read_input(opt);
    Stopwatch sw;
    const OutlierResult r = statistical_outlier_removal(
        cloud,
        {.k = opt.k, .stddev_mul = opt.stddev, .negative = opt.negative, .threads = opt.threads});
    const double t = sw.seconds();
    write_output(opt, select(cloud, r.kept));
    report(opt,
           fmt::format("SOR k {} stddev {} (threshold {:.4f} m, {} removed)", opt.k, opt.stddev,
                       r.threshold, r.removed.size()),
           cloud.size(), r.kept.size(), t);
}

void run_ror(const FilterOptions& opt) {
    const PointCloud cloud = read_input(opt);
    Stopwatch sw;
    const OutlierResult r = radius_outlier_removal(cloud, {.radius = opt.radius,
                                                           .min_neighbors = opt.min_neighbors,
                                                           .negative = opt.negative,
                                                           .threads = opt.threads});
    const double t = sw.seconds();
    write_output(opt, select(cloud, r.kept));
    report(opt,
           fmt::format("ROR radius {} min {} ({} removed)", opt.radius, opt.min_neighbors,
                       r.removed.size()),
           cloud.size(), r.kept.size(), t);
}

void run_mls(const FilterOptions& opt) {
    const PointCloud cloud = read_input(opt);
    const MlsParams params{
        .radius = opt.radius,
        .order = opt.order,
        .projection = opt.projection == "none"         ? MlsProjection::none
                      : opt.projection == "orthogonal" ? MlsProjection::orthogonal
                                                       : MlsProjection::simple,
        .compute_normals = opt.normals,
        .upsampling = opt.upsample == "local-plane"      ? MlsUpsampling::sample_local_plane
                      : opt.upsample == "random"         ? MlsUpsampling::random_uniform_density
                      : opt.upsample == "voxel-dilation" ? MlsUpsampling::voxel_grid_dilation
                                                         : MlsUpsampling::none,
        .upsampling_radius = opt.upsampling_radius,
        .upsampling_step = opt.upsampling_step,
        .point_density = opt.point_density,
        .seed = opt.seed,
        .dilation_voxel_size = opt.voxel,
        .dilation_iterations = opt.iterations,
        .threads = opt.threads};
    Stopwatch sw;
    const MlsResult r = moving_least_squares(cloud, params);
    const double t = sw.seconds();
    write_output(opt, r.cloud);
    report(opt,
           fmt::format("MLS radius {} order {} {} upsample {} ({} too few neighbours, {} plane "
                       "only, {} degenerate)",
                       opt.radius, opt.order, opt.projection, opt.upsample, r.too_few_neighbors,
                       r.plane_only, r.degenerate),
           cloud.size(), r.cloud.size(), t);
}

void run_crop(const FilterOptions& opt) {
    const bool box = !opt.min.empty() || !opt.max.empty();
    const bool oriented = !opt.center.empty() || !opt.size.empty();
    if (box == oriented) throw CLI::RequiredError("either --min and --max, or --center and --size");
    const Eigen::Vector3f rpy = parse_vector3(opt.rpy, "--rpy");
    const PointCloud cloud = read_input(opt);
    Stopwatch sw;
    Indices kept;
    if (box) {
        if (opt.min.empty() || opt.max.empty()) throw CLI::RequiredError("--min and --max");
        kept = crop_box(cloud, {.min = parse_vector3(opt.min, "--min"),
                                .max = parse_vector3(opt.max, "--max"),
                                .rotation = rpy,
                                .negative = opt.negative});
    } else {
        if (opt.center.empty() || opt.size.empty()) throw CLI::RequiredError("--center and --size");
        kept = crop_oriented_box(cloud, {.center = parse_vector3(opt.center, "--center"),
                                         .size = parse_vector3(opt.size, "--size"),
                                         .rotation = rotation_from_rpy(rpy),
                                         .negative = opt.negative});
    }
    const double t = sw.seconds();
    write_output(opt, select(cloud, kept));
    report(opt, opt.negative ? "crop (outside)" : "crop", cloud.size(), kept.size(), t);
}

void run_passthrough(const FilterOptions& opt) {
    const std::vector<float> l = parse_floats(opt.limits, "--limits");
    if (l.size() != 2)
        throw CLI::ValidationError("--limits", "expected MIN,MAX, got '" + opt.limits + "'");
    const PointCloud cloud = read_input(opt);
    Stopwatch sw;
    const Indices kept = pass_through(
        cloud, {.field = opt.field, .min = l[0], .max = l[1], .negative = opt.negative});
    const double t = sw.seconds();
    write_output(opt, select(cloud, kept));
    report(
        opt,
        fmt::format("{} in [{}, {}]{}", opt.field, l[0], l[1], opt.negative ? " (negative)" : ""),
        cloud.size(), kept.size(), t);
}

void run_nan(const FilterOptions& opt) {
    const PointCloud cloud = read_input(opt);
    Stopwatch sw;
    const RemoveNanResult r = remove_nan(cloud);
    const double t = sw.seconds();
    write_output(opt, r.cloud);
    report(opt, "NaN removal", cloud.size(), r.cloud.size(), t);
}

}  // namespace

void add_filter_command(CLI::App& app) {
    auto* filter = app.add_subcommand(
        "filter", "Filter a cloud: voxel grid, uniform sampling, outlier removal, MLS, crops");
    filter->require_subcommand(1);

    {
        auto opt = std::make_shared<FilterOptions>();
        auto* sub = add_common(*filter, "voxel",
                               "Voxel-grid downsampling: the centroid of each occupied voxel, all "
                               "attributes averaged (as pcl::VoxelGrid)",
                               opt);
        sub->add_option("--leaf", opt->leaf, "Voxel size [m]: L or LX,LY,LZ (default 0.01)");
        sub->add_option("--min-points", opt->min_points, "Minimum points per voxel (default 1)")
            ->check(CLI::PositiveNumber);
        sub->callback([opt] { run_voxel(*opt); });
    }
    {
        auto opt = std::make_shared<FilterOptions>();
        auto* sub = add_common(*filter, "uniform",
                               "Uniform sampling: per voxel, the input point nearest the voxel "
                               "centre (as pcl::UniformSampling)",
                               opt);
        sub->add_option("--leaf", opt->leaf, "Voxel size [m] (default 0.01)");
        sub->callback([opt] { run_uniform(*opt); });
    }
    {
        auto opt = std::make_shared<FilterOptions>();
        auto* sub = add_common(*filter, "sor",
                               "Statistical outlier removal: drop points whose mean distance to "
                               "k neighbours exceeds mean + stddev * sigma (as "
                               "pcl::StatisticalOutlierRemoval)",
                               opt);
        sub->add_option("-k,--k", opt->k, "Neighbours per point (default 50)")
            ->check(CLI::PositiveNumber);
        sub->add_option("--stddev", opt->stddev, "Standard-deviation multiplier (default 1.0)");
        sub->add_flag("--negative", opt->negative, "Keep the outliers instead");
        sub->callback([opt] { run_sor(*opt); });
    }
    {
        auto opt = std::make_shared<FilterOptions>();
        auto* sub = add_common(*filter, "ror",
                               "Radius outlier removal: drop points with fewer than N other "
                               "points within R (as pcl::RadiusOutlierRemoval)",
                               opt);
        sub->add_option("--radius", opt->radius, "Radius [m] (default 0.05)")
            ->check(CLI::PositiveNumber);
        sub->add_option("--min-neighbors", opt->min_neighbors,
                        "Other points required within the radius (default 2)")
            ->check(CLI::NonNegativeNumber);
        sub->add_flag("--negative", opt->negative, "Keep the outliers instead");
        sub->callback([opt] { run_ror(*opt); });
    }
    {
        auto opt = std::make_shared<FilterOptions>();
        auto* sub = add_common(*filter, "mls",
                               "Moving least squares smoothing (and upsampling): each point "
                               "projected onto a weighted polynomial fit of its neighbourhood "
                               "(as pcl::MovingLeastSquares)",
                               opt);
        sub->add_option("--radius", opt->radius, "Neighbourhood radius [m]")
            ->required()
            ->check(CLI::PositiveNumber);
        sub->add_option("--order", opt->order, "Polynomial order 0-3 (default 2; < 2 = plane)")
            ->check(CLI::Range(0, 3));
        sub->add_option("--projection", opt->projection,
                        "none | simple | orthogonal (default simple)")
            ->check(CLI::IsMember({"none", "simple", "orthogonal"}));
        sub->add_flag("--normals", opt->normals, "Write normals and curvature from the fit");
        sub->add_option("--upsample", opt->upsample,
                        "none | local-plane | random | voxel-dilation (default none)")
            ->check(CLI::IsMember({"none", "local-plane", "random", "voxel-dilation"}));
        sub->add_option("--upsampling-radius", opt->upsampling_radius,
                        "local-plane: disc radius [m]");
        sub->add_option("--upsampling-step", opt->upsampling_step, "local-plane: grid step [m]");
        sub->add_option("--point-density", opt->point_density,
                        "random: desired points per radius ball")
            ->check(CLI::NonNegativeNumber);
        sub->add_option("--seed", opt->seed, "random: seed (default 0)");
        sub->add_option("--voxel", opt->voxel, "voxel-dilation: voxel size [m]");
        sub->add_option("--iterations", opt->iterations,
                        "voxel-dilation: dilation iterations (default 0)")
            ->check(CLI::NonNegativeNumber);
        sub->callback([opt] { run_mls(*opt); });
    }
    {
        auto opt = std::make_shared<FilterOptions>();
        auto* sub = add_common(*filter, "crop",
                               "Crop to a box: --min/--max (pcl::CropBox, optional --rpy "
                               "rotation of the box) or an oriented --center/--size/--rpy box",
                               opt);
        sub->add_option("--min", opt->min, "Box minimum X,Y,Z [m] (with --max)");
        sub->add_option("--max", opt->max, "Box maximum X,Y,Z [m] (with --min)");
        sub->add_option("--center", opt->center, "Oriented box centre X,Y,Z [m] (with --size)");
        sub->add_option("--size", opt->size, "Oriented box edge lengths X,Y,Z [m]");
        sub->add_option("--rpy", opt->rpy,
                        "Box rotation roll,pitch,yaw [rad], R = Rz*Ry*Rx (default 0,0,0)");
        sub->add_flag("--negative", opt->negative, "Keep the points outside the box instead");
        sub->callback([opt] { run_crop(*opt); });
    }
    {
        auto opt = std::make_shared<FilterOptions>();
        auto* sub =
            add_common(*filter, "passthrough",
                       "Keep points whose field lies within limits (as pcl::PassThrough)", opt);
        sub->add_option("--field", opt->field,
                        "x, y, z, normal_x/y/z, intensity, curvature, label or an extra field "
                        "(default z)");
        sub->add_option("--limits", opt->limits, "MIN,MAX (inclusive)")->required();
        sub->add_flag("--negative", opt->negative, "Keep the points outside the limits instead");
        sub->callback([opt] { run_passthrough(*opt); });
    }
    {
        auto opt = std::make_shared<FilterOptions>();
        auto* sub = add_common(*filter, "nan",
                               "Remove points with non-finite coordinates (the result is "
                               "unorganized)",
                               opt);
        sub->callback([opt] { run_nan(*opt); });
    }
}

}  // namespace pointkit::cli
