// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Robust model fitting by sample consensus: RANSAC (Fischler, Bolles, "Random Sample Consensus:
/// A Paradigm for Model Fitting with Applications to Image Analysis and Automated Cartography",
/// CACM 1981) and MSAC (Torr, Zisserman, "MLESAC: A New Robust Estimator with Application to
/// Estimating Image Geometry", CVIU 2000). Follows pcl::SACSegmentation with
/// pcl::RandomSampleConsensus / pcl::MEstimatorSampleConsensus and the models
/// pcl::SampleConsensusModel{Plane,Sphere,Cylinder,Line}: the same coefficient layouts, the same
/// distance definitions, the same probability-based stopping rule and the same optional
/// least-squares refinement (optimizeModelCoefficients) followed by re-selection of the inliers.
/// The per-model entry points (fit_plane, fit_sphere, fit_cylinder, fit_line) live in
/// sac_plane.hpp, sac_sphere.hpp, sac_cylinder.hpp and sac_line.hpp.

#include <cstdint>
#include <limits>
#include <span>
#include <string_view>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/progress.hpp"

namespace pointkit {

/// Geometric model to fit; the coefficient layout is PCL's (pcl::SacModel).
enum class SacModel : uint8_t {
    kPlane,     ///< 4 coefficients a b c d: a x + b y + c z + d = 0 with (a, b, c) unit
    kSphere,    ///< 4 coefficients cx cy cz r [m]
    kCylinder,  ///< 7 coefficients: point on axis (3), unit axis direction (3), radius [m]
    kLine,      ///< 6 coefficients: point on line (3), unit direction (3)
};

/// Scoring of a hypothesis.
enum class SacEstimator : uint8_t {
    kRansac,  ///< number of points within the threshold (pcl::RandomSampleConsensus)
    kMsac,    ///< sum of min(distance, threshold), lower is better (pcl::MEstimatorSampleConsensus)
};

/// Why the hypothesis loop ended.
enum class SacStop : uint8_t {
    kProbability,    ///< enough iterations for `probability` of an outlier-free sample (PCL's k)
    kMaxIterations,  ///< reached `max_iterations`
    kTooManySkips,   ///< 10 * max_iterations samples gave no valid model (PCL's max_skip)
    kNoGoodSample,   ///< no non-degenerate sample found in kMaxSampleChecks draws
    kTooFewPoints,   ///< fewer candidate points than the model's sample size
};

/// Name of a stop reason ("probability", "max-iterations", ...).
[[nodiscard]] std::string_view to_string(SacStop stop);
/// Name of a model ("plane", "sphere", "cylinder", "line").
[[nodiscard]] std::string_view to_string(SacModel model);

/// Draws of a random sample before the sampler gives up on finding a non-degenerate one
/// (PCL's max_sample_checks_).
inline constexpr int kMaxSampleChecks = 1000;

/// Parameters of fit_sac_model. Defaults are PCL's SACSegmentation defaults where PCL has one.
struct SacParams {
    /// Inlier threshold [m]: a point is an inlier when its distance to the model is <= this.
    /// For the cylinder the distance is PCL's weighted one (see normal_distance_weight).
    float distance_threshold = 0.01f;
    int max_iterations = 1000;  ///< hypotheses evaluated at most (>= 1)
    double probability = 0.99;  ///< desired probability of one outlier-free sample, in (0, 1)
    SacEstimator estimator = SacEstimator::kRansac;
    bool refine = true;  ///< least-squares refit on the inliers, then re-select them
    uint64_t seed = 0;   ///< the random samples depend only on this (not on threads)
    /// Cylinder only: d = w * angle(normal, radial direction) [rad] + (1 - w) * |dist - r| [m]
    /// (pcl::SampleConsensusModelCylinder's setNormalDistanceWeight), w in [0, 1].
    float normal_distance_weight = 0.1f;
    float radius_min =
        0.0f;  ///< sphere and cylinder: hypotheses with a smaller radius are rejected [m]
    float radius_max = std::numeric_limits<float>::infinity();  ///< ... or a larger one [m]
    /// Rounds of refit + re-selection when `refine` (stops early when the inliers no longer
    /// change). PCL does 1; a few more converge to the plane consistent with its own inliers and
    /// make the result almost independent of the seed on thick, noisy planes.
    int max_refinements = 10;
    int threads = 0;  ///< 0 = default (see set_default_threads); results never depend on it
    const ProgressCallback* progress = nullptr;  ///< optional; may cancel (throws Cancelled)
};

/// What fit_sac_model found.
struct SacResult {
    bool success = false;  ///< a model was found (false: see `stop`; coefficients empty)
    SacModel model = SacModel::kPlane;
    Eigen::VectorXf coefficients;  ///< final model in PCL's layout (refined when params.refine)
    Eigen::VectorXf unrefined_coefficients;  ///< best hypothesis before refinement
    Indices inliers;     ///< ascending indices (into the cloud) within the threshold
    Indices sample;      ///< the minimal sample that gave the best hypothesis
    int iterations = 0;  ///< hypotheses evaluated (degenerate samples not counted, as PCL)
    int skipped = 0;     ///< samples whose model could not be computed or was rejected
    SacStop stop = SacStop::kMaxIterations;
    double score = 0.0;          ///< best score: inlier count (RANSAC) or penalty (MSAC)
    std::size_t candidates = 0;  ///< points considered (finite, in `indices`, finite normal)
    bool refined = false;        ///< refinement ran and changed the model
    int refinements = 0;         ///< refit rounds done
};

/// Fits `model` to the points of `cloud` (all of them, or `indices`) by sample consensus.
///
/// Points with a non-finite position are skipped (and, for the cylinder, points whose normal is
/// not finite). Samples are drawn uniformly without replacement by a std::mt19937_64 seeded with
/// `params.seed`; a sample is redrawn (up to kMaxSampleChecks times) when it is degenerate for
/// the model (coincident or collinear points for the plane, coincident points for the line,
/// coplanar points for the sphere, identical points for the cylinder). Each hypothesis is scored
/// over all candidates (in parallel, with a fixed chunking, so results never depend on the
/// thread count); the loop stops after k = log(1 - probability) / log(1 - w^s) hypotheses, w the
/// best inlier ratio so far and s the sample size, or after max_iterations (PCL's rule).
///
/// Refinement: plane and line by PCA of the inliers (PCL), sphere and cylinder by
/// Levenberg-Marquardt on the inlier distances (PCL's optimizeModelCoefficients); the inliers are
/// then re-selected with the refined model, as pcl::SACSegmentation does, and the two steps are
/// repeated up to max_refinements times until the inliers are stable. The refined plane
/// normal keeps the sign of the hypothesis (PCL's may flip).
///
/// @throws InvalidArgument for a bad parameter (named with its value), an index out of range,
///         a cloud without finite points, or a cylinder fit on a cloud without normals.
///         Too few candidates or no usable sample give success == false and the reason in stop.
[[nodiscard]] SacResult fit_sac_model(const PointCloud& cloud, SacModel model,
                                      const SacParams& params = {},
                                      std::span<const int> indices = {});

/// Distance of every point in `indices` (all points when empty) to `coefficients` of `model`,
/// as fit_sac_model measures it (NaN for non-finite points). Needs normals for the cylinder.
[[nodiscard]] std::vector<float> sac_distances(const PointCloud& cloud, SacModel model,
                                               const Eigen::VectorXf& coefficients,
                                               const SacParams& params = {},
                                               std::span<const int> indices = {});

}  // namespace pointkit
