// SPDX-License-Identifier: BSD-3-Clause
// Cylinder model with normals (pcl::SampleConsensusModelCylinder).
#include <algorithm>
#include <cmath>
#include <numbers>

#include "detail/levenberg_marquardt.hpp"
#include "detail/sac_model.hpp"

namespace pointkit::detail {

namespace {

/// Below this a c - b^2 the two normal lines are parallel (PCL's constant).
constexpr float kParallelEpsilon = 1e-8f;
/// Relative step of the numeric Jacobian of the refinement.
constexpr double kJacobianStep = 1e-7;

/// Distance from p to the line (p0, u), u unit.
inline double line_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& p0,
                            const Eigen::Vector3d& u) {
    return (p - p0).cross(u).norm();
}

class CylinderModel final : public SacModelImpl {
  public:
    using SacModelImpl::SacModelImpl;
    int sample_size() const override { return 2; }
    int coefficient_count() const override { return 7; }

    bool is_sample_good(std::span<const int> s) const override {
        const auto& p = cloud_.positions;
        return s[0] != s[1] && (p[s[0]] - p[s[1]]).squaredNorm() > 0.0f;
    }

    bool compute(std::span<const int> s, Eigen::VectorXf& c) const override {
        if (!is_sample_good(s)) return false;
        // The axis is the segment of closest approach between the lines p1 + t n1 and
        // p2 + t n2 (PCL's construction, kept exactly, including the offset of one normal).
        const Eigen::Vector3f p1 = cloud_.positions[s[0]];
        const Eigen::Vector3f p2 = cloud_.positions[s[1]];
        const Eigen::Vector3f n1 = cloud_.normals[s[0]];
        const Eigen::Vector3f n2 = cloud_.normals[s[1]];
        const Eigen::Vector3f w = n1 + p1 - p2;
        const float a = n1.dot(n1);
        const float b = n1.dot(n2);
        const float cc = n2.dot(n2);
        const float d = n1.dot(w);
        const float e = n2.dot(w);
        const float denominator = a * cc - b * b;
        float sc = 0.0f;
        float tc = 0.0f;
        if (denominator < kParallelEpsilon) {
            tc = b > cc ? d / b : e / cc;
        } else {
            sc = (b * e - cc * d) / denominator;
            tc = (a * e - b * d) / denominator;
        }
        const Eigen::Vector3f line_pt = p1 + n1 + sc * n1;
        Eigen::Vector3f line_dir = p2 + tc * n2 - line_pt;
        const float len = line_dir.norm();
        if (!(len > 0.0f) || !std::isfinite(len)) return false;
        line_dir /= len;
        const float r = (p1 - line_pt).cross(line_dir).norm();
        if (!line_pt.allFinite() || !radius_ok(r)) return false;
        c = pack(line_pt, line_dir, r);
        return true;
    }

    void distances(const Eigen::VectorXf& c, const int* idx, std::size_t n,
                   float* out) const override {
        // PCL's getDistancesToModel: w * (angle between the normal and the radial direction,
        // folded into [0, pi/2]) + (1 - w) * |distance to the axis - r|.
        const Eigen::Vector3f p0 = c.head<3>();
        const Eigen::Vector3f u = c.segment<3>(3).normalized();
        const float r = c[6];
        const float w = params_.normal_distance_weight;
        const auto pi = static_cast<float>(std::numbers::pi);
        for (std::size_t i = 0; i < n; ++i) {
            const Eigen::Vector3f& p = cloud_.positions[idx[i]];
            const Eigen::Vector3f& nrm = cloud_.normals[idx[i]];
            const Eigen::Vector3f v = p - p0;
            const Eigen::Vector3f radial = (v - v.dot(u) * u).normalized();
            const float euclid = std::abs(v.cross(u).norm() - r);
            const float cosine = std::clamp(nrm.normalized().dot(radial), -1.0f, 1.0f);
            float angle = std::acos(cosine);
            angle = std::min(angle, pi - angle);
            out[i] = std::abs(w * angle + (1.0f - w) * euclid);
        }
    }

    bool refine(const Eigen::VectorXf& c, const Indices& inliers,
                Eigen::VectorXf& refined) const override {
        if (inliers.size() < 7) return false;
        // Geometric least squares on (axis point, axis direction, radius): residual
        // dist(p, axis) - r (PCL minimises dist^2 - r^2 with the same 7 unknowns).
        Eigen::VectorXd x = c.cast<double>();
        const auto m = static_cast<Eigen::Index>(inliers.size());
        const auto eval = [&](const Eigen::VectorXd& v, Eigen::VectorXd& r) {
            r.resize(m);
            const Eigen::Vector3d p0 = v.head<3>();
            const Eigen::Vector3d u = v.segment<3>(3).normalized();
            for (Eigen::Index i = 0; i < m; ++i) {
                r[i] = line_distance(
                           cloud_.positions[inliers[static_cast<std::size_t>(i)]].cast<double>(),
                           p0, u) -
                       v[6];
            }
        };
        const auto residuals = [&](const Eigen::VectorXd& v, Eigen::VectorXd& r,
                                   Eigen::MatrixXd& jac) {
            eval(v, r);
            jac.resize(m, 7);
            Eigen::VectorXd shifted = v;
            Eigen::VectorXd r_shift;
            for (int j = 0; j < 7; ++j) {
                const double h = kJacobianStep * std::max(1.0, std::abs(v[j]));
                shifted[j] = v[j] + h;
                eval(shifted, r_shift);
                jac.col(j) = (r_shift - r) / h;
                shifted[j] = v[j];
            }
        };
        if (!levenberg_marquardt(x, residuals)) return false;
        Eigen::Vector3d u = x.segment<3>(3);
        if (!(u.norm() > 0.0) || !x.allFinite()) return false;
        u.normalize();
        if (u.dot(c.segment<3>(3).cast<double>()) < 0.0) u = -u;
        // Canonical axis point: the foot of the inliers' centroid on the axis.
        Eigen::Vector3d mean = Eigen::Vector3d::Zero();
        for (const int i : inliers) mean += cloud_.positions[i].cast<double>();
        mean /= static_cast<double>(inliers.size());
        const Eigen::Vector3d p0 = x.head<3>();
        const Eigen::Vector3d foot = p0 + (mean - p0).dot(u) * u;
        const double r = std::abs(x[6]);
        if (!radius_ok(static_cast<float>(r))) return false;
        refined = pack(foot.cast<float>(), u.cast<float>(), static_cast<float>(r));
        return true;
    }
};

}  // namespace

std::unique_ptr<SacModelImpl> make_cylinder_model(const PointCloud& cloud,
                                                  const SacParams& params) {
    return std::make_unique<CylinderModel>(cloud, params);
}

}  // namespace pointkit::detail
