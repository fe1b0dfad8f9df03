// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/io/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>

#include "pointkit/core/error.hpp"

namespace pointkit {

namespace {

std::string errno_text() { return std::strerror(errno); }

// A unique suffix per attempt: process id, a counter and the clock, so concurrent writers in one
// directory never share a temporary file (O_EXCL catches the rest).
std::string unique_suffix() {
    static std::atomic<uint64_t> counter{0};
    const auto now = std::chrono::steady_clock::now().time_since_epoch().count();
    return std::to_string(::getpid()) + "." + std::to_string(counter.fetch_add(1)) + "." +
           std::to_string(static_cast<uint64_t>(now) % 1000000007u);
}

}  // namespace

AtomicFileWriter::AtomicFileWriter(std::filesystem::path target) : target_(std::move(target)) {
    if (target_.filename().empty()) throw IoError(target_.string() + ": not a file name");
    const auto dir = target_.parent_path();
    constexpr int kAttempts = 16;
    for (int attempt = 0; attempt < kAttempts; ++attempt) {
        std::string temp_name(1, '.');
        temp_name += target_.filename().string();
        temp_name += ".tmp.";
        temp_name += unique_suffix();
        temp_ = dir / temp_name;
        // Mode 0666 minus the umask, as an ordinary new file would get.
        fd_ = ::open(temp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
        if (fd_ >= 0) return;
        if (errno != EEXIST) break;
    }
    const std::string reason = errno_text();
    temp_.clear();
    throw IoError(target_.string() + ": cannot create a temporary file next to it: " + reason);
}

AtomicFileWriter::~AtomicFileWriter() {
    if (!committed_) discard();
}

void AtomicFileWriter::discard() noexcept {
    if (fd_ >= 0) {
        ::close(fd_);
        fd_ = -1;
    }
    if (!temp_.empty()) {
        ::unlink(temp_.c_str());
        temp_.clear();
    }
}

void AtomicFileWriter::write(std::string_view bytes) {
    if (fd_ < 0 || committed_) throw IoError(target_.string() + ": write after commit");
    const char* p = bytes.data();
    std::size_t left = bytes.size();
    while (left > 0) {
        const ssize_t w = ::write(fd_, p, left);
        if (w < 0) {
            if (errno == EINTR) continue;
            const std::string reason = errno_text();
            discard();
            throw IoError(target_.string() + ": write failed: " + reason);
        }
        p += w;
        left -= static_cast<std::size_t>(w);
    }
}

void AtomicFileWriter::commit() {
    if (fd_ < 0 || committed_) throw IoError(target_.string() + ": commit without an open file");
    if (::fsync(fd_) != 0) {
        const std::string reason = errno_text();
        discard();
        throw IoError(target_.string() + ": flushing to disk failed: " + reason);
    }
    const int fd = fd_;
    fd_ = -1;
    if (::close(fd) != 0) {
        const std::string reason = errno_text();
        discard();
        throw IoError(target_.string() + ": closing failed: " + reason);
    }
    if (std::rename(temp_.c_str(), target_.c_str()) != 0) {
        const std::string reason = errno_text();
        discard();
        throw IoError(target_.string() + ": renaming the temporary file over it failed: " + reason);
    }
    committed_ = true;
    temp_.clear();
}

void write_file_atomically(const std::filesystem::path& target, std::string_view bytes) {
    AtomicFileWriter writer(target);
    writer.write(bytes);
    writer.commit();
}

}  // namespace pointkit
