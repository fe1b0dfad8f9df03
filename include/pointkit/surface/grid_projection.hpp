// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Grid projection surface reconstruction (R. Li, L. Liu, L. Phan, S. Abeysinghe, C. Grimm,
/// T. Ju, "Polygonizing extremal surfaces with manifold guarantees", SPM 2010). The counterpart
/// of pcl::GridProjection: the cloud is binned in cubic cells; every cell within `padding_size`
/// cells of a point evaluates, from the points of its (2·padding + 1)³ neighbourhood, a vector
/// field (Gaussian-weighted mean normal, pointing away from the density maximum) at one corner
/// and projects its centre on the surface (the field's sign change along the normal, found by
/// binary search). A grid edge whose end vectors point apart across a density maximum is crossed
/// by the surface and gives one quad joining the projected centres of the four cells around it.
/// The quads are PCL's; pointkit welds the shared vertices, orients every quad by the input
/// normals and splits it in two triangles (docs/surface.md).

#include <cstddef>
#include <vector>

#include <Eigen/Core>

#include "pointkit/core/mesh.hpp"
#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/progress.hpp"

namespace pointkit {

/// Parameters of grid_projection(). Names and defaults follow PCL's setters.
struct GridProjectionParams {
    /// Cell size [m] (PCL setResolution; > 0). As in PCL, a cloud whose bounding box is larger
    /// than 1 in some axis is first scaled into the unit box, so there the resolution is a
    /// fraction of the largest side (see `scale_to_unit_box`).
    double resolution = 0.001;
    /// Neighbourhood half-width in cells (PCL setPaddingSize; >= 1): the field of a cell uses the
    /// points of the (2·padding_size + 1)³ cells around it, and its Gaussian has
    /// σ² = ((padding_size + 1)·resolution / 2)².
    int padding_size = 3;
    /// PCL setNearestNeighborNum (>= 1). PCL 1.13's reconstruction never reads it (its k-nearest
    /// variants are not called), so it has no effect; kept so PCL parameter sets carry over.
    int nearest_neighbors = 50;
    /// Maximum bisection depth of the surface search along a cell's normal or a grid edge
    /// (PCL setMaxBinarySearchLevel; >= 0).
    int max_binary_search_level = 10;
    /// PCL's normalisation of clouds larger than the unit box (positions divided by the largest
    /// bounding-box side, the resolution unchanged). False keeps the resolution in metres for any
    /// cloud size.
    bool scale_to_unit_box = true;
    /// Orders each quad so that its normal agrees with the input normals near its grid edge
    /// (Gaussian-weighted sum, unflipped), then makes the mesh edge-manifold and consistent:
    /// on an edge of more than two quads the later ones are removed, quads are flipped across
    /// shared edges (each piece keeps the orientation of its majority) and the few that
    /// contradict an oriented neighbour are removed. False keeps all of PCL's quads in PCL's
    /// vertex order (fixed per edge axis).
    bool orient = true;
    int threads = 0;                             ///< 0 = default; never changes the result
    const ProgressCallback* progress = nullptr;  ///< optional; may cancel (throws Cancelled)
};

/// What grid_projection() produced.
struct GridProjectionResult {
    /// One vertex per cell used by a quad (its projected centre), two triangles per quad
    /// (quad a-b-c-d gives a-b-c and a-c-d).
    Mesh mesh;
    /// PCL's polygons (less those `orient` removed), as indices into `mesh.vertices`, in
    /// ascending order of the cell (x, then y, then z index) and edge axis that made them;
    /// PCL's own output repeats the four vertices of every quad (4 × quads points).
    std::vector<Eigen::Vector4i> quads;
    std::size_t cells = 0;      ///< cells evaluated (occupied cells and their padding)
    std::size_t flipped = 0;    ///< quads reversed by `orient` relative to PCL's order
    std::size_t removed = 0;    ///< quads removed by `orient` (non-manifold or contradicting)
    double scale_factor = 1.0;  ///< the unit-box scaling applied (1 when none)
};

/// Reconstructs a quad mesh from `cloud` (positions and normals). Points with a non-finite
/// position or normal are ignored. The cells are evaluated in parallel and the quads are
/// gathered in cell order, so the result is identical for any thread count. An empty cloud
/// gives an empty mesh.
/// @throws InvalidArgument when the cloud has no normals, a parameter is out of range, or the
///         grid would exceed 2^20 cells per axis (naming the value).
[[nodiscard]] GridProjectionResult grid_projection(const PointCloud& cloud,
                                                   const GridProjectionParams& params = {});

}  // namespace pointkit
