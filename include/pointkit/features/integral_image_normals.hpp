// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Normal estimation for organized clouds (depth images) with integral images, in constant time
/// per point whatever the smoothing window (S. Holzer, R. B. Rusu, M. Dixon, S. Gedikli, N. Navab,
/// "Adaptive Neighborhood Selection for Real-Time Surface Normal Estimation from Organized Point
/// Cloud Data Using Integral Images", IROS 2012). Matches pcl::IntegralImageNormalEstimation.

#include <cstdint>
#include <optional>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/progress.hpp"
#include "pointkit/features/normals.hpp"

namespace pointkit {

/// How the normal is obtained from the smoothing window (PCL's NormalEstimationMethod).
enum class IntegralNormalMethod : uint8_t {
    /// Smallest eigenvector of the 3D covariance of the window's points (9 integral images).
    /// The only method that gives a curvature.
    kCovarianceMatrix,
    /// Cross product of the window's mean horizontal and vertical 3D gradients (6 images).
    kAverage3dGradient,
    /// Cross product of tangents from the mean depth of four half windows (1 image); the
    /// fastest, the most sensitive to noise in x and y.
    kAverageDepthChange,
    /// Cross product of the differences of the window's opposite edge sums (3 images); no
    /// counting of invalid points, so it degrades near holes. Not with the mirror border.
    kSimple3dGradient,
};

/// What happens where the smoothing window leaves the image (PCL's BorderPolicy).
enum class IntegralBorderPolicy : uint8_t {
    /// Points closer than `smoothing_size` pixels to the image border get no normal.
    kIgnore,
    /// The window is reflected at the border; every point may get a normal.
    kMirror,
};

/// Parameters of integral-image normals. Defaults are PCL's.
struct IntegralImageNormalParams {
    /// Normal from the window's points (PCL's default is kAverage3dGradient).
    IntegralNormalMethod method = IntegralNormalMethod::kAverage3dGradient;
    /// Side of the square smoothing window [pixels] (PCL's normal smoothing size); the window
    /// shrinks near depth discontinuities (see below). Must be finite and > 0; a window that
    /// would be 2 pixels or less gives no normal.
    float smoothing_size = 10.0f;
    /// Neighbouring pixels whose depths z differ by more than 2 * factor * (|z| + 1) [m] are a
    /// depth discontinuity (PCL's max depth change factor). Must be finite and > 0.
    float max_depth_change_factor = 0.02f;
    /// Grow the window with depth: smoothing_size + z / 10 (z in [m]; PCL's rule) instead of
    /// smoothing_size.
    bool depth_dependent_smoothing = false;
    IntegralBorderPolicy border = IntegralBorderPolicy::kIgnore;
    /// Normals are flipped to face this point [m]; default: the cloud's sensor_origin, as PCL.
    std::optional<Eigen::Vector3f> viewpoint = std::nullopt;
    int threads = 0;                             ///< 0 = default (see set_default_threads)
    const ProgressCallback* progress = nullptr;  ///< optional; may cancel (throws Cancelled)
};

/// Normals (and, for kCovarianceMatrix, curvatures) of every pixel of an organized cloud, one
/// row per point in the cloud's row-major order.
///
/// Per pixel, as pcl::IntegralImageNormalEstimation: pixels whose right or lower neighbour is a
/// depth discontinuity (see max_depth_change_factor) or non-finite are edge pixels; a chamfer
/// distance transform (steps 1 and 1.4) gives each pixel its distance d to the nearest edge
/// pixel, and the window side is s = floor(min(d, smoothing_size)) (see
/// depth_dependent_smoothing): the window never reaches across a discontinuity. With s <= 2, a
/// non-finite z or (kIgnore) a pixel within smoothing_size of the image border, the row is NaN.
/// The window covers columns [c - s/2, c - s/2 + s) and the same rows (integer division).
///
/// Methods (non-finite points are left out of every window sum and count):
/// - kCovarianceMatrix: the scatter matrix C = sum(p p^T) - sum(p) sum(p)^T / n of the window's
///   n finite points; normal = eigenvector of its smallest eigenvalue l0, curvature =
///   |l0 / trace(C)| (0 when l0 <= 0). NaN normal when n = 0 or the points are on a line (then
///   the curvature is still given, as PCL).
/// - kAverage3dGradient: gx, gy = sums over the window of the central differences
///   p(r, c+1) - p(r, c-1) and p(r+1, c) - p(r-1, c) (0 on the image's outer ring of pixels);
///   normal = gy x gx.
/// - kAverageDepthChange: mean depths of the left, right, upper and lower half windows and the
///   points s/4 + 1 pixels left, right, above and below give two tangents; normal = their cross
///   product. Deviation: PCL takes the upper and lower points at (c -+ 1, r -+ s/4), off the
///   half windows' centres, which tilts its normals by ~15 deg on a plane sloping 20 deg; here
///   the vertical pair is the horizontal one transposed, exact on planes for s = 4k + 2 (the
///   default 10) and within a few degrees for other window sizes.
/// - kSimple3dGradient: differences of the sums of the window's opposite edge columns and rows.
/// Gradient methods give a NaN curvature (as PCL) and a NaN normal when the cross product is 0.
/// Every normal is flipped so that dot(viewpoint - p, n) >= 0.
///
/// Deviations from PCL, all toward accuracy (measured effect in docs/normals.md): the integral
/// images, the covariance and the eigen decomposition are computed in double (PCL sums in
/// double but forms the covariance and solves it in float, after subtracting two large sums,
/// which loses several digits on real depth images); the covariance images are of positions
/// relative to the cloud's mean (exact algebraically, better conditioned); a window that would
/// leave the image (depth-dependent smoothing or the mirror policy on images smaller than the
/// window) is clipped where PCL reads outside its buffers. PCL's mirror reflection and its
/// flat-array chamfer passes (whose first and last columns see the adjacent row's other end) are
/// reproduced as they are.
///
/// Results are identical for any thread count. `invalid` counts the NaN normals.
/// @throws InvalidArgument when the cloud is not organized (height <= 1) or width * height !=
///         size(), when smoothing_size or max_depth_change_factor is not finite and > 0, when
///         the viewpoint is not finite, or for kSimple3dGradient with kMirror (PCL throws too).
[[nodiscard]] NormalResult compute_integral_image_normals(
    const PointCloud& organized, const IntegralImageNormalParams& params = {});

}  // namespace pointkit
