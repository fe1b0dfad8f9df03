// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// NARF descriptors (Normal Aligned Radial Features; B. Steder, R. B. Rusu, K. Konolige,
/// W. Burgard, "Point Feature Extraction on 3D Range Scans Taking into Account Object
/// Boundaries", ICRA 2011): a 36-beam star over a patch of the range image seen along the
/// surface normal, each value the weighted change of the surface along its beam. Matches
/// pcl::NarfDescriptor (pcl::Narf36).

#include <array>
#include <cstddef>
#include <span>
#include <vector>

#include "pointkit/features/descriptor_result.hpp"
#include "pointkit/features/range_image.hpp"

namespace pointkit {

/// Values of a NARF descriptor (pcl::Narf36::descriptor).
inline constexpr int kNarfDescriptorSize = 36;

/// Parameters of compute_narf_descriptors() (pcl::NarfDescriptor::Parameters).
struct NarfDescriptorParams {
    /// Side of the surface patch a descriptor covers [m]; required, > 0.
    float support_size = 0.0f;
    /// Rotate each descriptor about the normal to its dominant orientation (PCL's default).
    bool rotation_invariant = true;
    /// With rotation_invariant: one row per dominant orientation (PCL's output: a point may give
    /// several rows, in order of strength) instead of only the strongest.
    bool all_rotations = false;
    int threads = 0;  ///< 0 = default; never changes the result
};

/// NARF descriptors with their poses.
struct NarfDescriptorResult {
    /// kNarfDescriptorSize values per row, each in [-0.5, 0.5]; name "narf" (PCD: pcl::Narf36's
    /// `descriptor[36]`). Invalid rows (no surface frame) are NaN.
    Descriptors descriptors;
    /// Per row: the query (position in `queries`, or the pixel index when all pixels are
    /// described) it describes.
    std::vector<int> query;
    /// Per row: the descriptor frame as pcl::Narf36's x, y, z [m] and roll, pitch, yaw [rad]
    /// (the frame's origin and orientation in the image's world frame).
    std::vector<std::array<float, 6>> poses;
    std::size_t invalid = 0;  ///< NaN rows
};

/// NARF descriptors of `image` at the pixels `queries` (row-major pixel indices, e.g.
/// detect_narf_keypoints' indices); every pixel when empty (as PCL without indices).
///
/// As pcl::Narf::extractFromRangeImage: the frame's z axis is the normal of the points within
/// support_size / 2 (distance-weighted PCA; the 15 nearest of the 5 x 5 window when there are
/// at most 10), its y axis the world's y projected; the image is resampled into a 10 x 10 patch
/// of side support_size in that frame (triangles between neighbouring pixels, far ranges
/// marked), upsampled to 20 x 20 with a 3 x 3 box blur, and each of the 36 beams (10 points from
/// the centre) gives atan2(sum of weighted height steps, support / 2) / pi. Rotation invariance
/// turns the star to the orientations scoring within 20 % of the best (at least 70 deg apart).
/// Pixels that are not valid give no row with all_rotations (as PCL) and a NaN row otherwise,
/// as do points without a frame. Results are identical for any thread count.
/// @throws InvalidArgument for a non-positive support size or a query outside the image.
[[nodiscard]] NarfDescriptorResult compute_narf_descriptors(const RangeImage& image,
                                                            const NarfDescriptorParams& params,
                                                            std::span<const int> queries = {});

}  // namespace pointkit
