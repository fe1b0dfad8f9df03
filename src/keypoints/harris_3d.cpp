// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/keypoints/harris_3d.hpp"

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Cholesky>

#include "detail/checks.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/features/normals.hpp"

namespace pointkit {

namespace {

constexpr int64_t kGrain = 256;
constexpr const char* kWho = "detect_harris_keypoints";
/// Harris' k (PCL hard-codes 0.04, and also adds it as a constant).
constexpr float kHarrisK = 0.04f;
constexpr int kRefineIterations = 10;
/// Refinement stops once the corner moves by at most this squared distance [m^2].
constexpr float kRefineTolerance = 1e-6f;
/// Refinement skips an update whose normal system has LDLT rcond at or below this.
constexpr float kRefineMinRcond = 1e-4f;

/// Upper triangle of the mean of n n^T over the neighbours' normals, in PCL's float order:
/// xx, xy, xz, yy, yz, zz.
struct NormalCovariance {
    float xx = 0, xy = 0, xz = 0, yy = 0, yz = 0, zz = 0;
    [[nodiscard]] float trace() const { return xx + yy + zz; }
    [[nodiscard]] float det() const {
        // pcl::HarrisKeypoint3D's expression, term for term.
        return xx * yy * zz + 2.0f * xy * xz * yz - xz * xz * yy - xy * xy * zz - yz * yz * xx;
    }
};

NormalCovariance normal_covariance(const std::vector<Eigen::Vector3f>& normals,
                                   const Indices& neighbors) {
    NormalCovariance c;
    unsigned count = 0;
    for (const int j : neighbors) {
        const Eigen::Vector3f& nn = normals[static_cast<std::size_t>(j)];
        if (!std::isfinite(nn.x())) continue;  // PCL tests normal_x only
        c.xx += nn.x() * nn.x();
        c.xy += nn.x() * nn.y();
        c.xz += nn.x() * nn.z();
        c.yy += nn.y() * nn.y();
        c.yz += nn.y() * nn.z();
        c.zz += nn.z() * nn.z();
        ++count;
    }
    if (count == 0) return {};
    // PCL divides (SSE _mm_div_ps), it does not multiply by the reciprocal.
    const auto f = static_cast<float>(count);
    c.xx /= f;
    c.xy /= f;
    c.xz /= f;
    c.yy /= f;
    c.yz /= f;
    c.zz /= f;
    return c;
}

/// pcl::computeRoots2 in float: the roots 0, (b -+ sqrt(b^2 - 4c)) / 2, sorted.
void roots2(float b, float c, std::array<float, 3>& roots) {
    roots[0] = 0.0f;
    float d = static_cast<float>(static_cast<double>(b * b) - 4.0 * static_cast<double>(c));
    if (d < 0.0f) d = 0.0f;
    const float sd = std::sqrt(d);
    roots[2] = 0.5f * (b + sd);
    roots[1] = 0.5f * (b - sd);
}

/// Smallest eigenvalue of a symmetric 3x3 float matrix by PCL's eigen33 (closed-form cubic on
/// the matrix scaled to unit max entry), in the same float arithmetic.
float smallest_eigenvalue(const NormalCovariance& c) {
    const std::array<float, 6> entries{c.xx, c.xy, c.xz, c.yy, c.yz, c.zz};
    float scale = 0.0f;
    for (const float e : entries) scale = std::max(scale, std::fabs(e));
    if (scale <= std::numeric_limits<float>::min()) scale = 1.0f;
    const float m00 = c.xx / scale, m01 = c.xy / scale, m02 = c.xz / scale;
    const float m11 = c.yy / scale, m12 = c.yz / scale, m22 = c.zz / scale;
    const float c0 = m00 * m11 * m22 + 2.0f * m01 * m02 * m12 - m00 * m12 * m12 - m11 * m02 * m02 -
                     m22 * m01 * m01;
    const float c1 = m00 * m11 - m01 * m01 + m00 * m22 - m02 * m02 + m11 * m22 - m12 * m12;
    const float c2 = m00 + m11 + m22;
    std::array<float, 3> roots{};
    if (std::fabs(c0) < std::numeric_limits<float>::epsilon()) {
        roots2(c2, c1, roots);
    } else {
        const auto inv3 = static_cast<float>(1.0 / 3.0);
        const float sqrt3 = std::sqrt(3.0f);
        const float c2_over_3 = c2 * inv3;
        float a_over_3 = (c1 - c2 * c2_over_3) * inv3;
        if (a_over_3 > 0.0f) a_over_3 = 0.0f;
        const float half_b = 0.5f * (c0 + c2_over_3 * (2.0f * c2_over_3 * c2_over_3 - c1));
        float q = half_b * half_b + a_over_3 * a_over_3 * a_over_3;
        if (q > 0.0f) q = 0.0f;
        const float rho = std::sqrt(-a_over_3);
        const float theta = std::atan2(std::sqrt(-q), half_b) * inv3;
        const float cos_theta = std::cos(theta);
        const float sin_theta = std::sin(theta);
        roots[0] = c2_over_3 + 2.0f * rho * cos_theta;
        roots[1] = c2_over_3 - rho * (cos_theta + sqrt3 * sin_theta);
        roots[2] = c2_over_3 - rho * (cos_theta - sqrt3 * sin_theta);
        if (roots[0] >= roots[1]) std::swap(roots[0], roots[1]);
        if (roots[1] >= roots[2]) {
            std::swap(roots[1], roots[2]);
            if (roots[0] >= roots[1]) std::swap(roots[0], roots[1]);
        }
        if (roots[0] <= 0.0f) roots2(c2, c1, roots);
    }
    return roots[0] * scale;
}

float response_of(const NormalCovariance& c, HarrisResponse method) {
    const float trace = c.trace();
    if (trace == 0.0f) return 0.0f;
    switch (method) {
        case HarrisResponse::kHarris:
            return kHarrisK + c.det() - kHarrisK * trace * trace;
        case HarrisResponse::kNoble:
            return c.det() / trace;
        case HarrisResponse::kLowe:
            return c.det() / (trace * trace);
        case HarrisResponse::kTomasi:
            return smallest_eigenvalue(c);
        case HarrisResponse::kCurvature:
            break;
    }
    return 0.0f;
}

/// pcl::HarrisKeypoint3D::refineCorners for one corner.
Eigen::Vector3f refine_corner(const PointCloud& cloud, const KdTree& tree,
                              const std::vector<Eigen::Vector3f>& normals, Eigen::Vector3f corner,
                              float radius) {
    thread_local Indices nn;
    thread_local std::vector<float> d2;
    for (int it = 0; it < kRefineIterations; ++it) {
        const Eigen::Vector3f previous = corner;
        Eigen::Matrix3f nnt_sum = Eigen::Matrix3f::Zero();
        Eigen::Vector3f nntp_sum = Eigen::Vector3f::Zero();
        tree.radius(previous, radius, nn, d2);
        for (const int j : nn) {
            const Eigen::Vector3f& nv = normals[static_cast<std::size_t>(j)];
            if (!std::isfinite(nv.x())) continue;
            const Eigen::Matrix3f nnt = nv * nv.transpose();
            nnt_sum += nnt;
            nntp_sum += nnt * cloud.positions[static_cast<std::size_t>(j)];
        }
        const Eigen::LDLT<Eigen::Matrix3f> ldlt(nnt_sum);
        if (ldlt.rcond() > kRefineMinRcond) corner = ldlt.solve(nntp_sum);
        if ((corner - previous).squaredNorm() <= kRefineTolerance) break;
    }
    return corner;
}

}  // namespace

KeypointResult detect_harris_keypoints(const PointCloud& cloud, const KdTree& tree,
                                       const HarrisParams& params) {
    keypoints_detail::check_positive(kWho, "radius", params.radius);
    if (!std::isfinite(params.threshold)) {
        throw InvalidArgument(std::string(kWho) + ": threshold must be finite, got " +
                              std::to_string(params.threshold));
    }
    const int method = static_cast<int>(params.method);
    if (method < static_cast<int>(HarrisResponse::kHarris) ||
        method > static_cast<int>(HarrisResponse::kCurvature)) {
        throw InvalidArgument(std::string(kWho) + ": unknown response method " +
                              std::to_string(method));
    }
    cloud.validate();
    keypoints_detail::check_tree(kWho, cloud, tree);
    const std::size_t n = cloud.size();

    // Normals (and curvatures): the cloud's, or PCA over `radius` as PCL.
    NormalResult computed;
    const std::vector<Eigen::Vector3f>* normals = &cloud.normals;
    const std::vector<float>* curvatures = &cloud.curvatures;
    if (!cloud.has_normals()) {
        computed =
            compute_normals(cloud, tree, {.radius = params.radius, .threads = params.threads});
        normals = &computed.normals;
        curvatures = &computed.curvatures;
    } else if (params.method == HarrisResponse::kCurvature && !cloud.has_curvatures()) {
        throw InvalidArgument(std::string(kWho) +
                              ": the curvature response needs the cloud's curvatures (it has "
                              "normals but no curvatures)");
    }

    std::vector<float> response(n, 0.0f);
    if (params.method == HarrisResponse::kCurvature) {
        for (std::size_t i = 0; i < n; ++i) response[i] = (*curvatures)[i];
    } else {
        parallel_for(0, static_cast<int64_t>(n),
                     [&](int64_t i) {
                         const auto index = static_cast<std::size_t>(i);
                         const Eigen::Vector3f& p = cloud.positions[index];
                         if (!is_finite(p)) return;
                         thread_local Indices nn;
                         thread_local std::vector<float> d2;
                         tree.radius(p, params.radius, nn, d2);  // sorted: PCL's summation order
                         response[index] =
                             response_of(normal_covariance(*normals, nn), params.method);
                     },
                     {.threads = params.threads,
                      .grain = kGrain,
                      .progress = params.progress,
                      .stage = "harris response"});
    }

    KeypointResult result;
    if (!params.non_max_suppression) {
        result.indices.reserve(n);
        for (std::size_t i = 0; i < n; ++i) result.indices.push_back(static_cast<int>(i));
        result.positions = cloud.positions;
        result.responses = std::move(response);
        result.candidates = n;
        return result;
    }

    std::vector<char> is_max(n, 0);
    std::size_t candidates = 0;
    const auto is_candidate = [&](std::size_t i) {
        return is_finite(cloud.positions[i]) && std::isfinite(response[i]) &&
               !(response[i] < params.threshold);
    };
    for (std::size_t i = 0; i < n; ++i)
        if (is_candidate(i)) ++candidates;
    parallel_for(0, static_cast<int64_t>(n),
                 [&](int64_t i) {
                     const auto index = static_cast<std::size_t>(i);
                     if (!is_candidate(index)) return;
                     thread_local Indices nn;
                     thread_local std::vector<float> d2;
                     tree.radius(cloud.positions[index], params.radius, nn, d2, {.sorted = false});
                     for (const int j : nn)
                         if (response[index] < response[static_cast<std::size_t>(j)]) return;
                     is_max[index] = 1;
                 },
                 {.threads = params.threads, .grain = kGrain});

    result.candidates = candidates;
    for (std::size_t i = 0; i < n; ++i) {
        if (is_max[i] == 0) continue;
        result.indices.push_back(static_cast<int>(i));
        result.responses.push_back(response[i]);
    }
    result.positions.resize(result.indices.size());
    parallel_for(0, static_cast<int64_t>(result.indices.size()),
                 [&](int64_t k) {
                     const auto slot = static_cast<std::size_t>(k);
                     const Eigen::Vector3f& p =
                         cloud.positions[static_cast<std::size_t>(result.indices[slot])];
                     result.positions[slot] =
                         params.refine ? refine_corner(cloud, tree, *normals, p, params.radius) : p;
                 },
                 {.threads = params.threads, .grain = 16});
    return result;
}

}  // namespace pointkit
