// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// A turntable driven by a microcontroller over a serial port, speaking the pointkit turntable
/// protocol (docs/turntable.md; firmware/turntable/turntable.ino is the Arduino side).
///
/// The protocol is modelled on FabScanPi's G-code: one command per line, answered by `ok` once done
/// (`error: <reason>` when refused); the device prints `ready` after reset.
///   G04 T<steps> F<steps/s>   turn by a signed number of motor steps at a feed rate
///   M17 / M18                 motors on / off
///   M114                      position: replies `T:<steps>` (steps since reset) then `ok`
///   M200                      version: replies `version: <name> <version> steps=<steps/rev>` then
///   `ok`

#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

#include "pointkit/scanner/serial_port.hpp"
#include "pointkit/scanner/turntable.hpp"

namespace pointkit {

/// Parameters of SerialTurntable.
struct SerialTurntableParams {
    std::string port;                 ///< e.g. /dev/ttyACM0 (used by the default `open`)
    int baud = 115200;                ///< serial speed (the firmware's default)
    int steps_per_revolution = 3200;  ///< 0 = ask the device (M200 `steps=`); 3200 = 200-step motor
                                      ///< at 16 microsteps, direct drive
    double rpm = 4.0;                 ///< table speed used for the feed rate F
    std::chrono::milliseconds reply_timeout{2000};  ///< for commands that do not move
    double move_timeout_factor = 1.5;  ///< a move may take this many times its nominal duration
    std::chrono::milliseconds boot_timeout{3000};  ///< wait for `ready` after opening (an Arduino
                                                   ///< resets when the port opens)
    int retries = 3;             ///< re-sends of a command that timed out or was refused
    int reconnect_attempts = 3;  ///< reopen attempts when the device is gone
    std::chrono::milliseconds reconnect_delay{1000};  ///< pause before each reopen
    /// Opens the link; default: open_serial_port(port, {baud}). Tests inject pseudo-terminals.
    std::function<std::unique_ptr<SerialLink>()> open;
    /// Receives one line per notable event (retry, reconnect); may be empty.
    std::function<void(std::string_view)> log;
};

/// Turntable on a serial port with timeouts, retries and reconnection. Moves are tracked in steps
/// against the device's own counter (M114), so a lost `ok` never makes the table turn twice: after
/// a timeout the position is queried and only the remainder is sent.
class SerialTurntable final : public Turntable {
  public:
    explicit SerialTurntable(SerialTurntableParams params);
    ~SerialTurntable() override;
    SerialTurntable(const SerialTurntable&) = delete;
    SerialTurntable& operator=(const SerialTurntable&) = delete;

    void connect() override;
    void set_motors(bool on) override;
    void rotate_by(double radians) override;
    [[nodiscard]] double angle() const override;
    [[nodiscard]] bool angle_uncertain() const override { return uncertain_; }
    [[nodiscard]] std::string description() const override { return firmware_; }
    /// Steps per table revolution in use (from the parameters or the device).
    [[nodiscard]] int steps_per_revolution() const { return steps_per_revolution_; }
    /// Absolute position in steps since connect().
    [[nodiscard]] long long position_steps() const { return base_steps_ + device_steps_; }
    /// Reconnects performed since connect() (for reports).
    [[nodiscard]] int reconnects() const { return reconnects_; }

  private:
    std::string transact(const std::string& command, std::chrono::milliseconds timeout,
                         std::string* payload);
    long long query_position();
    void open_link();
    void reconnect();
    void note(const std::string& message) const;

    SerialTurntableParams params_;
    std::unique_ptr<SerialLink> link_;
    std::string firmware_ = "not connected";
    int steps_per_revolution_ = 0;
    long long base_steps_ = 0;    ///< steps done on previous connections
    long long device_steps_ = 0;  ///< the device's counter (since its last reset)
    double target_angle_ = 0.0;   ///< commanded absolute angle [rad], never rounded
    long long target_steps_ = 0;  ///< target_angle_ in whole steps
    bool uncertain_ = false;
    int reconnects_ = 0;
};

}  // namespace pointkit
