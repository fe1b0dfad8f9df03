// SPDX-License-Identifier: BSD-3-Clause
// pointkit range-image IN -o OUT.pcd|OUT.png: a spherical range image of a cloud (as
// pcl::RangeImage::createFromPointCloud). PCD: the organized image as x y z range (loads as
// pcl::PointWithRange); PNG: grey levels, near bright, unobserved black, far ranges blue.

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>
#include <string>

#include <fmt/core.h>

#include "cli_common.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/io/atomic_file.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/viz/png.hpp"
#include "range_image_options.hpp"

namespace pointkit::cli {

namespace {

struct RangeImageCommand {
    std::string input;
    std::string output;
    RangeImageOptions image;
    int threads = 0;
};

std::string lower_extension(const std::string& path) {
    std::string ext = std::filesystem::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return ext;
}

std::string to_png(const RangeImage& image) {
    if (image.empty()) throw InvalidArgument("range image: no point fell into the image");
    float lo = 0.0f;
    float hi = 0.0f;
    image.min_max_range(lo, hi);
    IndexedImage png;
    png.width = image.width();
    png.height = image.height();
    png.palette.push_back({0, 0, 0});      // 0: unobserved
    png.palette.push_back({40, 60, 160});  // 1: far range
    for (int g = 0; g < 254; ++g) {        // 2..255: far (dark) to near (bright)
        const auto v = static_cast<uint8_t>(40 + (215 * g) / 253);
        png.palette.push_back({v, v, v});
    }
    png.pixels.resize(image.size());
    const float span = hi > lo ? hi - lo : 1.0f;
    for (std::size_t i = 0; i < image.size(); ++i) {
        const float r = image.ranges()[i];
        if (r == RangeImage::kUnobserved) {
            png.pixels[i] = 0;
        } else if (!std::isfinite(r)) {
            png.pixels[i] = 1;
        } else {
            const float t = std::clamp((hi - r) / span, 0.0f, 1.0f);
            png.pixels[i] = static_cast<uint8_t>(2 + std::lrint(t * 253.0f));
        }
    }
    return encode_png(png);
}

void run(const RangeImageCommand& opt) {
    const PointCloud cloud = read_point_cloud(opt.input);
    const std::string ext = lower_extension(opt.output);
    if (ext != ".pcd" && ext != ".png")
        throw InvalidArgument(opt.output + ": the output must be .pcd or .png");
    Stopwatch sw;
    std::string description;
    const RangeImage image = make_range_image(cloud, opt.image, opt.threads, description);
    const double t = sw.seconds();
    if (ext == ".png") {
        write_file_atomically(opt.output, to_png(image));
    } else {
        write_point_cloud(opt.output, image.to_point_cloud(), {});
    }
    say(fmt::format("{}: {} points -> {} in {:.3f} s -> {}", opt.input, cloud.size(), description,
                    t, opt.output));
}

void add_range_image_command(CLI::App& app) {
    auto opt = std::make_shared<RangeImageCommand>();
    auto* sub = app.add_subcommand(
        "range-image", "Spherical range image of a cloud (pcl::RangeImage), as PCD or PNG");
    sub->add_option("input", opt->input, "Input cloud (.pcd, .ply)")
        ->required()
        ->check(CLI::ExistingFile);
    sub->add_option("-o,--output", opt->output, "Range image: .pcd (x y z range) or .png")
        ->required();
    add_range_image_options(sub, opt->image);
    sub->add_option("-j,--threads", opt->threads, "Threads (0 = all cores)")
        ->check(CLI::NonNegativeNumber);
    sub->callback([opt] { run(*opt); });
}

const CommandRegistration kRegistration{42, &add_range_image_command};

}  // namespace

}  // namespace pointkit::cli
