// SPDX-License-Identifier: BSD-3-Clause
// pointkit evaluate: renders a tiny tabletop scene set from two real meshes (libcgal-demo),
// evaluates the global pipeline on it (report, ROC and rank plots), checks the local pipeline's
// hypothesis cap against an uncapped run, and rejects bad input with one line and exit code 2.

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "../unit/render/cgal_meshes.hpp"
#include "cli_run.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/recognition/scene_set.hpp"

namespace pointkit {
namespace {

using testing::run_cli;
using testing::scratch;
using testing::slurp;

/// The path in single quotes, for the shell.
std::string q(const std::filesystem::path& p) {
    std::string s(1, '\'');
    s += p.string();
    s += '\'';
    return s;
}

TEST(CliEvaluate, MakesScenesAndEvaluatesTheGlobalPipeline) {
    POINTKIT_REQUIRE_CGAL_MESH(a, "elephant.off");
    POINTKIT_REQUIRE_CGAL_MESH(b, "cow.off");
    const auto dir = scratch() / "evaluate";
    std::filesystem::create_directories(dir);
    const auto sets = dir / "sets";
    const auto made = run_cli("evaluate --make-scenes " + q(sets) + " --mesh " + q(a) + " --mesh " +
                              q(b) + " --scenes 1 --objects 2 --seed 4");
    ASSERT_EQ(made.code, 0) << made.err;
    const SceneSet separated = read_scene_set(sets / "separated.json");
    const SceneSet occluded = read_scene_set(sets / "occluded.json");
    ASSERT_EQ(separated.scenes.size(), 1u);
    ASSERT_EQ(occluded.scenes.size(), 1u);
    EXPECT_EQ(separated.scenes[0].objects.size(), 2u);
    EXPECT_EQ(separated.models[0].name, "elephant");
    EXPECT_TRUE(std::filesystem::exists(sets / "models" / "cow.ply"));

    const auto report = dir / "report.json";
    const auto plots = dir / "vfh";
    const auto r = run_cli("evaluate " + q(sets / "separated.json") +
                           " --pipeline global --descriptor vfh --views-level 1 --nn 5 -o " +
                           q(report) + " --plots " + q(plots));
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("recognition rate 100.0% (2 / 2)"), std::string::npos) << r.out;
    const auto j = nlohmann::json::parse(slurp(report));
    EXPECT_EQ(j["pipeline"], "global");
    EXPECT_EQ(j["descriptor"], "vfh");
    EXPECT_EQ(j["scenes"], 1);
    EXPECT_EQ(j["objects"], 2);
    EXPECT_EQ(j["true_positives"], 2);
    EXPECT_DOUBLE_EQ(j["recognition_rate"].get<double>(), 1.0);
    // Rendered ground truth, ICP-refined poses: millimetres.
    EXPECT_GT(j["mean_pose_rmse"].get<double>(), 0.0);
    EXPECT_LT(j["mean_pose_rmse"].get<double>(), 0.005);
    // ROC: starts at (0, 0) with threshold +inf (null), ends with every detection.
    const auto& roc = j["roc"];
    ASSERT_GE(roc.size(), 2u);
    EXPECT_TRUE(roc[0]["threshold"].is_null());
    EXPECT_EQ(roc[0]["true_positives"], 0);
    EXPECT_EQ(roc.back()["true_positives"], 2);
    EXPECT_EQ(roc.back()["false_positives"], j["false_positives"]);
    // Accumulated rank curve: non-decreasing, everything found at rank 1.
    const auto& rank = j["accumulated_recognition_rate"];
    ASSERT_FALSE(rank.empty());
    EXPECT_DOUBLE_EQ(rank[0].get<double>(), 1.0);
    for (std::size_t k = 1; k < rank.size(); ++k)
        EXPECT_GE(rank[k].get<double>(), rank[k - 1].get<double>());
    // By descriptor distance (the k nearest training views): non-decreasing, at most 1.
    const auto& by_descriptor = j["accumulated_recognition_rate_by_descriptor"];
    ASSERT_FALSE(by_descriptor.empty());
    EXPECT_LE(by_descriptor.size(), 5u);  // --nn 5 matches, each one rank
    for (std::size_t k = 1; k < by_descriptor.size(); ++k)
        EXPECT_GE(by_descriptor[k].get<double>(), by_descriptor[k - 1].get<double>());
    EXPECT_LE(by_descriptor.back().get<double>(), 1.0);
    // Per-scene outcomes agree with the totals; stage times are there.
    int correct = 0;
    for (const auto& s : j["per_scene"])
        for (const auto& d : s["detections"]) correct += d["correct"].get<bool>() ? 1 : 0;
    EXPECT_EQ(correct, 2);
    bool segmentation = false;
    for (const auto& s : j["timing"]["stages"]) segmentation |= s["stage"] == "segmentation";
    EXPECT_TRUE(segmentation) << j["timing"].dump();
    for (const char* name : {"_roc.png", "_rank.png"}) {
        const std::string png = slurp(plots.string() + name);
        ASSERT_GT(png.size(), 8u) << name;
        EXPECT_EQ(png.substr(1, 3), "PNG") << name;
    }
    for (const char* name : {"_roc.svg", "_rank.svg"})
        EXPECT_NE(slurp(plots.string() + name).find("<svg"), std::string::npos) << name;
    // Reports drawn together: one legend entry per report.
    const auto cmp = dir / "cmp";
    const auto count = [](const std::string& text, const std::string& what) {
        std::size_t n = 0;
        for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
        return n;
    };
    const auto c = run_cli("evaluate --compare " + q(report) + " --compare " + q(report) +
                           " --plots " + q(cmp));
    ASSERT_EQ(c.code, 0) << c.err;
    const std::string svg = slurp(cmp.string() + "_roc.svg");
    EXPECT_EQ(count(svg, ">global vfh<"), 2u) << svg;
    EXPECT_TRUE(std::filesystem::exists(cmp.string() + "_rank.png"));
    // The rank plot draws the curve by descriptor distance, and its legend says so.
    const std::string rank_svg = slurp(cmp.string() + "_rank.svg");
    EXPECT_EQ(count(rank_svg, ">global vfh, descriptor rank<"), 2u) << rank_svg;
    // Several reports after one --compare (what a shell glob gives).
    const auto cmp3 = dir / "cmp3";
    const auto c3 = run_cli("evaluate --compare " + q(report) + " " + q(report) + " " + q(report) +
                            " --plots " + q(cmp3));
    ASSERT_EQ(c3.code, 0) << c3.err;
    EXPECT_EQ(count(slurp(cmp3.string() + "_roc.svg"), ">global vfh<"), 3u);
    EXPECT_EQ(count(slurp(cmp3.string() + "_rank.svg"), ">global vfh, descriptor rank<"), 3u);
    const auto bad =
        run_cli("evaluate --compare " + q(sets / "separated.json") + " --plots " + q(cmp));
    EXPECT_EQ(bad.code, 2) << bad.err;
}

// evaluate --library: the models of a library trained from the set's meshes (pointkit train
// --global) instead of training them: the same report as training on the fly with the same
// view sphere.
TEST(CliEvaluate, GlobalPipelineFromALibraryAsFromTheMeshes) {
    POINTKIT_REQUIRE_CGAL_MESH(a, "elephant.off");
    POINTKIT_REQUIRE_CGAL_MESH(b, "cow.off");
    const auto dir = scratch() / "evaluate_library";
    std::filesystem::create_directories(dir);
    const auto sets = dir / "sets";
    ASSERT_EQ(run_cli("evaluate --make-scenes " + q(sets) + " --mesh " + q(a) + " --mesh " + q(b) +
                      " --scenes 1 --objects 2 --seed 4")
                  .code,
              0);
    const auto lib = dir / "lib.pkdb";
    const auto t =
        run_cli("train " + q(sets / "models" / "elephant.ply") + " " +
                q(sets / "models" / "cow.ply") + " --views-level 0 --global vfh -o " + q(lib));
    ASSERT_EQ(t.code, 0) << t.err;
    const auto from_lib = dir / "lib.json";
    const auto from_mesh = dir / "mesh.json";
    const std::string base =
        "evaluate " + q(sets / "separated.json") + " --pipeline global --descriptor vfh --nn 5 ";
    const auto l = run_cli(base + "--library " + q(lib) + " -o " + q(from_lib));
    ASSERT_EQ(l.code, 0) << l.err;
    const auto m = run_cli(base + "--views-level 0 -o " + q(from_mesh));
    ASSERT_EQ(m.code, 0) << m.err;
    const auto jl = nlohmann::json::parse(slurp(from_lib));
    const auto jm = nlohmann::json::parse(slurp(from_mesh));
    EXPECT_EQ(jl["parameters"]["library"], lib.string());
    EXPECT_GE(jl["true_positives"].get<int>(), 1);  // 20 views: 1 of 2 here, as on the fly
    EXPECT_EQ(jl["true_positives"], jm["true_positives"]);
    EXPECT_EQ(jl["roc"], jm["roc"]);
    EXPECT_EQ(jl["accumulated_recognition_rate_by_descriptor"],
              jm["accumulated_recognition_rate_by_descriptor"]);
    EXPECT_EQ(jl["per_scene"][0]["detections"], jm["per_scene"][0]["detections"]);
    // A library without one of the set's models, or without global descriptors.
    const auto one = dir / "one.pkdb";
    ASSERT_EQ(run_cli("train " + q(sets / "models" / "cow.ply") +
                      " --views-level 0 --global vfh -o " + q(one))
                  .code,
              0);
    const auto missing = run_cli(base + "--library " + q(one));
    EXPECT_NE(missing.code, 0);
    EXPECT_NE(missing.err.find("has no model 'elephant'"), std::string::npos) << missing.err;
    ASSERT_EQ(run_cli("train " + q(sets / "models" / "elephant.ply") + " " +
                      q(sets / "models" / "cow.ply") + " --views-level 0 -o " + q(one))
                  .code,
              0);
    const auto local_only = run_cli(base + "--library " + q(one));
    EXPECT_NE(local_only.code, 0);
    EXPECT_NE(local_only.err.find("no fused model clouds"), std::string::npos) << local_only.err;
}

TEST(CliEvaluate, HypothesisCapKeepsTheTopOfTheLocalRoc) {
    // The local pipeline without verification on two scenes, all hypotheses against the default
    // cap that --roc-fp-max 1 sets (4 per scene): each scene keeps the uncapped run's detections at
    // and above its cut, and the report's ROC is the uncapped one's at and above the larger cut
    // (the points below it, not exact, are left out); the default cap follows --roc-fp-max.
    POINTKIT_REQUIRE_CGAL_MESH(a, "elephant.off");
    POINTKIT_REQUIRE_CGAL_MESH(b, "cow.off");
    const auto dir = scratch() / "evaluate_cap";
    std::filesystem::create_directories(dir);
    const auto sets = dir / "sets";
    ASSERT_EQ(run_cli("evaluate --make-scenes " + q(sets) + " --mesh " + q(a) + " --mesh " + q(b) +
                      " --scenes 2 --objects 2 --seed 4")
                  .code,
              0);
    const std::string base = "evaluate " + q(sets / "separated.json") +
                             " --pipeline local --descriptor shot --views-level 0 "
                             "--scene-keypoints 0.015 --descriptor-radius 0.06 --lrf-radius 0.06 "
                             "--gc-size 0.008 --gc-threshold 3 --no-verify -j 1 ";
    const auto all_file = dir / "all.json";
    const auto cap_file = dir / "cap.json";
    const auto all = run_cli(base + "--max-hypotheses 0 -o " + q(all_file));
    ASSERT_EQ(all.code, 0) << all.err;
    // The default cap: ceil(--roc-fp-max x scenes) + the most objects in a scene = 1 x 2 + 2.
    const auto cap = run_cli(base + "--roc-fp-max 1 -o " + q(cap_file));
    ASSERT_EQ(cap.code, 0) << cap.err;
    const auto ja = nlohmann::json::parse(slurp(all_file));
    const auto jc = nlohmann::json::parse(slurp(cap_file));
    EXPECT_TRUE(ja["roc_exact_from_consensus"].is_null());
    EXPECT_EQ(ja["dropped_hypotheses"], 0);
    EXPECT_EQ(jc["parameters"]["max_hypotheses"], 4);
    int largest_cut = 0;
    for (std::size_t si = 0; si < 2; ++si) {
        const auto& scene = jc["per_scene"][si];
        ASSERT_GT(scene["dropped_hypotheses"].get<int>(), 0) << "nothing to cut in scene " << si;
        const int cut = scene["consensus_cut"].get<int>();
        EXPECT_GT(cut, 3);
        largest_cut = std::max(largest_cut, cut);
        EXPECT_GE(scene["hypotheses"].get<int>(), 4);
        EXPECT_EQ(scene["hypotheses"].get<int>() + scene["dropped_hypotheses"].get<int>(),
                  ja["per_scene"][si]["hypotheses"].get<int>());
        nlohmann::json above = nlohmann::json::array();
        for (const auto& d : ja["per_scene"][si]["detections"])
            if (d["score"].get<double>() >= cut) above.push_back(d);
        EXPECT_EQ(scene["detections"], above) << "scene " << si;
    }
    EXPECT_EQ(jc["roc_exact_from_consensus"], largest_cut);
    nlohmann::json top = nlohmann::json::array();
    for (const auto& p : ja["roc"])
        if (p["threshold"].is_null() || p["threshold"].get<double>() >= largest_cut)
            top.push_back(p);
    ASSERT_GE(top.size(), 2u);
    EXPECT_LT(top.size(), ja["roc"].size());
    EXPECT_EQ(jc["roc"], top);
}

TEST(CliEvaluate, BadInputsExitTwoWithOneLine) {
    const auto dir = scratch() / "evaluate_bad";
    std::filesystem::create_directories(dir);
    const auto set = dir / "set.json";
    const auto one_line = [](const testing::CliRun& r) {
        EXPECT_EQ(r.code, 2) << r.out << r.err;
        EXPECT_EQ(testing::count_lines(r.err), 1) << r.err;
    };
    std::ofstream(set) << "{\"format\": \"pointkit scene set\", \"version\": 2}";
    auto r = run_cli("evaluate " + q(set));
    one_line(r);
    EXPECT_NE(r.err.find("unsupported scene set version 2"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(set.string()), std::string::npos) << r.err;
    // A scene whose cloud is missing names the cloud.
    Mesh m;
    m.vertices = {{0, 0, 0}, {0.1f, 0, 0}, {0, 0.1f, 0}, {0, 0, 0.1f}};
    m.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
    write_mesh(dir / "t.ply", m);
    std::ofstream(set, std::ios::trunc)
        << R"({"format": "pointkit scene set", "version": 1, "models": [{"name": "t", "mesh": "t.ply"}],)"
        << R"( "scenes": [{"cloud": "nowhere.pcd", "objects": []}]})";
    r = run_cli("evaluate --pipeline global --views-level 0 " + q(set));
    one_line(r);
    EXPECT_NE(r.err.find("nowhere.pcd"), std::string::npos) << r.err;
    // Descriptors that do not fit the pipeline, options of the other mode.
    one_line(run_cli("evaluate --descriptor vfh " + q(set)));
    one_line(run_cli("evaluate --pipeline global --descriptor shot " + q(set)));
    one_line(run_cli("evaluate --pipeline global --descriptor fpfh " + q(set)));
    one_line(run_cli("evaluate --pipeline global --descriptor rops " + q(set)));
    one_line(run_cli("evaluate --mesh " + q(dir / "t.ply") + " " + q(set)));
    one_line(run_cli("evaluate --make-scenes " + q(dir / "out")));
    one_line(run_cli("evaluate"));
    EXPECT_FALSE(std::filesystem::exists(dir / "out" / "separated.json"));
}

}  // namespace
}  // namespace pointkit
