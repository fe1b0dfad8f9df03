// SPDX-License-Identifier: BSD-3-Clause
// `pointkit turntable` against the protocol emulator on a pseudo-terminal.
#include <gtest/gtest.h>

#include <string>

#include "cli_run.hpp"
#include "pointkit/scanner/turntable_emulator.hpp"

using pointkit::testing::run_cli;

TEST(CliTurntable, IdentifiesTurnsAndReleases) {
    pointkit::PseudoTerminalTurntable device(3200);
    const auto r = run_cli("turntable --port " + device.slave_path() + " -r 90 -r -45");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find("pointkit-turntable 1.0"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("table at 45.000 deg (400 steps)"), std::string::npos) << r.out;
    EXPECT_EQ(device.position(), 400);
    const auto received = device.received();
    ASSERT_FALSE(received.empty());
    EXPECT_EQ(received.back(), "M18") << "the motor is released at the end";
}

TEST(CliTurntable, MissingPortIsOneLineExitTwo) {
    const auto r = run_cli("turntable --port /dev/pointkit-missing -r 10");
    EXPECT_EQ(r.code, 2);
    EXPECT_NE(r.err.find("/dev/pointkit-missing"), std::string::npos) << r.err;
    EXPECT_EQ(pointkit::testing::count_lines(r.err), 1) << r.err;
    EXPECT_EQ(run_cli("turntable -r 10").code, 2) << "no port";
    EXPECT_EQ(run_cli("turntable --list").code, 0);
}
