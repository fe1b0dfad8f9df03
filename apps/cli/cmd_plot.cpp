// SPDX-License-Identifier: BSD-3-Clause
// pointkit plot DESCRIPTORS.pcd -o hist.png|svg [--row N]: histogram plots of descriptors
// without a window (PCL's PCLHistogramVisualizer / PCLPlotter, offscreen).

#include <algorithm>
#include <cctype>
#include <memory>
#include <string>

#include <fmt/core.h>

#include "cli_common.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/io/atomic_file.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/viz/histogram_plot.hpp"

namespace pointkit::cli {

namespace {

struct PlotOptions {
    std::string input;
    std::string output;
    long long row = -1;
    int width = 800;
    int height = 400;
    std::string title;
};

std::string extension(const std::string& path) {
    const auto dot = path.find_last_of('.');
    std::string e = dot == std::string::npos ? "" : path.substr(dot + 1);
    std::transform(e.begin(), e.end(), e.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return e;
}

void run_plot(const PlotOptions& opt) {
    const std::string ext = extension(opt.output);
    if (ext != "png" && ext != "svg")
        throw InvalidArgument(opt.output + ": the output must end in .png or .svg");
    const Descriptors d = read_descriptors(opt.input);
    if (opt.row >= 0 && static_cast<std::size_t>(opt.row) >= d.rows())
        throw InvalidArgument(opt.input + ": --row " + std::to_string(opt.row) + " out of range (" +
                              std::to_string(d.rows()) + " rows)");
    HistogramPlotParams p;
    p.width = opt.width;
    p.height = opt.height;
    p.row = opt.row;
    p.title = opt.title;
    const std::string bytes = ext == "png" ? plot_histogram_png(d, p) : plot_histogram_svg(d, p);
    write_file_atomically(opt.output, bytes);
    say(fmt::format("{}: {} rows of {} '{}' bins, plotted {} -> {}", opt.input, d.rows(), d.dim,
                    d.name, opt.row >= 0 ? fmt::format("row {}", opt.row) : "every row",
                    opt.output));
}

void add_plot_command(CLI::App& app) {
    auto opt = std::make_shared<PlotOptions>();
    auto* sub = app.add_subcommand(
        "plot", "Plot descriptors (PCD, e.g. from `pointkit features`) as a histogram image");
    sub->add_option("input", opt->input, "Descriptor file (.pcd)")
        ->required()
        ->check(CLI::ExistingFile);
    sub->add_option("-o,--output", opt->output, "Image (.png or .svg)")->required();
    sub->add_option("--row", opt->row, "Plot only this row, as bars (default: one line per row)")
        ->check(CLI::NonNegativeNumber);
    sub->add_option("--width", opt->width, "Image width in pixels (default 800)")
        ->check(CLI::Range(64, 16384));
    sub->add_option("--height", opt->height, "Image height in pixels (default 400)")
        ->check(CLI::Range(64, 16384));
    sub->add_option("--title", opt->title, "SVG title (default: name, bins, rows)");
    sub->callback([opt] { run_plot(*opt); });
}

const CommandRegistration kRegistration{90, &add_plot_command};

}  // namespace

}  // namespace pointkit::cli
