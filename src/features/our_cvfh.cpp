// SPDX-License-Identifier: BSD-3-Clause
// OUR-CVFH (pcl::OURCVFHEstimation): CVFH's regions, refined, with semi-global unique reference
// frames (SGURF) and the octant shape distribution of Aldoma et al., DAGM 2012, section 3.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Geometry>
#include <Eigen/SVD>

#include "detail/cvfh_regions.hpp"
#include "detail/global_common.hpp"
#include "detail/vfh_core.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/features/cvfh.hpp"

namespace pointkit {

namespace {

constexpr int kDistanceBins = 13;  // per octant
constexpr int kOctants = 8;
constexpr int kShapeBegin = 3 * kVfhBinsPerFeature;  // bins 135 .. 238
constexpr float kOctantSigma = 0.01f;                // soft octant boundary [m]

/// PCL's SSE point transform: x c0 + (y c1 + (z c2 + c3)) per row.
Eigen::Vector3f se3(const Eigen::Matrix4f& m, const Eigen::Vector3f& p) {
    Eigen::Vector3f out;
    for (int r = 0; r < 3; ++r)
        out[r] = p.x() * m(r, 0) + (p.y() * m(r, 1) + (p.z() * m(r, 2) + m(r, 3)));
    return out;
}

/// Vector3f norm as Eigen computes it.
float norm3(const Eigen::Vector3f& v) { return std::sqrt(detail::dot3(v, v)); }

/// pcl::getMaxDistance over `which` (all when empty): the first farthest point from `pivot`.
Eigen::Vector3f farthest(const std::vector<Eigen::Vector3f>& pts, std::span<const int> which,
                         const Eigen::Vector3f& pivot) {
    float best = std::numeric_limits<float>::lowest();
    Eigen::Vector3f out = pivot;
    const std::size_t n = which.empty() ? pts.size() : which.size();
    for (std::size_t k = 0; k < n; ++k) {
        const Eigen::Vector3f& p = pts[which.empty() ? k : static_cast<std::size_t>(which[k])];
        const float d = norm3(pivot - p);
        if (d > best) {
            best = d;
            out = p;
        }
    }
    return out;
}

/// OURCVFHEstimation::createTransFromAxes.
Eigen::Matrix4f trans_from_axes(const Eigen::Vector3f& evx, const Eigen::Vector3f& evy,
                                const Eigen::Vector3f& evz, const Eigen::Affine3f& to_z,
                                const Eigen::Matrix4f& center) {
    Eigen::Matrix4f trans = Eigen::Matrix4f::Identity();
    trans.block<3, 1>(0, 0) = evx;
    trans.block<3, 1>(0, 1) = evy;
    trans.block<3, 1>(0, 2) = evz;
    const Eigen::Matrix4f hom = to_z.matrix();
    const Eigen::Matrix4f inv = trans.inverse();
    return inv * center * hom;
}

/// The SGURF frames of one region (OURCVFHEstimation::sgurf); `pts` are the cluster's points,
/// `region` positions in `pts`.
std::vector<Eigen::Matrix4f> sgurf(const Eigen::Vector3f& centroid, const Eigen::Vector3f& normal,
                                   const std::vector<Eigen::Vector3f>& pts,
                                   std::span<const int> region, const OurCvfhParams& params) {
    Eigen::Vector3f plane_normal = -centroid;
    plane_normal.normalize();
    Eigen::Vector3f axis = plane_normal.cross(Eigen::Vector3f::UnitZ());
    const double rotation = -std::asin(axis.norm());
    axis.normalize();
    const Eigen::Affine3f to_z(Eigen::AngleAxisf(static_cast<float>(rotation), axis));
    const Eigen::Matrix4f to_z_m = to_z.matrix();

    std::vector<Eigen::Vector3f> grid(pts.size());
    for (std::size_t k = 0; k < pts.size(); ++k) grid[k] = se3(to_z_m, pts[k]);
    const Eigen::Vector4f c4 = to_z * Eigen::Vector4f(centroid.x(), centroid.y(), centroid.z(), 0);
    const Eigen::Vector4f n4 = to_z * Eigen::Vector4f(normal.x(), normal.y(), normal.z(), 0);
    const Eigen::Vector3f c3 = c4.head<3>();

    const Eigen::Vector3f far = farthest(grid, region, c3);
    const Eigen::Vector3f fd = far - c3;
    const float max_dist =
        std::sqrt(detail::dot4(fd.x(), fd.y(), fd.z(), -c4.w(), fd.x(), fd.y(), fd.z(), -c4.w()));
    for (auto& p : grid) p = Eigen::Vector3f(p.x() - c3.x(), p.y() - c3.y(), p.z() - c3.z());
    Eigen::Matrix4f center = Eigen::Matrix4f::Identity();
    center(0, 3) = -c4[0];
    center(1, 3) = -c4[1];
    center(2, 3) = -c4[2];

    // Weighted scatter about the centroid, weights max_dist - d (the paper's eq. (3)).
    Eigen::Matrix3f scatter = Eigen::Matrix3f::Zero();
    float sum_w = 0.0f;
    for (const int k : region) {
        const Eigen::Vector3f& p = grid[static_cast<std::size_t>(k)];
        const float w = max_dist - norm3(p);
        const Eigen::Matrix3f mat = p * p.transpose();
        scatter += mat * w;
        sum_w += w;
    }
    scatter /= sum_w;
    const Eigen::JacobiSVD<Eigen::MatrixXf> svd(scatter, Eigen::ComputeFullV);
    Eigen::Vector3f evx = svd.matrixV().col(0);
    Eigen::Vector3f evy = svd.matrixV().col(1);
    Eigen::Vector3f evz = svd.matrixV().col(2);
    const Eigen::Vector3f evxminus = evx * -1;
    const Eigen::Vector3f evyminus = evy * -1;
    const Eigen::Vector3f evzminus = evz * -1;

    // Sign disambiguation with every point of the cluster.
    float s_xplus = 0, s_xminus = 0, s_yplus = 0, s_yminus = 0;
    for (const auto& p : grid) {
        const float dist_x = std::abs(detail::dot3(evx, p));
        const float dist_y = std::abs(detail::dot3(evy, p));
        if (detail::dot3(p, evx) >= 0)
            s_xplus += dist_x;
        else
            s_xminus += dist_x;
        if (detail::dot3(p, evy) >= 0)
            s_yplus += dist_y;
        else
            s_yminus += dist_y;
    }
    if (s_xplus < s_xminus) evx = evxminus;
    if (s_yplus < s_yminus) evy = evyminus;
    float fx = std::min(s_xplus, s_xminus) / std::max(s_xplus, s_xminus);
    const float fy = std::min(s_yplus, s_yminus) / std::max(s_yplus, s_yminus);
    const Eigen::Vector3f normal3 = n4.head<3>();
    if (detail::dot3(normal3, evz) < 0) evz = evzminus;

    std::vector<Eigen::Matrix4f> frames;
    const float max_axis = std::max(fx, fy);
    const float min_axis = std::min(fx, fy);
    if (min_axis / max_axis > params.axis_ratio) {
        // Both axes equally hard to disambiguate: keep both (and, above min_axis_value, both
        // signs of each).
        const Eigen::Vector3f evy_copy = evy;
        const Eigen::Vector3f evx_neg = evx * -1;
        const Eigen::Vector3f evy_neg = evy * -1;
        if (min_axis > params.min_axis_value) {
            for (const Eigen::Vector3f& x : {evx, evx_neg, evy_copy, evy_neg})
                frames.push_back(trans_from_axes(x, x.cross(evz), evz, to_z, center));
        } else {
            for (const Eigen::Vector3f& x : {evx, evy_copy})
                frames.push_back(trans_from_axes(x, x.cross(evz), evz, to_z, center));
        }
    } else {
        if (fy < fx) {
            evx = evy;
            fx = fy;
        }
        frames.push_back(trans_from_axes(evx, evx.cross(evz), evz, to_z, center));
    }
    return frames;
}

/// The 8 x 13 octant shape distribution of the cluster in `frame`
/// (OURCVFHEstimation::computeRFAndShapeDistribution).
void shape_distribution(const std::vector<Eigen::Vector3f>& pts, const Eigen::Matrix4f& frame,
                        bool normalize_bins, std::span<float> out) {
    std::vector<Eigen::Vector3f> grid(pts.size());
    for (std::size_t k = 0; k < pts.size(); ++k) grid[k] = se3(frame, pts[k]);
    const Eigen::Vector3f far = farthest(grid, {}, Eigen::Vector3f::Zero());
    const double normalization = std::sqrt(detail::dot4(far, far));
    const float incr = normalize_bins ? 100.0f / static_cast<float>(grid.size() - 1) : 1.0f;
    constexpr float kSigmaSq = kOctantSigma * kOctantSigma;
    std::array<std::array<float, kDistanceBins>, kOctants> q{};
    for (const auto& p : grid) {
        const float d = std::sqrt(detail::dot4(p, p));
        const float wx = 1.f - std::exp(-((p[0] * p[0]) / (2.f * kSigmaSq)));
        const float wy = 1.f - std::exp(-((p[1] * p[1]) / (2.f * kSigmaSq)));
        const float wz = 1.f - std::exp(-((p[2] * p[2]) / (2.f * kSigmaSq)));
        std::array<float, kOctants> w{};
        const float xlo = 0.5f - wx * 0.5f, xhi = 0.5f + wx * 0.5f;
        for (int i = 0; i < 4; ++i) w[static_cast<std::size_t>(i)] = p[0] >= 0 ? xlo : xhi;
        for (int i = 4; i < 8; ++i) w[static_cast<std::size_t>(i)] = p[0] >= 0 ? xhi : xlo;
        const float ylo = 0.5f - wy * 0.5f, yhi = 0.5f + wy * 0.5f;
        for (const int i : {0, 1, 4, 5}) w[static_cast<std::size_t>(i)] *= p[1] >= 0 ? ylo : yhi;
        for (const int i : {2, 3, 6, 7}) w[static_cast<std::size_t>(i)] *= p[1] >= 0 ? yhi : ylo;
        const float zlo = 0.5f - wz * 0.5f, zhi = 0.5f + wz * 0.5f;
        for (const int i : {0, 2, 4, 6}) w[static_cast<std::size_t>(i)] *= p[2] >= 0 ? zlo : zhi;
        for (const int i : {1, 3, 5, 7}) w[static_cast<std::size_t>(i)] *= p[2] >= 0 ? zhi : zlo;
        int h = d <= 0 ? 0 : static_cast<int>(std::ceil(kDistanceBins * (d / normalization)) - 1);
        if (h > kDistanceBins - 1) h = kDistanceBins - 1;  // the farthest point itself
        if (h < 0) h = 0;
        for (int j = 0; j < kOctants; ++j)
            q[static_cast<std::size_t>(j)][static_cast<std::size_t>(h)] +=
                incr * w[static_cast<std::size_t>(j)];
    }
    std::size_t pos = kShapeBegin;
    for (const auto& oct : q)
        for (const float v : oct) out[pos++] = v;
}

}  // namespace

OurCvfhResult compute_our_cvfh(const PointCloud& cloud, const OurCvfhParams& params,
                               std::span<const int> indices) {
    detail::validate_cvfh("compute_our_cvfh", cloud, params.cvfh, indices);
    if (std::isnan(params.axis_ratio) || std::isnan(params.min_axis_value) ||
        std::isnan(params.refine_clusters))
        throw InvalidArgument(
            "compute_our_cvfh: axis_ratio, min_axis_value and refine_clusters "
            "must not be NaN");
    OurCvfhResult result;
    const std::vector<int> points = detail::valid_cluster(cloud, indices);
    if (points.size() < 2) {
        result.descriptors = Descriptors("vfh", kVfhSize, 1);
        result.descriptors.set_invalid(0);
        result.invalid = 1;
        result.transforms.push_back(Eigen::Matrix4f::Identity());
        result.valid_transforms.push_back(false);
        return result;
    }
    const float refine = params.refine_clusters > 0.0f ? params.refine_clusters : 1.0f;
    const detail::SmoothRegions s = detail::smooth_regions(cloud, points, params.cvfh);

    // Refined regions (positions in s.filtered), dropping the empty ones.
    std::vector<std::vector<int>> refined;
    for (const auto& region : s.regions) {
        Eigen::Vector3f c, n;
        detail::region_centroid_and_normal(s, region, c, n);
        std::vector<int> keep;
        for (const int k : region) {
            const double dot =
                detail::dot4(n, s.filtered_cloud.normals[static_cast<std::size_t>(k)]);
            if (std::abs(std::acos(dot)) < params.cvfh.eps_angle * refine) keep.push_back(k);
        }
        if (!keep.empty()) refined.push_back(std::move(keep));
    }

    detail::VfhCoreInput base;
    base.viewpoint = Eigen::Vector3f::Zero();
    base.normalize_bins = params.cvfh.normalize_bins;
    base.centroid_w = 0.0f;

    if (refined.empty()) {
        detail::VfhCoreInput in = base;
        in.centroid = detail::float_centroid(cloud, points);
        in.normal = detail::float_normal_mean(cloud, points);
        result.descriptors = Descriptors("vfh", kVfhSize, 1);
        detail::vfh_core(cloud, points, in, result.descriptors.row(0));
        result.centroids.push_back(in.centroid);
        result.transforms.push_back(Eigen::Matrix4f::Identity());
        result.valid_transforms.push_back(false);
        return result;
    }

    // The cluster's points in order; region members as positions in that list.
    std::vector<Eigen::Vector3f> pts;
    pts.reserve(points.size());
    for (const int i : points) pts.push_back(cloud.positions[static_cast<std::size_t>(i)]);
    std::vector<int> position_of(cloud.size(), -1);
    for (std::size_t k = 0; k < points.size(); ++k)
        position_of[static_cast<std::size_t>(points[k])] = static_cast<int>(k);

    const std::size_t nr = refined.size();
    std::vector<detail::VfhCoreInput> inputs(nr, base);
    std::vector<std::vector<int>> members(nr);
    for (std::size_t r = 0; r < nr; ++r) {
        detail::region_centroid_and_normal(s, refined[r], inputs[r].centroid, inputs[r].normal);
        result.centroids.push_back(inputs[r].centroid);
        result.normals.push_back(inputs[r].normal);
        Indices idx;
        for (const int k : refined[r]) {
            const int i = s.filtered[static_cast<std::size_t>(k)];
            idx.push_back(i);
            members[r].push_back(position_of[static_cast<std::size_t>(i)]);
        }
        result.regions.push_back(std::move(idx));
    }

    // Frames per region, then one row per frame; regions are independent.
    std::vector<std::vector<Eigen::Matrix4f>> frames(nr);
    std::vector<std::vector<float>> vfh(nr, std::vector<float>(kVfhSize));
    parallel_for(0, static_cast<int64_t>(nr),
                 [&](int64_t r) {
                     const auto u = static_cast<std::size_t>(r);
                     detail::vfh_core(cloud, points, inputs[u], vfh[u]);
                     frames[u] =
                         sgurf(inputs[u].centroid, inputs[u].normal, pts, members[u], params);
                 },
                 {.threads = params.cvfh.threads, .grain = 1});
    std::size_t rows = 0;
    for (const auto& f : frames) rows += f.size();
    result.descriptors = Descriptors("vfh", kVfhSize, rows);
    std::vector<std::pair<std::size_t, std::size_t>> jobs;  // (region, frame)
    for (std::size_t r = 0; r < nr; ++r) {
        result.region_axes.push_back(static_cast<int>(frames[r].size()));
        for (std::size_t f = 0; f < frames[r].size(); ++f) {
            jobs.emplace_back(r, f);
            result.transforms.push_back(frames[r][f]);
            result.valid_transforms.push_back(true);
        }
    }
    parallel_for(0, static_cast<int64_t>(jobs.size()),
                 [&](int64_t j) {
                     const auto [r, f] = jobs[static_cast<std::size_t>(j)];
                     std::span<float> row = result.descriptors.row(static_cast<std::size_t>(j));
                     std::copy(vfh[r].begin(), vfh[r].end(), row.begin());
                     shape_distribution(pts, frames[r][f], params.cvfh.normalize_bins, row);
                 },
                 {.threads = params.cvfh.threads, .grain = 1});
    return result;
}

}  // namespace pointkit
