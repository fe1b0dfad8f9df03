// SPDX-License-Identifier: BSD-3-Clause
// pointkit classify --train LABEL=FILE ... [--test LABEL=FILE ...] [QUERY ...]: k-NN
// classification of segmented objects by a global descriptor with the protocol of Aldoma et al.
// (RAM 2012): statistical outlier removal (50, 3 sigma), 5 mm voxel grid, normals within 2 cm;
// accuracy on labelled test views or by leave-one-object-out over the training views.

#include <filesystem>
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
#include "pointkit/recognition/classification.hpp"

namespace pointkit::cli {

namespace {

struct ClassifyOptions {
    std::vector<std::string> train;
    std::vector<std::string> test;
    std::vector<std::string> queries;
    std::string descriptor = "vfh";
    std::string output;
    float scale = 1.0f;
    bool leave_one_object_out = false;
    bool no_outlier_removal = false;
    ClassificationParams params;
    int threads = 0;
};

/// LABEL[:OBJECT]=FILE; the object defaults to the file.
ClassificationSample read_sample(const std::string& spec, float scale, const char* option) {
    const auto eq = spec.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == spec.size()) {
        throw InvalidArgument(std::string(option) + " '" + spec +
                              "': expected LABEL=FILE or LABEL:OBJECT=FILE");
    }
    std::string label = spec.substr(0, eq);
    const std::string file = spec.substr(eq + 1);
    std::string object = file;
    if (const auto colon = label.find(':'); colon != std::string::npos) {
        object = label.substr(colon + 1);
        label = label.substr(0, colon);
    }
    ClassificationSample s{label, object, read_point_cloud(file)};
    if (s.cloud.empty()) throw InvalidArgument(file + ": the cloud has no points");
    if (scale != 1.0f) {
        for (auto& p : s.cloud.positions) p *= scale;
        s.cloud.sensor_origin *= scale;
    }
    return s;
}

void run_classify(ClassifyOptions& opt) {
    Stopwatch total;
    if (opt.train.empty()) throw InvalidArgument("classify: give at least one --train LABEL=FILE");
    if (opt.test.empty() && opt.queries.empty() && !opt.leave_one_object_out) {
        throw InvalidArgument(
            "classify: nothing to classify (give QUERY files, --test LABEL=FILE or "
            "--leave-one-object-out)");
    }
    std::vector<ClassificationSample> train, test, queries;
    for (const auto& s : opt.train) train.push_back(read_sample(s, opt.scale, "--train"));
    for (const auto& s : opt.test) test.push_back(read_sample(s, opt.scale, "--test"));
    for (const auto& q : opt.queries) {
        ClassificationSample s{"", q, read_point_cloud(q)};
        if (s.cloud.empty()) throw InvalidArgument(q + ": the cloud has no points");
        for (auto& p : s.cloud.positions) p *= opt.scale;
        s.cloud.sensor_origin *= opt.scale;
        queries.push_back(std::move(s));
    }
    std::vector<GlobalDescriptor> descriptors;
    if (opt.descriptor == "all") {
        descriptors.assign(all_global_descriptors().begin(), all_global_descriptors().end());
    } else {
        descriptors.push_back(global_descriptor_from_string(opt.descriptor));
    }
    ClassificationParams p = opt.params;
    p.remove_outliers = !opt.no_outlier_removal;
    p.threads = opt.threads;

    nlohmann::ordered_json j;
    j["train"] = opt.train;
    j["k"] = p.k;
    nlohmann::ordered_json runs = nlohmann::json::array();
    for (const GlobalDescriptor d : descriptors) {
        p.descriptor = d;
        const std::string name(to_string(d));
        nlohmann::ordered_json run;
        run["descriptor"] = name;
        const GlobalClassifier classifier = train_classifier(train, p);
        const auto prediction_json = [&](const ClassificationSample& s, const Classification& c) {
            nlohmann::ordered_json e;
            e["file"] = s.object;
            if (!s.label.empty()) e["label"] = s.label;
            e["predicted"] = c.label;
            e["nearest"] = c.nearest >= 0 ? opt.train[static_cast<std::size_t>(c.nearest)] : "";
            e["distance"] = c.distance;
            e["votes"] = c.votes;
            return e;
        };
        if (!queries.empty()) {
            nlohmann::ordered_json list = nlohmann::json::array();
            for (const auto& q : queries) {
                const Classification c =
                    classify(describe_for_classification(q.cloud, p), classifier, p);
                say(fmt::format(
                    "{}: {} {} (nearest {}, distance {:.4g})", name, q.object,
                    c.label.empty() ? "(no class)" : c.label,
                    c.nearest >= 0 ? opt.train[static_cast<std::size_t>(c.nearest)] : "-",
                    c.distance));
                list.push_back(prediction_json(q, c));
            }
            run["queries"] = list;
        }
        if (!test.empty()) {
            std::size_t correct = 0;
            nlohmann::ordered_json list = nlohmann::json::array();
            for (const auto& t : test) {
                const Classification c =
                    classify(describe_for_classification(t.cloud, p), classifier, p);
                correct += c.label == t.label ? 1 : 0;
                list.push_back(prediction_json(t, c));
            }
            run["test"] = list;
            run["test_accuracy"] = static_cast<double>(correct) / static_cast<double>(test.size());
            say(fmt::format(
                "{}: test accuracy {} / {} ({:.1f}%)", name, correct, test.size(),
                100.0 * static_cast<double>(correct) / static_cast<double>(test.size())));
        }
        if (opt.leave_one_object_out) {
            std::size_t correct = 0;
            nlohmann::ordered_json list = nlohmann::json::array();
            for (std::size_t i = 0; i < train.size(); ++i) {
                const Classification c =
                    classify(classifier.signatures[i], classifier, p, train[i].object);
                correct += c.label == train[i].label ? 1 : 0;
                list.push_back(prediction_json(train[i], c));
            }
            run["leave_one_object_out"] = list;
            run["leave_one_object_out_accuracy"] =
                static_cast<double>(correct) / static_cast<double>(train.size());
            say(fmt::format(
                "{}: leave-one-object-out accuracy {} / {} ({:.1f}%)", name, correct, train.size(),
                100.0 * static_cast<double>(correct) / static_cast<double>(train.size())));
        }
        runs.push_back(run);
    }
    j["runs"] = runs;
    j["seconds"] = total.seconds();
    if (!opt.output.empty()) {
        write_file_atomically(opt.output, j.dump(2) + "\n");
        say(fmt::format("{} run(s), {} threads, {:.3f} s -> {}", runs.size(),
                        resolve_threads(opt.threads), total.seconds(), opt.output));
    }
}

void add_classify_command(CLI::App& app) {
    auto opt = std::make_shared<ClassifyOptions>();
    auto* sub = app.add_subcommand(
        "classify",
        "Classify segmented objects by the nearest training views of a global descriptor "
        "(outlier removal 50 / 3 sigma, 5 mm voxel grid, normals within 2 cm; accuracy on "
        "--test views or leave-one-object-out)");
    sub->add_option("query", opt->queries, "Unlabelled object clouds to classify (.pcd, .ply)")
        ->check(CLI::ExistingFile);
    sub->add_option("--train", opt->train,
                    "Training view LABEL=FILE or LABEL:OBJECT=FILE (object defaults to the file); "
                    "repeat")
        ->allow_extra_args(false);
    sub->add_option("--test", opt->test, "Labelled test view LABEL=FILE; repeat")
        ->allow_extra_args(false);
    sub->add_option("--descriptor", opt->descriptor,
                    "vfh (default) | cvfh | ourcvfh | esf | grsd | gpfh | all")
        ->check(CLI::IsMember({"vfh", "cvfh", "ourcvfh", "esf", "grsd", "gpfh", "all"}));
    sub->add_option("-k,--k", opt->params.k, "Nearest training views that vote (default 1)")
        ->check(CLI::Range(1, 100000));
    sub->add_option("--scale", opt->scale,
                    "Multiply coordinates by this first (0.001 for clouds in millimetres)")
        ->check(CLI::PositiveNumber);
    sub->add_option("--resolution", opt->params.description.resolution,
                    "Voxel grid [m] (default 0.005)")
        ->check(CLI::NonNegativeNumber);
    sub->add_option("--normal-radius", opt->params.description.normal_radius,
                    "Normal radius [m] (default 0.02)")
        ->check(CLI::PositiveNumber);
    sub->add_flag("--no-outlier-removal", opt->no_outlier_removal,
                  "Skip the statistical outlier removal (50 neighbours, 3 sigma)");
    sub->add_flag("--leave-one-object-out", opt->leave_one_object_out,
                  "Classify every training view by the views of the other objects");
    sub->add_option("-o,--output", opt->output, "Predictions and accuracies (JSON)");
    sub->add_option("-j,--threads", opt->threads, "Threads (0 = all cores)")
        ->check(CLI::NonNegativeNumber);
    sub->callback([opt] { run_classify(*opt); });
}

const CommandRegistration kRegistration{86, &add_classify_command};

}  // namespace

}  // namespace pointkit::cli
