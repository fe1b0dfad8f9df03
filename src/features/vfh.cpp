// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/features/vfh.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "detail/global_common.hpp"
#include "detail/pair_histogram.hpp"
#include "detail/vfh_core.hpp"
#include "pointkit/features/pair_features.hpp"

namespace pointkit {

namespace detail {

namespace {

int clamp_int(int b, int bins) { return b < 0 ? 0 : (b >= bins ? bins - 1 : b); }

}  // namespace

void vfh_core(const PointCloud& cloud, std::span<const int> points, const VfhCoreInput& in,
              std::span<float> out) {
    const std::size_t n = points.size();
    // Counts per bin, scaled once at the end: the same numbers as PCL's repeated float adds
    // to within a few ulps, and independent of any evaluation order.
    std::array<uint32_t, kVfhSize> counts{};

    double distance_normalization = 1.0;
    if (in.normalize_distances) {
        // pcl::getMaxDistance (float norms, first maximum wins), then |c - p_max| with c's
        // homogeneous coordinate against p_max's forced 0.
        float best = std::numeric_limits<float>::lowest();
        Eigen::Vector3f far = in.centroid;
        for (const int i : points) {
            const Eigen::Vector3f& p = cloud.positions[static_cast<std::size_t>(i)];
            const Eigen::Vector3f d = in.centroid - p;
            const float dist = std::sqrt(dot4(d, d));
            if (dist > best) {
                best = dist;
                far = p;
            }
        }
        const Eigen::Vector3f d = in.centroid - far;
        distance_normalization =
            std::sqrt(dot4(d.x(), d.y(), d.z(), in.centroid_w, d.x(), d.y(), d.z(), in.centroid_w));
    }

    for (const int i : points) {
        const auto u = static_cast<std::size_t>(i);
        const auto f =
            compute_pair_features(in.centroid, in.normal, cloud.positions[u], cloud.normals[u]);
        if (!f) continue;
        // PCL bins f1, f2 and f3 alike, as angles over [-pi, pi].
        const std::array<float, 3> angles{f->f1, f->f2, f->f3};
        for (int k = 0; k < 3; ++k) {
            const int b = angle_bin(angles[static_cast<std::size_t>(k)], kVfhBinsPerFeature);
            ++counts[static_cast<std::size_t>(k * kVfhBinsPerFeature + b)];
        }
        if (in.size_component) {
            int b = 0;
            if (in.normalize_distances) {
                b = static_cast<int>(std::floor(
                    kVfhBinsPerFeature * (static_cast<double>(f->f4) / distance_normalization)));
            } else {
                b = static_cast<int>(std::floor(f->f4 * 100.0f + 0.5f));  // pcl_round, f4 >= 0
            }
            ++counts[static_cast<std::size_t>(3 * kVfhBinsPerFeature +
                                              clamp_int(b, kVfhBinsPerFeature))];
        }
    }

    // Viewpoint component: the unit direction from the centroid to the viewpoint, in PCL's
    // homogeneous coordinates (viewpoint w = 0 minus centroid w).
    const Eigen::Vector3f dv = in.viewpoint - in.centroid;
    const float dw = -in.centroid_w;
    const float dnorm2 = dot4(dv.x(), dv.y(), dv.z(), dw, dv.x(), dv.y(), dv.z(), dw);
    Eigen::Vector3f dir = dv;
    if (dnorm2 > 0.0f) {
        const float s = std::sqrt(dnorm2);
        dir = Eigen::Vector3f(dv.x() / s, dv.y() / s, dv.z() / s);
    }
    for (const int i : points) {
        const Eigen::Vector3f& nrm = cloud.normals[static_cast<std::size_t>(i)];
        const double alpha = (static_cast<double>(dot4(nrm, dir)) + 1.0) * 0.5;
        const int b =
            clamp_int(static_cast<int>(std::floor(alpha * kVfhViewpointBins)), kVfhViewpointBins);
        ++counts[static_cast<std::size_t>(4 * kVfhBinsPerFeature + b)];
    }

    const float pair_incr = in.normalize_bins ? 100.0f / static_cast<float>(n - 1) : 1.0f;
    const float vp_incr =
        in.normalize_bins ? static_cast<float>(100.0 / static_cast<double>(n)) : 1.0f;
    for (int b = 0; b < kVfhSize; ++b) {
        const auto ub = static_cast<std::size_t>(b);
        const float incr = b < 4 * kVfhBinsPerFeature ? pair_incr : vp_incr;
        // Repeated float adds, as PCL's histogram updates (count * incr differs in the last bits).
        float v = 0.0f;
        for (uint32_t k = 0; k < counts[ub]; ++k) v += incr;
        out[ub] = v;
    }
}

}  // namespace detail

namespace {

void require_finite(const char* what, const Eigen::Vector3f& v) {
    if (!is_finite(v)) {
        throw InvalidArgument(std::string("compute_vfh: ") + what + " must be finite, got (" +
                              std::to_string(v.x()) + ", " + std::to_string(v.y()) + ", " +
                              std::to_string(v.z()) + ")");
    }
}

}  // namespace

DescriptorResult compute_vfh(const PointCloud& cloud, const VfhParams& params,
                             std::span<const int> indices) {
    detail::validate_cluster_input("compute_vfh", cloud, indices);
    require_finite("viewpoint", params.viewpoint);
    if (params.centroid) require_finite("centroid", *params.centroid);
    if (params.normal) require_finite("normal", *params.normal);

    DescriptorResult result;
    result.descriptors = Descriptors("vfh", kVfhSize, 1);
    const std::vector<int> points = detail::valid_cluster(cloud, indices);
    if (points.size() < 2) {
        result.descriptors.set_invalid(0);
        result.invalid = 1;
        return result;
    }
    detail::VfhCoreInput in;
    in.centroid = params.centroid ? *params.centroid : detail::float_centroid(cloud, points);
    in.centroid_w = params.centroid ? 0.0f : 1.0f;
    in.normal = params.normal ? *params.normal : detail::float_normal_mean(cloud, points);
    in.viewpoint = params.viewpoint;
    in.normalize_bins = params.normalize_bins;
    in.normalize_distances = params.normalize_distances;
    in.size_component = params.size_component;
    detail::vfh_core(cloud, points, in, result.descriptors.row(0));
    return result;
}

}  // namespace pointkit
