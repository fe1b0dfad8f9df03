// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The per-iteration work of ICP: nearest-neighbour correspondences (warm-started from the previous
// iteration's match), optional rejection, and the sums of the closed-form estimators, accumulated
// in fixed-size blocks added in order so that results do not depend on the thread count.

#include <memory>
#include <optional>
#include <vector>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/registration/correspondence_rejection.hpp"
#include "pointkit/registration/icp.hpp"
#include "pointkit/registration/transformation_estimation.hpp"
#include "pointkit/search/kdtree.hpp"
#include "registration/detail/voxel_nearest.hpp"

namespace pointkit::detail {

/// Sums of one ICP iteration.
struct IterationSums {
    CrossCovarianceSums cross;  ///< point-to-point
    PointToPlaneSums plane;     ///< point-to-plane
    double sum_sq_distance = 0.0;
    int count = 0;  ///< correspondences (after rejection)
};

class IcpWorkspace {
  public:
    IcpWorkspace(const PointCloud& source, const KdTree& target_tree, float max_distance);

    // Set by icp() before iterate().
    const PointCloud* target = nullptr;
    const KdTree* reciprocal_tree = nullptr;  ///< over the source, in its own frame
    IcpMethod method = IcpMethod::kPointToPoint;
    std::vector<CorrespondenceRejector> rejectors;

    /// Correspondences at pose T and the estimator sums (about T * source centroid).
    [[nodiscard]] IterationSums iterate(const Isometry3d& T, int threads);
    /// Fitness and inlier RMSE at pose T (no rejectors).
    [[nodiscard]] AlignmentQuality evaluate(const Isometry3d& T, int threads);

  private:
    /// Nearest target point of q within the maximum distance (-1 if none); `previous` is the
    /// last match of this source point, whose distance bounds the search.
    int nearest(const Eigen::Vector3f& q, int previous, float& d2) const;
    void add_pair(IterationSums& s, const Eigen::Vector3d& origin, const Eigen::Vector3f& q,
                  int match, float d2) const;
    /// Builds the neighbour lists of every target point that is some source point's previous
    /// match and has none yet (lists never change once built, so the order does not matter).
    void build_neighbour_lists(int threads);

    const PointCloud& source_;
    const KdTree& tree_;
    float max_distance_;
    double max_sq_;
    Indices valid_;                                       // finite source points
    std::vector<int> previous_;                           // last match per valid point (-1 = none)
    Eigen::Vector3d centroid_ = Eigen::Vector3d::Zero();  // of the valid source points
    // Built on the first iterate(): the warm-started searches run on it when their bound spans
    // a few cells (the same answer as the tree's, faster).
    std::optional<VoxelNearest> grid_;
    // Per target point m (built lazily, once m is a match): its kListSize nearest target points
    // (itself included) and `reach_[m]`, a distance below which every target point is listed.
    // When |q - m| + |q - c| < reach for the best listed point c, c is q's exact nearest
    // neighbour (triangle inequality), so most warm-started searches read one short list.
    static constexpr int kListSize = 10;
    std::unique_ptr<Eigen::Vector3f[]> list_points_;
    std::unique_ptr<int[]> list_ids_;
    std::vector<float> reach_;  // < 0: not built
};

}  // namespace pointkit::detail
