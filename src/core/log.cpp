// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/core/log.hpp"

#include <mutex>

namespace pointkit {

namespace {
std::mutex g_log_mutex;
LogCallback g_log_callback;
}  // namespace

void set_log_callback(LogCallback callback) {
    std::lock_guard<std::mutex> lock(g_log_mutex);
    g_log_callback = std::move(callback);
}

void log_message(LogLevel level, std::string_view message) {
    std::lock_guard<std::mutex> lock(g_log_mutex);
    if (g_log_callback) g_log_callback(level, message);
}

}  // namespace pointkit
