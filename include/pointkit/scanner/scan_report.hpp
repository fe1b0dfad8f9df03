// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// The scan pipeline's configuration file and JSON report (`pointkit scan --config`, `--report`).
///
/// Config (JSON object; every key optional, unknown keys are an error):
///   { "crop_radius": 0.6, "crop_bottom": 0.005, ..., "poisson_depth": 8,   <- ScanPipelineParams
///     "axis": { "origin": [x, y, z], "direction": [x, y, z], "table_radius": r } }  <- camera
///     frame
/// The keys are the field names of ScanPipelineParams, with their units.

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "pointkit/scanner/axis_calibration.hpp"
#include "pointkit/scanner/scan_pipeline.hpp"
#include "pointkit/surface/mesh_distance.hpp"

namespace pointkit {

/// A parsed configuration file.
struct ScanConfig {
    ScanPipelineParams pipeline;
    std::optional<AxisCalibration> axis;  ///< given axis (skips calibration), camera frame
};

/// Parses a configuration (JSON text); `name` names the source in errors. Values are checked by
/// validate_scan_params.
/// @throws ParseError naming the source and the key (unknown key, wrong type, not JSON);
///         InvalidArgument for a value out of range.
[[nodiscard]] ScanConfig parse_scan_config(std::string_view json, const std::string& name);
/// Reads and parses a configuration file. @throws IoError when it cannot be read.
[[nodiscard]] ScanConfig read_scan_config(const std::filesystem::path& path);
/// The default configuration as JSON text (every key), for `pointkit scan --print-config`.
[[nodiscard]] std::string default_scan_config_json();

/// What a report describes besides the pipeline result.
struct ScanReportContext {
    std::string session;                 ///< session folder
    std::string output;                  ///< mesh file written
    std::string camera;                  ///< camera description
    std::string turntable;               ///< turntable description
    std::vector<double> angles_degrees;  ///< per frame
    std::string axis_source;             ///< "known (virtual camera)", "calibrated", "config"
    AxisCalibration axis;
    std::vector<ScanStageTime> extra_stages_before;  ///< e.g. acquisition (not in result.stages)
    std::vector<ScanStageTime> extra_stages_after;   ///< e.g. writing the mesh
    std::optional<ChamferResult> ground_truth;       ///< against the source mesh (virtual camera)
};

/// The JSON report: per-stage times, per-frame registration residuals, loop-closure figures,
/// mesh checks (and the ground-truth distances when known). Lengths in the report are in mm.
[[nodiscard]] std::string scan_report_json(const ScanPipelineResult& result,
                                           const ScanReportContext& context);

}  // namespace pointkit
