// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Screened Poisson surface reconstruction (M. Kazhdan, M. Bolitho, H. Hoppe, "Poisson Surface
/// Reconstruction", SGP 2006; M. Kazhdan, H. Hoppe, "Screened Poisson Surface Reconstruction",
/// ACM TOG 32(3), 2013). The counterpart of pcl::Poisson and Open3D's
/// TriangleMesh::CreateFromPointCloudPoisson, which both wrap Kazhdan's PoissonRecon; this is
/// pointkit's own implementation (PoissonRecon is not a Debian library), described with its
/// deviations in docs/surface.md.
///
/// The indicator function chi of the solid minimises, in the domain cube scaled to [0, 1]^3,
///   E(chi) = integral |grad chi - V|^2 + alpha 2^d (A / N) sum_s chi(p_s)^2,
/// where V = sum_s (A / N) n_s psi_s is the oriented samples' normal field smoothed by a trilinear
/// kernel psi_s of the level's cell size, A the estimated surface area and N the sample count
/// (the screening weight is scaled by 2^d at level d as in the paper, section 4). It is
/// discretised with trilinear hat functions on the nodes of each level's grid and solved by
/// conjugate gradients level after level (cascadic multigrid): the coarse levels on the full
/// domain cube, the finer ones on an adaptive narrow band of cells around the samples (the
/// octree's refined part), their band boundary held at the coarser solution. The surface is the
/// iso-level of chi at the samples' mean value, extracted on the finest level by marching
/// tetrahedra (the Kuhn subdivision of each cell), which is watertight and manifold by
/// construction.

#include <cstddef>
#include <vector>

#include "pointkit/core/mesh.hpp"
#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/progress.hpp"

namespace pointkit {

/// Parameters of reconstruct_poisson(). Names and defaults follow PoissonRecon / Open3D.
struct PoissonParams {
    int depth = 8;  ///< finest level: 2^depth cells along the domain cube's side (1..10)
    float point_weight = 4.0f;  ///< screening weight alpha (0 = unscreened Poisson, 2006)
    /// A finest-level cell is refined (solved at that level) only when its parent cell holds at
    /// least this many samples; sparser samples are represented by the coarser levels.
    float samples_per_node = 1.5f;
    float scale = 1.1f;  ///< domain cube side / the samples' bounding-cube side (> 1)
    /// Trimming: when > 0, vertices whose density is below this quantile of all vertex densities
    /// (or zero: no sample within the density kernel) are removed with their triangles, components
    /// smaller than 1% of the largest are dropped, and the holes left are filled so the mesh is
    /// closed again. In [0, 1).
    float trim_quantile = 0.0f;
    int band_width = 4;           ///< cells around the samples solved at each fine level (>= 2)
    int max_cg_iterations = 200;  ///< per level
    float cg_tolerance = 1e-4f;   ///< relative residual at which a level's solve stops
    int threads = 0;              ///< 0 = default (see set_default_threads)
    const ProgressCallback* progress = nullptr;  ///< optional; may cancel (throws Cancelled)
};

/// What reconstruct_poisson() produced.
struct PoissonResult {
    Mesh mesh;  ///< outward-oriented triangles
    /// Per mesh vertex: the sample density there (samples per cell of level depth - 2, trilinear
    /// estimate), as Open3D's `densities`; low values mark surface far from the data.
    std::vector<float> densities;
    float iso_value = 0.0f;             ///< mean of chi at the samples
    std::size_t samples = 0;            ///< points with a finite position and normal used
    std::size_t band_nodes = 0;         ///< unknowns at the finest level
    int cg_iterations = 0;              ///< summed over levels
    std::size_t trimmed_triangles = 0;  ///< removed by trimming
    std::size_t holes_filled = 0;       ///< by trimming's hole filling
    std::size_t holes_left_open = 0;    ///< loops hole filling could not close
};

/// Reconstructs a closed surface from `cloud`'s points and normals (normals need not be unit;
/// they are normalised; they must point outward). Points with a non-finite position or normal,
/// or a zero normal, are skipped. The result is identical for any thread count.
/// @throws InvalidArgument when the cloud has no normals, fewer than 3 usable points, or a
///         parameter is out of range (naming it and its value).
[[nodiscard]] PoissonResult reconstruct_poisson(const PointCloud& cloud,
                                                const PoissonParams& params = {});

}  // namespace pointkit
