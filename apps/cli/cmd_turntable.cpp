// SPDX-License-Identifier: BSD-3-Clause
// pointkit turntable: drive the scanner's turntable by hand (list ports, identify, turn, release),
// and pointkit turntable-sim: serve the protocol emulator on a pseudo-terminal, so the scanner can
// be tried end to end without hardware.

#include <csignal>
#include <memory>
#include <numbers>
#include <string>
#include <thread>
#include <vector>

#include <fmt/core.h>

#include "cli_common.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/scanner/serial_port.hpp"
#include "pointkit/scanner/serial_turntable.hpp"
#include "pointkit/scanner/turntable_emulator.hpp"

namespace pointkit::cli {

namespace {

struct TurntableOptions {
    std::string port;
    bool list = false;
    std::vector<double> rotate_degrees;
    std::string motors;
    double rpm = 4.0;
    int steps_per_revolution = 0;
    int baud = 115200;
    double timeout = 2.0;
};

void run_turntable(const TurntableOptions& opt) {
    if (opt.list) {
        const auto ports = list_serial_ports();
        if (ports.empty()) say("no serial ports found");
        for (const auto& p : ports) {
            std::string usb;
            if (p.usb_vendor_id >= 0)
                usb = fmt::format(" [usb {:04x}:{:04x}{}]", p.usb_vendor_id, p.usb_product_id,
                                  p.serial_number.empty() ? "" : " " + p.serial_number);
            fmt::print("{}\t{}{}\n", p.path, p.description, usb);
        }
        return;
    }
    if (opt.port.empty()) throw InvalidArgument("turntable: give --port PATH (or --list)");
    SerialTurntableParams params;
    params.port = opt.port;
    params.baud = opt.baud;
    params.rpm = opt.rpm;
    params.steps_per_revolution = opt.steps_per_revolution;
    params.reply_timeout = std::chrono::milliseconds(static_cast<long>(opt.timeout * 1000.0));
    params.log = [](std::string_view m) {
        if (global_options().verbose) fmt::print(stderr, "pointkit: {}\n", m);
    };
    SerialTurntable table(params);
    table.connect();
    say(fmt::format("{}: {} ({} steps per revolution)", opt.port, table.description(),
                    table.steps_per_revolution()));
    for (const double deg : opt.rotate_degrees) {
        table.rotate_by(deg * std::numbers::pi / 180.0);
        say(fmt::format("turned {:+.3f} deg, table at {:.3f} deg ({} steps)", deg,
                        table.angle() * 180.0 / std::numbers::pi, table.position_steps()));
    }
    if (opt.motors == "on") table.set_motors(true);
    if (opt.motors == "off" || opt.motors.empty()) table.set_motors(false);
}

volatile std::sig_atomic_t g_stop = 0;

void run_turntable_sim(int steps, bool realtime) {
    PseudoTerminalTurntable device(steps, realtime ? 1.0 : 0.0);
    std::signal(SIGINT, [](int) { g_stop = 1; });
    std::signal(SIGTERM, [](int) { g_stop = 1; });
    // The path goes to stdout even with -q: it is the command's output.
    fmt::print("{}\n", device.slave_path());
    std::fflush(stdout);
    say("serving the pointkit turntable protocol; Ctrl-C to stop");
    while (g_stop == 0) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    say(fmt::format("stopped at {} steps", device.position()));
}

void add_turntable_command(CLI::App& app) {
    auto opt = std::make_shared<TurntableOptions>();
    auto* sub = app.add_subcommand(
        "turntable", "Talk to the scanner's turntable on a serial port: identify, turn, release");
    sub->add_option("-p,--port", opt->port, "Serial port of the turntable, e.g. /dev/ttyACM0");
    sub->add_flag("-l,--list", opt->list, "List the serial ports and exit");
    sub->add_option("-r,--rotate", opt->rotate_degrees,
                    "Turn by this many degrees (repeatable, signed; counter-clockwise from above)")
        ->allow_extra_args(false);
    sub->add_option("--motors", opt->motors, "Leave the motor on or off afterwards (default: off)")
        ->check(CLI::IsMember({"on", "off"}));
    sub->add_option("--rpm", opt->rpm, "Table speed [rev/min]")->check(CLI::Range(0.01, 120.0));
    sub->add_option("--steps-per-rev", opt->steps_per_revolution,
                    "Motor steps per table revolution (default: ask the device)")
        ->check(CLI::NonNegativeNumber);
    sub->add_option("--baud", opt->baud, "Serial speed")
        ->check(CLI::IsMember({9600, 19200, 38400, 57600, 115200, 230400}));
    sub->add_option("--timeout", opt->timeout, "Reply timeout [s]")->check(CLI::Range(0.01, 60.0));
    sub->callback([opt] { run_turntable(*opt); });

    auto steps = std::make_shared<int>(3200);
    auto realtime = std::make_shared<bool>(false);
    auto* sim = app.add_subcommand(
        "turntable-sim",
        "Serve a simulated turntable on a pseudo-terminal (prints its path) until Ctrl-C");
    sim->add_option("--steps-per-rev", *steps, "Steps per revolution the device reports")
        ->check(CLI::Range(1, 10000000));
    sim->add_flag("--realtime", *realtime, "Moves take as long as on the real table");
    sim->callback([steps, realtime] { run_turntable_sim(*steps, *realtime); });
}

const CommandRegistration kRegistration{70, &add_turntable_command};

}  // namespace

}  // namespace pointkit::cli
