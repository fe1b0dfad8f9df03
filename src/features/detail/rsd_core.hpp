// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// The RSD radii of one neighbourhood (pcl::computeRSD with squared distances), shared by
/// compute_rsd (k-d tree neighbours) and compute_grsd (voxel-grid neighbours).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numbers>
#include <span>
#include <string>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/core/point_cloud.hpp"

namespace pointkit::detail {

/// The checks compute_rsd and compute_grsd share: `size_name` (the radius or the voxel width),
/// `subdivisions` and `plane_radius`, each with a one-line "<fn>: <name> must be ..." message.
inline void check_rsd_params(const char* fn, const char* size_name, float size, int subdivisions,
                             double plane_radius) {
    if (!(size > 0.0f && std::isfinite(size)))
        throw InvalidArgument(std::string(fn) + ": " + size_name + " must be finite and > 0, got " +
                              std::to_string(size));
    if (subdivisions < 1)
        throw InvalidArgument(std::string(fn) + ": subdivisions must be >= 1, got " +
                              std::to_string(subdivisions));
    if (!(plane_radius > 0.0 && std::isfinite(plane_radius)))
        throw InvalidArgument(std::string(fn) + ": plane_radius must be finite and > 0, got " +
                              std::to_string(plane_radius));
}

/// PCL's folded angle (orientation ignored): acos(c), mirrored above pi/2.
inline double rsd_folded_angle(double c) {
    double angle = std::acos(c);
    if (angle > std::numbers::pi / 2) angle = std::numbers::pi - angle;
    return angle;
}

/// (r_min, r_max) into out[0], out[1] from the neighbours `nn` (indices into `normals`) at
/// squared distances `d2` from the query, in any order: the result does not depend on it.
/// The reference is the nearest neighbour, ties broken by index (what a sorted search puts
/// first). `hist`, when not empty, receives the nb x nb (angle, distance) counts.
inline void rsd_radii(std::span<const int> nn, std::span<const float> d2,
                      std::span<const Eigen::Vector3f> normals, int nb, double max_dist,
                      double plane_radius, float* out, std::span<float> hist) {
    if (nn.size() < 2) {
        out[0] = out[1] = 0.0f;
        return;
    }
    std::size_t ref = 0;
    for (std::size_t k = 1; k < nn.size(); ++k)
        if (d2[k] < d2[ref] || (d2[k] == d2[ref] && nn[k] < nn[ref])) ref = k;
    // Per distance bin the smallest and largest folded angle, tracked as the largest and
    // smallest |cosine| (the folded angle decreases with |c|), so acos runs twice per bin
    // instead of once per neighbour; bin 0 starts at angle 0. Equal |c| of opposite signs
    // (whose folded angles may differ by an ulp) keep the extreme angle, as PCL's min/max.
    const auto nbu = static_cast<std::size_t>(nb);
    thread_local std::vector<double> buffer;
    buffer.resize(4 * nbu);
    double* cmax = buffer.data();     // -> smallest angle
    double* cmin = cmax + nbu;        // -> largest angle
    double* cmax_value = cmin + nbu;  // its signed cosine
    double* cmin_value = cmax_value + nbu;
    std::fill(cmax, cmax + nbu, -1.0);
    std::fill(cmin, cmin + nbu, 2.0);
    std::fill(cmax_value, cmax_value + 2 * nbu, 0.0);
    const Eigen::Vector3f& nref = normals[static_cast<std::size_t>(nn[ref])];
    const bool ref_ok = is_finite(nref);
    for (std::size_t k = 0; k < nn.size(); ++k) {
        if (k == ref) continue;
        const Eigen::Vector3f& nk = normals[static_cast<std::size_t>(nn[k])];
        if (!is_finite(nk) || !ref_ok) continue;
        // Float products and sums, as PCL's expression.
        double cosine = nk.x() * nref.x() + nk.y() * nref.y() + nk.z() * nref.z();
        cosine = std::clamp(cosine, -1.0, 1.0);
        const double dist = std::sqrt(static_cast<double>(d2[k]));
        if (dist > max_dist) continue;
        const int bin_d = static_cast<int>(std::floor(nb * dist / max_dist));
        const auto u = static_cast<std::size_t>(bin_d);
        if (!hist.empty()) {
            const int bin_a =
                std::min(nb - 1, static_cast<int>(std::floor(nb * rsd_folded_angle(cosine) /
                                                             (std::numbers::pi / 2))));
            hist[static_cast<std::size_t>(bin_a * nb + bin_d)] += 1.0f;
        }
        const double ac = std::fabs(cosine);
        if (ac > cmax[u] || (ac == cmax[u] && cosine != cmax_value[u] &&
                             rsd_folded_angle(cosine) < rsd_folded_angle(cmax_value[u]))) {
            cmax[u] = ac;
            cmax_value[u] = cosine;
        }
        if (ac < cmin[u] || (ac == cmin[u] && cosine != cmin_value[u] &&
                             rsd_folded_angle(cosine) > rsd_folded_angle(cmin_value[u]))) {
            cmin[u] = ac;
            cmin_value[u] = cosine;
        }
    }
    // Least-squares slopes of d = r a through the bins' extreme angles.
    double amin2 = 0, amin_d = 0, amax2 = 0, amax_d = 0;
    for (std::size_t di = 0; di < nbu; ++di) {
        const bool seen = cmin[di] <= 1.0;
        double lo = 0.0;
        double hi = 0.0;
        if (di == 0) {
            hi = seen ? std::max(0.0, rsd_folded_angle(cmin_value[di])) : 0.0;
        } else {
            lo = seen ? rsd_folded_angle(cmax_value[di]) : std::numeric_limits<double>::max();
            hi = seen ? rsd_folded_angle(cmin_value[di]) : std::numeric_limits<double>::lowest();
        }
        if (!(hi >= 0)) continue;
        const double f = (static_cast<double>(di) + 0.5) * max_dist / nb;
        amin2 += lo * lo;
        amin_d += lo * f;
        amax2 += hi * hi;
        amax_d += hi * f;
    }
    float rmin = amin2 == 0.0 ? static_cast<float>(plane_radius)
                              : static_cast<float>(std::min(amin_d / amin2, plane_radius));
    float rmax = amax2 == 0.0 ? static_cast<float>(plane_radius)
                              : static_cast<float>(std::min(amax_d / amax2, plane_radius));
    rmin *= 1.1f;  // PCL's correction of the estimate's systematic error
    rmax *= 0.9f;
    out[0] = std::min(rmin, rmax);
    out[1] = std::max(rmin, rmax);
}

}  // namespace pointkit::detail
