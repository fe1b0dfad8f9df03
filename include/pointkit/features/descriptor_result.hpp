// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// The result of every local-descriptor function.

#include <cstddef>

#include "pointkit/core/descriptors.hpp"

namespace pointkit {

/// Descriptors, one row per query point, and how many rows are invalid (all NaN).
struct DescriptorResult {
    Descriptors descriptors;
    std::size_t invalid = 0;  ///< rows that are NaN (see each function for its rule)
};

}  // namespace pointkit
