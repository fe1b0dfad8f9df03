// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/recognition/hypothesis_verification.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"

namespace pointkit {

namespace {

/// What one hypothesis does to the scene, alone.
struct Footprint {
    bool considered = false;
    int visible = 0;
    int inliers = 0;
    int outliers = 0;
    Indices explained;  ///< scene points within inlier_threshold of an inlier (sorted, unique)
    Indices clutter;    ///< candidate clutter: near the model, normal agreeing (sorted, unique)
};

void sort_unique(Indices& v) {
    std::sort(v.begin(), v.end());
    v.erase(std::unique(v.begin(), v.end()), v.end());
}

void check_positive(float value, const char* name) {
    if (!(value > 0.0f) || !std::isfinite(value)) {
        throw InvalidArgument(std::string("verify_hypotheses: ") + name +
                              " must be finite and > 0, got " + std::to_string(value));
    }
}

void check_non_negative(float value, const char* name) {
    if (!(value >= 0.0f) || !std::isfinite(value)) {
        throw InvalidArgument(std::string("verify_hypotheses: ") + name +
                              " must be finite and >= 0, got " + std::to_string(value));
    }
}

Footprint footprint(const PointCloud& scene, const KdTree& tree, const Hypothesis& h,
                    const HypothesisVerificationParams& p) {
    Footprint f;
    const PointCloud& model = *h.model;
    const Eigen::Matrix3f R = h.T_scene_model.linear();
    const Eigen::Vector3f origin = scene.sensor_origin;
    Indices idx;
    std::vector<float> d2;
    const float tau2 = p.inlier_threshold * p.inlier_threshold;
    std::vector<Eigen::Vector3f> placed;
    std::vector<Eigen::Vector3f> placed_normals;
    for (std::size_t i = 0; i < model.size(); ++i) {
        if (!is_finite(model.positions[i]) || !is_finite(model.normals[i])) continue;
        const Eigen::Vector3f q = h.T_scene_model * model.positions[i];
        const Eigen::Vector3f n = R * model.normals[i];
        if (n.dot(origin - q) <= 0.0f) continue;  // faces away from the sensor
        ++f.visible;
        placed.push_back(q);
        placed_normals.push_back(n);
        if (tree.knn(q, 1, idx, d2) == 1 && d2[0] < tau2) {
            ++f.inliers;
            tree.radius(q, p.inlier_threshold, idx, d2, {.sorted = false});
            f.explained.insert(f.explained.end(), idx.begin(), idx.end());
        } else {
            ++f.outliers;
        }
    }
    if (f.visible == 0 ||
        static_cast<float>(f.inliers) < p.min_inlier_fraction * static_cast<float>(f.visible))
        return f;
    f.considered = true;
    sort_unique(f.explained);
    for (std::size_t i = 0; i < placed.size(); ++i) {
        tree.radius(placed[i], p.clutter_radius, idx, d2, {.sorted = false});
        for (const int s : idx) {
            const Eigen::Vector3f& ns = scene.normals[static_cast<std::size_t>(s)];
            if (is_finite(ns) && ns.dot(placed_normals[i]) > p.clutter_normal_cosine)
                f.clutter.push_back(s);
        }
    }
    sort_unique(f.clutter);
    // A point the hypothesis explains itself is not its clutter.
    Indices rest;
    std::set_difference(f.clutter.begin(), f.clutter.end(), f.explained.begin(), f.explained.end(),
                        std::back_inserter(rest));
    f.clutter = std::move(rest);
    return f;
}

/// The global cost terms, kept per scene point.
struct CostState {
    std::vector<int> explained_by;  ///< chosen hypotheses explaining each scene point
    std::vector<int> clutter_of;    ///< chosen hypotheses marking each point clutter
    double cost = 0.0;
};

double point_cost(int explained, int clutter, const HypothesisVerificationParams& p) {
    if (explained >= 2) return -1.0 + static_cast<double>(p.multiple_weight);
    if (explained == 1) return -1.0;
    return clutter > 0 ? static_cast<double>(p.clutter_weight) : 0.0;
}

/// Cost change when `f` is added to the chosen set.
double delta_cost(const CostState& s, const Footprint& f, const HypothesisVerificationParams& p) {
    double delta = static_cast<double>(p.outlier_weight) * f.outliers;
    // Points in both lists of f (cannot happen: clutter excludes explained) are handled apart.
    for (const int i : f.explained) {
        const auto u = static_cast<std::size_t>(i);
        delta += point_cost(s.explained_by[u] + 1, s.clutter_of[u], p) -
                 point_cost(s.explained_by[u], s.clutter_of[u], p);
    }
    for (const int i : f.clutter) {
        const auto u = static_cast<std::size_t>(i);
        delta += point_cost(s.explained_by[u], s.clutter_of[u] + 1, p) -
                 point_cost(s.explained_by[u], s.clutter_of[u], p);
    }
    return delta;
}

void add(CostState& s, const Footprint& f, double delta) {
    for (const int i : f.explained) ++s.explained_by[static_cast<std::size_t>(i)];
    for (const int i : f.clutter) ++s.clutter_of[static_cast<std::size_t>(i)];
    s.cost += delta;
}

}  // namespace

std::vector<HypothesisScore> verify_hypotheses(const PointCloud& scene, const KdTree& scene_tree,
                                               std::span<const Hypothesis> hypotheses,
                                               const HypothesisVerificationParams& params) {
    check_positive(params.inlier_threshold, "inlier_threshold");
    check_positive(params.clutter_radius, "clutter_radius");
    check_non_negative(params.outlier_weight, "outlier_weight");
    check_non_negative(params.clutter_weight, "clutter_weight");
    check_non_negative(params.multiple_weight, "multiple_weight");
    check_non_negative(params.min_inlier_fraction, "min_inlier_fraction");
    if (!std::isfinite(params.clutter_normal_cosine)) {
        throw InvalidArgument("verify_hypotheses: clutter_normal_cosine must be finite");
    }
    if (!scene.has_normals()) throw InvalidArgument("verify_hypotheses: the scene has no normals");
    if (scene_tree.source_size() != scene.size()) {
        throw InvalidArgument("verify_hypotheses: the tree is over " +
                              std::to_string(scene_tree.source_size()) + " points, the scene has " +
                              std::to_string(scene.size()));
    }
    for (std::size_t h = 0; h < hypotheses.size(); ++h) {
        if (hypotheses[h].model == nullptr) {
            throw InvalidArgument("verify_hypotheses: hypothesis " + std::to_string(h) +
                                  " has no model");
        }
        if (!hypotheses[h].model->has_normals()) {
            throw InvalidArgument("verify_hypotheses: the model of hypothesis " +
                                  std::to_string(h) + " has no normals");
        }
    }
    const auto n = static_cast<int64_t>(hypotheses.size());
    std::vector<Footprint> feet(hypotheses.size());
    parallel_for(0, n,
                 [&](int64_t h) {
                     feet[static_cast<std::size_t>(h)] = footprint(
                         scene, scene_tree, hypotheses[static_cast<std::size_t>(h)], params);
                 },
                 {.threads = params.threads, .grain = 1});

    std::vector<HypothesisScore> out(hypotheses.size());
    CostState state;
    state.explained_by.assign(scene.size(), 0);
    state.clutter_of.assign(scene.size(), 0);
    for (std::size_t h = 0; h < feet.size(); ++h) {
        const Footprint& f = feet[h];
        out[h].visible = f.visible;
        out[h].inliers = f.inliers;
        out[h].outliers = f.outliers;
        out[h].explained = static_cast<int>(f.explained.size());
        out[h].clutter = static_cast<int>(f.clutter.size());
        out[h].score = f.considered ? -delta_cost(state, f, params) : 0.0;
    }
    // Greedy descent on the global cost: add the hypothesis that lowers it most (the lower
    // index on ties), until none does.
    std::vector<char> chosen(feet.size(), 0);
    while (true) {
        int best = -1;
        double best_delta = 0.0;
        for (std::size_t h = 0; h < feet.size(); ++h) {
            if (chosen[h] || !feet[h].considered) continue;
            const double d = delta_cost(state, feet[h], params);
            if (d < best_delta) {
                best_delta = d;
                best = static_cast<int>(h);
            }
        }
        if (best < 0) break;
        const auto b = static_cast<std::size_t>(best);
        chosen[b] = 1;
        add(state, feet[b], best_delta);
        out[b].accepted = true;
        out[b].score = -best_delta;
    }
    return out;
}

}  // namespace pointkit
