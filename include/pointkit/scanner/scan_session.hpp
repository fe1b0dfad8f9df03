// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// A scan session: a folder that receives the frames of a turntable scan as they arrive, with a
/// manifest (session.json) rewritten atomically after every frame, so that a camera or turntable
/// that drops mid-scan loses nothing and the scan resumes where it stopped.
///
/// Layout: <dir>/session.json, <dir>/frames/frame_0000.pcd ... (binary compressed PCD).

#include <filesystem>
#include <string>
#include <vector>

#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/progress.hpp"
#include "pointkit/scanner/camera.hpp"
#include "pointkit/scanner/scan_pipeline.hpp"
#include "pointkit/scanner/turntable.hpp"

namespace pointkit {

/// What a scan acquires.
struct ScanPlan {
    int frames = 36;              ///< frames over the turn (>= 1)
    double turn_degrees = 360.0;  ///< the whole turn; frame i is at i * turn / frames
    std::string camera = {};      ///< description, for the record ("virtual:man.off")
    std::string turntable = {};   ///< description ("sim", "serial:/dev/ttyACM0")
};

/// One captured frame as recorded in the manifest.
struct ScanFrameRecord {
    int index = 0;
    std::string file;              ///< relative to the session folder
    double angle_degrees = 0.0;    ///< table angle of the frame in the session (the prior)
    bool angle_uncertain = false;  ///< the table lost its count before this frame (resumed
                                   ///< after a drop mid-move, or the device said so)
    double timestamp = 0.0;
    std::size_t points = 0;  ///< finite points
};

/// A session folder. Create one for a new scan, open one to resume it or to process its frames.
class ScanSession {
  public:
    /// Creates `dir` (which must not exist or be empty) with a manifest for `plan`.
    /// @throws InvalidArgument for a bad plan or a non-empty folder; IoError when it cannot write.
    static ScanSession create(const std::filesystem::path& dir, const ScanPlan& plan);
    /// Opens an existing session; checks the manifest and that every recorded frame is on disk.
    /// @throws ParseError / IoError naming the file and the problem.
    static ScanSession open(const std::filesystem::path& dir);

    /// Captures the frames still missing: for each, the table turns to the frame's angle, the
    /// camera takes a frame, the frame is written (atomically) and the manifest updated.
    /// The table's angle at connect() is taken to be where the session stopped (nobody touched
    /// it). When the camera or the table fails, everything captured so far stays recorded and
    /// the error is rethrown with the number of frames saved and how to resume.
    /// @throws IoError (device gone), Cancelled (progress callback).
    void acquire(Camera& camera, Turntable& table, const ProgressCallback* progress = nullptr);

    /// Runs the processing pipeline (process_scan) on the recorded frames at their session angles.
    /// Progress stages: "load" (reading the frames), then those of process_scan.
    /// @throws InvalidArgument when the session has no frame or for bad parameters; IoError /
    ///         ParseError when a frame file cannot be read.
    [[nodiscard]] ScanPipelineResult process(const AxisCalibration& axis,
                                             const ScanPipelineParams& params = {},
                                             const ProgressCallback* progress = nullptr) const;

    [[nodiscard]] const std::filesystem::path& dir() const { return dir_; }
    [[nodiscard]] const ScanPlan& plan() const { return plan_; }
    [[nodiscard]] const std::vector<ScanFrameRecord>& frames() const { return frames_; }
    [[nodiscard]] bool complete() const { return static_cast<int>(frames_.size()) == plan_.frames; }
    /// Reads frame `i` (as recorded) from disk.
    [[nodiscard]] PointCloud load_frame(std::size_t i) const;
    /// Where the table is in session degrees (the offset for OffsetTurntable on resume).
    [[nodiscard]] double table_angle_degrees() const { return table_degrees_; }
    /// The session angle of frame i [deg].
    [[nodiscard]] double planned_angle(int i) const {
        return plan_.turn_degrees * i / plan_.frames;
    }

  private:
    void save_manifest() const;

    std::filesystem::path dir_;
    ScanPlan plan_;
    std::vector<ScanFrameRecord> frames_;
    double table_degrees_ = 0.0;  ///< where the table is, in session degrees
    bool move_pending_ = false;   ///< a move was under way when the session stopped
};

/// A turntable seen through an angle offset, so that a table reconnected after a drop (whose
/// count restarted at zero) reports the session's angle: angle() = offset + inner.angle().
class OffsetTurntable final : public Turntable {
  public:
    OffsetTurntable(Turntable& inner, double offset_radians)
        : inner_(inner), offset_(offset_radians) {}
    void connect() override { inner_.connect(); }
    void set_motors(bool on) override { inner_.set_motors(on); }
    void rotate_by(double radians) override { inner_.rotate_by(radians); }
    [[nodiscard]] double angle() const override { return offset_ + inner_.angle(); }
    [[nodiscard]] bool angle_uncertain() const override { return inner_.angle_uncertain(); }
    [[nodiscard]] std::string description() const override { return inner_.description(); }

  private:
    Turntable& inner_;
    double offset_;
};

}  // namespace pointkit
