// SPDX-License-Identifier: BSD-3-Clause
// pointkit keypoints narf IN -o KEYS.pcd --support S and pointkit features narf IN -o NARF.pcd
// --support S: NARF key points and descriptors on the cloud's range image (see
// range_image_options.hpp). They are added as `narf` subcommands of `keypoints` and `features`
// from this file, registered after those commands.

#include <memory>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "cli_common.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/features/narf_descriptor.hpp"
#include "pointkit/io/atomic_file.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/keypoints/narf_keypoint.hpp"
#include "range_image_options.hpp"

namespace pointkit::cli {

namespace {

struct NarfOptions {
    std::string input;
    std::string output;
    std::string indices_out;
    RangeImageOptions image;
    float support = 0.0f;
    float keypoint_support = 0.0f;
    float min_interest = 0.45f;
    int max_keypoints = 0;
    bool complete = false;
    bool all_pixels = false;
    bool fixed_rotation = false;
    bool all_rotations = false;
    int threads = 0;
    std::string encoding = "binary";
};

PcdEncoding encoding_of(const std::string& name) {
    return name == "ascii"        ? PcdEncoding::kAscii
           : name == "compressed" ? PcdEncoding::kBinaryCompressed
                                  : PcdEncoding::kBinary;
}

NarfKeypointResult narf_keys(const RangeImage& image, const NarfOptions& opt, float support) {
    return detect_narf_keypoints(image, {.support_size = support,
                                         .max_keypoints = opt.max_keypoints,
                                         .min_interest_value = opt.min_interest,
                                         .sparse_interest_image = !opt.complete,
                                         .threads = opt.threads});
}

void run_keypoints_narf(const NarfOptions& opt) {
    const PointCloud cloud = read_point_cloud(opt.input);
    if (cloud.empty()) throw InvalidArgument(opt.input + ": the cloud has no points");
    Stopwatch sw;
    std::string description;
    const RangeImage image = make_range_image(cloud, opt.image, opt.threads, description);
    const NarfKeypointResult keys = narf_keys(image, opt, opt.support);
    const double t = sw.seconds();
    PointCloud out;
    out.positions = keys.positions;
    out.intensities = keys.responses;
    out.width = static_cast<uint32_t>(out.positions.size());
    out.height = 1;
    out.sensor_origin = cloud.sensor_origin;
    out.sensor_orientation = cloud.sensor_orientation;
    CloudWriteOptions w;
    w.pcd_encoding = encoding_of(opt.encoding);
    w.ply_binary = opt.encoding != "ascii";
    write_point_cloud(opt.output, out, w);
    if (!opt.indices_out.empty()) {
        std::string text;
        for (const int i : keys.indices) text += fmt::format("{}\n", i);
        write_file_atomically(opt.indices_out, text);
    }
    say(fmt::format(
        "{}: {} points, {}, NARF support {:.4g} m ({} threads): {} key points, "
        "{} obstacle-border pixels; {:.3f} s -> {}{}",
        opt.input, cloud.size(), description, opt.support, resolve_threads(opt.threads),
        keys.indices.size(), keys.borders.obstacle_borders, t, opt.output,
        opt.indices_out.empty() ? std::string() : ", pixel indices -> " + opt.indices_out));
}

void run_features_narf(const NarfOptions& opt) {
    const PointCloud cloud = read_point_cloud(opt.input);
    if (cloud.empty()) throw InvalidArgument(opt.input + ": the cloud has no points");
    Stopwatch sw;
    std::string description;
    const RangeImage image = make_range_image(cloud, opt.image, opt.threads, description);
    Indices queries;
    std::string where = "every pixel";
    if (!opt.all_pixels) {
        const float ks = opt.keypoint_support > 0.0f ? opt.keypoint_support : opt.support;
        queries = narf_keys(image, opt, ks).indices;
        where = fmt::format("{} NARF key points (support {:.4g} m)", queries.size(), ks);
        if (queries.empty())
            throw InvalidArgument(opt.input +
                                  ": no NARF key points (try a smaller --support, "
                                  "a finer --resolution or --all-pixels)");
    }
    const NarfDescriptorResult r =
        compute_narf_descriptors(image,
                                 {.support_size = opt.support,
                                  .rotation_invariant = !opt.fixed_rotation,
                                  .all_rotations = opt.all_rotations,
                                  .threads = opt.threads},
                                 queries);
    const double t = sw.seconds();
    write_descriptors(opt.output, r.descriptors, encoding_of(opt.encoding));
    say(
        fmt::format("{}: {} points, {}, NARF at {}, support {:.4g} m ({} threads): {} rows "
                    "written, {} invalid (NaN); {:.3f} s -> {}",
                    opt.input, cloud.size(), description, where, opt.support,
                    resolve_threads(opt.threads), r.descriptors.rows(), r.invalid, t, opt.output));
}

void add_common(CLI::App* sub, NarfOptions& o) {
    sub->add_option("input", o.input, "Input cloud (.pcd, .ply)")
        ->required()
        ->check(CLI::ExistingFile);
    sub->add_option("--support", o.support, "Support size [m]")
        ->required()
        ->check(CLI::PositiveNumber);
    add_range_image_options(sub, o.image);
    sub->add_option("--min-interest", o.min_interest,
                    "Smallest interest value of a key point (default 0.45)")
        ->check(CLI::Range(0.0f, 1.0f));
    sub->add_option("--max-keypoints", o.max_keypoints, "Keep the strongest N (default 0: all)")
        ->check(CLI::NonNegativeNumber);
    sub->add_flag("--complete", o.complete,
                  "Complete interest image (parallel) instead of PCL's sparse one");
    sub->add_option("-j,--threads", o.threads, "Threads (0 = all cores)")
        ->check(CLI::NonNegativeNumber);
    sub->add_option("-e,--encoding", o.encoding, "ascii | binary | compressed; default binary")
        ->check(CLI::IsMember({"ascii", "binary", "compressed"}));
}

CLI::App* find_command(CLI::App& app, const char* name) {
    for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; }))
        if (sub->get_name() == name) return sub;
    return nullptr;
}

void add_narf_subcommands(CLI::App& app) {
    CLI::App* keypoints = find_command(app, "keypoints");
    CLI::App* features = find_command(app, "features");
    if (keypoints != nullptr) {
        auto opt = std::make_shared<NarfOptions>();
        auto* sub = keypoints->add_subcommand(
            "narf", "NARF key points on the cloud's range image (pcl::NarfKeypoint)");
        add_common(sub, *opt);
        sub->add_option("-o,--output", opt->output, "Key points (.pcd, .ply): x y z intensity")
            ->required();
        sub->add_option("--indices-out", opt->indices_out,
                        "Also write the key points' range-image pixel indices, one per line");
        sub->callback([opt] { run_keypoints_narf(*opt); });
    }
    if (features != nullptr) {
        auto opt = std::make_shared<NarfOptions>();
        auto* sub = features->add_subcommand(
            "narf", "NARF, 36 values (pcl::Narf36) at NARF key points of the range image");
        add_common(sub, *opt);
        sub->add_option("-o,--output", opt->output, "Descriptors (.pcd)")->required();
        sub->add_option("--keypoint-support", opt->keypoint_support,
                        "Support size of the key points [m] (default --support)")
            ->check(CLI::PositiveNumber);
        sub->add_flag("--all-pixels", opt->all_pixels, "Describe every pixel, not key points");
        sub->add_flag("--fixed-rotation", opt->fixed_rotation,
                      "Do not rotate descriptors to their dominant orientation");
        sub->add_flag("--all-rotations", opt->all_rotations,
                      "One row per dominant orientation (PCL's output) instead of the strongest");
        sub->callback([opt] { run_features_narf(*opt); });
    }
}

const CommandRegistration kRegistration{43, &add_narf_subcommands};

}  // namespace

}  // namespace pointkit::cli
