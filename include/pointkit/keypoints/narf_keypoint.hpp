// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// NARF key points on range images (B. Steder, R. B. Rusu, K. Konolige, W. Burgard, "Point
/// Feature Extraction on 3D Range Scans Taking into Account Object Boundaries", ICRA 2011):
/// points where the surface changes strongly in several directions within the support size,
/// or at borders, and that are stable to find again. Matches pcl::NarfKeypoint.

#include <cstddef>
#include <vector>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/features/range_image.hpp"
#include "pointkit/features/range_image_borders.hpp"

namespace pointkit {

/// Parameters of detect_narf_keypoints() (pcl::NarfKeypoint::Parameters; defaults are PCL's).
struct NarfKeypointParams {
    /// Diameter of the area a key point describes [m] (PCL's support_size); required, > 0.
    float support_size = 0.0f;
    /// Most key points returned, strongest first; 0 = no limit.
    int max_keypoints = 0;
    /// Minimum distance between key points, as a factor of support_size; >= 0.
    float min_distance_between_interest_points = 0.25f;
    /// Distance to keep from areas of high surface change, as a factor of the support radius
    /// (support_size / 2); > 0.
    float optimal_distance_to_high_surface_change = 0.25f;
    /// Smallest interest value of a key point, in [0, 1].
    float min_interest_value = 0.45f;
    /// Pixels with a lower surface-change score do not contribute; >= 0.
    float min_surface_change_score = 0.2f;
    /// Also put key points on straight edges (interest = mean of the value and the strongest
    /// single direction).
    bool add_points_on_straight_edges = false;
    /// Keep only 3 x 3 local maxima of the interest image.
    bool do_non_maximum_suppression = true;
    /// PCL's sparse interest image (its default): neighbourhoods whose best possible value is
    /// below min_interest_value are skipped, and each pixel is computed from the neighbourhood
    /// of the first pixel (row-major) whose 1.5 x support radius covers it. The result depends
    /// on that order: the centres are chosen in it on one thread, and evaluated in parallel
    /// (the same result for any thread count). false = every pixel from its own
    /// neighbourhood (PCL's complete interest image), in parallel.
    bool sparse_interest_image = true;
    /// Border extraction the interest values are computed from.
    RangeImageBorderParams borders = {};
    int threads = 0;  ///< 0 = default; never changes the result
};

/// NARF key points of a range image.
struct NarfKeypointResult {
    /// Pixel indices (row-major) of the key points, ascending: PCL's NarfKeypoint::compute
    /// output.
    Indices indices;
    std::vector<Eigen::Vector3f> positions;  ///< the pixels' 3D points [m], one per index
    std::vector<float> responses;            ///< the interest value at each index, in [0, 1]
    std::size_t candidates = 0;  ///< local maxima above min_interest_value before spacing
    /// Interest value per pixel (0 where not computed; PCL's getInterestImage).
    std::vector<float> interest_image;
    RangeImageBorders borders;  ///< the borders and surface changes used
};

/// NARF key points of `image` (pcl::NarfKeypoint with a pcl::RangeImageBorderExtractor).
///
/// As PCL: borders and surface changes are extracted (see extract_range_image_borders); for a
/// pixel p, every connected valid pixel q within the support radius R = support_size / 2 (its
/// immediate neighbours always) that is not a shadow border or veil point and whose surface
/// change s(q) >= min_surface_change_score adds to an 18-bin histogram of the change
/// direction's angle (seen from the sensor) the value s (s (1 - d/R) beyond 1 pixel), and lowers
/// a negative score (1 - s/2 max(0, 1 - d / (optimal R)))^2; the interest value is the negative
/// score times sqrt of the largest h_i h_j a(i, j) over bin pairs (a = the bins' normalised
/// angle difference). Key points are the (3 x 3 maximal) pixels with interest >=
/// min_interest_value, strongest first, at least min_distance_between_interest_points *
/// support_size apart; each is reported at the pixel its 3D point projects to.
/// Not provided (PCL's defaults leave them off): polynomial refinement of the key-point
/// position and the recursive scale-space reduction.
/// @throws InvalidArgument naming the parameter for a non-positive support size, a negative
///         count, factor or threshold, or bad border parameters.
[[nodiscard]] NarfKeypointResult detect_narf_keypoints(const RangeImage& image,
                                                       const NarfKeypointParams& params);

}  // namespace pointkit
