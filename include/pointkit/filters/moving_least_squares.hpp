// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Moving least squares smoothing and upsampling (M. Alexa, J. Behr, D. Cohen-Or, S. Fleishman,
/// D. Levin, C. T. Silva, "Computing and Rendering Point Set Surfaces", IEEE TVCG 9(1), 2003).
/// Follows the conventions of pcl::MovingLeastSquares (pcl/surface/mls.h, PCL 1.13): a PCA plane
/// per neighbourhood, a Gaussian-weighted bivariate polynomial fitted to the heights above it, the
/// query point projected onto that polynomial, and PCL's four upsampling methods.

#include <cstddef>
#include <cstdint>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/progress.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit {

/// How a point is moved onto the fitted surface (PCL's MLSResult::ProjectionMethod).
enum class MlsProjection {
    none,        ///< onto the local PCA plane only (the polynomial is not used)
    simple,      ///< along the plane normal onto the polynomial (PCL's default)
    orthogonal,  ///< to the closest point of the polynomial (Newton iterations)
};

/// Which points are produced (PCL's MovingLeastSquares::UpsamplingMethod, without DISTINCT_CLOUD).
enum class MlsUpsampling {
    none,                ///< one output per input point: the input point projected
    sample_local_plane,  ///< a square grid (upsampling_step) inside a disc (upsampling_radius) of
                         ///< each point's plane, lifted onto the polynomial
    random_uniform_density,  ///< random samples in the half-radius disc until a neighbourhood
                             ///< holds point_density points (seeded per input point)
    voxel_grid_dilation,     ///< the input's voxel grid dilated, each voxel projected onto the
                             ///< surface fitted at its nearest input point
};

/// Parameters of moving_least_squares(). Defaults are PCL's unless stated.
struct MlsParams {
    float radius = 0.0f;  ///< neighbourhood radius [m] (setSearchRadius); required, > 0
    int order = 2;        ///< polynomial order 0-3 (setPolynomialOrder); 0 and 1 keep the
                          ///< PCA plane, as PCL (its fit starts at order 2)
    MlsProjection projection = MlsProjection::simple;  ///< setProjectionMethod
    bool compute_normals = false;  ///< output normals from the fit, curvature from the PCA
    /// Squared width h^2 of the Gaussian weight exp(-d^2 / h^2) [m^2]; 0 = radius^2, PCL's
    /// default (PCL 1.13 stores setSqrGaussParam but always weights with radius^2).
    double sqr_gauss_param = 0.0;
    MlsUpsampling upsampling = MlsUpsampling::none;  ///< setUpsamplingMethod
    float upsampling_radius = 0.0f;  ///< sample_local_plane: disc radius [m] (setUpsamplingRadius)
    float upsampling_step = 0.0f;    ///< sample_local_plane: grid step [m] (setUpsamplingStepSize)
    int point_density = 0;           ///< random_uniform_density: desired points per radius ball
                                     ///< (setPointDensity); 0 = only project the input points
    uint64_t seed = 0;  ///< random_uniform_density: point i draws from a generator seeded by
                        ///< (seed, i), so results do not depend on threads (PCL: random_device)
    float dilation_voxel_size = 1.0f;  ///< voxel_grid_dilation: voxel edge [m]
                                       ///< (setDilationVoxelSize)
    int dilation_iterations = 0;       ///< voxel_grid_dilation: dilations (setDilationIterations)
    int threads = 0;                   ///< 0 = default thread count; never changes the result
    const ProgressCallback* progress = nullptr;  ///< optional; may cancel (throws Cancelled)
};

/// What moving_least_squares() produced.
struct MlsResult {
    /// The output points (unorganized). Colours, intensities and labels are copied from each
    /// point's source point; normals and curvatures are filled when compute_normals is set
    /// (NaN normal where the plane is undefined), and absent otherwise (the input's normals,
    /// curvatures and extra fields no longer describe the moved points and are not copied).
    PointCloud cloud;
    /// For each output point, the input point whose fit produced it (PCL's
    /// getCorrespondingIndices()).
    Indices source_indices;
    std::size_t nonfinite = 0;          ///< input points with a NaN position (skipped)
    std::size_t too_few_neighbors = 0;  ///< finite input points with < 3 neighbours: no output
    std::size_t plane_only = 0;  ///< points with 3 .. (order+1)(order+2)/2 - 1 neighbours (order
                                 ///< >= 2): too few for the polynomial, projected onto the plane
    std::size_t degenerate = 0;  ///< neighbourhoods on a line: the point is output once,
                                 ///< unchanged, with a NaN normal (voxel dilation skips it)
};

/// Smooths (and optionally upsamples) `cloud` by moving least squares, as
/// pcl::MovingLeastSquares<PointT, PointNormal> with a k-d tree.
///
/// For every finite input point q: the neighbours N are the points closer than `radius`
/// (q included). With |N| < 3 the point is dropped (counted in too_few_neighbors). Otherwise
/// the PCA plane of N (normal n = the eigenvector of the smallest eigenvalue of N's covariance,
/// curvature l0 / trace) gives the origin m = q projected onto the plane and the frame
/// (u, v, n) with v = n.unitOrthogonal(), u = n x v (PCL's Darboux frame). For order >= 2 and
/// |N| >= (order+1)(order+2)/2 the polynomial f(u, v) = sum c_ij u^i v^j (i + j <= order) is
/// fitted to the heights of N above the plane by least squares with weights
/// exp(-|p - m|^2 / h^2), solved in double (normal equations, Cholesky). Projection:
/// none -> m; simple -> m + f(0, 0) n; orthogonal -> the closest point of the graph of f
/// (Newton on the 2-D stationarity conditions, falling back to simple when it diverges). The
/// output normal is that of the graph at the projected point (n - f_u u - f_v v, normalised)
/// or n without the polynomial. Its sign is the PCA eigenvector's (not flipped to a viewpoint,
/// as PCL); the construction follows PCL's eigen33, so the signs mostly agree with PCL's.
///
/// Output order is deterministic: input order, each point's samples together (upsampled points
/// in their generation order; voxel-dilation points in voxel index order, as PCL's std::map).
/// Identical for any thread count. `tree` must have been built over `cloud`.
///
/// Deviations from PCL 1.13: sqr_gauss_param is honoured; random upsampling is seeded per
/// point; a degenerate (line) neighbourhood yields the unchanged point with a NaN normal instead
/// of samples (PCL projects with an uninitialised frame); upsampling_step <= 0 throws
/// (PCL loops forever); the orthogonal Newton iteration is capped at 100 steps.
/// @throws InvalidArgument for radius not finite and > 0, order outside 0-3, sqr_gauss_param < 0,
///         a non-positive upsampling radius/step (sample_local_plane), point_density < 0,
///         dilation_voxel_size <= 0 or dilation_iterations < 0 (voxel_grid_dilation), a voxel
///         grid too large to index in 64 bits, or a tree of another cloud.
[[nodiscard]] MlsResult moving_least_squares(const PointCloud& cloud, const KdTree& tree,
                                             const MlsParams& params = {});

/// As above, building a k-d tree over `cloud`.
[[nodiscard]] MlsResult moving_least_squares(const PointCloud& cloud, const MlsParams& params = {});

}  // namespace pointkit
