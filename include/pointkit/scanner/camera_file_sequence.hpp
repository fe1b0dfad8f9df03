// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// A camera that replays PCD / PLY frames from a folder (PCL's PCDGrabber / ImageGrabber role).

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "pointkit/scanner/camera.hpp"

namespace pointkit {

/// Parameters of FileSequenceCamera.
struct FileSequenceParams {
    /// Timestamps of files whose names carry none: index / fps [s]. Names that end in PCL's
    /// grabber stamp `YYYYMMDDTHHMMSS.ffffff` (e.g. frame_20121214T142255.814212.pcd) give
    /// that UTC time in seconds since the epoch.
    double fps = 30.0;
    bool loop = false;  ///< start again after the last frame instead of ending
};

/// Replays every `.pcd` and `.ply` file of a folder (case-insensitive extensions, not
/// recursive), in byte-wise order of their names, organized or not, as read_point_cloud gives
/// them. Files are read one at a time, when their frame is requested.
class FileSequenceCamera final : public Camera {
  public:
    /// @throws IoError when `folder` is not a readable folder, InvalidArgument when it holds no
    ///         .pcd / .ply file or fps is not > 0.
    explicit FileSequenceCamera(const std::filesystem::path& folder,
                                FileSequenceParams params = {});
    [[nodiscard]] std::optional<CameraFrame> next_frame() override;
    [[nodiscard]] std::optional<PinholeCamera> intrinsics() const override { return std::nullopt; }
    [[nodiscard]] std::string description() const override;
    [[nodiscard]] const std::vector<std::filesystem::path>& files() const { return files_; }
    /// Restarts at the first file.
    void rewind() { next_ = 0; }

  private:
    std::filesystem::path folder_;
    FileSequenceParams params_;
    std::vector<std::filesystem::path> files_;
    std::size_t next_ = 0;
    uint64_t delivered_ = 0;
};

/// The PCL grabber timestamp in a file name stem ("..._20121214T142255.814212"), as seconds
/// since the epoch (UTC), or std::nullopt when the stem does not end in one.
[[nodiscard]] std::optional<double> parse_grabber_timestamp(const std::string& stem);

}  // namespace pointkit
