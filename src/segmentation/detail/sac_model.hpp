// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The model side of sample consensus (PCL's SampleConsensusModel): minimal-sample solver,
// distances, degeneracy test and least-squares refinement. One implementation per file
// (sac_plane.cpp, sac_sphere.cpp, sac_cylinder.cpp, sac_line.cpp); the estimator loop is in
// sample_consensus.cpp.

#include <cmath>
#include <cstddef>
#include <memory>
#include <span>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/segmentation/sample_consensus.hpp"

namespace pointkit::detail {

/// Coefficients from a point and a value (plane, sphere) or two vectors (line) or two vectors and
/// a value (cylinder), written element by element.
inline Eigen::VectorXf pack(const Eigen::Vector3f& a, float v) {
    Eigen::VectorXf c(4);
    c[0] = a.x();
    c[1] = a.y();
    c[2] = a.z();
    c[3] = v;
    return c;
}
inline Eigen::VectorXf pack(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
    Eigen::VectorXf c(6);
    for (int i = 0; i < 3; ++i) {
        c[i] = a[i];
        c[i + 3] = b[i];
    }
    return c;
}
inline Eigen::VectorXf pack(const Eigen::Vector3f& a, const Eigen::Vector3f& b, float v) {
    Eigen::VectorXf c(7);
    for (int i = 0; i < 3; ++i) {
        c[i] = a[i];
        c[i + 3] = b[i];
    }
    c[6] = v;
    return c;
}

class SacModelImpl {
  public:
    SacModelImpl(const PointCloud& cloud, const SacParams& params)
        : cloud_(cloud), params_(params) {}
    virtual ~SacModelImpl() = default;
    SacModelImpl(const SacModelImpl&) = delete;
    SacModelImpl& operator=(const SacModelImpl&) = delete;

    /// Points in a minimal sample.
    [[nodiscard]] virtual int sample_size() const = 0;
    /// Number of coefficients (PCL's model_size_).
    [[nodiscard]] virtual int coefficient_count() const = 0;
    /// Cheap degeneracy test of a sample (PCL's isSampleGood).
    [[nodiscard]] virtual bool is_sample_good(std::span<const int> sample) const = 0;
    /// Model through a minimal sample; false when degenerate or outside the radius limits.
    [[nodiscard]] virtual bool compute(std::span<const int> sample,
                                       Eigen::VectorXf& coefficients) const = 0;
    /// Distances of the points idx[0..n) to the model, into out[0..n).
    virtual void distances(const Eigen::VectorXf& coefficients, const int* idx, std::size_t n,
                           float* out) const = 0;
    /// Least-squares refit on `inliers`; false when it could not improve on `coefficients`.
    [[nodiscard]] virtual bool refine(const Eigen::VectorXf& coefficients, const Indices& inliers,
                                      Eigen::VectorXf& refined) const = 0;

  protected:
    [[nodiscard]] bool radius_ok(float r) const {
        return std::isfinite(r) && r >= params_.radius_min && r <= params_.radius_max;
    }
    const PointCloud& cloud_;
    SacParams params_;
};

[[nodiscard]] std::unique_ptr<SacModelImpl> make_plane_model(const PointCloud& cloud,
                                                             const SacParams& params);
[[nodiscard]] std::unique_ptr<SacModelImpl> make_sphere_model(const PointCloud& cloud,
                                                              const SacParams& params);
[[nodiscard]] std::unique_ptr<SacModelImpl> make_cylinder_model(const PointCloud& cloud,
                                                                const SacParams& params);
[[nodiscard]] std::unique_ptr<SacModelImpl> make_line_model(const PointCloud& cloud,
                                                            const SacParams& params);

}  // namespace pointkit::detail
