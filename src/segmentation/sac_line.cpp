// SPDX-License-Identifier: BSD-3-Clause
// Line model (pcl::SampleConsensusModelLine).
#include <cmath>

#include <Eigen/Eigenvalues>

#include "detail/sac_model.hpp"

namespace pointkit::detail {

namespace {

/// Two sample points closer than this (squared, [m^2]) do not define a direction.
constexpr float kMinSquaredSeparation = 1e-12f;

class LineModel final : public SacModelImpl {
  public:
    using SacModelImpl::SacModelImpl;
    int sample_size() const override { return 2; }
    int coefficient_count() const override { return 6; }

    bool is_sample_good(std::span<const int> s) const override {
        const auto& p = cloud_.positions;
        return (p[s[1]] - p[s[0]]).squaredNorm() > kMinSquaredSeparation;
    }

    bool compute(std::span<const int> s, Eigen::VectorXf& c) const override {
        if (!is_sample_good(s)) return false;
        const auto& p = cloud_.positions;
        c = pack(p[s[0]], (p[s[1]] - p[s[0]]).normalized());
        return true;
    }

    void distances(const Eigen::VectorXf& c, const int* idx, std::size_t n,
                   float* out) const override {
        const Eigen::Vector3f p0 = c.head<3>();
        const Eigen::Vector3f u = c.segment<3>(3);
        const auto& p = cloud_.positions;
        for (std::size_t i = 0; i < n; ++i) out[i] = (p[idx[i]] - p0).cross(u).norm();
    }

    bool refine(const Eigen::VectorXf& c, const Indices& inliers,
                Eigen::VectorXf& refined) const override {
        if (inliers.size() < 2) return false;
        // Orthogonal regression: the line through the centroid along the principal axis.
        Eigen::Vector3d mean = Eigen::Vector3d::Zero();
        for (const int i : inliers) mean += cloud_.positions[i].cast<double>();
        mean /= static_cast<double>(inliers.size());
        Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
        for (const int i : inliers) {
            const Eigen::Vector3d q = cloud_.positions[i].cast<double>() - mean;
            cov.noalias() += q * q.transpose();
        }
        const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
        if (eig.info() != Eigen::Success) return false;
        Eigen::Vector3d dir = eig.eigenvectors().col(2);
        if (!dir.allFinite()) return false;
        if (dir.dot(c.segment<3>(3).cast<double>()) < 0.0) dir = -dir;
        refined = pack(mean.cast<float>(), dir.cast<float>());
        return true;
    }
};

}  // namespace

std::unique_ptr<SacModelImpl> make_line_model(const PointCloud& cloud, const SacParams& params) {
    return std::make_unique<LineModel>(cloud, params);
}

}  // namespace pointkit::detail
