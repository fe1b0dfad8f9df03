// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/scanner/camera_file_sequence.hpp"

#include <algorithm>
#include <cctype>
#include <ctime>
#include <system_error>

#include <fmt/core.h>

#include "pointkit/core/error.hpp"
#include "pointkit/io/point_cloud_io.hpp"

namespace pointkit {

namespace {

std::string lower(std::string s) {
    for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

bool all_digits(const std::string& s, std::size_t pos, std::size_t n) {
    for (std::size_t i = pos; i < pos + n; ++i)
        if (!std::isdigit(static_cast<unsigned char>(s[i]))) return false;
    return true;
}

}  // namespace

std::optional<double> parse_grabber_timestamp(const std::string& stem) {
    // YYYYMMDDTHHMMSS.ffffff: 8 digits, 'T', 6 digits, '.', 6 digits.
    constexpr std::size_t kLen = 22;
    if (stem.size() < kLen) return std::nullopt;
    const std::string s = stem.substr(stem.size() - kLen);
    if (!all_digits(s, 0, 8) || s[8] != 'T' || !all_digits(s, 9, 6) || s[15] != '.' ||
        !all_digits(s, 16, 6)) {
        return std::nullopt;
    }
    std::tm tm{};
    tm.tm_year = std::stoi(s.substr(0, 4)) - 1900;
    tm.tm_mon = std::stoi(s.substr(4, 2)) - 1;
    tm.tm_mday = std::stoi(s.substr(6, 2));
    tm.tm_hour = std::stoi(s.substr(9, 2));
    tm.tm_min = std::stoi(s.substr(11, 2));
    tm.tm_sec = std::stoi(s.substr(13, 2));
    if (tm.tm_mon < 0 || tm.tm_mon > 11 || tm.tm_mday < 1 || tm.tm_mday > 31 || tm.tm_hour > 23 ||
        tm.tm_min > 59 || tm.tm_sec > 60) {
        return std::nullopt;
    }
    const std::time_t t = timegm(&tm);
    return static_cast<double>(t) + std::stoi(s.substr(16, 6)) * 1e-6;
}

FileSequenceCamera::FileSequenceCamera(const std::filesystem::path& folder,
                                       FileSequenceParams params)
    : folder_(folder), params_(params) {
    if (!(params_.fps > 0.0)) {
        throw InvalidArgument(
            fmt::format("file sequence {}: fps {} must be > 0", folder.string(), params_.fps));
    }
    std::error_code ec;
    if (!std::filesystem::is_directory(folder, ec)) {
        throw IoError(fmt::format("{}: not a folder of frames", folder.string()));
    }
    for (std::filesystem::directory_iterator it(folder, ec), end; !ec && it != end;
         it.increment(ec)) {
        if (!it->is_regular_file(ec)) continue;
        const std::string ext = lower(it->path().extension().string());
        if (ext == ".pcd" || ext == ".ply") files_.push_back(it->path());
    }
    if (ec)
        throw IoError(fmt::format("{}: cannot list the folder: {}", folder.string(), ec.message()));
    if (files_.empty()) {
        throw InvalidArgument(
            fmt::format("{}: no .pcd or .ply frames in the folder", folder.string()));
    }
    std::sort(files_.begin(), files_.end(), [](const auto& a, const auto& b) {
        return a.filename().string() < b.filename().string();
    });
}

std::optional<CameraFrame> FileSequenceCamera::next_frame() {
    if (next_ >= files_.size()) {
        if (!params_.loop) return std::nullopt;
        next_ = 0;
    }
    const std::filesystem::path& path = files_[next_];
    CameraFrame frame;
    frame.cloud = read_point_cloud(path);
    frame.index = delivered_;
    frame.source = path.filename().string();
    const auto stamp = parse_grabber_timestamp(path.stem().string());
    frame.timestamp = stamp ? *stamp : static_cast<double>(delivered_) / params_.fps;
    ++next_;
    ++delivered_;
    return frame;
}

std::string FileSequenceCamera::description() const {
    return fmt::format("files: {} ({} frames{})", folder_.string(), files_.size(),
                       params_.loop ? ", looping" : "");
}

}  // namespace pointkit
