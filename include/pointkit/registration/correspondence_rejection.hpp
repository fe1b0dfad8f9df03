// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Correspondence rejectors, usable one by one or composed as a pipeline (Rusinkiewicz, Levoy,
/// "Efficient Variants of the ICP Algorithm", 3DIM 2001; Holz et al., "Registration with the
/// Point Cloud Library", IEEE RAM 2015). Each matches the
/// pcl::registration::CorrespondenceRejector* class named in its comment. Correspondence distances
/// are squared [m^2], as produced by estimate_correspondences (and PCL's CorrespondenceEstimation).

#include <cstdint>
#include <span>
#include <variant>
#include <vector>

#include "pointkit/core/types.hpp"

namespace pointkit {

/// Keeps correspondences with distance < max_distance^2 (strict, as
/// pcl::registration::CorrespondenceRejectorDistance, whose setMaximumDistance squares its input).
struct RejectByDistance {
    float max_distance = 1.0f;  ///< [m]
};

/// Keeps correspondences with distance <= factor * median distance (of the squared distances,
/// upper median for an even count), as pcl::registration::CorrespondenceRejectorMedianDistance.
/// Adapts to the current alignment: the threshold shrinks as ICP converges.
struct RejectByMedianDistance {
    double factor = 1.0;  ///< multiple of the median squared distance (PCL's setMedianFactor)
};

/// Keeps, for every target (match) index, only its closest correspondence (the first in input
/// order among equal distances), as pcl::registration::CorrespondenceRejectorOneToOne. The
/// output is ordered by match index, as PCL's. Negative match indices are dropped.
struct RejectOneToOne {};

/// Keeps the inliers of the best rigid transform found by RANSAC over the correspondences
/// (samples of 3 pairs, SVD estimate, inlier when |T s - t| < inlier_threshold), as
/// pcl::registration::CorrespondenceRejectorSampleConsensus. When no model is found, or it has
/// fewer than 3 inliers, every correspondence is kept (PCL does the same). Needs the points.
struct RejectSampleConsensus {
    float inlier_threshold = 0.05f;  ///< [m] (PCL's default)
    int max_iterations = 1000;       ///< RANSAC iterations (PCL's default)
    bool refine =
        false;  ///< re-estimate from the inliers and re-select until stable (PCL's setRefine)
    uint64_t seed = 0;  ///< random seed (fixed: results are reproducible)
};

/// Keeps correspondences whose source and target normals have dot product > min_cosine, as
/// pcl::registration::CorrespondenceRejectorSurfaceNormal (its threshold is this cosine).
/// Pairs with a non-finite normal are rejected. Source normals must be in the target frame.
struct RejectByNormalCompatibility {
    double min_cosine = 0.8660254037844387;  ///< cos(30 deg)
};

/// Keeps the best overlap_ratio fraction by distance (at least min_correspondences, at most
/// all), sorted by increasing distance, as pcl::registration::CorrespondenceRejectorTrimmed.
struct RejectTrimmed {
    float overlap_ratio = 0.5f;   ///< fraction kept, clamped to [0, 1] (PCL clamps too)
    int min_correspondences = 0;  ///< lower bound on the number kept
};

/// One stage of a rejection pipeline.
using CorrespondenceRejector =
    std::variant<RejectByDistance, RejectByMedianDistance, RejectOneToOne, RejectSampleConsensus,
                 RejectByNormalCompatibility, RejectTrimmed>;

/// What the rejectors that look at geometry need: the points (source already mapped into the
/// target frame) and, for normal compatibility, the normals (source normals rotated likewise).
/// Correspondence indices index these spans.
struct RejectionInput {
    std::span<const Eigen::Vector3f> source = {};
    std::span<const Eigen::Vector3f> target = {};
    std::span<const Eigen::Vector3f> source_normals = {};
    std::span<const Eigen::Vector3f> target_normals = {};
};

[[nodiscard]] Correspondences reject_by_distance(const Correspondences& in,
                                                 const RejectByDistance& params);
/// @param median_out when not null, receives the median squared distance (0 for empty input).
[[nodiscard]] Correspondences reject_by_median_distance(const Correspondences& in,
                                                        const RejectByMedianDistance& params,
                                                        double* median_out = nullptr);
[[nodiscard]] Correspondences reject_one_to_one(const Correspondences& in);

/// Result of RANSAC rejection: the inliers and the transform they support.
struct SampleConsensusRejection {
    Correspondences inliers;
    Isometry3d T_target_source = Isometry3d::Identity();  ///< identity when no model was found
    bool model_found = false;
};
[[nodiscard]] SampleConsensusRejection reject_sample_consensus(
    const Correspondences& in, std::span<const Eigen::Vector3f> source,
    std::span<const Eigen::Vector3f> target, const RejectSampleConsensus& params = {});

[[nodiscard]] Correspondences reject_by_normal_compatibility(
    const Correspondences& in, std::span<const Eigen::Vector3f> source_normals,
    std::span<const Eigen::Vector3f> target_normals,
    const RejectByNormalCompatibility& params = {});
[[nodiscard]] Correspondences reject_trimmed(const Correspondences& in,
                                             const RejectTrimmed& params = {});

/// Applies one rejector. @throws InvalidArgument when a parameter is invalid or the input lacks
/// what the rejector needs (points for RANSAC, normals for normal compatibility) or an index is
/// out of range of those spans.
[[nodiscard]] Correspondences reject_correspondences(const Correspondences& in,
                                                     const CorrespondenceRejector& rejector,
                                                     const RejectionInput& input = {});
/// Applies the rejectors in order, each on the previous one's output (PCL's ICP chains its
/// rejectors the same way).
[[nodiscard]] Correspondences reject_correspondences(
    const Correspondences& in, std::span<const CorrespondenceRejector> pipeline,
    const RejectionInput& input = {});

}  // namespace pointkit
