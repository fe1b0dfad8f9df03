// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Seeded random sampling of a fixed number of points, order-preserving. Same algorithm as
/// pcl::RandomSample (pcl/filters/random_sample.h: selection sampling, Knuth's Algorithm S) with
/// a portable generator, so the indices differ from PCL's (which uses std::rand) but are the same
/// on every platform for a given seed.

#include <cstddef>
#include <cstdint>

#include "pointkit/core/point_cloud.hpp"

namespace pointkit {

/// Parameters of random_sampling().
struct RandomSamplingParams {
    std::size_t count = 1000;  ///< number of points to keep
    uint32_t seed = 0;         ///< seed of the std::mt19937 generator
};

/// `count` indices chosen uniformly without replacement among the finite points, in ascending
/// order (all finite points when there are no more than `count`).
[[nodiscard]] Indices random_sampling(const PointCloud& cloud, const RandomSamplingParams& params);

}  // namespace pointkit
