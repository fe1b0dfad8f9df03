// SPDX-License-Identifier: BSD-3-Clause
// pointkit recognize --pipeline local --model M.pcd [--model ...] SCENE -o detections.json: the
// local recognition pipeline (SHOT + Hough voting or geometric consistency + RANSAC + ICP +
// hypothesis verification) with PCL's correspondence-grouping tutorial parameters as defaults.
// --library L.pkdb (pointkit train) replaces --model/--mesh: the views are read from the file.
// pointkit recognize --pipeline global --mesh M.ply [--mesh ...] SCENE: the global pipeline
// (tabletop segmentation, a global descriptor per cluster, N nearest training views, CRH roll,
// ICP, re-ranking by inliers).

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "cli_common.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/io/atomic_file.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/recognition/global_pipeline.hpp"
#include "pointkit/recognition/local_pipeline.hpp"
#include "pointkit/recognition/model_library.hpp"
#include "pointkit/recognition/training.hpp"
#include "pointkit/viz/overlay.hpp"
#include "pointkit/viz/png.hpp"

namespace pointkit::cli {

namespace {

struct RecognizeOptions {
    std::string pipeline = "local";
    std::vector<std::string> models;
    std::vector<std::string> meshes;
    std::string library;
    /// Model-side options given explicitly (they must match a library's training).
    std::vector<const CLI::Option*> model_side;
    /// Global description options given explicitly (--resolution, --normal-radius).
    std::vector<const CLI::Option*> global_side;
    int views_level = 1;
    std::string scene;
    std::string output;
    std::string overlay;  ///< PNG of the scene with the detected models drawn over it
    std::string grouping = "hough";
    std::string matcher = "exact";
    LocalPipelineParams params;
    std::string descriptor;             ///< empty: shot (local) or vfh (global)
    std::string keypoints = "uniform";  ///< local: uniform | iss
    const CLI::Option* match_threshold = nullptr;
    GlobalPipelineParams global;
    bool no_verify = false;
    int threads = 0;
};

nlohmann::ordered_json pose_json(const Isometry3f& T) {
    nlohmann::ordered_json m = nlohmann::json::array();
    for (int r = 0; r < 4; ++r) m.push_back({T(r, 0), T(r, 1), T(r, 2), T(r, 3)});
    return m;
}

/// Writes --overlay (when given): the scene with each detection's model points drawn at its pose,
/// one colour per detection in the order printed.
void write_overlay(const RecognizeOptions& opt, const PointCloud& scene,
                   const std::vector<OverlayModel>& drawn) {
    if (opt.overlay.empty()) return;
    write_file_atomically(opt.overlay, encode_png(render_overlay(scene, drawn)));
    say(fmt::format("overlay of {} detection(s) -> {}", drawn.size(), opt.overlay));
}

/// Recognition from a model library: the library's model-side parameters unless given (then
/// they must match, else an error naming the library file).
void run_recognize_library(RecognizeOptions& opt, ProgressBar& bar) {
    Stopwatch total;
    if (!opt.models.empty() || !opt.meshes.empty())
        throw InvalidArgument("recognize: give --library or --model/--mesh, not both");
    Stopwatch load_watch;
    const ModelLibrary library = load_model_library(opt.library);
    const double load_seconds = load_watch.seconds();
    LocalPipelineParams p = with_library_params(library, opt.params);
    for (const CLI::Option* o : opt.model_side) {
        if (o->count() == 0) continue;
        const std::string name = o->get_name();
        if (name == "--normals-k") p.normal_k = opt.params.normal_k;
        if (name == "--model-keypoints") p.model_keypoint_radius = opt.params.model_keypoint_radius;
        if (name == "--descriptor-radius") p.descriptor_radius = opt.params.descriptor_radius;
        if (name == "--lrf-radius") p.lrf_radius = opt.params.lrf_radius;
    }
    check_library_compatible(library, p);
    const PointCloud scene = read_point_cloud(opt.scene);
    if (scene.empty()) throw InvalidArgument(opt.scene + ": the scene has no points");
    Stopwatch recognize_watch;
    const LocalPipelineResult r = recognize_local(scene, library, p);
    const double recognize_seconds = recognize_watch.seconds();
    bar.finish();
    const double seconds = total.seconds();

    nlohmann::ordered_json j;
    j["pipeline"] = opt.pipeline;
    j["scene"] = opt.scene;
    j["grouping"] = opt.grouping;
    j["matcher"] = opt.matcher;
    j["library"] = opt.library;
    nlohmann::ordered_json models = nlohmann::json::array();
    for (const LibraryModel& m : library.models()) models.push_back(m.name);
    j["models"] = models;
    j["views"] = library.view_count();
    j["scene_keypoints"] = r.scene_keypoints;
    std::vector<std::size_t> per_model(library.models().size(), 0);
    for (std::size_t v = 0; v < r.correspondences.size(); ++v)
        per_model[static_cast<std::size_t>(library.view(v).model)] += r.correspondences[v];
    j["correspondences"] = per_model;
    j["hypotheses"] = r.hypotheses.size();
    j["dropped_hypotheses"] = r.dropped_hypotheses;
    j["consensus_cut"] = r.consensus_cut;
    nlohmann::ordered_json dets = nlohmann::json::array();
    for (const auto& d : r.detections) {
        const LibraryModel& m =
            library.models()[static_cast<std::size_t>(library.view(d.model).model)];
        nlohmann::ordered_json e;
        e["model"] = m.name;
        e["model_file"] = m.source;
        e["view"] = d.model - m.first_view;
        e["T_scene_model"] = pose_json(d.T_scene_model);
        e["score"] = d.score;
        e["inliers"] = d.inliers;
        e["visible"] = d.visible;
        e["correspondences"] = d.correspondences;
        e["icp_rmse"] = d.icp_rmse;
        dets.push_back(e);
    }
    j["detections"] = dets;
    j["load_seconds"] = load_seconds;
    j["recognize_seconds"] = recognize_seconds;
    j["seconds"] = seconds;
    if (!opt.output.empty()) write_file_atomically(opt.output, j.dump(2) + "\n");
    // Every view of the detected model, in the model frame (the library keeps no other cloud).
    std::vector<std::vector<Eigen::Vector3f>> model_points(library.models().size());
    std::vector<OverlayModel> drawn;
    for (const auto& d : r.detections) {
        const auto m = static_cast<std::size_t>(library.view(d.model).model);
        if (model_points[m].empty()) {
            for (std::size_t v = 0; v < library.view_count(); ++v) {
                const LibraryView view = library.view(v);
                if (static_cast<std::size_t>(view.model) == m)
                    model_points[m].insert(model_points[m].end(), view.positions.begin(),
                                           view.positions.end());
            }
        }
        drawn.push_back({model_points[m], d.T_scene_model, overlay_color(drawn.size())});
    }
    write_overlay(opt, scene, drawn);
    say(fmt::format(
        "{}: {} scene key points, {} hypotheses, {} detection(s) ({} grouping, {} threads, "
        "library {} models / {} views loaded in {:.3f} s, {:.3f} s){}",
        opt.scene, r.scene_keypoints, r.hypotheses.size(), r.detections.size(), opt.grouping,
        resolve_threads(opt.threads), library.models().size(), library.view_count(), load_seconds,
        seconds, opt.output.empty() ? "" : " -> " + opt.output));
    for (const auto& d : r.detections) {
        const Eigen::Vector3f t = d.T_scene_model.translation();
        say(fmt::format(
            "  {} at ({:.4f}, {:.4f}, {:.4f}) m, score {:.1f}, {} / {} visible "
            "points inliers, {} correspondences",
            d.model_name, t.x(), t.y(), t.z(), d.score, d.inliers, d.visible, d.correspondences));
    }
}

void run_recognize_global(RecognizeOptions& opt) {
    Stopwatch total;
    const bool from_library = !opt.library.empty();
    if (from_library && (!opt.models.empty() || !opt.meshes.empty()))
        throw InvalidArgument("recognize: give --library or --mesh, not both");
    if (!opt.models.empty()) {
        throw InvalidArgument(
            "recognize: the global pipeline trains from meshes (--mesh) or reads a --library, "
            "not --model clouds");
    }
    if (opt.meshes.empty() && !from_library)
        throw InvalidArgument("recognize: give at least one --mesh, or --library");
    GlobalPipelineParams& p = opt.global;
    if (opt.descriptor.empty()) opt.descriptor = "vfh";
    if (opt.descriptor == "shot" || opt.descriptor == "fpfh" || opt.descriptor == "usc" ||
        opt.descriptor == "3dsc" || opt.descriptor == "spin" || opt.descriptor == "rops") {
        throw InvalidArgument("recognize: the global pipeline needs a global descriptor, not " +
                              opt.descriptor);
    }
    p.descriptor = global_descriptor_from_string(opt.descriptor);
    p.threads = opt.threads;
    p.icp_iterations = opt.params.icp_iterations;
    p.inlier_threshold = opt.params.verification.inlier_threshold;
    ProgressBar bar;
    const auto cb = bar.callback();
    // A library: its description parameters unless given (then they must match).
    ModelLibrary library;
    double load_seconds = 0.0;
    if (from_library) {
        Stopwatch load_watch;
        library = load_model_library(opt.library);
        load_seconds = load_watch.seconds();
        const GlobalDescriptionParams asked = p.description;
        p = with_library_params(library, p);
        for (const CLI::Option* o : opt.global_side) {
            if (o->count() == 0) continue;
            if (o->get_name() == "--resolution") p.description.resolution = asked.resolution;
            if (o->get_name() == "--normal-radius")
                p.description.normal_radius = asked.normal_radius;
        }
        check_library_compatible(library, p);
    }
    const PointCloud scene = read_point_cloud(opt.scene);
    if (scene.empty()) throw InvalidArgument(opt.scene + ": the scene has no points");
    std::vector<GlobalModel> models;
    for (const auto& path : opt.meshes) {
        GlobalTrainingParams tp;
        tp.views.level = opt.views_level;
        tp.descriptors = {p.descriptor};
        tp.description = p.description;
        tp.threads = opt.threads;
        tp.progress = &cb;
        try {
            models.push_back(train_global_models(read_mesh(path),
                                                 std::filesystem::path(path).stem().string(), tp));
        } catch (const InvalidArgument& e) {
            throw InvalidArgument(path + ": " + e.what());
        }
    }
    p.progress = &cb;
    GlobalPipelineResult r;
    try {
        r = from_library ? recognize_global(scene, library, p) : recognize_global(scene, models, p);
    } catch (const InvalidArgument& e) {
        throw InvalidArgument(opt.scene + ": " + e.what());
    }
    bar.finish();
    const double seconds = total.seconds();

    // A detection's view within its model (a library numbers the views of all its models).
    const auto model_view = [&](const GlobalDetection& d) {
        return from_library
                   ? d.view - library.models()[static_cast<std::size_t>(d.model)].first_view
                   : d.view;
    };
    const auto detection_json = [&](const GlobalDetection& d) {
        nlohmann::ordered_json e;
        e["model"] = d.model_name;
        const auto m = static_cast<std::size_t>(d.model);
        e["model_file"] = from_library ? library.models()[m].source : opt.meshes[m];
        e["cluster"] = d.cluster;
        e["rank"] = d.rank;
        e["T_scene_model"] = pose_json(d.T_scene_model);
        e["score"] = d.score;
        e["inliers"] = d.inliers;
        // From a library: the view within its model, and the library's view index.
        e["view"] = model_view(d);
        if (from_library) e["library_view"] = d.view;
        e["view_row"] = d.view_row;
        e["descriptor_distance"] = d.descriptor_distance;
        e["roll_deg"] = d.roll_deg;
        e["icp_rmse"] = d.icp_rmse;
        if (std::isfinite(d.coverage)) e["coverage"] = d.coverage;
        return e;
    };
    nlohmann::ordered_json j;
    j["pipeline"] = "global";
    j["scene"] = opt.scene;
    j["descriptor"] = opt.descriptor;
    if (from_library) {
        j["library"] = opt.library;
        nlohmann::ordered_json names = nlohmann::json::array();
        for (const LibraryModel& lm : library.models()) names.push_back(lm.name);
        j["models"] = names;
        j["load_seconds"] = load_seconds;
    } else {
        j["meshes"] = opt.meshes;
    }
    j["nn"] = p.nn;
    j["plane_found"] = r.plane_found;
    j["plane"] = {r.plane[0], r.plane[1], r.plane[2], r.plane[3]};
    nlohmann::ordered_json clusters = nlohmann::json::array();
    for (const auto& c : r.clusters) {
        nlohmann::ordered_json e;
        e["points"] = c.indices.size();
        e["centroid"] = {c.centroid.x(), c.centroid.y(), c.centroid.z()};
        e["hypotheses"] = c.hypotheses.size();
        nlohmann::ordered_json best = nlohmann::json::array();
        for (std::size_t k = 0; k < std::min<std::size_t>(c.hypotheses.size(), 5); ++k)
            best.push_back(detection_json(c.hypotheses[k]));
        e["best"] = best;
        clusters.push_back(e);
    }
    j["clusters"] = clusters;
    nlohmann::ordered_json dets = nlohmann::json::array();
    for (const auto& d : r.detections) dets.push_back(detection_json(d));
    j["detections"] = dets;
    j["seconds"] = seconds;
    if (!opt.output.empty()) write_file_atomically(opt.output, j.dump(2) + "\n");
    std::vector<OverlayModel> drawn;
    std::vector<PointCloud> library_clouds;  // kept alive for the overlay
    if (from_library)
        for (const auto& d : r.detections)
            library_clouds.push_back(library.global_model_cloud(static_cast<std::size_t>(d.model)));
    for (std::size_t i = 0; i < r.detections.size(); ++i) {
        const GlobalDetection& d = r.detections[i];
        drawn.push_back({from_library ? library_clouds[i].positions
                                      : models[static_cast<std::size_t>(d.model)].cloud.positions,
                         d.T_scene_model, overlay_color(drawn.size())});
    }
    write_overlay(opt, scene, drawn);
    std::size_t views = 0;
    for (const auto& m : models) views += m.views.size();
    if (from_library) {
        const LibraryGlobalDescriptors& set = *library.find_global(opt.descriptor);
        for (std::size_t v = 0; v < library.view_count(); ++v)
            views += set.view_offsets[v + 1] > set.view_offsets[v] ? 1 : 0;
    }
    say(
        fmt::format("{}: {} training views, {}, {} cluster(s), {} detection(s) ({}, nn {}, {} "
                    "threads, {:.3f} s){}",
                    opt.scene, views, r.plane_found ? "plane found" : "no plane", r.clusters.size(),
                    r.detections.size(), opt.descriptor, p.nn, resolve_threads(opt.threads),
                    seconds, opt.output.empty() ? "" : " -> " + opt.output));
    for (const auto& d : r.detections) {
        const Eigen::Vector3f t = d.T_scene_model.translation();
        say(
            fmt::format("  cluster {}: {} at ({:.4f}, {:.4f}, {:.4f}) m, {} inliers ({:.0f}%), "
                        "view {}, roll {:.0f} deg",
                        d.cluster, d.model_name, t.x(), t.y(), t.z(), d.inliers, 100.0 * d.score,
                        model_view(d), d.roll_deg));
    }
}

void run_recognize(RecognizeOptions& opt) {
    if (opt.pipeline == "global") {
        run_recognize_global(opt);
        return;
    }
    Stopwatch total;
    LocalPipelineParams& p = opt.params;
    if (opt.descriptor.empty()) opt.descriptor = "shot";
    try {
        p.descriptor = local_descriptor_from_string(opt.descriptor);
    } catch (const InvalidArgument&) {
        throw InvalidArgument(
            "recognize: the local pipeline takes shot, fpfh, usc, 3dsc, spin or rops, not '" +
            opt.descriptor + "'");
    }
    p.keypoints = local_keypoints_from_string(opt.keypoints);
    // SHOT's default threshold is a squared distance between unit vectors; the others match
    // their nearest neighbour without one (the paper's local pipeline) unless it is given.
    if (p.descriptor != LocalDescriptor::kShot && opt.match_threshold->count() == 0)
        p.match_threshold = std::numeric_limits<float>::infinity();
    p.grouping =
        opt.grouping == "gc" ? GroupingMethod::kGeometricConsistency : GroupingMethod::kHough3d;
    p.verify = !opt.no_verify;
    p.threads = opt.threads;
    p.matching.matcher = opt.matcher == "faiss-flat"   ? DescriptorMatcher::kFaissFlat
                         : opt.matcher == "faiss-hnsw" ? DescriptorMatcher::kFaissHnsw
                                                       : DescriptorMatcher::kExact;
    if (p.matching.matcher != DescriptorMatcher::kExact && !faiss_available()) {
        throw InvalidArgument("--matcher " + opt.matcher +
                              ": this pointkit was built without FAISS (libfaiss-dev)");
    }
    ProgressBar bar;
    const auto cb = bar.callback();
    p.progress = &cb;
    if (!opt.library.empty()) {
        run_recognize_library(opt, bar);
        return;
    }
    std::vector<LocalModel> models;
    for (const auto& path : opt.models) {
        const PointCloud cloud = read_point_cloud(path);
        if (cloud.empty()) throw InvalidArgument(path + ": the model has no points");
        models.push_back(
            prepare_local_model(cloud, std::filesystem::path(path).stem().string(), p));
    }
    // Meshes are trained on the fly: one model per rendered view, all named after the file.
    std::vector<std::string> files = opt.models;
    for (const auto& path : opt.meshes) {
        LocalTrainingParams tp;
        tp.views.level = opt.views_level;
        tp.pipeline = p;
        for (auto& m :
             train_local_models(read_mesh(path), std::filesystem::path(path).stem().string(), tp)) {
            models.push_back(std::move(m));
            files.push_back(path);
        }
    }
    if (models.empty())
        throw InvalidArgument("recognize: give at least one --model or --mesh, or --library");
    const PointCloud scene = read_point_cloud(opt.scene);
    if (scene.empty()) throw InvalidArgument(opt.scene + ": the scene has no points");
    const LocalPipelineResult r = recognize_local(scene, models, p);
    bar.finish();
    const double seconds = total.seconds();

    nlohmann::ordered_json j;
    j["pipeline"] = opt.pipeline;
    j["scene"] = opt.scene;
    j["descriptor"] = opt.descriptor;
    j["grouping"] = opt.grouping;
    j["matcher"] = opt.matcher;
    j["models"] = opt.models;
    j["meshes"] = opt.meshes;
    j["scene_keypoints"] = r.scene_keypoints;
    j["correspondences"] = r.correspondences;
    j["hypotheses"] = r.hypotheses.size();
    j["dropped_hypotheses"] = r.dropped_hypotheses;
    j["consensus_cut"] = r.consensus_cut;
    nlohmann::ordered_json dets = nlohmann::json::array();
    for (const auto& d : r.detections) {
        nlohmann::ordered_json e;
        e["model"] = d.model_name;
        e["model_file"] = files[static_cast<std::size_t>(d.model)];
        e["T_scene_model"] = pose_json(d.T_scene_model);
        e["score"] = d.score;
        e["inliers"] = d.inliers;
        e["visible"] = d.visible;
        e["correspondences"] = d.correspondences;
        e["icp_rmse"] = d.icp_rmse;
        dets.push_back(e);
    }
    j["detections"] = dets;
    j["seconds"] = seconds;
    if (!opt.output.empty()) write_file_atomically(opt.output, j.dump(2) + "\n");
    // A cloud model as given; a mesh model as all its rendered views (one model per view).
    std::vector<std::vector<Eigen::Vector3f>> model_points(models.size());
    std::vector<OverlayModel> drawn;
    for (const auto& d : r.detections) {
        const auto m = static_cast<std::size_t>(d.model);
        if (model_points[m].empty()) {
            for (std::size_t i = 0; i < models.size(); ++i)
                if (files[i] == files[m])
                    model_points[m].insert(model_points[m].end(), models[i].cloud.positions.begin(),
                                           models[i].cloud.positions.end());
        }
        drawn.push_back({model_points[m], d.T_scene_model, overlay_color(drawn.size())});
    }
    write_overlay(opt, scene, drawn);
    say(fmt::format(
        "{}: {} scene key points, {} hypotheses, {} detection(s) ({} grouping, {} "
        "threads, {:.3f} s){}",
        opt.scene, r.scene_keypoints, r.hypotheses.size(), r.detections.size(), opt.grouping,
        resolve_threads(opt.threads), seconds, opt.output.empty() ? "" : " -> " + opt.output));
    for (const auto& d : r.detections) {
        const Eigen::Vector3f t = d.T_scene_model.translation();
        say(fmt::format(
            "  {} at ({:.4f}, {:.4f}, {:.4f}) m, score {:.1f}, {} / {} visible "
            "points inliers, {} correspondences",
            d.model_name, t.x(), t.y(), t.z(), d.score, d.inliers, d.visible, d.correspondences));
    }
}

void add_recognize_command(CLI::App& app) {
    auto opt = std::make_shared<RecognizeOptions>();
    auto* sub = app.add_subcommand(
        "recognize",
        "Find models in a scene and their 6-DoF poses (local pipeline: SHOT, Hough voting or "
        "geometric consistency, RANSAC, ICP, hypothesis verification; global pipeline: tabletop "
        "clusters, VFH/CVFH/OUR-CVFH/ESF/GRSD/global PFH, CRH roll, ICP) and write the "
        "detections as JSON");
    sub->add_option("scene", opt->scene, "Scene cloud (.pcd, .ply), e.g. a Kinect frame")
        ->required()
        ->check(CLI::ExistingFile);
    sub->add_option("-m,--model", opt->models, "Model cloud (.pcd, .ply); repeat for several")
        ->allow_extra_args(false)
        ->check(CLI::ExistingFile);
    sub->add_option("--mesh", opt->meshes,
                    "Model mesh (.ply, .off, .obj, .stl), trained from views rendered on a "
                    "view sphere (see --views-level); repeat for several")
        ->allow_extra_args(false)
        ->check(CLI::ExistingFile);
    sub->add_option("--library", opt->library,
                    "Model library (.pkdb, see 'pointkit train'): its views and training "
                    "parameters replace --model/--mesh; model-side options given must match it")
        ->check(CLI::ExistingFile);
    sub->add_option("--views-level", opt->views_level,
                    "View sphere subdivisions for --mesh: 20 * 4^level views (default 1: 80)")
        ->check(CLI::Range(0, 3));
    sub->add_option("-o,--output", opt->output, "Detections (JSON, T_scene_model per detection)");
    sub->add_option("--overlay", opt->overlay,
                    "PNG image of the scene with each detected model drawn at its pose (organized "
                    "scenes pixel for pixel, else framed from the sensor)");
    sub->add_option("--pipeline", opt->pipeline,
                    "local (default: key points + SHOT) | global (tabletop clusters + a global "
                    "descriptor per cluster; needs --mesh or a --library trained with --global)")
        ->check(CLI::IsMember({"local", "global"}));
    sub->add_option("--descriptor", opt->descriptor,
                    "Local pipeline: shot (default) | fpfh | usc | 3dsc | spin (spin image) | rops "
                    "(on a mesh of the cloud: its pixel grid when organized); global pipeline: "
                    "vfh (default) | cvfh | ourcvfh | esf | grsd | gpfh")
        ->check(CLI::IsMember({"shot", "fpfh", "usc", "3dsc", "spin", "rops", "vfh", "cvfh",
                               "ourcvfh", "esf", "grsd", "gpfh"}));
    GlobalPipelineParams& g = opt->global;
    sub->add_option("--nn", g.nn,
                    "Global pipeline: nearest training views per cluster (default 10)")
        ->check(CLI::Range(1, 10000));
    sub->add_option("--min-score", g.min_score,
                    "Global pipeline: min fraction of cluster points within --inlier-threshold of "
                    "the placed model for a detection (default 0.5)")
        ->check(CLI::Range(0.0, 1.0));
    sub->add_option("--min-coverage", g.min_coverage,
                    "Global pipeline: min fraction of the placed model's sensor-facing points "
                    "with a cluster point within --inlier-threshold for a detection")
        ->check(CLI::Range(0.0, 1.0));
    opt->global_side.push_back(
        sub->add_option("--resolution", g.description.resolution,
                        "Global pipeline: voxel grid of views and clusters [m] (default 0.005; "
                        "--library: the library's)")
            ->check(CLI::NonNegativeNumber));
    opt->global_side.push_back(sub->add_option("--normal-radius", g.description.normal_radius,
                                               "Global pipeline: normal radius [m] (default "
                                               "0.02; --library: the library's)")
                                   ->check(CLI::PositiveNumber));
    sub->add_option("--plane-threshold", g.segmentation.plane_threshold,
                    "Global pipeline: table plane RANSAC distance [m] (default 0.01)")
        ->check(CLI::PositiveNumber);
    sub->add_option("--cluster-tolerance", g.segmentation.cluster_tolerance,
                    "Global pipeline: Euclidean clustering distance [m] (default 0.015)")
        ->check(CLI::PositiveNumber);
    sub->add_option("--grouping", opt->grouping,
                    "hough (Hough 3D voting with BOARD frames, default) | gc (geometric "
                    "consistency)")
        ->check(CLI::IsMember({"hough", "gc"}));
    LocalPipelineParams& p = opt->params;
    opt->model_side.push_back(
        sub->add_option("--normals-k", p.normal_k, "Neighbours for normals (default 10)")
            ->check(CLI::Range(3, 10000)));
    opt->model_side.push_back(
        sub->add_option("--model-keypoints", p.model_keypoint_radius,
                        "Model key point voxel [m] (uniform sampling, default 0.01)")
            ->check(CLI::PositiveNumber));
    sub->add_option("--keypoints", opt->keypoints,
                    "Local pipeline: key points of models and scene: uniform (voxel of "
                    "--model-keypoints / --scene-keypoints, default) | iss (ISS 3D, those radii "
                    "as non-maximum radius, 1.5 times them as salient radius)")
        ->check(CLI::IsMember({"uniform", "iss"}));
    sub->add_option("--scene-keypoints", p.scene_keypoint_radius,
                    "Scene key point voxel [m] (default 0.03)")
        ->check(CLI::PositiveNumber);
    opt->model_side.push_back(sub->add_option("--descriptor-radius", p.descriptor_radius,
                                              "Descriptor support radius [m] (default 0.02)")
                                  ->check(CLI::PositiveNumber));
    sub->add_option("--matcher", opt->matcher,
                    "Descriptor matching: exact (brute force through GEMM, default) | faiss-flat "
                    "(FAISS IndexFlatL2) | faiss-hnsw (FAISS HNSW, approximate); FAISS ones need "
                    "a build with FAISS")
        ->check(CLI::IsMember({"exact", "faiss-flat", "faiss-hnsw"}));
    sub->add_option("--hnsw-ef", p.matching.hnsw_ef_search,
                    "HNSW search candidate list (faiss-hnsw; default 64, larger = better recall)")
        ->check(CLI::Range(1, 100000));
    opt->match_threshold =
        sub->add_option("--match-threshold", p.match_threshold,
                        "Max squared descriptor distance of a correspondence (default 0.25 for "
                        "shot, none for the others)")
            ->check(CLI::PositiveNumber);
    opt->model_side.push_back(
        sub->add_option("--lrf-radius", p.lrf_radius, "BOARD frame radius [m] (default 0.015)")
            ->check(CLI::PositiveNumber));
    sub->add_option("--bin-size", p.hough.bin_size, "Hough bin size [m] (default 0.01)")
        ->check(CLI::PositiveNumber);
    sub->add_option("--hough-threshold", p.hough.threshold, "Min Hough votes (default 5)");
    sub->add_option("--gc-size", p.consistency.consensus_size,
                    "Geometric consistency size [m] (default 0.01)")
        ->check(CLI::PositiveNumber);
    sub->add_option("--gc-threshold", p.consistency.threshold,
                    "A consistent group needs more than this many correspondences (default 5)")
        ->check(CLI::NonNegativeNumber);
    sub->add_option("--icp-iterations", p.icp_iterations, "ICP iterations (0 = off, default 30)")
        ->check(CLI::NonNegativeNumber);
    sub->add_option(
           "--inlier-threshold", p.verification.inlier_threshold,
           "Verification inlier distance; global: re-ranking inlier distance [m] (default 0.005)")
        ->check(CLI::PositiveNumber);
    sub->add_option("--max-hypotheses", p.max_hypotheses,
                    "Local: refine and verify only the K hypotheses with the largest consensus "
                    "sets (ties at the cut kept; 0 = all, the default)")
        ->check(CLI::NonNegativeNumber);
    sub->add_flag("--no-verify", opt->no_verify,
                  "Report every hypothesis (no hypothesis verification)");
    sub->add_option("-j,--threads", opt->threads, "Threads (0 = all cores)")
        ->check(CLI::NonNegativeNumber);
    sub->callback([opt] { run_recognize(*opt); });
}

const CommandRegistration kRegistration{85, &add_recognize_command};

}  // namespace

}  // namespace pointkit::cli
