// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Global hypothesis verification: which of several model-in-scene pose hypotheses are real,
/// decided jointly from how well the chosen set explains the scene (after A. Aldoma, F. Tombari,
/// L. Di Stefano, M. Vincze, "A Global Hypotheses Verification Method for 3D Object
/// Recognition", ECCV 2012; PCL's pcl::GlobalHypothesesVerification).
///
/// Each hypothesis is a model cloud (with normals) placed in the scene by T_scene_model. Its
/// visible points (normal facing the sensor) are inliers when a scene point lies within
/// `inlier_threshold`, outliers otherwise; the scene points within inlier_threshold of an
/// inlier are what it explains. Scene points within `clutter_radius` of the placed model whose
/// normal agrees with the nearest model point's but which no chosen hypothesis explains are
/// clutter (the paper's term for a hypothesis that covers part of a surface only). The cost of a
/// set of hypotheses is
///   - (scene points explained by exactly one) + multiple_weight * (points explained by several)
///   + outlier_weight * (outliers of the set) + clutter_weight * (clutter points of the set),
/// and the set is grown greedily: the hypothesis that lowers the cost most is added until none
/// lowers it (the paper minimises the same kind of cost by local search / simulated annealing;
/// greedy is a documented simplification that is exact when hypotheses do not overlap).

#include <cstddef>
#include <span>
#include <vector>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/types.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit {

/// Parameters of verify_hypotheses (defaults as pcl::GlobalHypothesesVerification where it has
/// one).
struct HypothesisVerificationParams {
    float inlier_threshold = 0.005f;  ///< model-to-scene distance of an inlier [m]
    float clutter_radius = 0.03f;     ///< neighbourhood of the placed model for clutter [m]
    float outlier_weight = 3.0f;      ///< cost of an outlier (PCL's regularizer is 3)
    float clutter_weight = 5.0f;      ///< cost of a clutter point (PCL's clutter_regularizer)
    float multiple_weight = 1.0f;     ///< cost of a scene point explained twice or more
    /// Clutter needs cos(angle between the scene and model normals) above this.
    float clutter_normal_cosine = 0.9f;
    /// A hypothesis is only considered when at least this fraction of its visible points are
    /// inliers (a cheap first cut; 0 = off).
    float min_inlier_fraction = 0.1f;
    int threads = 0;  ///< 0 = default (see set_default_threads)
};

/// One hypothesis: a model cloud (with normals, in model coordinates) and its pose.
struct Hypothesis {
    const PointCloud* model = nullptr;  ///< borrowed; must outlive the call
    Isometry3f T_scene_model = Isometry3f::Identity();
};

/// Per-hypothesis verdict.
struct HypothesisScore {
    bool accepted = false;
    int visible = 0;    ///< model points whose normal faces the sensor
    int inliers = 0;    ///< visible points with a scene point within inlier_threshold
    int outliers = 0;   ///< visible points without one
    int explained = 0;  ///< scene points it explains (alone)
    int clutter = 0;    ///< scene points it leaves as clutter (alone)
    /// Decrease of the global cost when this hypothesis was added (accepted ones), or the
    /// cost decrease it would give alone (rejected ones); larger is better.
    double score = 0.0;
};

/// Verifies `hypotheses` against `scene` (positions and normals; `scene_tree` over it; the
/// sensor at scene.sensor_origin). Returns one verdict per hypothesis, in input order.
/// Results are identical for any thread count.
/// @throws InvalidArgument for a bad parameter, a scene or model without normals, a null
///         model, or a tree not over the scene.
[[nodiscard]] std::vector<HypothesisScore> verify_hypotheses(
    const PointCloud& scene, const KdTree& scene_tree, std::span<const Hypothesis> hypotheses,
    const HypothesisVerificationParams& params = {});

}  // namespace pointkit
