// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// Float arithmetic of the NARF family as PCL 1.13 performs it, step for step, so that border
// flags, key points and descriptors come out the same: PCL's running mean/covariance
// (pcl::VectorAverage3f), its closed-form symmetric 3x3 eigen decomposition in float
// (pcl::eigen33: Cardano roots of the characteristic cubic on the max-scaled matrix, eigenvectors
// from the longest cross product of two rows of A - l I) and its frame helpers.

#include <algorithm>
#include <array>
#include <cmath>
#include <iterator>
#include <limits>
#include <numbers>
#include <utility>

#if defined(__SSE__) || defined(__x86_64__)
#include <xmmintrin.h>
#endif

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace pointkit::detail {

inline constexpr float kNarfPi = std::numbers::pi_v<float>;

/// Weighted running mean and covariance (West's update), as pcl::VectorAverage3f.
struct RunningCovariance3f {
    int samples = 0;
    float weight_sum = 0.0f;
    Eigen::Vector3f mean = Eigen::Vector3f::Zero();
    Eigen::Matrix3f covariance = Eigen::Matrix3f::Zero();

    void add(const Eigen::Vector3f& sample, float weight = 1.0f) {
        if (weight == 0.0f) return;
        ++samples;
        weight_sum += weight;
        update(sample, weight / weight_sum);
    }

    /// add(sample) for an average whose every sample has weight 1: the weight sum is then the
    /// sample count (exact in float), and 1 / count comes from a table instead of a division.
    void add_unit(const Eigen::Vector3f& sample) {
        ++samples;
        weight_sum += 1.0f;
        update(sample, samples < kUnitAlphas ? kUnitAlpha[static_cast<std::size_t>(samples)]
                                             : 1.0f / weight_sum);
    }

  private:
    static constexpr int kUnitAlphas = 64;
    static constexpr std::array<float, kUnitAlphas> kUnitAlpha = [] {
        std::array<float, kUnitAlphas> a{};
        for (int k = 1; k < kUnitAlphas; ++k)
            a[static_cast<std::size_t>(k)] = 1.0f / static_cast<float>(k);
        return a;
    }();

    void update(const Eigen::Vector3f& sample, float alpha) {
        const float beta = 1.0f - alpha;
        const float d0 = sample[0] - mean[0];
        const float d1 = sample[1] - mean[1];
        const float d2 = sample[2] - mean[2];
        // PCL's (covariance + (diff diff^T) alpha) (1 - alpha) element by element, each element
        // ((c + (d_i d_j) alpha) (1 - alpha)) exactly as Eigen evaluates it; the matrix is
        // symmetric, so the upper triangle is computed and mirrored.
        Eigen::Matrix3f& c = covariance;
        c(0, 0) = (c(0, 0) + d0 * d0 * alpha) * beta;
        c(0, 1) = (c(0, 1) + d0 * d1 * alpha) * beta;
        c(0, 2) = (c(0, 2) + d0 * d2 * alpha) * beta;
        c(1, 1) = (c(1, 1) + d1 * d1 * alpha) * beta;
        c(1, 2) = (c(1, 2) + d1 * d2 * alpha) * beta;
        c(2, 2) = (c(2, 2) + d2 * d2 * alpha) * beta;
        c(1, 0) = c(0, 1);
        c(2, 0) = c(0, 2);
        c(2, 1) = c(1, 2);
        mean[0] += d0 * alpha;
        mean[1] += d1 * alpha;
        mean[2] += d2 * alpha;
    }
};

/// Roots of x^2 - b x + c (one root known to be 0), ascending into roots(0..2).
inline void quadratic_roots(float b, float c, Eigen::Vector3f& roots) {
    roots(0) = 0.0f;
    // The discriminant is formed in double (4.0 is a double literal in PCL), then rounded.
    float d = static_cast<float>(b * b - 4.0 * c);
    if (d < 0.0f) d = 0.0f;
    const float sd = std::sqrt(d);
    roots(2) = 0.5f * (b + sd);
    roots(1) = 0.5f * (b - sd);
}

/// Eigenvalues of a symmetric 3x3 matrix, ascending (PCL's computeRoots).
inline void cubic_roots(const Eigen::Matrix3f& m, Eigen::Vector3f& roots) {
    const float c0 = m(0, 0) * m(1, 1) * m(2, 2) + 2.0f * m(0, 1) * m(0, 2) * m(1, 2) -
                     m(0, 0) * m(1, 2) * m(1, 2) - m(1, 1) * m(0, 2) * m(0, 2) -
                     m(2, 2) * m(0, 1) * m(0, 1);
    const float c1 = m(0, 0) * m(1, 1) - m(0, 1) * m(0, 1) + m(0, 0) * m(2, 2) - m(0, 2) * m(0, 2) +
                     m(1, 1) * m(2, 2) - m(1, 2) * m(1, 2);
    const float c2 = m(0, 0) + m(1, 1) + m(2, 2);
    if (std::abs(c0) < std::numeric_limits<float>::epsilon()) {
        quadratic_roots(c2, c1, roots);
        return;
    }
    const float inv3 = static_cast<float>(1.0 / 3.0);
    const float sqrt3 = std::sqrt(3.0f);
    const float c2_over_3 = c2 * inv3;
    float a_over_3 = (c1 - c2 * c2_over_3) * inv3;
    if (a_over_3 > 0.0f) a_over_3 = 0.0f;
    const float half_b = 0.5f * (c0 + c2_over_3 * (2.0f * c2_over_3 * c2_over_3 - c1));
    float q = half_b * half_b + a_over_3 * a_over_3 * a_over_3;
    if (q > 0.0f) q = 0.0f;
    const float rho = std::sqrt(-a_over_3);
    const float theta = std::atan2(std::sqrt(-q), half_b) * inv3;
    const float cos_t = std::cos(theta);
    const float sin_t = std::sin(theta);
    roots(0) = c2_over_3 + 2.0f * rho * cos_t;
    roots(1) = c2_over_3 - rho * (cos_t + sqrt3 * sin_t);
    roots(2) = c2_over_3 - rho * (cos_t - sqrt3 * sin_t);
    if (roots(0) >= roots(1)) std::swap(roots(0), roots(1));
    if (roots(1) >= roots(2)) {
        std::swap(roots(1), roots(2));
        if (roots(0) >= roots(1)) std::swap(roots(0), roots(1));
    }
    if (roots(0) <= 0.0f) quadratic_roots(c2, c1, roots);
}

/// The longest pairwise cross product of the rows of `a` (along the null space of a rank-2
/// matrix) and its length.
[[gnu::always_inline]] inline std::pair<Eigen::Vector3f, float> longest_row_cross(
    const Eigen::Matrix3f& a) {
    Eigen::Matrix3f cross;
    cross << a.row(0).cross(a.row(1)), a.row(0).cross(a.row(2)), a.row(1).cross(a.row(2));
    const auto len = cross.rowwise().norm();
    Eigen::Index index = 0;
    const float length = len.maxCoeff(&index);
    return {cross.row(index).transpose(), length};
}

/// Unit vector along the longest pairwise cross product of the rows of `a` (the null space of a
/// rank-2 matrix) and that length.
inline std::pair<Eigen::Vector3f, float> null_vector(const Eigen::Matrix3f& a) {
    const auto [cross, length] = longest_row_cross(a);
    return {cross / length, length};
}

/// Eigenvalues (ascending) and eigenvectors (columns, matching) of a symmetric 3x3 matrix, as
/// pcl::eigen33(mat, evecs, evals).
inline void symmetric_eigen3f(const Eigen::Matrix3f& mat, Eigen::Matrix3f& vectors,
                              Eigen::Vector3f& values) {
    float scale = mat.cwiseAbs().maxCoeff();
    if (scale <= std::numeric_limits<float>::min()) scale = 1.0f;
    const Eigen::Matrix3f scaled = mat / scale;
    cubic_roots(scaled, values);
    constexpr float kEps = std::numeric_limits<float>::epsilon();
    if ((values(2) - values(0)) <= kEps) {
        vectors.setIdentity();
    } else if ((values(1) - values(0)) <= kEps) {
        Eigen::Matrix3f tmp = scaled;
        tmp.diagonal().array() -= values(2);
        vectors.col(2) = null_vector(tmp).first;
        vectors.col(1) = vectors.col(2).unitOrthogonal();
        vectors.col(0) = vectors.col(1).cross(vectors.col(2));
    } else if ((values(2) - values(1)) <= kEps) {
        Eigen::Matrix3f tmp = scaled;
        tmp.diagonal().array() -= values(0);
        vectors.col(0) = null_vector(tmp).first;
        vectors.col(1) = vectors.col(0).unitOrthogonal();
        vectors.col(2) = vectors.col(0).cross(vectors.col(1));
    } else {
        std::array<float, 3> lengths{};
        for (int i = 0; i < 3; ++i) {
            Eigen::Matrix3f tmp = scaled;
            tmp.diagonal().array() -= values(i);
            const auto [v, l] = null_vector(tmp);
            vectors.col(i) = v;
            lengths[static_cast<std::size_t>(i)] = l;
        }
        // The two least reliable vectors are re-derived from the others (std::minmax_element:
        // first smallest, last largest, as PCL).
        const auto mm = std::minmax_element(lengths.cbegin(), lengths.cend());
        const int min_i = static_cast<int>(std::distance(lengths.cbegin(), mm.first));
        const int max_i = static_cast<int>(std::distance(lengths.cbegin(), mm.second));
        const int mid_i = 3 - min_i - max_i;
        vectors.col(min_i) =
            vectors.col((min_i + 1) % 3).cross(vectors.col((min_i + 2) % 3)).normalized();
        vectors.col(mid_i) =
            vectors.col((mid_i + 1) % 3).cross(vectors.col((mid_i + 2) % 3)).normalized();
    }
    values *= scale;
}

/// Column `column` of symmetric_eigen3f(mat, vectors, values)'s vectors (bit for bit), and all
/// the values, without computing the columns it does not depend on: in the general case the
/// three null vectors' lengths decide which two columns are re-derived, but only the needed
/// ones are normalised and crossed.
[[gnu::always_inline]] inline Eigen::Vector3f symmetric_eigen3f_column(const Eigen::Matrix3f& mat,
                                                                       Eigen::Vector3f& values,
                                                                       int column) {
    float scale = mat.cwiseAbs().maxCoeff();
    if (scale <= std::numeric_limits<float>::min()) scale = 1.0f;
    const Eigen::Matrix3f scaled = mat / scale;
    cubic_roots(scaled, values);
    constexpr float kEps = std::numeric_limits<float>::epsilon();
    Eigen::Vector3f out;
    auto null_of = [&](int i) {
        Eigen::Matrix3f tmp = scaled;
        tmp.diagonal().array() -= values(i);
        return null_vector(tmp);
    };
    if ((values(2) - values(0)) <= kEps) {
        out = Eigen::Vector3f::Unit(column);
    } else if ((values(1) - values(0)) <= kEps) {
        const Eigen::Vector3f v2 = null_of(2).first;
        out = column == 2 ? v2 : Eigen::Vector3f(v2.unitOrthogonal().cross(v2));
        if (column == 1) out = v2.unitOrthogonal();
    } else if ((values(2) - values(1)) <= kEps) {
        const Eigen::Vector3f v0 = null_of(0).first;
        out = column == 0 ? v0 : Eigen::Vector3f(v0.cross(v0.unitOrthogonal()));
        if (column == 1) out = v0.unitOrthogonal();
    } else {
        // The null vectors unnormalised first (their lengths decide), normalised when used.
        std::array<Eigen::Vector3f, 3> v;
        std::array<float, 3> lengths{};
        for (int i = 0; i < 3; ++i) {
            Eigen::Matrix3f tmp = scaled;
            tmp.diagonal().array() -= values(i);
            const auto [cross, length] = longest_row_cross(tmp);
            v[static_cast<std::size_t>(i)] = cross;
            lengths[static_cast<std::size_t>(i)] = length;
        }
        const auto mm = std::minmax_element(lengths.cbegin(), lengths.cend());
        const int min_i = static_cast<int>(std::distance(lengths.cbegin(), mm.first));
        const int max_i = static_cast<int>(std::distance(lengths.cbegin(), mm.second));
        // Column min_i is re-derived from the other two, column mid_i from min_i's and max_i's:
        // min_i's own null vector is never used.
        for (int i = 0; i < 3; ++i)
            if (i != min_i && (column == max_i ? i == max_i : true))
                v[static_cast<std::size_t>(i)] /= lengths[static_cast<std::size_t>(i)];
        auto col = [&](int i) -> Eigen::Vector3f& { return v[static_cast<std::size_t>(i % 3)]; };
        if (column != max_i) {
            col(min_i) = col(min_i + 1).cross(col(min_i + 2)).normalized();
            if (column != min_i) col(column) = col(column + 1).cross(col(column + 2)).normalized();
        }
        out = col(column);
    }
    values *= scale;
    return out;
}

/// Rotation whose rows are x = normalize(y_direction x z), y = normalize(z x x), z = normalize(z)
/// (pcl::getTransFromUnitVectorsZY).
inline Eigen::Affine3f frame_from_z_and_y(const Eigen::Vector3f& z_axis,
                                          const Eigen::Vector3f& y_direction) {
    const Eigen::Vector3f t0 = (y_direction.cross(z_axis)).normalized();
    const Eigen::Vector3f t1 = (z_axis.cross(t0)).normalized();
    const Eigen::Vector3f t2 = z_axis.normalized();
    Eigen::Affine3f t;
    t.matrix() << t0[0], t0[1], t0[2], 0.0f, t1[0], t1[1], t1[2], 0.0f, t2[0], t2[1], t2[2], 0.0f,
        0.0f, 0.0f, 0.0f, 1.0f;
    return t;
}

/// frame_from_z_and_y with the origin moved to `origin` (pcl::
/// getTransformationFromTwoUnitVectorsAndOrigin).
inline Eigen::Affine3f frame_from_z_and_y(const Eigen::Vector3f& z_axis,
                                          const Eigen::Vector3f& y_direction,
                                          const Eigen::Vector3f& origin) {
    Eigen::Affine3f t = frame_from_z_and_y(z_axis, y_direction);
    const Eigen::Vector3f translation = t * origin;
    t(0, 3) = -translation[0];
    t(1, 3) = -translation[1];
    t(2, 3) = -translation[2];
    return t;
}

/// std::lrint(v) in the default rounding mode (round half to even) without the libm call: SSE's
/// cvtss2si rounds by MXCSR as lrintf does. For values in int range.
inline int round_half_even(float v) {
#if defined(__SSE__) || defined(__x86_64__)
    return _mm_cvt_ss2si(_mm_set_ss(v));
#else
    return static_cast<int>(std::lrint(v));
#endif
}

/// Angle into [-pi, pi) (pcl::normAngle).
/// std::fmod(a, 2 pi) for a >= 0 without the libm call where it is exact anyway: a itself below
/// 2 pi, a - 2 pi below 4 pi (exact by Sterbenz' lemma, and the remainder fmod returns; checked
/// for every float in [0, 100]).
inline float fmod_two_pi(float a) {
    constexpr float kTwoPi = 2.0f * kNarfPi;
    if (a < kTwoPi) return a;
    if (a < 2.0f * kTwoPi) return a - kTwoPi;
    return std::fmod(a, kTwoPi);
}

inline float norm_angle(float alpha) {
    return alpha >= 0 ? fmod_two_pi(alpha + kNarfPi) - kNarfPi
                      : -(fmod_two_pi(kNarfPi - alpha) - kNarfPi);
}

/// PCL's squaredEuclideanDistance(p1, p2): (p2 - p1) squared, summed x, y, z in order.
inline float squared_distance(const Eigen::Vector3f& p1, const Eigen::Vector3f& p2) {
    const float dx = p2.x() - p1.x();
    const float dy = p2.y() - p1.y();
    const float dz = p2.z() - p1.z();
    return dx * dx + dy * dy + dz * dz;
}

}  // namespace pointkit::detail
