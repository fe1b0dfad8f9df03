// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/scanner/serial_turntable.hpp"

#include <charconv>
#include <cmath>
#include <numbers>
#include <thread>

#include "pointkit/core/error.hpp"

namespace pointkit {
namespace {

enum class Reply { kOk, kError, kTimeout };

/// Reads replies until `ok` or `error`; payload lines (anything else) are appended to `payload`.
/// A stale `ok` (the late answer to an earlier command) is skipped when `need_payload` says the
/// command always sends a line before its `ok`.
Reply read_reply(SerialLink& link, std::chrono::milliseconds timeout, std::string* payload,
                 std::string_view need_payload_prefix, std::string* error) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    bool have_payload = need_payload_prefix.empty();
    for (;;) {
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
            deadline - std::chrono::steady_clock::now());
        if (left.count() <= 0) return Reply::kTimeout;
        auto line = link.read_line(left);
        if (!line) return Reply::kTimeout;
        if (*line == "ok") {
            if (have_payload) return Reply::kOk;
            continue;
        }
        if (line->rfind("error", 0) == 0) {
            if (error != nullptr) *error = *line;
            return Reply::kError;
        }
        if (*line == "ready" || line->empty()) continue;
        if (!need_payload_prefix.empty() && line->rfind(need_payload_prefix, 0) == 0)
            have_payload = true;
        if (payload != nullptr && have_payload) *payload = *line;
    }
}

long long parse_steps(const std::string& payload, const std::string& port) {
    long long v = 0;
    const char* first = payload.data() + 2;  // after "T:"
    const char* last = payload.data() + payload.size();
    const auto [ptr, ec] = std::from_chars(first, last, v);
    if (ec != std::errc() || ptr != last)
        throw IoError(port + ": turntable sent a malformed position '" + payload + "'");
    return v;
}

}  // namespace

SerialTurntable::SerialTurntable(SerialTurntableParams params) : params_(std::move(params)) {
    if (params_.steps_per_revolution < 0)
        throw InvalidArgument("turntable: steps_per_revolution " +
                              std::to_string(params_.steps_per_revolution) + " must be >= 0");
    if (!(params_.rpm > 0.0) || params_.rpm > 120.0)
        throw InvalidArgument("turntable: rpm " + std::to_string(params_.rpm) +
                              " must be in (0, 120]");
    if (params_.retries < 0 || params_.reconnect_attempts < 0)
        throw InvalidArgument("turntable: retries and reconnect_attempts must be >= 0");
    if (!params_.open) {
        if (params_.port.empty()) throw InvalidArgument("turntable: no serial port given");
        params_.open = [port = params_.port, baud = params_.baud] {
            return open_serial_port(port, SerialPortParams{baud});
        };
    }
}

SerialTurntable::~SerialTurntable() {
    // Leave the motor released: a stalled, energised stepper gets hot.
    if (link_) {
        try {
            link_->write("M18\n");
        } catch (const Error&) {
        }
    }
}

void SerialTurntable::note(const std::string& message) const {
    if (params_.log) params_.log(message);
}

void SerialTurntable::open_link() {
    link_ = params_.open();
    // An Arduino resets when the port opens and prints `ready`; other boards may not reset, so a
    // missing banner is not an error: M200 below finds out whether anyone is there.
    const auto deadline = std::chrono::steady_clock::now() + params_.boot_timeout;
    for (;;) {
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
            deadline - std::chrono::steady_clock::now());
        if (left.count() <= 0) break;
        const auto line = link_->read_line(left);
        if (!line || *line == "ready") break;
    }
    std::string version;
    if (transact("M200", params_.reply_timeout, &version) != "ok")
        throw IoError(link_->name() + ": no turntable answers (M200 timed out)");
    firmware_ = version.rfind("version: ", 0) == 0 ? version.substr(9) : version;
    if (params_.steps_per_revolution == 0) {
        const auto at = version.find("steps=");
        int steps = 0;
        if (at != std::string::npos) {
            const char* first = version.data() + at + 6;
            std::from_chars(first, version.data() + version.size(), steps);
        }
        if (steps <= 0)
            throw IoError(link_->name() + ": turntable did not report steps per revolution ('" +
                          version + "'); set steps_per_revolution");
        steps_per_revolution_ = steps;
    } else {
        steps_per_revolution_ = params_.steps_per_revolution;
    }
    device_steps_ = query_position();
    if (transact("M17", params_.reply_timeout, nullptr) != "ok")
        throw IoError(link_->name() + ": turntable refused M17 (motors on)");
}

void SerialTurntable::connect() {
    link_.reset();
    open_link();
    base_steps_ = -device_steps_;
    target_angle_ = 0.0;
    target_steps_ = 0;
    uncertain_ = false;
    reconnects_ = 0;
}

void SerialTurntable::reconnect() {
    const long long known = position_steps();
    for (int attempt = 1; attempt <= params_.reconnect_attempts; ++attempt) {
        note("turntable: reconnecting (attempt " + std::to_string(attempt) + " of " +
             std::to_string(params_.reconnect_attempts) + ")");
        link_.reset();
        std::this_thread::sleep_for(params_.reconnect_delay);
        try {
            open_link();
            base_steps_ = known - device_steps_;
            ++reconnects_;
            return;
        } catch (const IoError& e) {
            note(std::string("turntable: ") + e.what());
        }
    }
    link_.reset();
    throw IoError((params_.port.empty() ? std::string("turntable") : params_.port) +
                  ": device gone and " + std::to_string(params_.reconnect_attempts) +
                  " reconnect attempts failed");
}

std::string SerialTurntable::transact(const std::string& command, std::chrono::milliseconds timeout,
                                      std::string* payload) {
    // Idempotent commands only: resent on timeout or refusal.
    std::string error;
    for (int attempt = 0; attempt <= params_.retries; ++attempt) {
        if (attempt > 0) {
            note("turntable: retrying " + command + " (" + (error.empty() ? "timeout" : error) +
                 ")");
            link_->discard_input();
        }
        error.clear();
        link_->write(command + "\n");
        const std::string_view prefix = command == "M114"   ? "T:"
                                        : command == "M200" ? "version"
                                                            : "";
        const Reply r = read_reply(*link_, timeout, payload, prefix, &error);
        if (r == Reply::kOk) return "ok";
    }
    return error.empty() ? "timeout" : error;
}

long long SerialTurntable::query_position() {
    std::string payload;
    if (transact("M114", params_.reply_timeout, &payload) != "ok" || payload.rfind("T:", 0) != 0)
        throw IoError(link_->name() + ": turntable does not report its position (M114)");
    return parse_steps(payload, link_->name());
}

void SerialTurntable::set_motors(bool on) {
    if (!link_) throw IoError("turntable: not connected");
    const std::string command = on ? "M17" : "M18";
    try {
        if (transact(command, params_.reply_timeout, nullptr) == "ok") return;
    } catch (const IoError& e) {
        note(std::string("turntable: ") + e.what());
        reconnect();  // open_link() switches the motors on; M18 must still be sent
        if (transact(command, params_.reply_timeout, nullptr) == "ok") return;
    }
    throw IoError(link_->name() + ": turntable refused " + command);
}

double SerialTurntable::angle() const {
    if (steps_per_revolution_ == 0) return 0.0;
    return 2.0 * std::numbers::pi * static_cast<double>(position_steps()) /
           static_cast<double>(steps_per_revolution_);
}

void SerialTurntable::rotate_by(double radians) {
    if (!std::isfinite(radians)) throw InvalidArgument("turntable: angle is not finite");
    if (!link_) throw IoError("turntable: not connected");
    const double steps_per_radian = steps_per_revolution_ / (2.0 * std::numbers::pi);
    // The commanded absolute target, so rounding to whole steps never accumulates.
    target_angle_ += radians;
    target_steps_ = std::llround(target_angle_ * steps_per_radian);
    const double feed = params_.rpm * steps_per_revolution_ / 60.0;
    for (int attempt = 0; attempt <= params_.retries; ++attempt) {
        const long long remaining = target_steps_ - position_steps();
        if (remaining == 0) return;
        const auto nominal = std::chrono::duration<double>(std::abs(remaining) / feed);
        const auto timeout = std::chrono::duration_cast<std::chrono::milliseconds>(
                                 nominal * params_.move_timeout_factor) +
                             params_.reply_timeout;
        try {
            if (attempt > 0)
                note("turntable: resending the remaining " + std::to_string(remaining) + " steps");
            link_->write("G04 T" + std::to_string(remaining) + " F" + std::to_string(feed) + "\n");
            std::string error;
            const Reply r = read_reply(*link_, timeout, nullptr, "", &error);
            if (r == Reply::kError) note("turntable: " + error);
            // Whatever the reply, the device's counter says where the table is.
            device_steps_ = query_position();
        } catch (const IoError& e) {
            note(std::string("turntable: ") + e.what());
            uncertain_ = true;  // it may have moved part of the way before it vanished
            reconnect();
        }
    }
    if (target_steps_ != position_steps())
        throw IoError(link_->name() + ": turntable did not reach the commanded angle after " +
                      std::to_string(params_.retries + 1) + " attempts");
}

}  // namespace pointkit
