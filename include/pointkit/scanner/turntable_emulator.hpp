// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// The device side of the turntable protocol, in software: the reference the Arduino firmware
/// mirrors, served on a pseudo-terminal for tests and `pointkit turntable-sim`.

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

namespace pointkit {

/// Faults the emulator can inject, to test timeouts, retries and reconnection.
struct TurntableFaults {
    int drop_replies = 0;     ///< swallow the replies to this many commands (the move still runs)
    std::string drop_prefix;  ///< ... counting only commands that start with this (empty: any)
    int refuse_commands = 0;  ///< answer this many commands with `error: busy` (nothing done)
    int hang_up_after = -1;   ///< >= 0: close the line on the command after this many commands
    bool mute = false;        ///< never answer anything
};

/// The protocol state machine: position counter, motor state, command parsing.
class TurntableEmulator {
  public:
    explicit TurntableEmulator(int steps_per_revolution = 3200);
    /// The line printed after reset.
    [[nodiscard]] static std::string banner() { return "ready"; }
    /// Replies to one command line (each without "\n"); a move also returns its duration in
    /// seconds through `move_seconds`.
    std::vector<std::string> handle(std::string_view line, double* move_seconds = nullptr);
    [[nodiscard]] long long position() const { return position_; }
    [[nodiscard]] bool motors_on() const { return motors_; }

  private:
    int steps_per_revolution_;
    long long position_ = 0;
    bool motors_ = false;
};

/// A TurntableEmulator served on the master side of a pseudo-terminal by a background thread;
/// open slave_path() with open_serial_port like a real device.
class PseudoTerminalTurntable {
  public:
    /// `time_scale` 1 makes moves take their real duration, 0 answers at once.
    explicit PseudoTerminalTurntable(int steps_per_revolution = 3200, double time_scale = 0.0,
                                     TurntableFaults faults = {});
    ~PseudoTerminalTurntable();
    PseudoTerminalTurntable(const PseudoTerminalTurntable&) = delete;
    PseudoTerminalTurntable& operator=(const PseudoTerminalTurntable&) = delete;

    [[nodiscard]] const std::string& slave_path() const { return slave_path_; }
    /// The emulated device's step counter.
    [[nodiscard]] long long position() const;
    /// Commands received so far.
    [[nodiscard]] std::vector<std::string> received() const;
    /// Stops serving and closes the line (the device is "unplugged").
    void hang_up();

  private:
    void serve();

    int master_ = -1;
    std::string slave_path_;
    double time_scale_;
    TurntableFaults faults_;
    TurntableEmulator emulator_;
    mutable std::mutex mutex_;
    std::vector<std::string> received_;
    std::atomic<bool> stop_{false};
    std::thread thread_;
};

}  // namespace pointkit
