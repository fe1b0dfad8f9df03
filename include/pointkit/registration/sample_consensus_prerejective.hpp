// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Global rigid alignment without an initial guess: RANSAC over feature correspondences with
/// pre-rejection of samples whose polygon edge lengths disagree (A. G. Buch, D. Kraft,
/// J.-K. Kämäräinen, H. G. Petersen, N. Krüger, "Pose Estimation using Local Structure-Specific
/// Shape and Appearance Context", ICRA 2013). Matches pcl::SampleConsensusPrerejective.

#include <cstdint>
#include <span>

#include "pointkit/core/descriptors.hpp"
#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/progress.hpp"
#include "pointkit/core/types.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit {

/// Parameters of sample_consensus_prerejective. Defaults are PCL's where PCL has one.
struct PrerejectiveParams {
    /// Inlier distance [m]: a transformed source point is an inlier when its nearest target point
    /// is closer than this (strictly), as PCL's setMaxCorrespondenceDistance. PCL's default is
    /// unbounded; there is no useful default without a scale, so this must be set.
    float max_correspondence_distance = 0.01f;
    int max_iterations = 5000;  ///< hypotheses drawn (setMaximumIterations; PCL's default 5000)
    /// Each sampled source point is matched to one of its k nearest target features in
    /// descriptor space, chosen at random (setCorrespondenceRandomness, PCL's default 2).
    int correspondence_randomness = 2;
    /// Pre-rejection: a sample survives when, for every polygon edge, the shorter of the source
    /// and target edge lengths is >= this fraction of the longer (setSimilarityThreshold, in
    /// [0, 1), PCL's default 0.75 of CorrespondenceRejectorPoly).
    float similarity_threshold = 0.75f;
    /// A hypothesis is acceptable only when at least this fraction of the source points are
    /// inliers (setInlierFraction, in [0, 1], PCL's default 0).
    float inlier_fraction = 0.0f;
    int samples = 3;    ///< points per sample (setNumberOfSamples, >= 3; PCL's default 3)
    uint64_t seed = 0;  ///< the hypotheses depend only on this, never on the thread count
    int threads = 0;    ///< 0 = default (see set_default_threads)
    const ProgressCallback* progress = nullptr;  ///< optional; may cancel (throws Cancelled)
};

/// What sample_consensus_prerejective found.
struct PrerejectiveResult {
    /// An acceptable hypothesis was found (PCL's hasConverged). When false the pose is the
    /// identity and must not be used.
    bool converged = false;
    Isometry3f T_target_source = Isometry3f::Identity();  ///< maps source points into the target
    float fitness = 0.0f;        ///< inlier fraction of the best hypothesis (over `candidates`)
    float inlier_mse = 0.0f;     ///< mean squared inlier distance [m²] (the score PCL minimises)
    Indices inliers;             ///< source indices, ascending (PCL's getInliers)
    Indices sample;              ///< source indices of the sample that gave the pose
    Indices sample_matches;      ///< their target matches
    int iterations = 0;          ///< hypotheses drawn
    int prerejected = 0;         ///< samples rejected by the edge-length test (PCL's debug count)
    int degenerate = 0;          ///< samples whose source or target points are (nearly) collinear
    std::size_t candidates = 0;  ///< source points with a finite position and a valid feature
};

/// Aligns `source` to `target` from their feature descriptors (row i describes point i), with
/// no initial guess.
///
/// As pcl::SampleConsensusPrerejective: every iteration draws `samples` distinct source points
/// uniformly, matches each to one of its `correspondence_randomness` nearest target features
/// (squared L2 in descriptor space, exact k-d tree), rejects the sample when an edge-length ratio
/// of the source and target polygons is below `similarity_threshold`, estimates the rigid
/// transform of the surviving sample (SVD, Umeyama), and scores it over all source points:
/// inliers are those whose nearest target point (`target_tree`) is closer than
/// `max_correspondence_distance`; the hypothesis is kept when its inlier fraction is at least
/// `inlier_fraction` and its inlier mean squared distance is the lowest so far (the first of
/// equal scores wins).
///
/// Deviations from PCL: source points with a NaN position or an invalid (NaN) feature row are
/// never sampled and are not counted in the fraction's denominator (PCL would sample them and
/// divide by the full size); target rows likewise are never matched. Samples whose source or
/// target points are collinear (the rotation is not fixed) are skipped and counted in
/// `degenerate` (PCL estimates an arbitrary rotation for them). Hypotheses are drawn in
/// sequence from a seeded std::mt19937_64 and scored in parallel; the best is chosen in
/// iteration order, so the result is the same for any thread count. A hypothesis's scoring stops
/// early once it can no longer reach `inlier_fraction` (same decision, less work).
/// @throws InvalidArgument for a bad parameter (named with its value), descriptor rows that do
///         not match the cloud sizes, descriptors of different dimensions, or a target tree not
///         built over `target`. Too few usable points (fewer than `samples` source candidates or
///         fewer than one target feature) give converged == false.
[[nodiscard]] PrerejectiveResult sample_consensus_prerejective(
    const PointCloud& source, const Descriptors& source_features, const PointCloud& target,
    const Descriptors& target_features, const KdTree& target_tree,
    const PrerejectiveParams& params = {});

}  // namespace pointkit
