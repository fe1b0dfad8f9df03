// SPDX-License-Identifier: BSD-3-Clause
// BOARD local reference frame (Petrelli, Di Stefano, ICCV 2011) as
// pcl::BOARDLocalReferenceFrameEstimation::computePointLRF without hole search.
#include <cmath>
#include <limits>
#include <string>

#include <Eigen/Eigenvalues>

#include "detail/checks.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/features/local_reference_frame.hpp"

namespace pointkit {

namespace {

constexpr int64_t kGrain = 64;
/// Fewer neighbours within the z radius (the query included) give no frame (PCL's rule).
constexpr std::size_t kMinNeighbors = 6;

/// Unit vector from `origin` to the projection of `point` on the plane through `origin` with unit
/// normal `axis`; false when that projection is `origin` itself.
bool directed_orthogonal_axis(const Eigen::Vector3f& axis, const Eigen::Vector3f& origin,
                              const Eigen::Vector3f& point, Eigen::Vector3f& out) {
    const float t = axis.dot(point - origin);
    out = (point - t * axis) - origin;
    const float norm2 = out.squaredNorm();
    if (!(norm2 > 0.0f)) return false;
    out /= std::sqrt(norm2);
    return true;
}

bool board_frame(const PointCloud& cloud, const KdTree& tree, const BoardLrfParams& params,
                 float tangent_radius, const Eigen::Vector3f& p, Indices& idx,
                 std::vector<float>& d2, Eigen::Matrix3f& axes) {
    tree.radius(p, params.radius, idx, d2, {.sorted = false});
    if (idx.size() < kMinNeighbors) return false;

    // z: normal of the least-squares plane (PCL: last right singular vector of the centred points;
    // here the eigenvector of the smallest eigenvalue of their scatter matrix, in double).
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const int j : idx) mean += cloud.positions[static_cast<std::size_t>(j)].cast<double>();
    mean /= static_cast<double>(idx.size());
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    Eigen::Vector3f normal_sum = Eigen::Vector3f::Zero();
    for (const int j : idx) {
        const auto u = static_cast<std::size_t>(j);
        const Eigen::Vector3d v = cloud.positions[u].cast<double>() - mean;
        scatter += v * v.transpose();
        if (is_finite(cloud.normals[u])) normal_sum += cloud.normals[u];
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(scatter);
    Eigen::Vector3f z = solver.eigenvectors().col(0).cast<float>();
    if (!is_finite(z)) return false;
    // Oriented along the mean normal of the support.
    if (z.dot(normal_sum) < 0.0f) z = -z;

    // x: towards the neighbour whose normal is most inclined to z, preferring the support margin.
    if (tangent_radius != params.radius) tree.radius(p, tangent_radius, idx, d2, {.sorted = false});
    const float margin2 = params.margin * params.margin * tangent_radius * tangent_radius;
    auto pick = [&](bool outer) {
        int best = -1;
        float best_cos = std::numeric_limits<float>::max();
        float best_d2 = 0.0f;
        for (std::size_t k = 0; k < idx.size(); ++k) {
            if ((d2[k] > margin2) != outer) continue;
            const Eigen::Vector3f& nq = cloud.normals[static_cast<std::size_t>(idx[k])];
            const float c = z.dot(nq);
            // NaN cosines never win; ties go to the nearer point, then the lower index.
            if (c < best_cos || (c == best_cos && best >= 0 &&
                                 (d2[k] < best_d2 || (d2[k] == best_d2 && idx[k] < best)))) {
                best = idx[k];
                best_cos = c;
                best_d2 = d2[k];
            }
        }
        return best;
    };
    bool any_outer = false;
    for (const float v : d2) any_outer = any_outer || v > margin2;
    const int chosen = pick(any_outer);
    if (chosen < 0) return false;
    Eigen::Vector3f x;
    if (!directed_orthogonal_axis(z, p, cloud.positions[static_cast<std::size_t>(chosen)], x))
        return false;
    axes.row(0) = x.transpose();
    axes.row(1) = z.cross(x).transpose();
    axes.row(2) = z.transpose();
    return true;
}

}  // namespace

LrfResult compute_board_lrf(const PointCloud& cloud, const KdTree& tree,
                            const BoardLrfParams& params, std::span<const int> queries) {
    const std::string fn = "compute_board_lrf";
    detail::check_radius(fn, "radius", params.radius, false);
    if (!(params.tangent_radius >= 0.0f && std::isfinite(params.tangent_radius)))
        throw InvalidArgument(fn + ": tangent_radius must be finite and >= 0, got " +
                              std::to_string(params.tangent_radius));
    if (!(params.margin > 0.0f && params.margin <= 1.0f))
        throw InvalidArgument(fn + ": margin must be in (0, 1], got " +
                              std::to_string(params.margin));
    detail::check_search_input(fn, cloud, tree, queries, true);
    const bool all = queries.empty();
    const std::size_t n = all ? cloud.size() : queries.size();
    const float tangent_radius =
        params.tangent_radius > 0.0f ? params.tangent_radius : params.radius;
    LrfResult result;
    result.frames.assign(n, Eigen::Matrix3f::Constant(std::numeric_limits<float>::quiet_NaN()));
    parallel_for(0, static_cast<int64_t>(n),
                 [&](int64_t row) {
                     thread_local Indices idx;
                     thread_local std::vector<float> d2;
                     const auto slot = static_cast<std::size_t>(row);
                     const auto index = all ? slot : static_cast<std::size_t>(queries[slot]);
                     const Eigen::Vector3f& p = cloud.positions[index];
                     if (!is_finite(p)) return;
                     Eigen::Matrix3f axes;
                     if (board_frame(cloud, tree, params, tangent_radius, p, idx, d2, axes))
                         result.frames[slot] = axes;
                 },
                 {.threads = params.threads,
                  .grain = kGrain,
                  .progress = params.progress,
                  .stage = "board lrf"});
    for (const auto& f : result.frames) result.invalid += std::isfinite(f(0, 0)) ? 0 : 1;
    return result;
}

}  // namespace pointkit
