// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/registration/transformation_estimation.hpp"

#include <cmath>
#include <string>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "pointkit/core/error.hpp"
#include "pointkit/core/point_cloud.hpp"

namespace pointkit {

std::string_view to_string(EstimationStatus status) {
    switch (status) {
        case EstimationStatus::kOk:
            return "ok";
        case EstimationStatus::kTooFewCorrespondences:
            return "too few correspondences";
        case EstimationStatus::kDegenerate:
            return "degenerate";
    }
    return "unknown";
}

namespace {

constexpr int kMinPairs = 3;

void check_weights(std::span<const float> weights, std::size_t expected, const char* who) {
    if (weights.empty()) return;
    if (weights.size() != expected) {
        throw InvalidArgument(std::string(who) + ": weights has " + std::to_string(weights.size()) +
                              " entries, expected " + std::to_string(expected));
    }
    for (std::size_t i = 0; i < weights.size(); ++i) {
        if (!std::isfinite(weights[i]) || weights[i] < 0.0f) {
            throw InvalidArgument(std::string(who) + ": weights[" + std::to_string(i) +
                                  "] must be finite and >= 0, got " + std::to_string(weights[i]));
        }
    }
}

void check_index(int index, std::size_t size, const char* who, const char* what) {
    if (index < 0 || static_cast<std::size_t>(index) >= size) {
        throw InvalidArgument(std::string(who) + ": " + what + " index " + std::to_string(index) +
                              " out of range (" + std::to_string(size) + " points)");
    }
}

/// Calls f(source_index, target_index, weight) for every usable pair.
template <typename F>
void for_each_pair(std::span<const Eigen::Vector3f> source, std::span<const Eigen::Vector3f> target,
                   const Correspondences* correspondences, std::span<const float> weights,
                   const char* who, F&& f) {
    const std::size_t n = correspondences ? correspondences->size() : source.size();
    if (!correspondences && source.size() != target.size()) {
        throw InvalidArgument(std::string(who) + ": source has " + std::to_string(source.size()) +
                              " points but target has " + std::to_string(target.size()));
    }
    check_weights(weights, n, who);
    for (std::size_t i = 0; i < n; ++i) {
        int s = static_cast<int>(i);
        int t = static_cast<int>(i);
        if (correspondences) {
            s = (*correspondences)[i].query;
            t = (*correspondences)[i].match;
            check_index(s, source.size(), who, "source");
            check_index(t, target.size(), who, "target");
        }
        const double w = weights.empty() ? 1.0 : static_cast<double>(weights[i]);
        if (w <= 0.0) continue;
        if (!is_finite(source[static_cast<std::size_t>(s)]) ||
            !is_finite(target[static_cast<std::size_t>(t)]))
            continue;
        f(s, t, w);
    }
}

CrossCovarianceSums accumulate_cross(std::span<const Eigen::Vector3f> source,
                                     std::span<const Eigen::Vector3f> target,
                                     const Correspondences* correspondences,
                                     std::span<const float> weights, const char* who) {
    CrossCovarianceSums sums;
    bool first = true;
    for_each_pair(source, target, correspondences, weights, who, [&](int s, int t, double w) {
        const Eigen::Vector3d ps = source[static_cast<std::size_t>(s)].cast<double>();
        const Eigen::Vector3d pt = target[static_cast<std::size_t>(t)].cast<double>();
        if (first) {  // sums about the first pair: no cancellation far from the origin
            sums.origin_source = ps;
            sums.origin_target = pt;
            first = false;
        }
        const Eigen::Vector3d a = ps - sums.origin_source;
        const Eigen::Vector3d b = pt - sums.origin_target;
        sums.weight += w;
        sums.source_sum += w * a;
        sums.target_sum += w * b;
        sums.cross += w * a * b.transpose();
        ++sums.count;
    });
    return sums;
}

}  // namespace

RigidEstimate solve_rigid(const CrossCovarianceSums& sums, bool use_horn,
                          double degeneracy_threshold) {
    RigidEstimate out;
    out.used = sums.count;
    if (sums.count < kMinPairs || !(sums.weight > 0.0)) return out;
    const Eigen::Vector3d mean_s = sums.source_sum / sums.weight;
    const Eigen::Vector3d mean_t = sums.target_sum / sums.weight;
    // Centred cross-covariance H = sum w (s - s_bar)(t - t_bar)^T / W.
    const Eigen::Matrix3d H = sums.cross / sums.weight - mean_s * mean_t.transpose();
    if (!H.allFinite()) {
        out.status = EstimationStatus::kDegenerate;
        return out;
    }
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const Eigen::Vector3d sv = svd.singularValues();
    if (!(sv(0) > 0.0) || sv(1) <= degeneracy_threshold * sv(0)) {
        out.status = EstimationStatus::kDegenerate;
        return out;
    }
    Eigen::Matrix3d R;
    if (!use_horn) {
        // Umeyama (TPAMI 1991, eq. 39-40): with Sigma = H^T = V S U^T, R = V D U^T where D
        // flips the last axis when det(U) det(V) < 0 (Eigen::umeyama, used by PCL).
        const Eigen::Matrix3d& U = svd.matrixU();
        const Eigen::Matrix3d& V = svd.matrixV();
        Eigen::Vector3d d(1.0, 1.0, 1.0);
        if (U.determinant() * V.determinant() < 0.0) d(2) = -1.0;
        R = V * d.asDiagonal() * U.transpose();
    } else {
        // Horn (JOSA A 1987, eq. 4.10 ff.): N from S = H (S_ab = sum s_a t_b); the unit
        // quaternion of the rotation is the eigenvector of N's largest eigenvalue.
        const Eigen::Matrix3d& S = H;
        Eigen::Matrix4d N;
        N << S(0, 0) + S(1, 1) + S(2, 2), S(1, 2) - S(2, 1), S(2, 0) - S(0, 2), S(0, 1) - S(1, 0),
            S(1, 2) - S(2, 1), S(0, 0) - S(1, 1) - S(2, 2), S(0, 1) + S(1, 0), S(2, 0) + S(0, 2),
            S(2, 0) - S(0, 2), S(0, 1) + S(1, 0), -S(0, 0) + S(1, 1) - S(2, 2), S(1, 2) + S(2, 1),
            S(0, 1) - S(1, 0), S(2, 0) + S(0, 2), S(1, 2) + S(2, 1), -S(0, 0) - S(1, 1) + S(2, 2);
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(N);
        const Eigen::Vector4d q = eig.eigenvectors().col(3);  // ascending eigenvalues
        R = Eigen::Quaterniond(q(0), q(1), q(2), q(3)).normalized().toRotationMatrix();
    }
    const Eigen::Vector3d t = (sums.origin_target + mean_t) - R * (sums.origin_source + mean_s);
    if (!R.allFinite() || !t.allFinite()) {
        out.status = EstimationStatus::kDegenerate;
        return out;
    }
    out.T_target_source.linear() = R;
    out.T_target_source.translation() = t;
    out.status = EstimationStatus::kOk;
    return out;
}

RigidEstimate estimate_rigid_svd(std::span<const Eigen::Vector3f> source,
                                 std::span<const Eigen::Vector3f> target,
                                 const Correspondences& correspondences,
                                 const EstimationOptions& options) {
    return solve_rigid(
        accumulate_cross(source, target, &correspondences, options.weights, "estimate_rigid_svd"),
        false, options.degeneracy_threshold);
}

RigidEstimate estimate_rigid_svd(std::span<const Eigen::Vector3f> source,
                                 std::span<const Eigen::Vector3f> target,
                                 const EstimationOptions& options) {
    return solve_rigid(
        accumulate_cross(source, target, nullptr, options.weights, "estimate_rigid_svd"), false,
        options.degeneracy_threshold);
}

RigidEstimate estimate_rigid_horn(std::span<const Eigen::Vector3f> source,
                                  std::span<const Eigen::Vector3f> target,
                                  const Correspondences& correspondences,
                                  const EstimationOptions& options) {
    return solve_rigid(
        accumulate_cross(source, target, &correspondences, options.weights, "estimate_rigid_horn"),
        true, options.degeneracy_threshold);
}

RigidEstimate estimate_rigid_horn(std::span<const Eigen::Vector3f> source,
                                  std::span<const Eigen::Vector3f> target,
                                  const EstimationOptions& options) {
    return solve_rigid(
        accumulate_cross(source, target, nullptr, options.weights, "estimate_rigid_horn"), true,
        options.degeneracy_threshold);
}

Isometry3d pose_from_euler_xyz(double alpha, double beta, double gamma, const Eigen::Vector3d& t) {
    Isometry3d T = Isometry3d::Identity();
    T.linear() = (Eigen::AngleAxisd(gamma, Eigen::Vector3d::UnitZ()) *
                  Eigen::AngleAxisd(beta, Eigen::Vector3d::UnitY()) *
                  Eigen::AngleAxisd(alpha, Eigen::Vector3d::UnitX()))
                     .toRotationMatrix();
    T.translation() = t;
    return T;
}

RigidEstimate solve_point_to_plane(const PointToPlaneSums& sums, double degeneracy_threshold) {
    RigidEstimate out;
    out.used = sums.count;
    if (sums.count < kMinPairs) return out;
    if (!sums.ata.allFinite() || !sums.atb.allFinite()) {
        out.status = EstimationStatus::kDegenerate;
        return out;
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(sums.ata);
    const auto& lambda = eig.eigenvalues();  // ascending
    const double top = lambda(5);
    if (!(top > 0.0) || lambda(0) <= degeneracy_threshold * degeneracy_threshold * top) {
        out.status = EstimationStatus::kDegenerate;
        return out;
    }
    // x = ATA^-1 ATb through the eigen-decomposition (ATA is symmetric positive definite here).
    const Eigen::Matrix<double, 6, 1> x =
        eig.eigenvectors() *
        (lambda.cwiseInverse().asDiagonal() * (eig.eigenvectors().transpose() * sums.atb));
    const Isometry3d T_shifted = pose_from_euler_xyz(x(0), x(1), x(2), x.tail<3>());
    // The system was written about `origin`: T = Tr(o) * T_shifted * Tr(-o).
    Isometry3d T = T_shifted;
    T.translation() = T_shifted.translation() + sums.origin - T_shifted.linear() * sums.origin;
    if (!T.matrix().allFinite()) {
        out.status = EstimationStatus::kDegenerate;
        return out;
    }
    out.T_target_source = T;
    out.status = EstimationStatus::kOk;
    return out;
}

RigidEstimate estimate_point_to_plane(std::span<const Eigen::Vector3f> source,
                                      std::span<const Eigen::Vector3f> target,
                                      std::span<const Eigen::Vector3f> target_normals,
                                      const Correspondences& correspondences,
                                      const EstimationOptions& options) {
    constexpr const char* kWho = "estimate_point_to_plane";
    if (target_normals.size() != target.size()) {
        throw InvalidArgument(std::string(kWho) + ": target_normals has " +
                              std::to_string(target_normals.size()) + " entries, target has " +
                              std::to_string(target.size()));
    }
    PointToPlaneSums sums;  // about the origin, exactly as PCL's LLS
    for_each_pair(source, target, &correspondences, options.weights, kWho,
                  [&](int si, int ti, double w) {
                      const Eigen::Vector3f& nf = target_normals[static_cast<std::size_t>(ti)];
                      if (!is_finite(nf)) return;
                      const Eigen::Vector3d s = source[static_cast<std::size_t>(si)].cast<double>();
                      const Eigen::Vector3d d = target[static_cast<std::size_t>(ti)].cast<double>();
                      const Eigen::Vector3d n = nf.cast<double>();
                      Eigen::Matrix<double, 6, 1> row;
                      row.head<3>() = s.cross(n);
                      row.tail<3>() = n;
                      const double b = n.dot(d - s);
                      sums.ata.noalias() += w * row * row.transpose();
                      sums.atb.noalias() += (w * b) * row;
                      ++sums.count;
                  });
    return solve_point_to_plane(sums, options.degeneracy_threshold);
}

}  // namespace pointkit
