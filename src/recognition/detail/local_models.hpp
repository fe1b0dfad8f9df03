// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// The local pipeline on borrowed model data: recognize_local runs on LocalModel values and on
// the views of a model library (arrays viewed in the memory-mapped file) through one code path.

#include <cstddef>
#include <functional>
#include <span>
#include <string_view>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/recognition/local_pipeline.hpp"
#include "recognition/detail/nearest_descriptor.hpp"

namespace pointkit::detail {

/// What the pipeline reads of one prepared model; every member is borrowed.
struct LocalModelRef {
    std::string_view name;
    std::span<const Eigen::Vector3f> keypoint_positions;
    DescriptorRows descriptors;               ///< one row per key point
    std::span<const Eigen::Matrix3f> frames;  ///< BOARD frames, one per key point (Hough only)
    /// nullptr: made on demand by recognize_local_refs' `make_verification` (only for models
    /// with a hypothesis).
    const PointCloud* verification_cloud = nullptr;
};

/// Makes the verification cloud of model `i` (for refs without one).
using VerificationCloudMaker = std::function<PointCloud(std::size_t)>;

/// recognize_local on borrowed models (Detection::model indexes `models`).
[[nodiscard]] LocalPipelineResult recognize_local_refs(
    const PointCloud& scene, std::span<const LocalModelRef> models,
    const LocalPipelineParams& params, const VerificationCloudMaker& make_verification = {});

/// The down-sampled cloud ICP and verification use (uniform sampling at `resolution`; all
/// finite points when 0), as prepare_local_model makes it.
[[nodiscard]] PointCloud make_verification_cloud(const PointCloud& cloud, float resolution);

/// Throws InvalidArgument naming the bad parameter (the pipeline's own validation).
void validate_local_params(const LocalPipelineParams& params);

}  // namespace pointkit::detail
