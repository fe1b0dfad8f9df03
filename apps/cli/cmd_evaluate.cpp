// SPDX-License-Identifier: BSD-3-Clause
// pointkit evaluate SET.json --pipeline local|global [--descriptor ...] -o report.json
// [--plots PREFIX]: runs a recognition pipeline over a scene set with ground truth (see
// pointkit/recognition/scene_set.hpp) and reports the measures of Aldoma et al., IEEE RAM 2012:
// recognition rate, ROC points, accumulated recognition rate by rank (global), pose RMSE of the
// correct detections, time per stage; ROC and rank curves as PNG and SVG.
// pointkit evaluate --make-scenes DIR --mesh a.off --mesh b.ply ...: renders the two tabletop
// sets (separated, occluded) with their ground truth into DIR.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <numeric>
#include <optional>
#include <string>
#include <vector>

#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include "cli_common.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/io/atomic_file.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/recognition/evaluation.hpp"
#include "pointkit/recognition/global_pipeline.hpp"
#include "pointkit/recognition/local_pipeline.hpp"
#include "pointkit/recognition/model_library.hpp"
#include "pointkit/recognition/scene_set.hpp"
#include "pointkit/recognition/training.hpp"
#include "pointkit/viz/line_plot.hpp"

namespace pointkit::cli {

namespace {

/// evaluate's default cap of the local pipeline's hypotheses per scene is automatic: with K per
/// scene the exact part of the ROC reaches at least (K - the most objects in a scene) / scenes
/// false positives per scene (the scene with the largest cut alone holds at least K hypotheses
/// at it, at most that many of them true), so K = ceil(F * scenes) + the most objects in a scene
/// covers F false positives per scene: F = --roc-fp-max, or 20 without it.
constexpr double kDefaultExactFalsePositivesPerScene = 20.0;
constexpr int kAutomaticMaxHypotheses = -1;

struct EvaluateOptions {
    std::string set;
    std::string make_scenes;
    std::vector<std::string> meshes;
    TabletopSceneSetParams scene_params;
    bool no_noise = false;
    std::string pipeline = "local";
    std::string descriptor;
    int views_level = 1;
    std::string grouping = "gc";
    std::string keypoints = "uniform";
    bool no_verify = false;
    LocalPipelineParams local;
    float match_threshold = std::numeric_limits<float>::quiet_NaN();  ///< NaN = by descriptor
    GlobalPipelineParams global;
    EvaluationParams tolerances;
    std::string library;  ///< a model library instead of training
    std::string output;
    std::string plots;
    std::vector<std::string> compare;
    double roc_fp_max = 0.0;  ///< x range of the ROC plots; 0 = the data's
    /// Local: hypotheses per scene refined (LocalPipelineParams::max_hypotheses); 0 = all;
    /// kAutomaticMaxHypotheses = from the set (see kDefaultExactFalsePositivesPerScene).
    int max_hypotheses = kAutomaticMaxHypotheses;
    int threads = 0;
};

nlohmann::ordered_json pose_json(const Isometry3f& T) {
    nlohmann::ordered_json m = nlohmann::json::array();
    for (int r = 0; r < 4; ++r) m.push_back({T(r, 0), T(r, 1), T(r, 2), T(r, 3)});
    return m;
}

std::string read_text_file(const std::string& file) {
    std::FILE* f = std::fopen(file.c_str(), "rb");
    if (f == nullptr) throw IoError(file + ": cannot open");
    std::string text;
    char buf[1 << 16];
    std::size_t n = 0;
    while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) text.append(buf, n);
    std::fclose(f);
    return text;
}

/// NaN and infinities as JSON null.
nlohmann::ordered_json number(double v) {
    if (!std::isfinite(v)) return nullptr;
    return v;
}

void run_make_scenes(const EvaluateOptions& opt) {
    if (!opt.set.empty())
        throw InvalidArgument("evaluate: --make-scenes writes a scene set; give no SET file");
    if (opt.meshes.empty())
        throw InvalidArgument("evaluate --make-scenes: give at least one --mesh");
    std::vector<Mesh> meshes;
    std::vector<std::string> names;
    for (const auto& path : opt.meshes) {
        meshes.push_back(read_mesh(path));
        if (meshes.back().empty()) throw InvalidArgument(path + ": the mesh has no triangles");
        names.push_back(std::filesystem::path(path).stem().string());
    }
    TabletopSceneSetParams p = opt.scene_params;
    p.camera.noise = !opt.no_noise;
    Stopwatch watch;
    const TabletopSceneSetFiles files = make_tabletop_scene_sets(opt.make_scenes, meshes, names, p);
    say(fmt::format("{} models, {} scenes x 2 sets of {} objects ({:.1f} s) -> {}, {}",
                    meshes.size(), p.scenes, p.objects, watch.seconds(), files.separated.string(),
                    files.occluded.string()));
}

/// The axes of a ROC plot: true-positive rate against false positives per scene, up to the
/// largest `fp_max` (1 when there is none).
LinePlotParams roc_plot_params(const std::string& title, double fp_max) {
    return {.title = title,
            .x_label = "false positives per scene",
            .y_label = "true positive rate (recognition rate)",
            .x_min = 0.0,
            .x_max = fp_max > 0.0 ? fp_max : 1.0,
            .y_min = 0.0,
            .y_max = 1.0};
}

/// The right end of a rank axis that starts at 1 and shows `ranks` ranks: 1 + a multiple of 4,
/// so the grid lines (quarters of the range) fall on whole ranks.
double rank_axis_max(std::size_t ranks) {
    const std::size_t steps = std::max<std::size_t>(1, (std::max<std::size_t>(ranks, 2) + 2) / 4);
    return 1.0 + 4.0 * static_cast<double>(steps);
}

/// Curves of the report as PNG and SVG next to PREFIX: PREFIX_roc.{png,svg} and, with ranked
/// hypotheses, PREFIX_rank.{png,svg}.
std::vector<std::string> write_plots(const std::string& prefix, const EvaluationResult& r,
                                     const std::vector<double>& descriptor_rank_rate,
                                     const std::string& label, double roc_fp_max) {
    std::vector<std::string> written;
    const auto emit = [&](const std::string& name, const std::vector<LineSeries>& series,
                          const LinePlotParams& params) {
        const std::string png = prefix + "_" + name + ".png", svg = prefix + "_" + name + ".svg";
        write_file_atomically(png, plot_lines_png(series, params));
        write_file_atomically(svg, plot_lines_svg(series, params));
        written.push_back(png);
        written.push_back(svg);
    };
    LineSeries roc{.label = label, .x = {}, .y = {}, .markers = true};
    for (const RocPoint& p : r.roc) {
        roc.x.push_back(p.false_positives_per_scene);
        roc.y.push_back(p.true_positive_rate);
    }
    const double fp_max = roc_fp_max > 0.0 ? roc_fp_max
                          : roc.x.empty()  ? 0.0
                                           : *std::max_element(roc.x.begin(), roc.x.end());
    emit("roc", {roc},
         roc_plot_params("ROC: " + label + " (" + std::to_string(r.scenes) + " scenes, " +
                             std::to_string(r.objects) + " objects)",
                         fp_max));
    if (!r.accumulated_rank_rate.empty()) {
        const auto curve = [](const std::string& name, const std::vector<double>& rate) {
            LineSeries s{.label = name, .x = {}, .y = {}, .markers = true};
            for (std::size_t k = 0; k < rate.size(); ++k) {
                s.x.push_back(static_cast<double>(k + 1));
                s.y.push_back(rate[k]);
            }
            return s;
        };
        std::vector<LineSeries> curves{
            curve(label + ", descriptor rank", descriptor_rank_rate),
            curve(label + ", after re-ranking", r.accumulated_rank_rate)};
        if (descriptor_rank_rate.empty()) curves.erase(curves.begin());
        emit("rank", curves,
             {.title = "Accumulated recognition rate: " + label,
              .x_label = "rank",
              .y_label = "recognition rate",
              .x_min = 1.0,
              .x_max = rank_axis_max(
                  std::max(r.accumulated_rank_rate.size(), descriptor_rank_rate.size())),
              .y_min = 0.0,
              .y_max = 1.0});
    }
    return written;
}

/// Reads the curves of evaluate reports into one ROC and one rank plot.
void run_compare(const EvaluateOptions& opt) {
    if (opt.plots.empty()) throw InvalidArgument("evaluate --compare: give --plots PREFIX");
    if (!opt.set.empty())
        throw InvalidArgument("evaluate --compare: give reports, not a scene set");
    std::vector<LineSeries> roc, rank;
    std::string set_name;
    double fp_max = 0.0;
    std::size_t ranks = 0;
    for (const std::string& file : opt.compare) {
        nlohmann::json j;
        try {
            j = nlohmann::json::parse(read_text_file(file));
            const std::string label =
                j.at("pipeline").get<std::string>() + " " + j.at("descriptor").get<std::string>();
            if (set_name.empty()) set_name = j.value("set_name", std::string());
            LineSeries r{.label = label, .x = {}, .y = {}, .markers = true};
            for (const auto& p : j.at("roc")) {
                r.x.push_back(p.at("false_positives_per_scene").get<double>());
                r.y.push_back(p.at("true_positive_rate").get<double>());
                fp_max = std::max(fp_max, r.x.back());
            }
            roc.push_back(std::move(r));
            // The paper's curve (by descriptor distance) when the report has it, else the
            // re-ranked one (reports of older binaries); the legend says which.
            const bool by_descriptor = j.contains("accumulated_recognition_rate_by_descriptor") &&
                                       !j.at("accumulated_recognition_rate_by_descriptor").empty();
            const auto& a = by_descriptor ? j.at("accumulated_recognition_rate_by_descriptor")
                                          : j.at("accumulated_recognition_rate");
            if (!a.empty()) {
                LineSeries k{
                    .label = label + (by_descriptor ? ", descriptor rank" : ", after re-ranking"),
                    .x = {},
                    .y = {},
                    .markers = true};
                for (std::size_t i = 0; i < a.size(); ++i) {
                    k.x.push_back(static_cast<double>(i + 1));
                    k.y.push_back(a[i].get<double>());
                }
                ranks = std::max(ranks, a.size());
                rank.push_back(std::move(k));
            }
        } catch (const nlohmann::json::exception& e) {
            throw IoError(file + ": not a pointkit evaluate report (" + e.what() + ")");
        }
    }
    const std::string title = set_name.empty() ? std::string() : " (" + set_name + ")";
    const auto emit = [&](const std::string& name, const std::vector<LineSeries>& series,
                          const LinePlotParams& params) {
        const std::string png = opt.plots + "_" + name + ".png",
                          svg = opt.plots + "_" + name + ".svg";
        write_file_atomically(png, plot_lines_png(series, params));
        write_file_atomically(svg, plot_lines_svg(series, params));
        say("  plot -> " + png);
        say("  plot -> " + svg);
    };
    emit("roc", roc,
         roc_plot_params("ROC" + title, opt.roc_fp_max > 0.0 ? opt.roc_fp_max : fp_max));
    if (!rank.empty()) {
        emit("rank", rank,
             {.title = "Accumulated recognition rate" + title,
              .x_label = "rank",
              .y_label = "recognition rate",
              .x_min = 1.0,
              .x_max = rank_axis_max(ranks),
              .y_min = 0.0,
              .y_max = 1.0});
    }
}

void run_evaluate(EvaluateOptions& opt) {
    if (!opt.make_scenes.empty()) {
        run_make_scenes(opt);
        return;
    }
    if (!opt.compare.empty()) {
        run_compare(opt);
        return;
    }
    if (opt.set.empty())
        throw InvalidArgument("evaluate: give a scene set file (or --make-scenes)");
    const bool global = opt.pipeline == "global";
    if (opt.descriptor.empty()) opt.descriptor = global ? "vfh" : "shot";
    const bool local_descriptor = opt.descriptor == "shot" || opt.descriptor == "fpfh" ||
                                  opt.descriptor == "usc" || opt.descriptor == "3dsc" ||
                                  opt.descriptor == "spin" || opt.descriptor == "rops";
    if (!global && !local_descriptor) {
        throw InvalidArgument(
            "evaluate: the local pipeline takes shot, fpfh, usc, 3dsc, spin or rops, not '" +
            opt.descriptor + "'");
    }
    if (global && local_descriptor) {
        throw InvalidArgument("evaluate: the global pipeline needs a global descriptor, not " +
                              opt.descriptor);
    }
    if (!opt.meshes.empty())
        throw InvalidArgument(
            "evaluate: the models come from the scene set; --mesh is for --make-scenes");
    Stopwatch total;
    const SceneSet set = read_scene_set(opt.set);
    if (set.scenes.empty()) throw InvalidArgument(opt.set + ": the scene set has no scenes");
    // Fail before the training when a file is missing.
    for (const SceneSetModel& m : set.models)
        if (!std::filesystem::is_regular_file(m.mesh))
            throw IoError(m.mesh.string() + ": cannot open (model '" + m.name + "' of " + opt.set +
                          ")");
    for (const SceneSetScene& s : set.scenes)
        if (!std::filesystem::is_regular_file(s.cloud))
            throw IoError(s.cloud.string() + ": cannot open (a scene of " + opt.set + ")");

    // Models: the set's meshes, trained once.
    ProgressBar bar;
    const auto cb = bar.callback();
    LocalPipelineParams& lp = opt.local;
    lp.grouping =
        opt.grouping == "hough" ? GroupingMethod::kHough3d : GroupingMethod::kGeometricConsistency;
    lp.verify = !opt.no_verify;
    if (opt.max_hypotheses == kAutomaticMaxHypotheses) {
        std::size_t most = 0;
        for (const SceneSetScene& s : set.scenes) most = std::max(most, s.objects.size());
        const double fp =
            opt.roc_fp_max > 0.0 ? opt.roc_fp_max : kDefaultExactFalsePositivesPerScene;
        lp.max_hypotheses =
            static_cast<int>(std::min(1e9, std::ceil(fp * static_cast<double>(set.scenes.size())) +
                                               static_cast<double>(most)));
    } else {
        lp.max_hypotheses = opt.max_hypotheses;
    }
    lp.threads = opt.threads;
    if (!global) {
        lp.descriptor = local_descriptor_from_string(opt.descriptor);
        lp.keypoints = local_keypoints_from_string(opt.keypoints);
        // SHOT's threshold is a squared distance between unit vectors; the others match their
        // nearest neighbour without a threshold (the paper's local pipeline) unless given.
        if (std::isnan(opt.match_threshold)) {
            lp.match_threshold = lp.descriptor == LocalDescriptor::kShot
                                     ? LocalPipelineParams{}.match_threshold
                                     : std::numeric_limits<float>::infinity();
        } else {
            lp.match_threshold = opt.match_threshold;
        }
    }
    GlobalPipelineParams& gp = opt.global;
    if (global) gp.descriptor = global_descriptor_from_string(opt.descriptor);
    gp.threads = opt.threads;
    const float min_score = gp.min_score;
    gp.min_score = 0.0f;  // every cluster's best hypothesis: the ROC spans the inlier fraction
    std::vector<EvaluationModel> eval_models;
    std::vector<LocalModel> local_models;
    std::vector<GlobalModel> global_models;
    Stopwatch training;
    // A model library (pointkit train) instead of training: the set's models by name, with the
    // library's model-side parameters (given ones must match).
    std::optional<ModelLibrary> library;
    if (!opt.library.empty()) {
        library = load_model_library(opt.library);
        for (const SceneSetModel& m : set.models) {
            const auto& lm = library->models();
            if (std::none_of(lm.begin(), lm.end(),
                             [&](const LibraryModel& x) { return x.name == m.name; }))
                throw IoError(opt.library + ": has no model '" + m.name + "' (a model of " +
                              opt.set + ")");
        }
        if (global) {
            gp = with_library_params(*library, gp);
            check_library_compatible(*library, gp);
        } else {
            lp = with_library_params(*library, lp);
            check_library_compatible(*library, lp);
        }
    }
    for (const SceneSetModel& m : set.models) {
        const std::string file = m.mesh.string();
        const Mesh mesh = read_mesh(m.mesh);
        if (mesh.empty()) throw InvalidArgument(file + ": the mesh has no triangles");
        eval_models.push_back({m.name, mesh.vertices});
        if (library) continue;  // the mesh only for the pose RMSE
        try {
            if (global) {
                GlobalTrainingParams tp;
                tp.views.level = opt.views_level;
                tp.descriptors = {gp.descriptor};
                tp.description = gp.description;
                tp.threads = opt.threads;
                tp.progress = &cb;
                global_models.push_back(train_global_models(mesh, m.name, tp));
            } else {
                LocalTrainingParams tp;
                tp.views.level = opt.views_level;
                tp.pipeline = lp;
                tp.pipeline.progress = nullptr;
                tp.progress = &cb;
                for (auto& v : train_local_models(mesh, m.name, tp))
                    local_models.push_back(std::move(v));
            }
        } catch (const InvalidArgument& e) {
            throw InvalidArgument(file + ": " + e.what());
        }
    }
    const double training_seconds = training.seconds();

    // Scenes.
    std::vector<SceneEvaluationInput> inputs;
    std::vector<std::size_t> hypotheses;
    std::vector<std::size_t> dropped(set.scenes.size(), 0);         // local: unrefined (the cap)
    std::vector<int> cuts(set.scenes.size(), 0);                    // local: consensus_cut
    std::vector<std::vector<double>> coverages(set.scenes.size());  // global: per detection
    std::vector<std::vector<EvaluationCandidate>> descriptor_ranked(set.scenes.size());
    for (std::size_t si = 0; si < set.scenes.size(); ++si) {
        const SceneSetScene& s = set.scenes[si];
        const std::string file = s.cloud.string();
        StageTimer timer;
        timer.begin("load scene");
        const PointCloud scene = read_point_cloud(s.cloud);
        if (scene.empty()) throw InvalidArgument(file + ": the scene has no points");
        const ProgressCallback stages = timer.callback();
        const ProgressCallback both = [&](double f, std::string_view stage) {
            (void)stages(f, stage);
            return cb(f, stage);
        };
        SceneEvaluationInput in;
        for (const SceneSetObject& o : s.objects) in.truth.push_back({o.model, o.T_scene_model});
        try {
            if (global) {
                gp.progress = &both;
                const GlobalPipelineResult r = library ? recognize_global(scene, *library, gp)
                                                       : recognize_global(scene, global_models, gp);
                std::size_t n = 0;
                for (const GlobalCluster& c : r.clusters) {
                    n += c.hypotheses.size();
                    for (const GlobalDetection& h : c.hypotheses)
                        in.ranked.push_back(
                            {h.model_name, h.T_scene_model, h.score, h.cluster, h.rank});
                    // The paper's ranks: the k-th nearest training row in descriptor space (its
                    // CRH rolls share the rank), each hypothesis with its pose after ICP.
                    std::vector<const GlobalDetection*> by_distance;
                    for (const GlobalDetection& h : c.hypotheses) by_distance.push_back(&h);
                    std::stable_sort(by_distance.begin(), by_distance.end(),
                                     [](const GlobalDetection* a, const GlobalDetection* b) {
                                         // Equal distances: keep each match's rolls together.
                                         if (a->descriptor_distance != b->descriptor_distance)
                                             return a->descriptor_distance < b->descriptor_distance;
                                         if (a->model != b->model) return a->model < b->model;
                                         if (a->view != b->view) return a->view < b->view;
                                         return a->view_row < b->view_row;
                                     });
                    int rank = -1;
                    const GlobalDetection* prev = nullptr;
                    for (const GlobalDetection* h : by_distance) {
                        if (prev == nullptr || h->model != prev->model || h->view != prev->view ||
                            h->view_row != prev->view_row)
                            ++rank;
                        prev = h;
                        descriptor_ranked[si].push_back(
                            {h->model_name, h->T_scene_model, h->score, h->cluster, rank});
                    }
                }
                for (const GlobalDetection& d : r.detections) {
                    in.detections.push_back({d.model_name, d.T_scene_model, d.score, d.cluster, 0});
                    coverages[si].push_back(d.coverage);
                }
                hypotheses.push_back(n);
            } else {
                lp.progress = &both;
                const LocalPipelineResult r = library ? recognize_local(scene, *library, lp)
                                                      : recognize_local(scene, local_models, lp);
                // The ROC threshold: the consensus set (the group's RANSAC inliers).
                for (const Detection& d : r.detections)
                    in.detections.push_back(
                        {d.model_name, d.T_scene_model, static_cast<double>(d.correspondences)});
                hypotheses.push_back(r.hypotheses.size());
                dropped[si] = r.dropped_hypotheses;
                cuts[si] = r.consensus_cut;
            }
        } catch (const InvalidArgument& e) {
            throw InvalidArgument(file + ": " + e.what());
        }
        in.stages = timer.finish();
        inputs.push_back(std::move(in));
    }
    bar.finish();
    EvaluationResult r = evaluate_recognition(inputs, eval_models, opt.tolerances);
    // The cap drops hypotheses below each scene's cut unrefined: the ROC is exact at every
    // threshold at or above the largest cut (all hypotheses there were kept in every scene);
    // the points below it are left out.
    const int exact_cut = *std::max_element(cuts.begin(), cuts.end());
    std::size_t roc_cut_points = 0;
    if (exact_cut > 0) {
        const std::size_t before = r.roc.size();
        std::erase_if(r.roc, [exact_cut](const RocPoint& p) {
            return std::isfinite(p.threshold) && p.threshold < static_cast<double>(exact_cut);
        });
        roc_cut_points = before - r.roc.size();
    }
    // The rank curve by descriptor distance (global): the same scenes with the other ranking.
    std::vector<double> descriptor_rank_rate;
    if (global) {
        std::vector<SceneEvaluationInput> by_descriptor = inputs;
        for (std::size_t si = 0; si < by_descriptor.size(); ++si)
            by_descriptor[si].ranked = descriptor_ranked[si];
        descriptor_rank_rate =
            evaluate_recognition(by_descriptor, eval_models, opt.tolerances).accumulated_rank_rate;
    }
    const double seconds = total.seconds();

    // The global pipeline's own operating point: detections need min_score.
    const RocPoint* at_min = nullptr;
    if (global) {
        for (const RocPoint& p : r.roc)
            if (p.threshold >= static_cast<double>(min_score)) at_min = &p;
    }

    nlohmann::ordered_json j;
    j["set"] = opt.set;
    j["set_name"] = set.name;
    j["pipeline"] = opt.pipeline;
    j["descriptor"] = opt.descriptor;
    nlohmann::ordered_json params;
    if (library) params["library"] = opt.library;
    params["views_level"] = opt.views_level;
    if (global) {
        params["nn"] = gp.nn;
        params["resolution"] = gp.description.resolution;
        params["normal_radius"] = gp.description.normal_radius;
        params["inlier_threshold"] = gp.inlier_threshold;
        params["min_score"] = min_score;
        params["min_coverage"] = gp.min_coverage;
        params["roc_score"] = "inlier fraction of each cluster's best hypothesis";
    } else {
        params["grouping"] = opt.grouping;
        params["match_threshold"] = number(static_cast<double>(lp.match_threshold));
        params["verify"] = lp.verify;
        params["keypoints"] = to_string(lp.keypoints);
        params["model_keypoint_radius"] = lp.model_keypoint_radius;
        params["scene_keypoint_radius"] = lp.scene_keypoint_radius;
        params["descriptor_radius"] = lp.descriptor_radius;
        params["lrf_radius"] = lp.lrf_radius;
        params["gc_size"] = lp.consistency.consensus_size;
        params["gc_threshold"] = lp.consistency.threshold;
        params["hough_bin"] = lp.hough.bin_size;
        params["hough_threshold"] = lp.hough.threshold;
        params["roc_score"] = "consensus set size (group correspondences) of each detection";
        params["max_hypotheses"] = lp.max_hypotheses;
    }
    params["threads"] = resolve_threads(opt.threads);
    j["parameters"] = params;
    j["tolerances"] = {{"max_translation", opt.tolerances.max_translation},
                       {"max_rotation_deg", opt.tolerances.max_rotation_deg}};
    j["scenes"] = r.scenes;
    j["objects"] = r.objects;
    j["detections"] = r.detections;
    j["true_positives"] = r.true_positives;
    j["false_positives"] = r.false_positives;
    j["recognition_rate"] = r.recognition_rate;
    if (at_min != nullptr) {
        j["at_min_score"] = {{"min_score", min_score},
                             {"true_positives", at_min->true_positives},
                             {"false_positives", at_min->false_positives},
                             {"recognition_rate", at_min->true_positive_rate}};
    }
    j["mean_pose_rmse"] = r.mean_pose_rmse;
    j["max_pose_rmse"] = r.max_pose_rmse;
    j["mean_translation_error"] = r.mean_translation_error;
    j["mean_rotation_error_deg"] = r.mean_rotation_error_deg;
    nlohmann::ordered_json roc = nlohmann::json::array();
    for (const RocPoint& p : r.roc) {
        nlohmann::ordered_json e;
        e["threshold"] = number(p.threshold);
        e["true_positives"] = p.true_positives;
        e["false_positives"] = p.false_positives;
        e["true_positive_rate"] = p.true_positive_rate;
        e["false_positives_per_scene"] = p.false_positives_per_scene;
        e["precision"] = p.precision;
        roc.push_back(e);
    }
    j["roc"] = roc;
    if (!global) {
        // null: nothing was dropped, the ROC spans every hypothesis.
        j["roc_exact_from_consensus"] = exact_cut > 0 ? nlohmann::ordered_json(exact_cut) : nullptr;
        std::size_t all_dropped = 0;
        for (const std::size_t d : dropped) all_dropped += d;
        j["dropped_hypotheses"] = all_dropped;
    }
    j["accumulated_recognition_rate"] = r.accumulated_rank_rate;
    if (global) j["accumulated_recognition_rate_by_descriptor"] = descriptor_rank_rate;
    nlohmann::ordered_json timing;
    timing["training_seconds"] = training_seconds;
    nlohmann::ordered_json stages = nlohmann::json::array();
    for (const StageTiming& t : r.timing) {
        stages.push_back({{"stage", t.stage},
                          {"seconds", t.seconds},
                          {"mean_seconds", t.mean_seconds()},
                          {"scenes", t.scenes}});
    }
    timing["stages"] = stages;
    timing["total_seconds"] = seconds;
    j["timing"] = timing;
    nlohmann::ordered_json per_scene = nlohmann::json::array();
    for (std::size_t si = 0; si < inputs.size(); ++si) {
        nlohmann::ordered_json e;
        e["cloud"] = set.scenes[si].cloud.string();
        e["objects"] = inputs[si].truth.size();
        e["hypotheses"] = hypotheses[si];
        if (!global) {
            e["dropped_hypotheses"] = dropped[si];
            e["consensus_cut"] = cuts[si];
        }
        nlohmann::ordered_json dets = nlohmann::json::array();
        for (const DetectionOutcome& o : r.outcomes) {
            if (o.scene != static_cast<int>(si)) continue;
            const EvaluationCandidate& d =
                inputs[si].detections[static_cast<std::size_t>(o.detection)];
            nlohmann::ordered_json x;
            x["model"] = d.model;
            x["score"] = d.score;
            if (global)
                x["coverage"] = number(coverages[si][static_cast<std::size_t>(o.detection)]);
            x["correct"] = o.correct;
            x["object"] = o.object;
            x["translation_error"] = number(o.translation_error);
            x["rotation_error_deg"] = number(o.rotation_error_deg);
            x["pose_rmse"] = number(o.pose_rmse);
            x["T_scene_model"] = pose_json(d.T_scene_model);
            dets.push_back(x);
        }
        e["detections"] = dets;
        per_scene.push_back(e);
    }
    j["per_scene"] = per_scene;
    if (!opt.output.empty()) write_file_atomically(opt.output, j.dump(2) + "\n");
    std::vector<std::string> plots;
    if (!opt.plots.empty())
        plots = write_plots(opt.plots, r, descriptor_rank_rate, opt.pipeline + " " + opt.descriptor,
                            opt.roc_fp_max);

    say(fmt::format(
        "{}: {} scenes, {} objects, {} pipeline ({}): recognition rate {:.1f}% ({} / {}), {} "
        "false positive(s), mean pose RMSE {:.2f} mm ({:.1f} s){}",
        opt.set, r.scenes, r.objects, opt.pipeline, opt.descriptor, 100.0 * r.recognition_rate,
        r.true_positives, r.objects, r.false_positives, 1000.0 * r.mean_pose_rmse, seconds,
        opt.output.empty() ? "" : " -> " + opt.output));
    if (at_min != nullptr) {
        say(fmt::format("  at --min-score {:.2f}: recognition rate {:.1f}%, {} false positive(s)",
                        min_score, 100.0 * at_min->true_positive_rate, at_min->false_positives));
    }
    if (!descriptor_rank_rate.empty()) {
        std::string ranks;
        for (std::size_t k = 0; k < std::min<std::size_t>(descriptor_rank_rate.size(), 5); ++k)
            ranks += fmt::format("{}{:.0f}%", k == 0 ? "" : ", ", 100.0 * descriptor_rank_rate[k]);
        say("  accumulated recognition rate by descriptor distance, ranks 1-5: " + ranks);
    }
    if (!r.accumulated_rank_rate.empty()) {
        std::string ranks;
        for (std::size_t k = 0; k < std::min<std::size_t>(r.accumulated_rank_rate.size(), 5); ++k)
            ranks +=
                fmt::format("{}{:.0f}%", k == 0 ? "" : ", ", 100.0 * r.accumulated_rank_rate[k]);
        say("  accumulated recognition rate after re-ranking, ranks 1-5: " + ranks);
    }
    if (exact_cut > 0 && !r.roc.empty()) {
        say(fmt::format(
            "  --max-hypotheses {}: {} hypotheses dropped unrefined; ROC exact for "
            "consensus >= {} (down to {:.1f} false positives per scene), {} point(s) "
            "below left out",
            lp.max_hypotheses, std::accumulate(dropped.begin(), dropped.end(), std::size_t{0}),
            exact_cut, r.roc.back().false_positives_per_scene, roc_cut_points));
    }
    for (const auto& p : plots) say("  plot -> " + p);
}

void add_evaluate_command(CLI::App& app) {
    auto opt = std::make_shared<EvaluateOptions>();
    auto* sub = app.add_subcommand(
        "evaluate",
        "Run a recognition pipeline over a scene set with ground truth and report recognition "
        "rate, ROC points, accumulated recognition rate by rank, pose RMSE and time per stage "
        "(JSON, PNG/SVG plots); --make-scenes renders tabletop scene sets");
    sub->add_option("set", opt->set,
                    "Scene set (JSON: scene clouds, T_scene_model per object, model meshes; see "
                    "docs/recognition.md)")
        ->check(CLI::ExistingFile);
    sub->add_option("--make-scenes", opt->make_scenes,
                    "Render the two tabletop sets (separated, occluded) of the --mesh models "
                    "into this folder instead (DIR/separated.json, DIR/occluded.json)");
    sub->add_option("--mesh", opt->meshes,
                    "--make-scenes: a model mesh (.ply, .off, .obj, .stl); repeat for several")
        ->allow_extra_args(false)
        ->check(CLI::ExistingFile);
    TabletopSceneSetParams& sp = opt->scene_params;
    sub->add_option("--scenes", sp.scenes, "--make-scenes: scenes per set (default 5)")
        ->check(CLI::Range(1, 100000));
    sub->add_option("--objects", sp.objects, "--make-scenes: objects per scene (default 3)")
        ->check(CLI::Range(1, 100));
    sub->add_option("--object-size", sp.object_size,
                    "--make-scenes: scale meshes to this largest extent [m] (default 0.2; 0 = "
                    "keep)")
        ->check(CLI::NonNegativeNumber);
    sub->add_option("--seed", sp.seed, "--make-scenes: layouts and sensor noise (default 1)");
    sub->add_flag("--no-noise", opt->no_noise, "--make-scenes: ideal depth (no Kinect noise)");
    sub->add_option("--pipeline", opt->pipeline, "local (default: SHOT) | global")
        ->check(CLI::IsMember({"local", "global"}));
    sub->add_option("--descriptor", opt->descriptor,
                    "local: shot (default) | fpfh | usc | 3dsc | spin (spin image) | rops; "
                    "global: vfh (default) | cvfh | ourcvfh | esf | grsd | gpfh")
        ->check(CLI::IsMember({"shot", "fpfh", "usc", "3dsc", "spin", "rops", "vfh", "cvfh",
                               "ourcvfh", "esf", "grsd", "gpfh"}));
    sub->add_option("--views-level", opt->views_level,
                    "Training views per mesh: 20 * 4^level (default 1: 80)")
        ->check(CLI::Range(0, 3));
    EvaluationParams& t = opt->tolerances;
    sub->add_option("--max-translation", t.max_translation,
                    "A detection is correct within this distance of the true model origin [m] "
                    "(default 0.01)")
        ->check(CLI::NonNegativeNumber);
    sub->add_option("--max-rotation", t.max_rotation_deg,
                    "... and this rotation from the true pose [deg] (default 10)")
        ->check(CLI::NonNegativeNumber);
    LocalPipelineParams& p = opt->local;
    sub->add_option("--grouping", opt->grouping,
                    "Local: gc (geometric consistency, default) | hough")
        ->check(CLI::IsMember({"hough", "gc"}));
    sub->add_flag("--no-verify", opt->no_verify,
                  "Local: no hypothesis verification (the ROC then spans every hypothesis)");
    sub->add_option("--max-hypotheses", opt->max_hypotheses,
                    "Local: refine only the K hypotheses with the largest consensus sets per "
                    "scene (ties at the cut kept); the ROC is reported where it is exact, every "
                    "consensus at or above the largest cut, at least (K - objects in a scene) / "
                    "scenes false positives per scene; 0 = all; default: 20 (or --roc-fp-max) x "
                    "scenes + objects in a scene, exact to 20 (--roc-fp-max) false positives per "
                    "scene")
        ->check(CLI::NonNegativeNumber);
    sub->add_option("--match-threshold", opt->match_threshold,
                    "Local: max squared descriptor distance of a correspondence (default: 0.25 "
                    "for shot, none for the others)")
        ->check(CLI::PositiveNumber);
    sub->add_option("--model-keypoints", p.model_keypoint_radius,
                    "Local: model key point voxel [m] (default 0.01)")
        ->check(CLI::PositiveNumber);
    sub->add_option("--keypoints", opt->keypoints,
                    "Local: uniform (voxel of --model-keypoints / --scene-keypoints, default) | "
                    "iss (ISS 3D, those radii as non-maximum radius, 1.5 times as salient)")
        ->check(CLI::IsMember({"uniform", "iss"}));
    sub->add_option("--scene-keypoints", p.scene_keypoint_radius,
                    "Local: scene key point voxel [m] (default 0.03)")
        ->check(CLI::PositiveNumber);
    sub->add_option("--descriptor-radius", p.descriptor_radius,
                    "Local: descriptor support radius [m] (default 0.02)")
        ->check(CLI::PositiveNumber);
    sub->add_option("--lrf-radius", p.lrf_radius, "Local: BOARD frame radius [m] (default 0.015)")
        ->check(CLI::PositiveNumber);
    sub->add_option("--gc-size", p.consistency.consensus_size,
                    "Local: geometric consistency size [m] (default 0.01)")
        ->check(CLI::PositiveNumber);
    sub->add_option("--gc-threshold", p.consistency.threshold,
                    "Local: a group needs more than this many correspondences (default 5)")
        ->check(CLI::NonNegativeNumber);
    sub->add_option("--bin-size", p.hough.bin_size, "Local: Hough bin size [m] (default 0.01)")
        ->check(CLI::PositiveNumber);
    sub->add_option("--hough-threshold", p.hough.threshold, "Local: min Hough votes (default 5)");
    GlobalPipelineParams& g = opt->global;
    sub->add_option("--nn", g.nn, "Global: nearest training views per cluster (default 10)")
        ->check(CLI::Range(1, 10000));
    sub->add_option("--min-score", g.min_score,
                    "Global: the pipeline's detection threshold (inlier fraction, default 0.5), "
                    "reported as an operating point of the ROC")
        ->check(CLI::Range(0.0, 1.0));
    sub->add_option("--min-coverage", g.min_coverage,
                    "Global: a cluster's best hypothesis counts only when this fraction of the "
                    "placed model's sensor-facing points have a cluster point within the inlier "
                    "distance")
        ->check(CLI::Range(0.0, 1.0));
    sub->add_option("--library", opt->library,
                    "Model library (.pkdb, 'pointkit train'; --global ... for the global "
                    "pipeline) instead of training the set's meshes: its models of the set's "
                    "names, its training parameters")
        ->check(CLI::ExistingFile);
    sub->add_option("-o,--output", opt->output, "Report (JSON)");
    sub->add_option("--plots", opt->plots,
                    "Write PREFIX_roc.png/.svg and (global) PREFIX_rank.png/.svg");
    sub->add_option("--roc-fp-max", opt->roc_fp_max,
                    "ROC plots: false positives per scene at the right end of the x axis (curves "
                    "beyond it are clipped; default: the largest in the data)")
        ->check(CLI::NonNegativeNumber);
    sub->add_option("--compare", opt->compare,
                    "Instead of evaluating: draw the ROC and rank curves of these reports "
                    "(from -o; several after one --compare, e.g. a glob, or --compare again) "
                    "into one plot each (--plots PREFIX); the rank plot shows each report's "
                    "rank by descriptor distance when it has one")
        ->allow_extra_args(true)
        ->check(CLI::ExistingFile);
    sub->add_option("-j,--threads", opt->threads, "Threads (0 = all cores)")
        ->check(CLI::NonNegativeNumber);
    sub->callback([opt] { run_evaluate(*opt); });
}

const CommandRegistration kRegistration{87, &add_evaluate_command};

}  // namespace

}  // namespace pointkit::cli
