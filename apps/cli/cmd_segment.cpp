// SPDX-License-Identifier: BSD-3-Clause
// pointkit segment <plane|clusters|tabletop|region-growing> IN -o OUT: labels as the `label`
// field (0 = none, clusters 1..N largest first; plane: 1 = inlier), optionally one file per
// cluster.

#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "cli_common.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/features/normals.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/search/kdtree.hpp"
#include "pointkit/segmentation/euclidean_cluster_extraction.hpp"
#include "pointkit/segmentation/region_growing.hpp"
#include "pointkit/segmentation/sac_plane.hpp"
#include "pointkit/segmentation/tabletop.hpp"

namespace pointkit::cli {

namespace {

struct SegmentOptions {
    std::string mode;
    std::string input;
    std::string output;
    float threshold = 0.01f;
    int max_iterations = 1000;
    std::string method = "ransac";
    uint64_t seed = 0;
    float tolerance = 0.0f;  // 0 = the mode's default
    int min_size = 0;        // 0 = the mode's default
    int max_size = std::numeric_limits<int>::max();
    float min_height = 0.01f;
    float max_height = 0.5f;
    int k = 30;
    int normal_k = 30;
    float smoothness_deg = 30.0f;
    float curvature = 0.05f;
    bool split = false;
    int threads = 0;
    std::string encoding = "binary";
};

std::filesystem::path split_path(const std::filesystem::path& out, std::size_t i) {
    auto p = out;
    p.replace_filename(
        fmt::format("{}_{:03d}{}", out.stem().string(), i, out.extension().string()));
    return p;
}

void run_segment(const SegmentOptions& opt) {
    Stopwatch total;
    const PointCloud cloud = read_point_cloud(opt.input);
    if (cloud.empty()) throw InvalidArgument(opt.input + ": the cloud has no points");
    const double t_read = total.seconds();
    ProgressBar bar;
    const auto cb = bar.callback();
    Stopwatch sw;

    std::vector<Indices> groups;  // what gets labels 1..N and --split files
    std::string summary;
    if (opt.mode == "plane") {
        SacParams p;
        p.distance_threshold = opt.threshold;
        p.max_iterations = opt.max_iterations;
        p.estimator = opt.method == "msac" ? SacEstimator::kMsac : SacEstimator::kRansac;
        p.seed = opt.seed;
        p.threads = opt.threads;
        p.progress = &cb;
        const SacResult r = fit_plane(cloud, p);
        if (!r.success) {
            throw InvalidArgument(
                fmt::format("{}: no plane found ({})", opt.input, to_string(r.stop)));
        }
        groups.push_back(r.inliers);
        summary = fmt::format("plane {:.5f} {:.5f} {:.5f} {:.5f}, {} inliers, {} iterations ({})",
                              r.coefficients[0], r.coefficients[1], r.coefficients[2],
                              r.coefficients[3], r.inliers.size(), r.iterations, to_string(r.stop));
    } else if (opt.mode == "clusters") {
        const KdTree tree(cloud);
        EuclideanClusterParams p;
        p.tolerance = opt.tolerance > 0.0f ? opt.tolerance : 0.02f;
        p.min_cluster_size = opt.min_size > 0 ? opt.min_size : 100;
        p.max_cluster_size = opt.max_size;
        p.threads = opt.threads;
        p.progress = &cb;
        ClusterResult r = extract_euclidean_clusters(cloud, tree, p);
        summary = fmt::format(
            "{} clusters (tolerance {} m) with {} points; {} components "
            "dropped as too small, {} as too large",
            r.clusters.size(), p.tolerance, r.clustered_points, r.dropped_too_small,
            r.dropped_too_large);
        groups = std::move(r.clusters);
    } else if (opt.mode == "tabletop") {
        TabletopParams p;
        p.plane_threshold = opt.threshold;
        p.plane_max_iterations = opt.max_iterations;
        p.seed = opt.seed;
        p.min_height = opt.min_height;
        p.max_height = opt.max_height;
        if (opt.tolerance > 0.0f) p.cluster_tolerance = opt.tolerance;
        if (opt.min_size > 0) p.min_cluster_size = opt.min_size;
        p.max_cluster_size = opt.max_size;
        p.threads = opt.threads;
        p.progress = &cb;
        TabletopResult r = segment_tabletop(cloud, p);
        if (!r.success) {
            throw InvalidArgument(
                fmt::format("{}: no table plane found ({})", opt.input, to_string(r.plane.stop)));
        }
        std::string sizes;
        for (const auto& c : r.clusters)
            sizes += fmt::format("{}{}", sizes.empty() ? "" : " ", c.size());
        summary =
            fmt::format("table {} points, {} points above it, {} objects ({})",
                        r.plane.inliers.size(), r.object_points.size(), r.clusters.size(), sizes);
        groups = std::move(r.clusters);
    } else {  // region-growing
        PointCloud with = cloud;
        if (!cloud.has_normals() || !cloud.has_curvatures()) {
            const KdTree tree(cloud);
            NormalParams np;
            np.k = opt.normal_k;
            np.threads = opt.threads;
            NormalResult nr = compute_normals(cloud, tree, np);
            with.normals = std::move(nr.normals);
            with.curvatures = std::move(nr.curvatures);
        }
        const KdTree tree(with);
        RegionGrowingParams p;
        p.k = opt.k;
        p.smoothness_threshold = opt.smoothness_deg / 180.0f * std::numbers::pi_v<float>;
        p.curvature_threshold = opt.curvature;
        p.min_cluster_size = opt.min_size > 0 ? opt.min_size : 50;
        p.max_cluster_size = opt.max_size;
        p.threads = opt.threads;
        p.progress = &cb;
        RegionGrowingResult r = segment_region_growing(with, tree, p);
        summary = fmt::format("{} regions (of {} grown; {} outside the size limits)",
                              r.clusters.size(), r.regions, r.dropped);
        groups = std::move(r.clusters);
    }
    bar.finish();
    const double t_seg = sw.seconds();

    CloudWriteOptions w;
    w.pcd_encoding = opt.encoding == "ascii"        ? PcdEncoding::kAscii
                     : opt.encoding == "compressed" ? PcdEncoding::kBinaryCompressed
                                                    : PcdEncoding::kBinary;
    w.ply_binary = opt.encoding != "ascii";
    PointCloud out = cloud;
    out.labels = cluster_labels(cloud.size(), groups);
    write_point_cloud(opt.output, out, w);
    if (opt.split) {
        for (std::size_t i = 0; i < groups.size(); ++i)
            write_point_cloud(split_path(opt.output, i), select(cloud, groups[i]), w);
    }
    say(fmt::format("{}: {} points, {}: {}; read {:.3f} s, segment {:.3f} s -> {}{}", opt.input,
                    cloud.size(), opt.mode, summary, t_read, t_seg, opt.output,
                    opt.split ? fmt::format(" (+{} files)", groups.size()) : ""));
}

}  // namespace

void add_segment_command(CLI::App& app) {
    auto opt = std::make_shared<SegmentOptions>();
    auto* sub = app.add_subcommand(
        "segment",
        "Segment a cloud: plane (RANSAC/MSAC), clusters (Euclidean, as "
        "pcl::EuclideanClusterExtraction), tabletop (objects on the dominant plane), "
        "region-growing (normals and curvature, as pcl::RegionGrowing); writes the `label` field");
    sub->add_option("mode", opt->mode, "plane | clusters | tabletop | region-growing")
        ->required()
        ->check(CLI::IsMember({"plane", "clusters", "tabletop", "region-growing"}));
    sub->add_option("input", opt->input, "Input cloud (.pcd, .ply)")
        ->required()
        ->check(CLI::ExistingFile);
    sub->add_option("-o,--output", opt->output, "Output cloud with labels (.pcd, .ply)")
        ->required();
    sub->add_option("-t,--threshold", opt->threshold,
                    "plane, tabletop: RANSAC inlier distance [m]; default 0.01")
        ->check(CLI::PositiveNumber);
    sub->add_option("--max-iterations", opt->max_iterations, "plane, tabletop: RANSAC trials")
        ->check(CLI::PositiveNumber);
    sub->add_option("--method", opt->method, "plane: ransac | msac")
        ->check(CLI::IsMember({"ransac", "msac"}));
    sub->add_option("--seed", opt->seed, "plane, tabletop: RANSAC seed");
    sub->add_option("--tolerance", opt->tolerance,
                    "clusters, tabletop: cluster distance [m]; default 0.02 / 0.015")
        ->check(CLI::PositiveNumber);
    sub->add_option("--min-size", opt->min_size,
                    "Smallest cluster kept; default 100 (clusters, tabletop), 50 (region-growing)")
        ->check(CLI::PositiveNumber);
    sub->add_option("--max-size", opt->max_size, "Largest cluster kept")
        ->check(CLI::PositiveNumber);
    sub->add_option("--min-height", opt->min_height,
                    "tabletop: lowest object point [m] above the table");
    sub->add_option("--max-height", opt->max_height, "tabletop: highest object point [m]");
    sub->add_option("-k,--k", opt->k, "region-growing: neighbours; default 30")
        ->check(CLI::Range(1, 100000));
    sub->add_option("--normal-k", opt->normal_k,
                    "region-growing: k of the normals when the input has none; default 30")
        ->check(CLI::Range(3, 100000));
    sub->add_option("--smoothness", opt->smoothness_deg,
                    "region-growing: max normal angle [deg]; default 30")
        ->check(CLI::Range(0.0f, 180.0f));
    sub->add_option("--curvature", opt->curvature,
                    "region-growing: curvature threshold for growing; default 0.05");
    sub->add_flag("--split", opt->split, "Also write one file per cluster: OUT_000.pcd, ...");
    sub->add_option("-j,--threads", opt->threads, "Threads (0 = all cores)")
        ->check(CLI::NonNegativeNumber);
    sub->add_option("-e,--encoding", opt->encoding, "ascii | binary | compressed; default binary")
        ->check(CLI::IsMember({"ascii", "binary", "compressed"}));
    sub->callback([opt] { run_segment(*opt); });
}

}  // namespace pointkit::cli
