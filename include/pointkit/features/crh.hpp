// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Camera Roll Histogram of a view and the roll alignment of two views (A. Aldoma, N. Blodow,
/// D. Gossow, S. Gedikli, R. B. Rusu, M. Vincze, G. Bradski, "CAD-Model Recognition and 6DOF Pose
/// Estimation Using 3D Cues", ICCV Workshops 2011). Matches pcl::CRHEstimation and
/// pcl::CRHAlignment: the global pipeline's step from a 5-DoF match (VFH/CVFH, blind to the roll
/// about the viewing ray) to a 6-DoF pose.

#include <span>
#include <vector>

#include <Eigen/Geometry>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/features/descriptor_result.hpp"

namespace pointkit {

/// Roll bins of the CRH (4 degrees each) and the length of the descriptor (PCL's Histogram<90>).
constexpr int kCrhSize = 90;

/// The 90-value CRH (name `crh`) of the view `indices` of `cloud` (all points when empty), as
/// one descriptor row: the spectrum of the histogram of normal directions about the viewing
/// ray through `centroid` (the view's centroid as VFH or CVFH computed it, in the camera frame,
/// camera at the origin).
///
/// As pcl::CRHEstimation: the rotation R (about -centroid x z, by -asin |-c/|c| x z|) that
/// PCL uses to turn the viewing ray towards the camera's z axis is applied to every normal;
/// each normal votes sqrt(nx^2 + ny^2) into bin floor((atan2(ny, nx) + pi) / 4 deg) of 90
/// bins, the histogram is divided by its sum, and its real DFT X (46 coefficients) is stored
/// as X0, Re X1, Im X1, ..., Re X44, Im X44, Re X45. Values are the DFT of the histogram
/// except X0, which is 1 (PCL divides the spectrum by X0 in place, which rescales X0 only).
///
/// Only points with finite position and normal vote. No votes (empty view, or every normal
/// along the ray) give a NaN row (`invalid` = 1).
/// @throws InvalidArgument when the cloud has no normals, an index is out of range, or the
///         centroid is not finite.
[[nodiscard]] DescriptorResult compute_crh(const PointCloud& cloud, const Eigen::Vector3f& centroid,
                                           std::span<const int> indices = {});

/// Parameters of align_crh (defaults are pcl::CRHAlignment's).
struct CrhAlignmentParams {
    int max_peaks = 5;              ///< roll hypotheses at most
    float quantile = 0.2f;          ///< only the best quantile * 180 correlation values are peaks
    float accept_threshold = 0.8f;  ///< ... with at least this fraction of the best value
};

/// One roll hypothesis.
struct CrhRoll {
    /// PCL's roll angle [deg], in 2-degree steps: the input view is the target view rolled by
    /// -angle_deg about the viewing ray (so a view rolled by +30 deg gives 330).
    float angle_deg = 0.0f;
    float score = 0.0f;  ///< phase correlation at that roll (the best is first)
    /// T_input_target: maps the target view's points onto the input view's. PCL's
    /// pcl::CRHAlignment::getTransforms holds the inverse of this matrix.
    Eigen::Matrix4f T_input_target = Eigen::Matrix4f::Identity();
};

/// Roll hypotheses between two views from their CRHs (each a kCrhSize span) and centroids, as
/// pcl::CRHAlignment::align: the phase correlation of the two spectra, zero-padded to 180
/// complex values (PCL puts the Nyquist term at index 89), inverted; the best peaks (see
/// CrhAlignmentParams; peaks within 5 bins of a kept one are dropped) give the roll angles,
/// best first, each with the 6-DoF transform that aligns the target to the input.
/// @throws InvalidArgument when a CRH has the wrong length or NaN values, or parameters are out
///         of range (max_peaks >= 1, quantile in (0, 1], accept_threshold in [0, 1]).
[[nodiscard]] std::vector<CrhRoll> align_crh(std::span<const float> input_crh,
                                             std::span<const float> target_crh,
                                             const Eigen::Vector3f& input_centroid,
                                             const Eigen::Vector3f& target_centroid,
                                             const CrhAlignmentParams& params = {});

}  // namespace pointkit
