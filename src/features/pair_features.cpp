// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/features/pair_features.hpp"

#include <cmath>

namespace pointkit {

namespace {

/// Dot product summed in the order of Eigen's SSE reduction of a 4-vector whose last entry is 0
/// ((x0 y0 + x2 y2) + x1 y1), which is what PCL computes on Vector4f; summing in another order
/// moves features across bin edges in the last bit.
float dot4(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
    const float s02 = a.x() * b.x() + a.z() * b.z();
    const float s13 = a.y() * b.y() + 0.0f;
    return s02 + s13;
}

Eigen::Vector3f cross(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
    return {a.y() * b.z() - a.z() * b.y(), a.z() * b.x() - a.x() * b.z(),
            a.x() * b.y() - a.y() * b.x()};
}

}  // namespace

std::optional<PairFeatures> compute_pair_features(const Eigen::Vector3f& p1,
                                                  const Eigen::Vector3f& n1,
                                                  const Eigen::Vector3f& p2,
                                                  const Eigen::Vector3f& n2) {
    PairFeatures f;
    Eigen::Vector3f dp2p1 = p2 - p1;
    f.f4 = std::sqrt(dot4(dp2p1, dp2p1));
    if (f.f4 == 0.0f) return std::nullopt;

    Eigen::Vector3f u = n1;
    Eigen::Vector3f n2_copy = n2;
    const float angle1 = dot4(u, dp2p1) / f.f4;
    const float angle2 = dot4(n2_copy, dp2p1) / f.f4;
    // The source is the point whose normal is closer to the connecting line, so that the
    // feature does not depend on the order of the pair (IROS 2008, eq. (1)).
    if (std::acos(std::fabs(angle1)) > std::acos(std::fabs(angle2))) {
        u = n2;
        n2_copy = n1;
        dp2p1 = -dp2p1;
        f.f3 = -angle2;
    } else {
        f.f3 = angle1;
    }

    Eigen::Vector3f v = cross(dp2p1, u);
    const float v_norm = std::sqrt(dot4(v, v));
    if (v_norm == 0.0f) return std::nullopt;
    v /= v_norm;
    const Eigen::Vector3f w = cross(u, v);  // unit by construction
    f.f2 = dot4(v, n2_copy);
    f.f1 = std::atan2(dot4(w, n2_copy), dot4(u, n2_copy));
    return f;
}

}  // namespace pointkit
