// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Border extraction on range images: obstacle borders (the last pixel of a foreground surface
/// before a jump in range), shadow borders (the first background pixel after it) and veil points
/// (the interpolated pixels in between), plus the border directions and surface-change scores
/// NARF key points build on (B. Steder et al., ICRA 2011). Matches
/// pcl::RangeImageBorderExtractor.

#include <cstddef>
#include <cstdint>
#include <vector>

#include "pointkit/features/range_image.hpp"

namespace pointkit {

/// Per-pixel border flags, bit positions as pcl::BorderTrait (so PCL's traits.to_ulong() equals
/// the mask).
enum BorderTrait : uint16_t {
    kObstacleBorder = 1u << 0,
    kShadowBorder = 1u << 1,
    kVeilPoint = 1u << 2,
    kShadowBorderTop = 1u << 3,
    kShadowBorderRight = 1u << 4,
    kShadowBorderBottom = 1u << 5,
    kShadowBorderLeft = 1u << 6,
    kObstacleBorderTop = 1u << 7,
    kObstacleBorderRight = 1u << 8,
    kObstacleBorderBottom = 1u << 9,
    kObstacleBorderLeft = 1u << 10,
    kVeilPointTop = 1u << 11,
    kVeilPointRight = 1u << 12,
    kVeilPointBottom = 1u << 13,
    kVeilPointLeft = 1u << 14,
};

/// Parameters of extract_range_image_borders() (pcl::RangeImageBorderExtractor::Parameters; the
/// defaults are PCL's).
struct RangeImageBorderParams {
    /// How far [pixels] to look for the range jump and its shadow border; >= 1.
    int pixel_radius_borders = 3;
    /// Window radius [pixels] of the local plane fit per pixel; >= 1.
    int pixel_radius_plane_extraction = 2;
    /// Radius [pixels] over which border directions are averaged; >= 0.
    int pixel_radius_border_direction = 2;
    /// Border score a pixel needs to be an obstacle border, in (0, 1].
    float minimum_border_probability = 0.8f;
    /// Radius [pixels] of the normals used for the principal curvature; >= 1.
    int pixel_radius_principal_curvature = 2;
    /// Also compute border directions and surface-change scores (needed by NARF key points).
    bool surface_changes = true;
    int threads = 0;  ///< 0 = default; never changes the result
};

/// Borders of a range image, one entry per pixel (row-major, as the image).
struct RangeImageBorders {
    std::vector<uint16_t> traits;  ///< BorderTrait mask per pixel
    /// Unit 3D direction of the border at obstacle-border pixels (pointing away from the
    /// obstacle, averaged over pixel_radius_border_direction); NaN elsewhere. Empty without
    /// surface_changes.
    std::vector<Eigen::Vector3f> border_directions;
    /// Surface change per pixel: 1 at borders with a direction, else the square root of the
    /// largest eigenvalue of the neighbouring normals' covariance; 0 on shadow borders, veil
    /// points and where undefined. Empty without surface_changes.
    std::vector<float> surface_change_scores;
    /// Direction of the surface change (the border direction, or the principal curvature
    /// direction); zero where the score is 0 for lack of data. Empty without surface_changes.
    std::vector<Eigen::Vector3f> surface_change_directions;
    std::size_t obstacle_borders = 0;
    std::size_t shadow_borders = 0;
    std::size_t veil_points = 0;

    [[nodiscard]] bool has(std::size_t pixel, BorderTrait trait) const {
        return (traits[pixel] & trait) != 0;
    }
};

/// Obstacle borders, shadow borders and veil points of `image` (pcl::RangeImageBorderExtractor::
/// compute, getBorderDirections, getSurfaceChangeScores).
///
/// As PCL: per valid pixel a plane is fitted to its window of radius pixel_radius_plane_extraction
/// (the nearest (r / step + 1)^2 points, then all within twice their distance); in each of the
/// four image directions the average of the next pixel_radius_borders pixels scores
/// 1 - sqrt(d_max^2 / d^2) when it is farther (d) than the plane's neighbours (d_max), negative
/// when nearer, 1 for a far range. Scores are raised by their neighbours', kept only where a
/// matching negative (shadow) score follows within pixel_radius_borders pixels and where they are
/// the maximum along the direction; the pixels in between become veil points.
/// Results are identical for any thread count; an empty image gives empty vectors.
/// @throws InvalidArgument naming the parameter for a radius out of range or a probability
///         outside (0, 1].
[[nodiscard]] RangeImageBorders extract_range_image_borders(
    const RangeImage& image, const RangeImageBorderParams& params = {});

}  // namespace pointkit
