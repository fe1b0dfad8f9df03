// SPDX-License-Identifier: BSD-3-Clause
// pointkit scan: acquire a turntable scan into a session folder (frames written as they arrive),
// from a virtual turntable camera or a folder of frames, with a simulated or serial turntable;
// --resume continues a session that stopped when a device dropped.

#include <filesystem>
#include <memory>
#include <numbers>
#include <optional>
#include <string>

#include <fmt/core.h>

#include "cli_common.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/render/sensor.hpp"
#include "pointkit/scanner/camera_file_sequence.hpp"
#include "pointkit/scanner/camera_virtual_turntable.hpp"
#include "pointkit/scanner/scan_session.hpp"
#include "pointkit/scanner/serial_turntable.hpp"

namespace pointkit::cli {

namespace {

struct ScanOptions {
    std::string camera;
    std::string turntable = "sim";
    std::string session;
    bool resume = false;
    int frames = 36;
    double turn = 360.0;
    std::string up = "y";
    float height = 0.0f;
    std::string sensor = "kinect2";
    unsigned seed = 0;
    double rpm = 4.0;
    int sim_fail_after = -1;
    int threads = 0;
};

Eigen::Vector3f axis_named(const std::string& s) {
    const float sign = s.front() == '-' ? -1.0f : 1.0f;
    const char c = s.back();
    return sign * (c == 'x'   ? Eigen::Vector3f::UnitX()
                   : c == 'y' ? Eigen::Vector3f::UnitY()
                              : Eigen::Vector3f::UnitZ());
}

void run_scan(const ScanOptions& opt) {
    // Check everything before any work: camera spec, turntable spec, session folder.
    const auto colon = opt.camera.find(':');
    const std::string kind = opt.camera.substr(0, colon);
    const std::string where = colon == std::string::npos ? "" : opt.camera.substr(colon + 1);
    if ((kind != "virtual" && kind != "files") || where.empty())
        throw InvalidArgument("scan: --camera '" + opt.camera +
                              "' must be virtual:<mesh file> or files:<folder>");
    const bool serial = opt.turntable.rfind("serial:", 0) == 0;
    if (opt.turntable != "sim" && !(serial && opt.turntable.size() > 7))
        throw InvalidArgument("scan: --turntable '" + opt.turntable +
                              "' must be sim or serial:<port>");

    std::optional<Mesh> mesh;
    std::unique_ptr<FileSequenceCamera> files;
    if (kind == "virtual")
        mesh = read_mesh(where);
    else
        files = std::make_unique<FileSequenceCamera>(where);

    std::optional<ScanSession> session;
    if (opt.resume) {
        session = ScanSession::open(opt.session);
        if (session->complete()) {
            say(fmt::format("{}: all {} frames already captured", opt.session,
                            session->frames().size()));
            return;
        }
    } else {
        session = ScanSession::create(opt.session, ScanPlan{.frames = opt.frames,
                                                            .turn_degrees = opt.turn,
                                                            .camera = opt.camera,
                                                            .turntable = opt.turntable});
    }

    std::unique_ptr<Turntable> table;
    if (serial) {
        SerialTurntableParams p;
        p.port = opt.turntable.substr(7);
        p.rpm = opt.rpm;
        p.steps_per_revolution = 0;
        table = std::make_unique<SerialTurntable>(p);
    } else {
        table = std::make_unique<SimulatedTurntable>(
            SimulatedTurntableParams{.rpm = opt.rpm, .fail_after_moves = opt.sim_fail_after});
    }
    table->connect();
    // A reconnected table counts from zero: see it through the session's angle.
    OffsetTurntable at_session_angle(*table,
                                     session->table_angle_degrees() * std::numbers::pi / 180.0);

    std::unique_ptr<Camera> camera;
    if (kind == "virtual") {
        VirtualTurntableParams p;
        p.mesh_up = axis_named(opt.up);
        p.object_height = opt.height;
        p.sensor = sensor_by_name(opt.sensor, kinect_v2_sensor().camera);
        p.seed = opt.seed + session->frames().size();
        p.threads = opt.threads;
        auto cam = std::make_unique<VirtualTurntableCamera>(
            *mesh, p, std::filesystem::path(where).filename().string());
        cam->attach(&at_session_angle);
        camera = std::move(cam);
    } else {
        for (std::size_t i = 0; i < session->frames().size(); ++i) (void)files->next_frame();
        camera = std::move(files);
    }

    Stopwatch sw;
    const std::size_t before = session->frames().size();
    ProgressBar bar;
    const auto cb = bar.callback();
    session->acquire(*camera, at_session_angle, &cb);
    bar.finish();
    say(fmt::format("{}: {} frames captured ({} this run) from {} on {} in {:.2f} s", opt.session,
                    session->frames().size(), session->frames().size() - before,
                    camera->description(), table->description(), sw.seconds()));
}

void add_scan_command(CLI::App& app) {
    auto opt = std::make_shared<ScanOptions>();
    auto* sub = app.add_subcommand(
        "scan", "Acquire a turntable scan into a session folder (frames written as they arrive)");
    sub->add_option("-c,--camera", opt->camera, "virtual:<mesh file> | files:<folder of frames>")
        ->required();
    sub->add_option("-t,--turntable", opt->turntable, "sim | serial:<port> (default sim)");
    sub->add_option("-s,--session", opt->session, "Session folder (new unless --resume)")
        ->required();
    sub->add_flag("--resume", opt->resume, "Continue the session where it stopped");
    sub->add_option("-n,--frames", opt->frames, "Frames over the turn (default 36)")
        ->check(CLI::Range(1, 100000));
    sub->add_option("--turn", opt->turn, "Degrees of the whole turn (default 360)")
        ->check(CLI::Range(-3600.0, 3600.0));
    sub->add_option("--up", opt->up, "Virtual camera: the mesh's up axis x|y|z|-x|-y|-z")
        ->check(CLI::IsMember({"x", "y", "z", "-x", "-y", "-z"}));
    sub->add_option("--height", opt->height, "Virtual camera: scale the mesh to this height [m]")
        ->check(CLI::NonNegativeNumber);
    sub->add_option("--sensor", opt->sensor, "Virtual camera: kinect2 | ideal")
        ->check(CLI::IsMember({"kinect2", "ideal"}));
    sub->add_option("--seed", opt->seed, "Virtual camera: noise seed");
    sub->add_option("--rpm", opt->rpm, "Table speed [rev/min] (default 4)")
        ->check(CLI::Range(0.01, 120.0));
    sub->add_option("--sim-fail-after", opt->sim_fail_after,
                    "Simulated table: drop the connection after N moves (to try --resume)")
        ->check(CLI::NonNegativeNumber);
    sub->add_option("-j,--threads", opt->threads, "Threads (0 = all cores)")
        ->check(CLI::NonNegativeNumber);
    sub->callback([opt] { run_scan(*opt); });
}

const CommandRegistration kRegistration{75, &add_scan_command};

}  // namespace

}  // namespace pointkit::cli
