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
    std::string global;  ///< comma-separated global descriptors ("vfh,cvfh")
    int threads = 0;
};

std::vector<GlobalDescriptor> parse_globals(const std::string& list) {
    std::vector<GlobalDescriptor> out;
    std::size_t start = 0;
    while (start <= list.size() && !list.empty()) {
        const std::size_t comma = std::min(list.find(',', start), list.size());
        const std::string name = list.substr(start, comma - start);
        try {
            out.push_back(global_descriptor_from_string(name));
        } catch (const InvalidArgument&) {
            throw InvalidArgument("--global: unknown descriptor '" + name +
                                  "' (vfh, cvfh, ourcvfh, esf, grsd, gpfh)");
        }
        start = comma + 1;
    }
    return out;
}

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
    const std::vector<GlobalDescriptor> globals = parse_globals(opt.global);
    // The global pipeline's training: the same view sphere (same poses), its defaults otherwise.
    GlobalTrainingParams gp;
    gp.views = tp.views;
    gp.descriptors = globals;
    gp.threads = opt.threads;
    ProgressBar bar;
    const ProgressCallback cb = bar.callback();
    const std::size_t n = opt.inputs.size();
    std::size_t meshes = 0;
    for (std::size_t i = 0; i < n; ++i) {
        const std::string& path = opt.inputs[i];
        const std::string name = std::filesystem::path(path).stem().string();
        // The bar advances per view of this model (one bar line per model).
        const std::string stage = fmt::format("training {} ({} / {})", name, i + 1, n);
        const ProgressCallback model_cb = [&](double f, std::string_view /*view*/) {
            return cb(f, stage);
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
                const int model = builder.add_mesh(mesh, name, path, &model_cb);
                ++meshes;
                if (!globals.empty()) {
                    // Signatures per view and the fused model cloud (the ICP target).
                    (void)builder.add_global_signatures(model, train_global_models(mesh, name, gp),
                                                        gp);
                }
            } else {
                const PointCloud cloud = read_point_cloud(path);
                if (cloud.empty()) throw InvalidArgument("the model has no points");
                const int model = builder.add_cloud(cloud, name, path);
                if (!globals.empty()) {
                    // A cloud is one view seen from its sensor (PCD VIEWPOINT) at the origin.
                    if (!cloud.sensor_origin.isZero()) {
                        throw InvalidArgument(
                            "--global needs a cloud whose sensor is at the origin (its camera "
                            "frame)");
                    }
                    const GlobalDescription d =
                        describe_global(cloud, globals, gp.description, opt.threads);
                    const int view = static_cast<int>(builder.view_count()) - 1;
                    for (const GlobalSignature& sig : d.signatures) {
                        builder.set_global_descriptors(view, std::string(to_string(sig.descriptor)),
                                                       sig.rows, sig.crh.data, sig.centroids);
                    }
                    // Its ICP target: the processed cloud (voxel grid + normals), model frame.
                    builder.set_global_model_cloud(model, d.cloud, gp);
                }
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
    for (const LibraryGlobalDescriptors& g : library.global_descriptors()) {
        std::size_t with_rows = 0;
        for (std::size_t v = 0; v < library.view_count(); ++v)
            with_rows += g.view_offsets[v + 1] > g.view_offsets[v] ? 1 : 0;
        say(fmt::format("  global {}: {} rows of {} values in {} view(s)", g.name, g.rows(), g.dim,
                        with_rows));
    }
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
    sub->add_option("--global", opt->global,
                    "Also store global descriptors per view for the global pipeline, "
                    "comma-separated: vfh, cvfh, ourcvfh, esf, grsd, gpfh (with a CRH and a "
                    "centroid per row)");
    sub->add_option("-j,--threads", opt->threads, "Threads (0 = all cores)")
        ->check(CLI::NonNegativeNumber);
    sub->callback([opt] { run_train(*opt); });
}

const CommandRegistration kRegistration{84, &add_train_command};

}  // namespace

}  // namespace pointkit::cli
