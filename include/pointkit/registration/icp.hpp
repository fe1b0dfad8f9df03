// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Iterative closest point: point-to-point (Besl, McKay, "A Method for Registration of 3-D
/// Shapes", TPAMI 1992) and point-to-plane (Chen, Medioni, "Object Modelling by Registration of
/// Multiple Range Images", IVC 1992), with the termination criteria of PCL's
/// DefaultConvergenceCriteria (Holz et al., "Registration with the Point Cloud Library", IEEE RAM
/// 2015). Matches pcl::IterativeClosestPoint / IterativeClosestPointWithNormals: each iteration
/// finds nearest-neighbour correspondences within max_correspondence_distance, applies the
/// rejectors in order, estimates the increment in closed form (SVD, or point-to-plane linear
/// least squares) and composes it onto the pose.

#include <cstdint>
#include <limits>
#include <memory>
#include <string_view>
#include <vector>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/progress.hpp"
#include "pointkit/registration/correspondence_rejection.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit {

/// Error metric minimised in each iteration.
enum class IcpMethod : uint8_t {
    kPointToPoint,  ///< sum |R s + t - q|^2 (SVD, Umeyama)
    kPointToPlane,  ///< sum ((R s + t - q) . n_q)^2 (needs target normals)
};
[[nodiscard]] std::string_view to_string(IcpMethod method);

/// What stopped ICP (PCL's ConvergenceState, plus the criteria pointkit adds).
enum class IcpStop : uint8_t {
    kMaxIterations,      ///< criteria.max_iterations reached (not converged)
    kAbsoluteTransform,  ///< increment below translation and rotation thresholds (PCL TRANSFORM)
    kRelativeTransform,  ///< increment below a fraction of the accumulated motion
    kAbsoluteMse,        ///< |mse - previous mse| < absolute_mse (PCL ABS_MSE)
    kRelativeMse,        ///< |mse - previous mse| / previous mse < relative_mse (PCL REL_MSE)
    kTooFewCorrespondences,  ///< fewer than 3 correspondences left (PCL NO_CORRESPONDENCES)
    kDegenerate,             ///< the estimator could not fix the pose (collinear, one plane)
    /// fitness and correspondence RMSE both changed less than their thresholds since the
    /// previous iteration (Open3D's ICPConvergenceCriteria)
    kFitnessAndRmse,
};
[[nodiscard]] std::string_view to_string(IcpStop stop);
/// True for the criteria that mean convergence (transform and MSE criteria).
[[nodiscard]] bool is_convergence(IcpStop stop);

/// Termination criteria, checked after every iteration in PCL's order: iterations, absolute
/// transform, relative transform, absolute MSE, relative MSE (and Open3D's fitness/RMSE rule,
/// checked on the correspondences before each step). A transform or MSE criterion
/// that holds only counts as "similar" until it has held max_similar_iterations times in a row
/// (PCL's setMaximumIterationsSimilarTransforms). The MSE is the mean squared distance of the
/// iteration's correspondences after rejection, measured before the increment is applied (as
/// PCL's). A threshold <= 0 disables its criterion.
struct IcpCriteria {
    int max_iterations = 50;  ///< >= 1
    /// Absolute transform: stop when the increment's translation is <= this [m] and its rotation
    /// <= rotation_threshold. PCL's setTransformationEpsilon(e) is translation_threshold^2.
    double translation_threshold = 1e-6;
    /// [rad]. PCL's setTransformationRotationEpsilon(c) is cos(rotation_threshold) (PCL uses
    /// c = 1 - transformation epsilon when it is not set).
    double rotation_threshold = 1e-6;
    /// Relative transform: stop when the increment's translation is <= this fraction of the
    /// accumulated translation and its angle <= this fraction of the accumulated angle
    /// (pointkit's; 0 = off).
    double relative_transform_threshold = 0.0;
    int max_similar_iterations = 0;  ///< consecutive "similar" iterations required
    double relative_mse = 1e-6;      ///< PCL's setEuclideanFitnessEpsilon (0 = off)
    double absolute_mse = 1e-12;     ///< [m^2] (PCL's default)
    /// Open3D's stopping rule (ICPConvergenceCriteria relative_fitness / relative_rmse): stop,
    /// before taking the step, when the correspondences at the current pose changed since the
    /// previous iteration's by less than `relative_fitness` in fitness (correspondences after
    /// rejection / finite source points) and by less than `relative_rmse` [m] in RMSE. Absolute
    /// changes, as Open3D's despite the names. Off unless both are > 0; checked before the
    /// criteria above, and not subject to max_similar_iterations.
    double relative_fitness = 0.0;
    double relative_rmse = 0.0;  ///< [m]
};

/// ICP parameters.
struct IcpParams {
    IcpMethod method = IcpMethod::kPointToPoint;
    /// Correspondences farther apart than this are ignored [m] (PCL's
    /// setMaxCorrespondenceDistance).
    float max_correspondence_distance = 0.05f;
    IcpCriteria criteria = {};
    /// Reciprocal correspondences only (a tree over the source is built once).
    bool reciprocal = false;
    /// Applied in order to each iteration's correspondences. Normal compatibility needs normals
    /// on both clouds (source normals are rotated into the target frame).
    std::vector<CorrespondenceRejector> rejectors = {};
    int threads = 0;                             ///< 0 = default (see set_default_threads)
    const ProgressCallback* progress = nullptr;  ///< per iteration; may cancel (throws Cancelled)
    bool record_history = true;                  ///< fill IcpResult::history
};

/// One iteration of ICP.
struct IcpIteration {
    int correspondences = 0;        ///< after rejection
    double mse = 0.0;               ///< mean squared correspondence distance [m^2], before the step
    double step_translation = 0.0;  ///< |t| of the increment [m]
    double step_rotation = 0.0;     ///< angle of the increment [rad]
};

/// ICP outcome. The pose is always finite: a failed step leaves the previous pose.
struct IcpResult {
    Isometry3d T_target_source = Isometry3d::Identity();  ///< maps source into target
    bool converged = false;  ///< stop is a convergence criterion (is_convergence)
    IcpStop stop = IcpStop::kMaxIterations;
    int iterations = 0;  ///< increments applied
    /// At the final pose: the fraction of finite source points with a target point within
    /// max_correspondence_distance (Open3D's fitness), their number and RMSE [m] (Open3D's
    /// inlier_rmse; rejectors are not applied here).
    double fitness = 0.0;
    int inliers = 0;
    double inlier_rmse = 0.0;
    std::vector<IcpIteration> history;
};

/// Aligns `source` to `target` starting from `T_init` (T_target_source). `target_tree` is a tree
/// over `target` (built once by the caller and reused). Point-to-plane needs target.normals
/// (pairs with a NaN normal are skipped). NaN source points are ignored.
///
/// Results are identical for any thread count: sums are accumulated in fixed-size blocks that are
/// added in order.
/// @throws InvalidArgument on a bad parameter (named), a tree that does not match the target,
///         missing normals, or a non-finite T_init.
[[nodiscard]] IcpResult icp(const PointCloud& source, const PointCloud& target,
                            const KdTree& target_tree, const IcpParams& params = {},
                            const Isometry3d& T_init = Isometry3d::Identity());

/// A target prepared once for many ICP runs against it (e.g. one scene and thousands of pose
/// hypotheses): the cloud, its tree and the leaf-start search structure icp() otherwise builds
/// over the tree on every call. Holds references: `target` and `target_tree` must outlive it.
/// Immutable once built; any number of icp() calls, also concurrent, may share it.
class IcpTarget {
  public:
    /// @throws InvalidArgument when `target_tree` was not built over `target`.
    IcpTarget(const PointCloud& target, const KdTree& target_tree);
    ~IcpTarget();
    IcpTarget(IcpTarget&&) noexcept;
    IcpTarget& operator=(IcpTarget&&) noexcept;
    IcpTarget(const IcpTarget&) = delete;
    IcpTarget& operator=(const IcpTarget&) = delete;

    [[nodiscard]] const PointCloud& cloud() const { return *cloud_; }
    [[nodiscard]] const KdTree& tree() const { return *tree_; }

    struct Search;  ///< the search structure (implementation detail)
    [[nodiscard]] const Search& search() const { return *search_; }

  private:
    const PointCloud* cloud_;
    const KdTree* tree_;
    std::unique_ptr<const Search> search_;
};

/// icp() against a prepared target: the same result as icp(source, target.cloud(),
/// target.tree(), params, T_init), without rebuilding the target's search structure.
[[nodiscard]] IcpResult icp(const PointCloud& source, const IcpTarget& target,
                            const IcpParams& params = {},
                            const Isometry3d& T_init = Isometry3d::Identity());

/// Two-stage ICP: a coarse pass with a large correspondence distance (to pull in a far start),
/// then a fine pass from its pose with a small one. `coarse` and `fine` are complete parameter
/// sets (typically equal but for max_correspondence_distance). The result is the fine pass's,
/// with `iterations` and `history` covering both passes.
struct TwoStageIcpParams {
    IcpParams coarse = {.max_correspondence_distance = 0.05f};
    IcpParams fine = {.max_correspondence_distance = 0.01f};
};
[[nodiscard]] IcpResult icp_two_stage(const PointCloud& source, const PointCloud& target,
                                      const KdTree& target_tree,
                                      const TwoStageIcpParams& params = {},
                                      const Isometry3d& T_init = Isometry3d::Identity());
/// icp_two_stage() against a prepared target: the same result, both passes sharing its search
/// structure.
[[nodiscard]] IcpResult icp_two_stage(const PointCloud& source, const IcpTarget& target,
                                      const TwoStageIcpParams& params = {},
                                      const Isometry3d& T_init = Isometry3d::Identity());

/// Fitness and RMSE of `source` mapped by T_target_source against `target` (as the final
/// evaluation of icp): source points with a target point within max_distance [m].
struct AlignmentQuality {
    double fitness = 0.0;
    int inliers = 0;
    double inlier_rmse = 0.0;
};
[[nodiscard]] AlignmentQuality evaluate_alignment(const PointCloud& source,
                                                  const KdTree& target_tree,
                                                  const Isometry3d& T_target_source,
                                                  float max_distance, int threads = 0);

}  // namespace pointkit
