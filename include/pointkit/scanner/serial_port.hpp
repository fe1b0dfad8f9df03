// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// Line-oriented serial links to devices such as the turntable's Arduino.

#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace pointkit {

/// A byte stream to a device, read line by line. Implementations: a serial port (open_serial_port)
/// and, in tests or `pointkit turntable-sim`, the slave side of a pseudo-terminal.
class SerialLink {
  public:
    virtual ~SerialLink() = default;
    /// Writes all of `bytes`. @throws IoError naming the port when the device is gone.
    virtual void write(std::string_view bytes) = 0;
    /// One line without its "\n" / "\r\n", waiting at most `timeout`; nullopt on timeout.
    /// @throws IoError naming the port when the device is gone (unplugged, hung up).
    virtual std::optional<std::string> read_line(std::chrono::milliseconds timeout) = 0;
    /// Drops whatever the device sent and nobody read yet.
    virtual void discard_input() = 0;
    /// The port's path, for messages.
    [[nodiscard]] virtual const std::string& name() const = 0;
};

/// Settings of open_serial_port: 8 data bits, no parity, 1 stop bit, no flow control.
struct SerialPortParams {
    int baud = 115200;  ///< one of the standard rates 9600 ... 230400
};

/// Opens a serial port (a USB CDC device such as /dev/ttyACM0, a USB-serial adapter, or a
/// pseudo-terminal) in raw mode with POSIX termios.
/// @throws IoError naming the port when it cannot be opened or configured;
///         InvalidArgument for an unsupported baud rate.
[[nodiscard]] std::unique_ptr<SerialLink> open_serial_port(const std::string& path,
                                                           const SerialPortParams& params = {});

/// A serial port the system knows about.
struct SerialPortInfo {
    std::string path;         ///< e.g. /dev/ttyACM0
    std::string description;  ///< e.g. "Arduino Uno"
    int usb_vendor_id = -1;   ///< -1 when not a USB device
    int usb_product_id = -1;
    std::string serial_number;
};

/// The serial ports present (through libserialport's enumeration; empty when none).
[[nodiscard]] std::vector<SerialPortInfo> list_serial_ports();

}  // namespace pointkit
