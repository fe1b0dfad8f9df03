// SPDX-License-Identifier: BSD-3-Clause
// pointkit train MODELS... -o library.pkdb: the model library of the local recognition pipeline.
// Meshes (.ply with faces, .obj, .off, .stl) are rendered from the cameras of a view sphere and
// every view is described (key points, SHOT, BOARD frames); clouds (.pcd, .ply without faces) are
// one view each, as scanned. `pointkit recognize --library library.pkdb SCENE` uses the file.

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "cli_common.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/recognition/model_library.hpp"

namespace pointkit::cli {

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

struct TrainOptions {
    std::vector<std::string> inputs;
    std::string output;
    int views_level = 1;
    int resolution = 150;
    double view_angle = 57.0;
    LocalTrainingParams params;
    int threads = 0;
};

std::string lower_extension(const std::string& path) {
    std::string e = std::filesystem::path(path).extension().string();
    std::transform(e.begin(), e.end(), e.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return e;
}

void run_train(TrainOptions& opt) {
    Stopwatch total;
    LocalTrainingParams tp = opt.params;
    tp.views.level = opt.views_level;
    tp.views.resolution = static_cast<uint32_t>(opt.resolution);
    tp.views.view_angle = opt.view_angle * kDeg;
    tp.pipeline.threads = opt.threads;
    ModelLibraryBuilder builder(tp);
    ProgressBar bar;
    const ProgressCallback cb = bar.callback();
    const std::size_t n = opt.inputs.size();
    std::size_t meshes = 0;
    for (std::size_t i = 0; i < n; ++i) {
        const std::string& path = opt.inputs[i];
        const std::string name = std::filesystem::path(path).stem().string();
        // Per view progress of this model, as a share of all models.
        const ProgressCallback model_cb = [&, i](double f, std::string_view stage) {
            return cb((static_cast<double>(i) + f) / static_cast<double>(n),
                      fmt::format("{}: {}", name, stage));
        };
        const std::string ext = lower_extension(path);
        bool as_mesh = ext == ".obj" || ext == ".off" || ext == ".stl";
        Mesh mesh;
        if (ext == ".ply") {
            mesh = read_mesh(path);
            as_mesh = !mesh.triangles.empty();  // a PLY without faces is a cloud
        } else if (as_mesh) {
            mesh = read_mesh(path);
        }
        try {
            if (as_mesh) {
                builder.add_mesh(mesh, name, path, &model_cb);
                ++meshes;
            } else {
                const PointCloud cloud = read_point_cloud(path);
                if (cloud.empty()) throw InvalidArgument("the model has no points");
                builder.add_cloud(cloud, name, path);
            }
        } catch (const InvalidArgument& e) {
            throw InvalidArgument(path + ": " + e.what());
        }
        if (!model_cb(1.0, "done")) throw Cancelled("train: cancelled");
    }
    const ModelLibrary library = builder.build();
    save_model_library(library, opt.output);
    bar.finish();
    std::size_t keypoints = 0;
    for (std::size_t v = 0; v < library.view_count(); ++v)
        keypoints += library.view(v).keypoints.size();
    say(
        fmt::format("{}: {} model(s) ({} meshes), {} views, {} key points, {:.1f} MB; {:.3f} s "
                    "({} threads)",
                    opt.output, library.models().size(), meshes, library.view_count(), keypoints,
                    static_cast<double>(library.bytes().size()) / (1024.0 * 1024.0),
                    total.seconds(), resolve_threads(opt.threads)));
    for (const LibraryModel& m : library.models())
        say(fmt::format("  {} ({}): {} view(s)", m.name, m.source, m.view_count));
}

void add_train_command(CLI::App& app) {
    auto opt = std::make_shared<TrainOptions>();
    auto* sub = app.add_subcommand(
        "train",
        "Build a model library (.pkdb) for 'pointkit recognize --library': meshes are rendered "
        "from a view sphere and every view described (key points, SHOT, BOARD frames); clouds "
        "are one view each");
    sub->add_option("models", opt->inputs,
                    "Models: meshes (.ply, .obj, .off, .stl) or clouds (.pcd, .ply without faces)")
        ->required()
        ->check(CLI::ExistingFile);
    sub->add_option("-o,--output", opt->output, "The library file (.pkdb)")->required();
    sub->add_option("--views-level", opt->views_level,
                    "View sphere subdivisions: 20 * 4^level views (0: 20, 1: 80 (default), "
                    "2: 320, 3: 1280)")
        ->check(CLI::Range(0, 3));
    sub->add_option("--resolution", opt->resolution,
                    "Rendered view size [pixels, square] (default 150)")
        ->check(CLI::Range(16, 4096));
    sub->add_option("--view-angle", opt->view_angle,
                    "Field of view of the training cameras [deg] (default 57)")
        ->check(CLI::Range(1.0, 179.0));
    LocalTrainingParams& t = opt->params;
    sub->add_option("--min-view-points", t.min_view_points,
                    "Views with fewer points are dropped (default 100)")
        ->check(CLI::Range(1, 100000000));
    LocalPipelineParams& p = t.pipeline;
    sub->add_option("--normals-k", p.normal_k, "Neighbours for normals (default 10)")
        ->check(CLI::Range(3, 10000));
    sub->add_option("--model-keypoints", p.model_keypoint_radius,
                    "Key point voxel [m] (uniform sampling, default 0.01)")
        ->check(CLI::PositiveNumber);
    sub->add_option("--descriptor-radius", p.descriptor_radius,
                    "SHOT support radius [m] (default 0.02)")
        ->check(CLI::PositiveNumber);
    sub->add_option("--lrf-radius", p.lrf_radius, "BOARD frame radius [m] (default 0.015)")
        ->check(CLI::PositiveNumber);
    sub->add_option("-j,--threads", opt->threads, "Threads (0 = all cores)")
        ->check(CLI::NonNegativeNumber);
    sub->callback([opt] { run_train(*opt); });
}

const CommandRegistration kRegistration{84, &add_train_command};

}  // namespace

}  // namespace pointkit::cli
