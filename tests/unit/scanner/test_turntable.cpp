// SPDX-License-Identifier: BSD-3-Clause
// The turntable over a real serial line: the host side (SerialTurntable) against the protocol
// emulator served on a pseudo-terminal, with injected timeouts, refusals and unplugging.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/scanner/serial_port.hpp"
#include "pointkit/scanner/serial_turntable.hpp"
#include "pointkit/scanner/turntable.hpp"
#include "pointkit/scanner/turntable_emulator.hpp"

namespace pk = pointkit;
using namespace std::chrono_literals;

namespace {

constexpr double kPi = std::numbers::pi;

pk::SerialTurntableParams fast_params(pk::PseudoTerminalTurntable& device) {
    pk::SerialTurntableParams p;
    p.port = device.slave_path();
    p.reply_timeout = 300ms;
    p.boot_timeout = 300ms;
    p.reconnect_delay = 10ms;
    p.rpm = 60.0;
    return p;
}

int count(const std::vector<std::string>& lines, const std::string& prefix) {
    int n = 0;
    for (const auto& l : lines) n += l.rfind(prefix, 0) == 0 ? 1 : 0;
    return n;
}

}  // namespace

TEST(TurntableEmulator, SpeaksTheProtocol) {
    pk::TurntableEmulator e(3200);
    EXPECT_EQ(e.handle("M200").front(), "version: pointkit-turntable 1.0 steps=3200");
    EXPECT_EQ(e.handle("G04 T100 F200").front().rfind("error", 0), 0u) << "motors off";
    EXPECT_EQ(e.handle("M17"), std::vector<std::string>{"ok"});
    double seconds = 0;
    EXPECT_EQ(e.handle("G04 T-400 F200", &seconds), std::vector<std::string>{"ok"});
    EXPECT_DOUBLE_EQ(seconds, 2.0);
    EXPECT_EQ(e.handle("M114"), (std::vector<std::string>{"T:-400", "ok"}));
    EXPECT_EQ(e.handle("G04 T1.5 F200").front().rfind("error", 0), 0u);
    EXPECT_EQ(e.handle("G04 T10").front().rfind("error", 0), 0u);
    EXPECT_EQ(e.handle("G04 T10 F-1").front().rfind("error", 0), 0u);
    EXPECT_EQ(e.handle("X99").front(), "error: unknown command X99");
    EXPECT_TRUE(e.handle("   ").empty());
    EXPECT_EQ(e.position(), -400);
}

TEST(SerialTurntable, TurnsAFullRevolutionInStepsWithoutDrift) {
    pk::PseudoTerminalTurntable device(3200);
    pk::SerialTurntable table(fast_params(device));
    table.connect();
    EXPECT_EQ(table.description(), "pointkit-turntable 1.0 steps=3200");
    // 36 frames of 10°: 3200 / 36 is not whole, yet the commanded absolute target keeps the sum
    // exact.
    for (int i = 0; i < 36; ++i) table.rotate_by(2.0 * kPi / 36.0);
    EXPECT_EQ(device.position(), 3200);
    EXPECT_EQ(table.position_steps(), 3200);
    EXPECT_NEAR(table.angle(), 2.0 * kPi, 1e-12);
    EXPECT_FALSE(table.angle_uncertain());
    table.rotate_by(-kPi / 2.0);
    EXPECT_EQ(device.position(), 2400);
}

TEST(SerialTurntable, AsksTheDeviceForStepsPerRevolution) {
    pk::PseudoTerminalTurntable device(1600);
    auto params = fast_params(device);
    params.steps_per_revolution = 0;
    pk::SerialTurntable table(params);
    table.connect();
    EXPECT_EQ(table.steps_per_revolution(), 1600);
    table.rotate_by(kPi);
    EXPECT_EQ(device.position(), 800);
}

TEST(SerialTurntable, LostOkDoesNotTurnTwice) {
    // The `ok` of the move is lost: the host times out, asks the position (M114), sees the move
    // was done and does not send it again.
    pk::TurntableFaults faults;
    faults.drop_replies = 1;
    faults.drop_prefix = "G04";
    pk::PseudoTerminalTurntable device(3200, 0.0, faults);
    auto params = fast_params(device);
    params.reply_timeout = 200ms;
    pk::SerialTurntable table(params);
    table.connect();
    table.rotate_by(kPi);
    EXPECT_EQ(device.position(), 1600);
    EXPECT_EQ(table.position_steps(), 1600);
    EXPECT_EQ(count(device.received(), "G04"), 1);
}

TEST(SerialTurntable, LostVersionReplyIsRetried) {
    pk::TurntableFaults faults;
    faults.drop_replies = 1;
    pk::PseudoTerminalTurntable device(3200, 0.0, faults);
    pk::SerialTurntable table(fast_params(device));
    table.connect();
    EXPECT_EQ(count(device.received(), "M200"), 2);
    table.rotate_by(kPi);
    EXPECT_EQ(device.position(), 1600);
}

TEST(SerialTurntable, RetriesRefusedCommands) {
    pk::TurntableFaults faults;
    faults.refuse_commands = 2;
    pk::PseudoTerminalTurntable device(3200, 0.0, faults);
    std::vector<std::string> log;
    auto params = fast_params(device);
    params.log = [&log](std::string_view m) { log.emplace_back(m); };
    pk::SerialTurntable table(params);
    table.connect();
    table.rotate_by(kPi / 2.0);
    EXPECT_EQ(device.position(), 800);
    EXPECT_EQ(count(device.received(), "M200"), 3);
    EXPECT_FALSE(log.empty());
}

TEST(SerialTurntable, SilentDeviceIsAClearError) {
    pk::TurntableFaults faults;
    faults.mute = true;
    pk::PseudoTerminalTurntable device(3200, 0.0, faults);
    auto params = fast_params(device);
    params.retries = 1;
    params.reply_timeout = 100ms;
    pk::SerialTurntable table(params);
    try {
        table.connect();
        FAIL() << "connect to a mute device succeeded";
    } catch (const pk::IoError& e) {
        const std::string msg = e.what();
        EXPECT_NE(msg.find(device.slave_path()), std::string::npos) << msg;
        EXPECT_NE(msg.find("M200"), std::string::npos) << msg;
    }
}

TEST(SerialTurntable, MissingPortNamesThePort) {
    pk::SerialTurntableParams params;
    params.port = "/dev/pointkit-no-such-port";
    pk::SerialTurntable table(params);
    try {
        table.connect();
        FAIL();
    } catch (const pk::IoError& e) {
        EXPECT_NE(std::string(e.what()).find("/dev/pointkit-no-such-port"), std::string::npos);
    }
    EXPECT_THROW(pk::SerialTurntable(pk::SerialTurntableParams{}), pk::InvalidArgument);
    pk::SerialTurntableParams bad_rpm;
    bad_rpm.port = "/dev/null";
    bad_rpm.rpm = 0.0;
    EXPECT_THROW(pk::SerialTurntable{bad_rpm}, pk::InvalidArgument);
    EXPECT_THROW((void)pk::open_serial_port("/dev/null"), pk::IoError) << "not a tty";
}

TEST(SerialTurntable, ReconnectsWhenUnpluggedAndKeepsTheAngle) {
    // The first device vanishes on its 6th command (during the second move); the host reopens
    // the port (a fresh device whose counter restarts at 0) and finishes the turn.
    pk::TurntableFaults faults;
    faults.hang_up_after = 5;  // M200, M114, M17, G04, M114 answered; the next G04 kills it
    std::vector<std::unique_ptr<pk::PseudoTerminalTurntable>> devices;
    devices.push_back(std::make_unique<pk::PseudoTerminalTurntable>(3200, 0.0, faults));
    pk::SerialTurntableParams params = fast_params(*devices.front());
    int opens = 0;
    params.open = [&] {
        if (opens++ > 0) devices.push_back(std::make_unique<pk::PseudoTerminalTurntable>(3200));
        return pk::open_serial_port(devices.back()->slave_path());
    };
    pk::SerialTurntable table(params);
    table.connect();
    table.rotate_by(kPi / 2.0);
    table.rotate_by(kPi / 2.0);
    ASSERT_EQ(devices.size(), 2u);
    EXPECT_EQ(table.reconnects(), 1);
    EXPECT_TRUE(table.angle_uncertain());
    EXPECT_EQ(table.position_steps(), 1600);
    EXPECT_EQ(devices.back()->position(), 800) << "the new device did the second quarter";
}

TEST(SerialTurntable, GivesUpAfterTheReconnectAttempts) {
    pk::TurntableFaults faults;
    faults.hang_up_after = 3;
    pk::PseudoTerminalTurntable device(3200, 0.0, faults);
    auto params = fast_params(device);
    params.reconnect_attempts = 2;
    int opens = 0;
    params.open = [&]() -> std::unique_ptr<pk::SerialLink> {
        if (opens++ > 0)
            throw pk::IoError("/dev/ttyFAKE: cannot open serial port (No such device)");
        return pk::open_serial_port(device.slave_path());
    };
    pk::SerialTurntable table(params);
    table.connect();
    EXPECT_THROW(table.rotate_by(1.0), pk::IoError);
    EXPECT_EQ(opens, 3);
}

TEST(SimulatedTurntable, ExactAnglesAndInjectedUnplug) {
    pk::SimulatedTurntableParams p;
    p.fail_after_moves = 3;
    pk::SimulatedTurntable t(p);
    EXPECT_THROW(t.rotate_by(1.0), pk::IoError) << "not connected";
    t.connect();
    for (int i = 0; i < 3; ++i) t.rotate_by(0.25);
    EXPECT_DOUBLE_EQ(t.angle(), 0.75);
    EXPECT_THROW(t.rotate_by(0.25), pk::IoError);
    EXPECT_DOUBLE_EQ(t.angle(), 0.75) << "a failed move does not count";
    EXPECT_THROW(t.rotate_by(std::nan("")), pk::InvalidArgument);
}
