// SPDX-License-Identifier: BSD-3-Clause
// Serial I/O with POSIX termios; port enumeration with libserialport.
//
// Why not libserialport for the I/O too: it opens only ports that have a sysfs tty entry, so it
// refuses pseudo-terminals (socat bridges, `pointkit turntable-sim`, the tests' simulated device).
// termios covers every tty in a hundred lines; libserialport's enumeration (USB ids, product
// names) is what it does best, so that part uses it.
#include "pointkit/scanner/serial_port.hpp"

#include <fcntl.h>
#include <libserialport.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "pointkit/core/error.hpp"

namespace pointkit {
namespace {

speed_t to_speed(int baud) {
    switch (baud) {
        case 9600:
            return B9600;
        case 19200:
            return B19200;
        case 38400:
            return B38400;
        case 57600:
            return B57600;
        case 115200:
            return B115200;
        case 230400:
            return B230400;
        default:
            throw InvalidArgument("serial port: baud " + std::to_string(baud) +
                                  " is not one of 9600, 19200, 38400, 57600, 115200, 230400");
    }
}

class TermiosLink final : public SerialLink {
  public:
    TermiosLink(std::string path, int fd) : path_(std::move(path)), fd_(fd) {}
    ~TermiosLink() override { ::close(fd_); }
    TermiosLink(const TermiosLink&) = delete;
    TermiosLink& operator=(const TermiosLink&) = delete;

    void write(std::string_view bytes) override {
        while (!bytes.empty()) {
            const ssize_t n = ::write(fd_, bytes.data(), bytes.size());
            if (n < 0 && errno == EINTR) continue;
            if (n < 0 && errno == EAGAIN) {
                pollfd p{fd_, POLLOUT, 0};
                ::poll(&p, 1, 100);
                continue;
            }
            if (n <= 0) fail("write failed");
            bytes.remove_prefix(static_cast<std::size_t>(n));
        }
    }

    std::optional<std::string> read_line(std::chrono::milliseconds timeout) override {
        const auto deadline = std::chrono::steady_clock::now() + timeout;
        for (;;) {
            if (auto line = take_line()) return line;
            const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                deadline - std::chrono::steady_clock::now());
            if (left.count() <= 0) return std::nullopt;
            pollfd p{fd_, POLLIN, 0};
            const int r = ::poll(&p, 1, static_cast<int>(left.count()));
            if (r < 0 && errno == EINTR) continue;
            if (r < 0) fail("poll failed");
            if (r == 0) return std::nullopt;
            if ((p.revents & POLLIN) == 0 && (p.revents & (POLLHUP | POLLERR | POLLNVAL)) != 0)
                fail("device hung up");
            char chunk[256];
            const ssize_t n = ::read(fd_, chunk, sizeof chunk);
            if (n < 0 && (errno == EINTR || errno == EAGAIN)) continue;
            if (n <= 0) fail("device hung up");
            buffer_.append(chunk, static_cast<std::size_t>(n));
            if (buffer_.size() > kMaxLine && buffer_.find('\n') == std::string::npos)
                fail("line longer than " + std::to_string(kMaxLine) + " bytes");
        }
    }

    void discard_input() override {
        ::tcflush(fd_, TCIFLUSH);
        buffer_.clear();
    }

    [[nodiscard]] const std::string& name() const override { return path_; }

  private:
    static constexpr std::size_t kMaxLine = 4096;

    std::optional<std::string> take_line() {
        const auto eol = buffer_.find('\n');
        if (eol == std::string::npos) return std::nullopt;
        std::string line = buffer_.substr(0, eol);
        buffer_.erase(0, eol + 1);
        if (!line.empty() && line.back() == '\r') line.pop_back();
        return line;
    }

    [[noreturn]] void fail(const std::string& what) const {
        const int err = errno;
        throw IoError(path_ + ": " + what +
                      (err != 0 ? std::string(" (") + std::strerror(err) + ")" : ""));
    }

    std::string path_;
    int fd_;
    std::string buffer_;
};

}  // namespace

std::unique_ptr<SerialLink> open_serial_port(const std::string& path,
                                             const SerialPortParams& params) {
    const speed_t speed = to_speed(params.baud);
    const int fd = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) throw IoError(path + ": cannot open serial port (" + std::strerror(errno) + ")");
    termios tio{};
    if (::tcgetattr(fd, &tio) != 0) {
        const int err = errno;
        ::close(fd);
        throw IoError(path + ": not a serial port (" + std::strerror(err) + ")");
    }
    ::cfmakeraw(&tio);
    tio.c_cflag |= CLOCAL | CREAD;
    tio.c_cflag &= ~static_cast<tcflag_t>(CSTOPB | CRTSCTS | PARENB);
    tio.c_cc[VMIN] = 0;
    tio.c_cc[VTIME] = 0;
    ::cfsetispeed(&tio, speed);
    ::cfsetospeed(&tio, speed);
    if (::tcsetattr(fd, TCSANOW, &tio) != 0) {
        const int err = errno;
        ::close(fd);
        throw IoError(path + ": cannot configure serial port (" + std::strerror(err) + ")");
    }
    return std::make_unique<TermiosLink>(path, fd);
}

std::vector<SerialPortInfo> list_serial_ports() {
    std::vector<SerialPortInfo> out;
    sp_port** ports = nullptr;
    if (sp_list_ports(&ports) != SP_OK) return out;
    for (sp_port** p = ports; *p != nullptr; ++p) {
        SerialPortInfo info;
        info.path = sp_get_port_name(*p);
        if (const char* d = sp_get_port_description(*p)) info.description = d;
        if (sp_get_port_transport(*p) == SP_TRANSPORT_USB) {
            sp_get_port_usb_vid_pid(*p, &info.usb_vendor_id, &info.usb_product_id);
            if (const char* s = sp_get_port_usb_serial(*p)) info.serial_number = s;
        }
        out.push_back(std::move(info));
    }
    sp_free_port_list(ports);
    return out;
}

}  // namespace pointkit
