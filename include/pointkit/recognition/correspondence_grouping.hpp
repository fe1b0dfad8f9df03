// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Correspondence grouping: from model-scene key point correspondences (descriptor matches, many
/// of them wrong) to groups that agree on one pose of the model in the scene, each with the pose
/// RANSAC finds for it.
///
/// - Geometric consistency: H. Chen, B. Bhanu, "3D Free-Form Object Recognition in Range Images
///   Using Local Surface Patches", Pattern Recognition Letters 2007. Matches
///   pcl::GeometricConsistencyGrouping.
/// - Hough 3D voting: F. Tombari, L. Di Stefano, "Object recognition in 3D scenes with occlusions
///   and clutter by Hough voting", PSIVT 2010. Matches pcl::Hough3DGrouping (with given local
///   reference frames, e.g. compute_board_lrf).
///
/// Convention (PCL's): Correspondence::query indexes the model key points, ::match the scene key
/// points; `distance` is the squared descriptor distance of the match.

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "pointkit/core/types.hpp"

namespace pointkit {

/// One group of mutually consistent correspondences and the pose it supports.
struct CorrespondenceGroup {
    /// The RANSAC inliers of the group (PCL's clustered correspondences), in group order.
    Correspondences correspondences;
    /// The group before RANSAC: the consensus set (geometric consistency) or the voters of the
    /// Hough maximum, in the order they were added / voted.
    Correspondences consensus;
    /// RANSAC's best rigid transform of the group (PCL's getBestTransformation): maps model
    /// coordinates into the scene. Identity when RANSAC found no model (`pose_found` false).
    Isometry3f T_scene_model = Isometry3f::Identity();
    bool pose_found = false;
    /// Hough: the value of the maximum's bin (interpolated votes); geometric consistency: the size
    /// of the consensus set.
    double votes = 0.0;
};

/// RANSAC over a group's correspondences (as pcl::CorrespondenceRejectorSampleConsensus inside
/// both PCL groupings: samples of 3, SVD estimate, pose of the best sample).
struct GroupingRansacParams {
    int max_iterations = 10000;  ///< PCL's groupings use 10000 (adaptive stop at p = 0.99)
    uint64_t seed = 0;           ///< the result depends only on this
};

/// Parameters of group_geometric_consistency.
struct GeometricConsistencyParams {
    /// Consensus size epsilon [m]: a correspondence j joins a group when, for every member k,
    /// | |s_k - s_j| - |m_k - m_j| | <= epsilon (PCL's setGCSize). Also RANSAC's inlier threshold.
    float consensus_size = 0.008f;
    /// A group is kept when it has more than this many correspondences (strict, as PCL's
    /// setGCThreshold; PCL's default 3).
    int threshold = 3;
    GroupingRansacParams ransac = {};
};

/// Geometric consistency grouping, as pcl::GeometricConsistencyGrouping: the correspondences are
/// sorted by increasing distance (stable: equal distances keep their input order); each one not
/// yet taken seeds a group, and every later-or-earlier untaken one (in sorted order) that is
/// consistent with all members so far joins it; groups with more than `threshold` members are
/// kept (their members are taken), their RANSAC inliers (threshold consensus_size) and pose
/// recorded. Groups come in seed order. Deviation: a correspondence with a non-finite point
/// neither seeds nor joins a group (in PCL its NaN distance test never fails, so it joins every
/// group).
/// @param model_points the model key points (indexed by Correspondence::query)
/// @param scene_points the scene key points (indexed by Correspondence::match)
/// @throws InvalidArgument for consensus_size not finite and > 0, threshold < 0, ransac
///         iterations < 1, or an index out of range.
[[nodiscard]] std::vector<CorrespondenceGroup> group_geometric_consistency(
    std::span<const Eigen::Vector3f> model_points, std::span<const Eigen::Vector3f> scene_points,
    const Correspondences& correspondences, const GeometricConsistencyParams& params = {});

/// Parameters of group_hough_3d.
struct Hough3dParams {
    float bin_size = 0.01f;  ///< edge of a Hough bin [m] (setHoughBinSize); RANSAC's threshold
    /// A bin is a group when its value is >= this (setHoughThreshold). A value in [-1, 0) means
    /// the fraction -threshold of the largest bin value (PCL's convention).
    double threshold = 5.0;
    /// Each vote is shared among the 8 bins around it by trilinear weights (setUseInterpolation;
    /// PCL's default true); otherwise it goes whole to its bin.
    bool interpolation = true;
    /// Votes weigh 1 - distance / max distance (setUseDistanceWeight; PCL's default false).
    bool distance_weight = false;
    GroupingRansacParams ransac = {};
};

/// Hough 3D grouping, as pcl::Hough3DGrouping with the frames given (setInputRf/setSceneRf).
///
/// Training: the model's reference point is the centroid c of the finite model key points; each
/// model key point m stores c - m in its own frame F_m (row-major axes: v = F_m (c - m)). Voting:
/// correspondence (m, s) votes for s + F_s^T v in the scene. The Hough grid spans the votes'
/// bounding box from its minimum corner, ceil(extent / bin_size) bins per axis (a vote exactly on
/// the far face of a whole number of bins falls outside, as in PCL). A bin is a maximum when its
/// value reaches the threshold and no face neighbour (6-neighbourhood) is larger; its voters
/// (every correspondence that put weight in it, in correspondence order) form the group; groups
/// come in bin order (x fastest, then y, z), as PCL. RANSAC (threshold bin_size) gives each
/// group's inliers and pose.
///
/// Deviations: correspondences whose model or scene frame (or point) is not finite do not vote
/// (PCL's NaN votes are undefined behaviour, in practice dropped); bins no vote reached are never
/// maxima (PCL reports empty groups for them when the threshold is <= 0). Votes are computed in
/// PCL's float arithmetic and accumulated in double, so maxima and voters are PCL's.
/// @param model_frames one frame per model key point (row 0 x, row 1 y, row 2 z axis)
/// @param scene_frames one frame per scene key point
/// @throws InvalidArgument for a bin_size not finite and > 0, a threshold < -1 or not finite,
///         ransac iterations < 1, frames of the wrong length, or an index out of range.
[[nodiscard]] std::vector<CorrespondenceGroup> group_hough_3d(
    std::span<const Eigen::Vector3f> model_points, std::span<const Eigen::Matrix3f> model_frames,
    std::span<const Eigen::Vector3f> scene_points, std::span<const Eigen::Matrix3f> scene_frames,
    const Correspondences& correspondences, const Hough3dParams& params = {});

}  // namespace pointkit
