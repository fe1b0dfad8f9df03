// SPDX-License-Identifier: BSD-3-Clause
// Sphere model (pcl::SampleConsensusModelSphere).
#include <cmath>

#include <Eigen/LU>

#include "detail/levenberg_marquardt.hpp"
#include "detail/sac_model.hpp"

namespace pointkit::detail {

namespace {

/// |det| of the three edge vectors over the product of their lengths below which four points
/// count as coplanar (PCL rejects only an exactly zero determinant).
constexpr double kCoplanarEpsilon = 1e-9;

class SphereModel final : public SacModelImpl {
  public:
    using SacModelImpl::SacModelImpl;
    int sample_size() const override { return 4; }
    int coefficient_count() const override { return 4; }

    bool is_sample_good(std::span<const int> s) const override {
        Eigen::Matrix3d a;
        return edges(s, a);
    }

    bool compute(std::span<const int> s, Eigen::VectorXf& c) const override {
        // The centre is equidistant from the four points: 2 (p_i - p_0) . c = |p_i|^2 - |p_0|^2
        // for i = 1..3 (the same solution as PCL's 4x4 determinant ratios).
        Eigen::Matrix3d a;
        if (!edges(s, a)) return false;
        const Eigen::Vector3d p0 = cloud_.positions[s[0]].cast<double>();
        Eigen::Vector3d b;
        for (int i = 0; i < 3; ++i) {
            const Eigen::Vector3d pi = cloud_.positions[s[i + 1]].cast<double>();
            b[i] = 0.5 * (pi.squaredNorm() - p0.squaredNorm());
        }
        const Eigen::Vector3d centre = a.partialPivLu().solve(b);
        const double r = (p0 - centre).norm();
        if (!centre.allFinite() || !radius_ok(static_cast<float>(r))) return false;
        c = pack(centre.cast<float>(), static_cast<float>(r));
        return true;
    }

    void distances(const Eigen::VectorXf& c, const int* idx, std::size_t n,
                   float* out) const override {
        const Eigen::Vector3f centre = c.head<3>();
        const float r = c[3];
        const auto& p = cloud_.positions;
        for (std::size_t i = 0; i < n; ++i) out[i] = std::abs((p[idx[i]] - centre).norm() - r);
    }

    bool refine(const Eigen::VectorXf& c, const Indices& inliers,
                Eigen::VectorXf& refined) const override {
        if (inliers.size() < 4) return false;
        // Geometric least squares: minimise sum (|p - c| - r)^2 over (c, r).
        Eigen::VectorXd x = c.cast<double>();
        const auto residuals = [&](const Eigen::VectorXd& v, Eigen::VectorXd& r,
                                   Eigen::MatrixXd& jac) {
            const auto m = static_cast<Eigen::Index>(inliers.size());
            r.resize(m);
            jac.resize(m, 4);
            const Eigen::Vector3d centre = v.head<3>();
            for (Eigen::Index i = 0; i < m; ++i) {
                const Eigen::Vector3d d =
                    cloud_.positions[inliers[static_cast<std::size_t>(i)]].cast<double>() - centre;
                const double len = d.norm();
                r[i] = len - v[3];
                if (len > 0.0)
                    jac.row(i).head<3>() = -d.transpose() / len;
                else
                    jac.row(i).head<3>().setZero();
                jac(i, 3) = -1.0;
            }
        };
        if (!levenberg_marquardt(x, residuals)) return false;
        x[3] = std::abs(x[3]);
        if (!x.allFinite() || !radius_ok(static_cast<float>(x[3]))) return false;
        refined = x.cast<float>();
        return true;
    }

  private:
    bool edges(std::span<const int> s, Eigen::Matrix3d& a) const {
        const Eigen::Vector3d p0 = cloud_.positions[s[0]].cast<double>();
        double scale = 1.0;
        for (int i = 0; i < 3; ++i) {
            a.row(i) = (cloud_.positions[s[i + 1]].cast<double>() - p0).transpose();
            scale *= a.row(i).norm();
        }
        if (!(scale > 0.0)) return false;
        return std::abs(a.determinant()) > kCoplanarEpsilon * scale;
    }
};

}  // namespace

std::unique_ptr<SacModelImpl> make_sphere_model(const PointCloud& cloud, const SacParams& params) {
    return std::make_unique<SphereModel>(cloud, params);
}

}  // namespace pointkit::detail
