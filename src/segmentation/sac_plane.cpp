// SPDX-License-Identifier: BSD-3-Clause
// Plane model (pcl::SampleConsensusModelPlane).
#include <cmath>

#include <Eigen/Eigenvalues>

#include "detail/sac_model.hpp"

namespace pointkit::detail {

namespace {

/// Below this cross-product norm three points are collinear (PCL: Eigen's dummy_precision).
constexpr float kCollinearEpsilon = 1e-5f;

class PlaneModel final : public SacModelImpl {
  public:
    using SacModelImpl::SacModelImpl;
    int sample_size() const override { return 3; }
    int coefficient_count() const override { return 4; }

    bool is_sample_good(std::span<const int> s) const override {
        const auto& p = cloud_.positions;
        return (p[s[1]] - p[s[0]]).cross(p[s[2]] - p[s[0]]).stableNorm() >= kCollinearEpsilon;
    }

    bool compute(std::span<const int> s, Eigen::VectorXf& c) const override {
        const auto& p = cloud_.positions;
        const Eigen::Vector3f n = (p[s[1]] - p[s[0]]).cross(p[s[2]] - p[s[0]]);
        const float norm = n.norm();
        if (!(norm >= kCollinearEpsilon)) return false;
        const Eigen::Vector3f unit = n / norm;
        c = pack(unit, -unit.dot(p[s[0]]));
        return true;
    }

    void distances(const Eigen::VectorXf& c, const int* idx, std::size_t n,
                   float* out) const override {
        const Eigen::Vector3f normal = c.head<3>();
        const float d = c[3];
        const auto& p = cloud_.positions;
        for (std::size_t i = 0; i < n; ++i) out[i] = std::abs(normal.dot(p[idx[i]]) + d);
    }

    bool refine(const Eigen::VectorXf& c, const Indices& inliers,
                Eigen::VectorXf& refined) const override {
        if (inliers.size() < 3) return false;
        // Total least squares: the normal is the eigenvector of the smallest eigenvalue of the
        // inliers' covariance, the plane passes through their centroid (PCL's
        // optimizeModelCoefficients with computeMeanAndCovarianceMatrix + eigen33).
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
        Eigen::Vector3d normal = eig.eigenvectors().col(0);
        if (!normal.allFinite()) return false;
        // Keep the orientation of the hypothesis so callers can rely on the sign.
        if (normal.dot(c.head<3>().cast<double>()) < 0.0) normal = -normal;
        refined = pack(normal.cast<float>(), static_cast<float>(-normal.dot(mean)));
        return true;
    }
};

}  // namespace

std::unique_ptr<SacModelImpl> make_plane_model(const PointCloud& cloud, const SacParams& params) {
    return std::make_unique<PlaneModel>(cloud, params);
}

}  // namespace pointkit::detail
