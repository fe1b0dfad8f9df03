// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// The motorised turntable of the scanner: an interface and an in-process simulation.

#include <chrono>
#include <string>

namespace pointkit {

/// A turntable that turns by commanded angles and reports where it is.
/// Angles are in radians, positive counter-clockwise seen from above the table.
class Turntable {
  public:
    virtual ~Turntable() = default;
    /// Connects (or reconnects) to the device. @throws IoError when it does not answer.
    virtual void connect() = 0;
    /// Energises (true) or releases (false) the motor.
    virtual void set_motors(bool on) = 0;
    /// Turns by `radians` and returns once the table has stopped.
    /// @throws IoError when the device is gone and reconnecting failed.
    virtual void rotate_by(double radians) = 0;
    /// The table's angle since connect(), as the device counts it, radians.
    [[nodiscard]] virtual double angle() const = 0;
    /// True when a reconnect happened during a move, so angle() is the commanded angle and not a
    /// count from the device: registration must then not trust the prior.
    [[nodiscard]] virtual bool angle_uncertain() const = 0;
    /// "firmware-name version" or "simulated", for reports.
    [[nodiscard]] virtual std::string description() const = 0;
};

/// Parameters of SimulatedTurntable.
struct SimulatedTurntableParams {
    double rpm = 4.0;           ///< table speed, revolutions per minute (the report's rig: 4 rpm)
    double time_scale = 0.0;    ///< 1 = wait as long as the real table, 0 = return at once
    int fail_after_moves = -1;  ///< >= 0: the move after this many moves throws IoError (unplug)
};

/// An in-process turntable: exact angles, optional real-time waiting, optional failure injection
/// (for resumable-session tests and `pointkit scan --turntable sim`).
class SimulatedTurntable final : public Turntable {
  public:
    explicit SimulatedTurntable(SimulatedTurntableParams params = {});
    void connect() override;
    void set_motors(bool on) override;
    void rotate_by(double radians) override;
    [[nodiscard]] double angle() const override { return angle_; }
    [[nodiscard]] bool angle_uncertain() const override { return false; }
    [[nodiscard]] std::string description() const override { return "simulated turntable"; }
    [[nodiscard]] bool motors_on() const { return motors_; }
    [[nodiscard]] int moves() const { return moves_; }

  private:
    SimulatedTurntableParams params_;
    double angle_ = 0.0;
    bool motors_ = false;
    bool connected_ = false;
    int moves_ = 0;
};

}  // namespace pointkit
