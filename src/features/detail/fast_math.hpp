// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Arithmetic shared by the descriptors that reproduce PCL bit for bit: dot and cross products in
/// the order PCL's Eigen Vector4f code evaluates them, and a double-precision atan polynomial.

#include <cmath>
#include <numbers>

#include <Eigen/Core>

namespace pointkit::detail {

/// Dot product of two 4-vectors summed as Eigen's SSE reduction of Vector4f
/// ((a0 b0 + a2 b2) + (a1 b1 + a3 b3)), which is what PCL computes.
inline float dot4(float a0, float a1, float a2, float a3, float b0, float b1, float b2, float b3) {
    const float s02 = a0 * b0 + a2 * b2;
    const float s13 = a1 * b1 + a3 * b3;
    return s02 + s13;
}

/// Dot product of 3-vectors as PCL's Vector4f with a zero fourth entry.
inline float dot4(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
    return dot4(a.x(), a.y(), a.z(), 0.0f, b.x(), b.y(), b.z(), 0.0f);
}

/// Cross product component by component, as Eigen's cross3 on Vector4f.
inline Eigen::Vector3f cross3(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
    return {a.y() * b.z() - a.z() * b.y(), a.z() * b.x() - a.x() * b.z(),
            a.x() * b.y() - a.y() * b.x()};
}

/// atan(u) for u in [-1, 1] (Abramowitz and Stegun 4.4.49: |error| <= 2e-8), in double.
inline double atan_unit(double u) {
    const double z = u * u;
    double p = 0.0028662257;
    p = p * z - 0.0161657367;
    p = p * z + 0.0429096138;
    p = p * z - 0.0752896400;
    p = p * z + 0.1065626393;
    p = p * z - 0.1420889944;
    p = p * z + 0.1999355085;
    p = p * z - 0.3333314528;
    return u * (1.0 + p * z);
}

/// atan2(y, x) in [-pi, pi] for (x, y) != (0, 0), with atan2's quadrant conventions
/// (|error| <= 2e-8 rad).
inline double fast_atan2(double y, double x) {
    const double ax = std::abs(x);
    const double ay = std::abs(y);
    double a = ax >= ay ? atan_unit(ay / ax) : std::numbers::pi / 2.0 - atan_unit(ax / ay);
    if (x < 0.0) a = std::numbers::pi - a;
    return std::signbit(y) ? -a : a;
}

}  // namespace pointkit::detail
