// SPDX-License-Identifier: BSD-3-Clause
#include <chrono>
#include <cmath>
#include <numbers>
#include <thread>

#include "pointkit/core/error.hpp"
#include "pointkit/scanner/turntable.hpp"

namespace pointkit {

SimulatedTurntable::SimulatedTurntable(SimulatedTurntableParams params) : params_(params) {
    if (!(params_.rpm > 0.0)) throw InvalidArgument("simulated turntable: rpm must be > 0");
    if (!(params_.time_scale >= 0.0))
        throw InvalidArgument("simulated turntable: time_scale must be >= 0");
}

void SimulatedTurntable::connect() {
    connected_ = true;
    motors_ = true;
    angle_ = 0.0;
    moves_ = 0;
}

void SimulatedTurntable::set_motors(bool on) {
    if (!connected_) throw IoError("simulated turntable: not connected");
    motors_ = on;
}

void SimulatedTurntable::rotate_by(double radians) {
    if (!std::isfinite(radians)) throw InvalidArgument("turntable: angle is not finite");
    if (!connected_) throw IoError("simulated turntable: not connected");
    if (params_.fail_after_moves >= 0 && moves_ >= params_.fail_after_moves) {
        connected_ = false;
        throw IoError("simulated turntable: disconnected (injected after " +
                      std::to_string(params_.fail_after_moves) + " moves)");
    }
    if (!motors_) throw IoError("simulated turntable: motors are off");
    if (params_.time_scale > 0.0) {
        const double seconds = std::abs(radians) / (2.0 * std::numbers::pi) * 60.0 / params_.rpm;
        std::this_thread::sleep_for(std::chrono::duration<double>(seconds * params_.time_scale));
    }
    angle_ += radians;
    ++moves_;
}

}  // namespace pointkit
