// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Progress reporting and cancellation for long-running functions.

#include <functional>
#include <string_view>

namespace pointkit {

/// Called with the fraction done in [0, 1] and the current stage name. Return false to cancel:
/// the running function then throws pointkit::Cancelled. Called from the calling thread only.
using ProgressCallback = std::function<bool(double fraction, std::string_view stage)>;

/// Invokes `callback` (when set) and throws Cancelled if it asks to stop.
void report_progress(const ProgressCallback& callback, double fraction, std::string_view stage);

}  // namespace pointkit
