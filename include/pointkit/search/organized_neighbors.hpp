// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Neighbour search on the image grid of an organized cloud (as PCL's OrganizedNeighbor is used:
/// look only at the pixels around a point instead of building a k-d tree).

#include <cstdint>
#include <vector>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit {

/// A rectangular window of pixels centred on a pixel, clipped at the image border.
struct OrganizedWindow {
    int half_width = 3;   ///< columns on each side of the centre [pixels]
    int half_height = 3;  ///< rows on each side of the centre [pixels]
};

/// The finite points in `window` around pixel (row, col), row-major order, centre included
/// when finite. Returns how many. @throws InvalidArgument when the cloud is not organized
/// (width * height != size()), the pixel is outside the image or the window is negative.
int organized_window_neighbors(const PointCloud& cloud, uint32_t row, uint32_t col,
                               const OrganizedWindow& window, Indices& indices);

/// The points of `window` around the pixel of point `index` closer than `radius` [m] to that
/// point (strictly, the point itself included), as KdTree::radius restricted to the
/// window: sorted by distance with ties broken by index unless `options.sorted` is false (then
/// row-major), at most `options.max_results` nearest when > 0. A non-finite point finds nothing.
int organized_radius(const PointCloud& cloud, int index, float radius,
                     const OrganizedWindow& window, Indices& indices,
                     std::vector<float>& sq_distances, const RadiusSearchOptions& options = {});

/// The k nearest points to point `index` among the finite points of `window` around its pixel,
/// nearest first (ties by index). Returns how many (< k when the window holds fewer).
int organized_knn(const PointCloud& cloud, int index, int k, const OrganizedWindow& window,
                  Indices& indices, std::vector<float>& sq_distances);

}  // namespace pointkit
