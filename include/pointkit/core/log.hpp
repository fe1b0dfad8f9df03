// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Library-level logging: silent unless the application installs a callback (the CLI maps it to
/// --verbose). Messages are single lines without a trailing newline.

#include <functional>
#include <string_view>

namespace pointkit {

enum class LogLevel { kDebug = 0, kInfo = 1, kWarning = 2 };

using LogCallback = std::function<void(LogLevel, std::string_view)>;

/// Installs `callback` for all subsequent library messages (empty = silent). Not thread-safe with
/// respect to concurrent logging; call it once at start-up.
void set_log_callback(LogCallback callback);

/// Emits a message through the installed callback, if any. Thread-safe.
void log_message(LogLevel level, std::string_view message);

}  // namespace pointkit
