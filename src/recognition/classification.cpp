// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/recognition/classification.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/core/transforms.hpp"
#include "pointkit/filters/statistical_outlier_removal.hpp"

namespace pointkit {

namespace {

void validate(const ClassificationParams& p) {
    if (p.k < 1)
        throw InvalidArgument("classification: k must be >= 1, got " + std::to_string(p.k));
    if (p.remove_outliers) {
        if (p.outlier_k < 1) {
            throw InvalidArgument("classification: outlier_k must be >= 1, got " +
                                  std::to_string(p.outlier_k));
        }
        if (!std::isfinite(p.outlier_stddev)) {
            throw InvalidArgument("classification: outlier_stddev must be finite, got " +
                                  std::to_string(p.outlier_stddev));
        }
    }
}

}  // namespace

GlobalSignature describe_for_classification(const PointCloud& cloud,
                                            const ClassificationParams& params) {
    validate(params);
    cloud.validate();
    Indices finite = finite_indices(cloud);
    if (finite.empty()) throw InvalidArgument("classification: the view has no finite point");
    PointCloud c;
    c.positions.reserve(finite.size());
    for (const int i : finite) c.positions.push_back(cloud.positions[static_cast<std::size_t>(i)]);
    c.width = static_cast<uint32_t>(c.positions.size());
    if (params.remove_outliers && static_cast<int>(c.size()) > params.outlier_k) {
        const OutlierResult sor =
            statistical_outlier_removal(c, {.k = params.outlier_k,
                                            .stddev_mul = params.outlier_stddev,
                                            .threads = params.threads});
        c = select(c, sor.kept);
    }
    // Into the sensor's frame: VFH's viewpoint component and CVFH assume the camera at 0.
    const Isometry3f T_cloud_sensor =
        Eigen::Translation3f(cloud.sensor_origin) * cloud.sensor_orientation.normalized();
    if (!T_cloud_sensor.matrix().isIdentity(0.0f)) c = transform_cloud(c, T_cloud_sensor.inverse());
    const std::array<GlobalDescriptor, 1> one{params.descriptor};
    GlobalDescription d = describe_global(c, one, params.description, params.threads);
    return std::move(d.signatures.front());
}

double signature_distance(const GlobalSignature& a, const GlobalSignature& b) {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < a.rows.rows(); ++i) {
        if (!a.rows.is_valid(i)) continue;
        for (std::size_t j = 0; j < b.rows.rows(); ++j)
            if (b.rows.is_valid(j))
                best = std::min(best, global_l1_distance(a.rows.row(i), b.rows.row(j)));
    }
    return best;
}

GlobalClassifier train_classifier(std::span<const ClassificationSample> samples,
                                  const ClassificationParams& params) {
    validate(params);
    GlobalClassifier c;
    c.descriptor = params.descriptor;
    c.signatures.resize(samples.size());
    ClassificationParams inner = params;
    inner.threads = 1;
    parallel_for(0, static_cast<int64_t>(samples.size()),
                 [&](int64_t i) {
                     const ClassificationSample& s = samples[static_cast<std::size_t>(i)];
                     try {
                         c.signatures[static_cast<std::size_t>(i)] =
                             describe_for_classification(s.cloud, inner);
                     } catch (const InvalidArgument& e) {
                         throw InvalidArgument("sample " + std::to_string(i) + " (" + s.label +
                                               ", " + s.object + "): " + e.what());
                     }
                 },
                 {.threads = params.threads, .grain = 1});
    for (const auto& s : samples) {
        c.labels.push_back(s.label);
        c.objects.push_back(s.object);
    }
    return c;
}

Classification classify(const GlobalSignature& query, const GlobalClassifier& classifier,
                        const ClassificationParams& params, const std::string& exclude_object) {
    validate(params);
    if (query.descriptor != classifier.descriptor) {
        throw InvalidArgument("classify: the query is " + std::string(to_string(query.descriptor)) +
                              ", the classifier " + std::string(to_string(classifier.descriptor)));
    }
    std::vector<std::pair<double, int>> near;
    for (std::size_t i = 0; i < classifier.signatures.size(); ++i) {
        if (!exclude_object.empty() && classifier.objects[i] == exclude_object) continue;
        const double d = signature_distance(query, classifier.signatures[i]);
        if (std::isfinite(d)) near.emplace_back(d, static_cast<int>(i));
    }
    Classification out;
    if (near.empty()) return out;
    const std::size_t k = std::min<std::size_t>(near.size(), static_cast<std::size_t>(params.k));
    std::partial_sort(near.begin(), near.begin() + static_cast<std::ptrdiff_t>(k), near.end());
    // Majority of the k nearest; a tie goes to the label whose first vote is nearest.
    std::map<std::string, std::pair<int, std::size_t>> votes;  // label -> (votes, first rank)
    for (std::size_t r = 0; r < k; ++r) {
        const std::string& label = classifier.labels[static_cast<std::size_t>(near[r].second)];
        auto [it, inserted] = votes.try_emplace(label, 0, r);
        ++it->second.first;
    }
    int best_votes = -1;
    std::size_t best_rank = 0;
    for (const auto& [label, v] : votes) {
        if (v.first > best_votes || (v.first == best_votes && v.second < best_rank)) {
            best_votes = v.first;
            best_rank = v.second;
            out.label = label;
        }
    }
    out.votes = best_votes;
    out.nearest = near.front().second;
    out.distance = near.front().first;
    return out;
}

ClassificationEvaluation evaluate_leave_one_object_out(
    std::span<const ClassificationSample> samples, const ClassificationParams& params) {
    const GlobalClassifier c = train_classifier(samples, params);
    ClassificationEvaluation e;
    for (std::size_t i = 0; i < samples.size(); ++i) {
        e.predictions.push_back(classify(c.signatures[i], c, params, samples[i].object));
        e.correct += e.predictions.back().label == samples[i].label ? 1 : 0;
        ++e.total;
    }
    return e;
}

ClassificationEvaluation evaluate_split(std::span<const ClassificationSample> train,
                                        std::span<const ClassificationSample> test,
                                        const ClassificationParams& params) {
    const GlobalClassifier c = train_classifier(train, params);
    const GlobalClassifier q = train_classifier(test, params);
    ClassificationEvaluation e;
    for (std::size_t i = 0; i < test.size(); ++i) {
        e.predictions.push_back(classify(q.signatures[i], c, params));
        e.correct += e.predictions.back().label == test[i].label ? 1 : 0;
        ++e.total;
    }
    return e;
}

}  // namespace pointkit
