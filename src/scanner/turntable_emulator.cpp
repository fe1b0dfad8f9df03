// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/scanner/turntable_emulator.hpp"

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include "pointkit/core/error.hpp"

namespace pointkit {
namespace {

/// The number after `letter` in a G-code word list ("G04 T800 F213" → T = 800); false if absent.
bool word_value(std::string_view line, char letter, double& value) {
    for (std::size_t i = 0; i < line.size(); ++i) {
        const bool starts = (i == 0 || line[i - 1] == ' ') && (line[i] == letter);
        if (!starts) continue;
        const char* first = line.data() + i + 1;
        const char* last = line.data() + line.size();
        const auto [ptr, ec] = std::from_chars(first, last, value);
        return ec == std::errc() && (ptr == last || *ptr == ' ');
    }
    return false;
}

}  // namespace

TurntableEmulator::TurntableEmulator(int steps_per_revolution)
    : steps_per_revolution_(steps_per_revolution) {
    if (steps_per_revolution <= 0)
        throw InvalidArgument("turntable emulator: steps_per_revolution " +
                              std::to_string(steps_per_revolution) + " must be > 0");
}

std::vector<std::string> TurntableEmulator::handle(std::string_view line, double* move_seconds) {
    if (move_seconds != nullptr) *move_seconds = 0.0;
    while (!line.empty() && (line.back() == ' ' || line.back() == '\r')) line.remove_suffix(1);
    while (!line.empty() && line.front() == ' ') line.remove_prefix(1);
    if (line.empty()) return {};
    const auto command = line.substr(0, line.find(' '));
    if (command == "M200")
        return {"version: pointkit-turntable 1.0 steps=" + std::to_string(steps_per_revolution_),
                "ok"};
    if (command == "M17") {
        motors_ = true;
        return {"ok"};
    }
    if (command == "M18") {
        motors_ = false;
        return {"ok"};
    }
    if (command == "M114") return {"T:" + std::to_string(position_), "ok"};
    if (command == "G04") {
        double steps = 0.0;
        double feed = 0.0;
        if (!word_value(line, 'T', steps) || steps != std::floor(steps) || std::abs(steps) > 1e9)
            return {"error: G04 needs T<integer steps>"};
        if (!word_value(line, 'F', feed) || !(feed > 0.0) || feed > 1e6)
            return {"error: G04 needs F<steps per second> > 0"};
        if (!motors_) return {"error: motors off (send M17)"};
        position_ += static_cast<long long>(steps);
        if (move_seconds != nullptr) *move_seconds = std::abs(steps) / feed;
        return {"ok"};
    }
    return {"error: unknown command " + std::string(command)};
}

PseudoTerminalTurntable::PseudoTerminalTurntable(int steps_per_revolution, double time_scale,
                                                 TurntableFaults faults)
    : time_scale_(time_scale), faults_(faults), emulator_(steps_per_revolution) {
    master_ = ::posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
    if (master_ < 0 || ::grantpt(master_) != 0 || ::unlockpt(master_) != 0)
        throw IoError(std::string("turntable emulator: cannot create a pseudo-terminal (") +
                      std::strerror(errno) + ")");
    char name[128];
    if (::ptsname_r(master_, name, sizeof name) != 0)
        throw IoError("turntable emulator: ptsname failed");
    slave_path_ = name;
    // Raw mode on the slave side before anyone opens it, so the banner is not echoed back.
    const int slave = ::open(name, O_RDWR | O_NOCTTY | O_CLOEXEC);
    if (slave >= 0) {
        termios tio{};
        if (::tcgetattr(slave, &tio) == 0) {
            ::cfmakeraw(&tio);
            ::tcsetattr(slave, TCSANOW, &tio);
        }
        ::close(slave);
    }
    const std::string banner = TurntableEmulator::banner() + "\r\n";
    if (!faults_.mute && ::write(master_, banner.data(), banner.size()) < 0)
        throw IoError("turntable emulator: cannot write the banner");
    thread_ = std::thread([this] { serve(); });
}

PseudoTerminalTurntable::~PseudoTerminalTurntable() { hang_up(); }

void PseudoTerminalTurntable::hang_up() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    if (master_ >= 0) {
        ::close(master_);
        master_ = -1;
    }
}

long long PseudoTerminalTurntable::position() const {
    const std::lock_guard lock(mutex_);
    return emulator_.position();
}

std::vector<std::string> PseudoTerminalTurntable::received() const {
    const std::lock_guard lock(mutex_);
    return received_;
}

void PseudoTerminalTurntable::serve() {
    std::string buffer;
    int commands = 0;
    while (!stop_) {
        pollfd p{master_, POLLIN, 0};
        const int r = ::poll(&p, 1, 20);
        if (r <= 0) continue;
        if ((p.revents & POLLIN) == 0) {  // hang-up: nobody has the slave open (yet)
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
            continue;
        }
        char chunk[256];
        const ssize_t n = ::read(master_, chunk, sizeof chunk);
        if (n <= 0) continue;
        buffer.append(chunk, static_cast<std::size_t>(n));
        for (auto eol = buffer.find('\n'); eol != std::string::npos; eol = buffer.find('\n')) {
            const std::string line = buffer.substr(0, eol);
            buffer.erase(0, eol + 1);
            if (faults_.hang_up_after >= 0 && commands >= faults_.hang_up_after) {
                stop_ = true;  // the device vanishes: the destructor/hang_up closes the master
                ::close(master_);
                master_ = -1;
                return;
            }
            ++commands;
            std::vector<std::string> replies;
            double seconds = 0.0;
            {
                const std::lock_guard lock(mutex_);
                received_.push_back(line);
                if (faults_.refuse_commands > 0) {
                    --faults_.refuse_commands;
                    replies = {"error: busy"};
                } else {
                    replies = emulator_.handle(line, &seconds);
                }
            }
            if (time_scale_ > 0.0 && seconds > 0.0)
                std::this_thread::sleep_for(std::chrono::duration<double>(seconds * time_scale_));
            if (faults_.mute) continue;
            if (faults_.drop_replies > 0 && line.rfind(faults_.drop_prefix, 0) == 0) {
                --faults_.drop_replies;
                continue;
            }
            for (const auto& reply : replies) {
                const std::string out = reply + "\r\n";
                if (::write(master_, out.data(), out.size()) < 0) break;
            }
        }
    }
}

}  // namespace pointkit
