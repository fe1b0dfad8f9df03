// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// The sums behind NeighborhoodMoments, accumulated point by point in double about an origin.
/// One definition of the order of the additions, so KdTree's radius and k-NN moments and GICP's
/// covariances give the same bits for the same neighbours in the same order.

#include <Eigen/Core>

#include "pointkit/search/kdtree.hpp"

namespace pointkit::detail {

class MomentSums {
  public:
    explicit MomentSums(const Eigen::Vector3f& origin)
        : origin_(origin), qx_(origin.x()), qy_(origin.y()), qz_(origin.z()) {}

    /// Adds p - origin to the sums.
    void add(const Eigen::Vector3f& p) {
        const double x = static_cast<double>(p.x()) - qx_;
        const double y = static_cast<double>(p.y()) - qy_;
        const double z = static_cast<double>(p.z()) - qz_;
        acc_[0] += x;
        acc_[1] += y;
        acc_[2] += z;
        acc_[3] += x * x;
        acc_[4] += x * y;
        acc_[5] += x * z;
        acc_[6] += y * y;
        acc_[7] += y * z;
        acc_[8] += z * z;
        ++count_;
    }

    [[nodiscard]] int count() const { return count_; }

    [[nodiscard]] NeighborhoodMoments moments() const {
        NeighborhoodMoments m;
        m.count = count_;
        m.origin = origin_.cast<double>();
        m.sum = Eigen::Vector3d(acc_[0], acc_[1], acc_[2]);
        m.sum_outer << acc_[3], acc_[4], acc_[5], acc_[4], acc_[6], acc_[7], acc_[5], acc_[7],
            acc_[8];
        return m;
    }

  private:
    Eigen::Vector3f origin_;
    double qx_, qy_, qz_;
    double acc_[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
    int count_ = 0;
};

}  // namespace pointkit::detail
