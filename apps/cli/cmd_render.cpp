// SPDX-License-Identifier: BSD-3-Clause
// pointkit render MESH -o DIR: depth views of a mesh from a tessellated view sphere (training views
// for recognition, as PCL's RenderViewsTesselatedSphere), or with --turntable the frames of a
// virtual turntable scan (the mesh standing on a table before a wall, seen by a Kinect v2).

#include <filesystem>
#include <memory>
#include <numbers>
#include <string>

#include <fmt/core.h>

#include "cli_common.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/core/transforms.hpp"
#include "pointkit/io/atomic_file.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/render/view_sphere.hpp"
#include "pointkit/scanner/camera_virtual_turntable.hpp"

namespace pointkit::cli {

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

struct RenderOptions {
    std::string input;
    std::string output;
    int level = 1;
    int views = 0;
    bool use_vertices = false;
    int resolution = 150;
    double view_angle = 57.0;
    float distance = 0.0f;
    std::string sensor;  // empty: ideal for views, kinect2 for --turntable
    bool organized = false;
    bool model_frame = false;
    uint64_t seed = 0;
    int threads = 0;
    std::string encoding = "binary";
    // --turntable
    bool turntable = false;
    int frames = 36;
    std::string up = "y";
    float height = 0.0f;
    float wall = 1.0f;
    bool no_table = false;
};

CloudWriteOptions write_options(const std::string& encoding) {
    CloudWriteOptions w;
    w.pcd_encoding = encoding == "ascii"        ? PcdEncoding::kAscii
                     : encoding == "compressed" ? PcdEncoding::kBinaryCompressed
                                                : PcdEncoding::kBinary;
    return w;
}

Eigen::Vector3f axis_by_name(const std::string& name) {
    const bool neg = !name.empty() && name[0] == '-';
    const std::string a = neg ? name.substr(1) : name;
    Eigen::Vector3f v = a == "x"   ? Eigen::Vector3f::UnitX()
                        : a == "y" ? Eigen::Vector3f::UnitY()
                                   : Eigen::Vector3f::UnitZ();
    return neg ? Eigen::Vector3f(-v) : v;
}

std::string matrix_row_major(const Eigen::Isometry3f& T) {
    std::string s;
    const Eigen::Matrix4f M = T.matrix();
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) s += fmt::format(" {:.9g}", M(r, c));
    return s;
}

void run_views(const RenderOptions& opt, const Mesh& mesh, const std::filesystem::path& dir) {
    int level = opt.level;
    if (opt.views > 0) {
        level = -1;
        for (int l = 0; l <= 6; ++l) {
            const int n = opt.use_vertices ? 10 * (1 << (2 * l)) + 2 : 20 * (1 << (2 * l));
            if (n == opt.views) level = l;
        }
        if (level < 0) {
            throw InvalidArgument(fmt::format(
                "--views {}: a tessellated sphere has {} views (level 0, 1, 2, ...)", opt.views,
                opt.use_vertices ? "12, 42, 162, 642, ..." : "20, 80, 320, 1280, ..."));
        }
    }
    const std::string sensor_name = opt.sensor.empty() ? "ideal" : opt.sensor;
    ViewSphereParams p;
    p.level = level;
    p.use_vertices = opt.use_vertices;
    p.resolution = static_cast<uint32_t>(opt.resolution);
    p.view_angle = opt.view_angle * kDeg;
    p.distance = opt.distance;
    p.organized = opt.organized;
    p.seed = opt.seed;
    p.threads = opt.threads;
    const SensorModel sensor = sensor_by_name(
        sensor_name, PinholeCamera::from_vertical_fov(p.resolution, p.resolution, p.view_angle));
    if (sensor_name != "ideal") p.sensor = &sensor;
    ProgressBar bar;
    const auto cb = bar.callback();
    p.progress = &cb;
    Stopwatch sw;
    const ViewSphereResult r = render_view_sphere(mesh, p);
    bar.finish();
    const double t_render = sw.seconds();

    std::string poses = fmt::format(
        "# pointkit render: {} views of {} ({} triangles), {} x {} pixels, view angle {} deg, "
        "sensor {}\n# centre {:.9g} {:.9g} {:.9g}, bounding radius {:.9g} m, camera distance "
        "{:.9g} m\n"
        "# camera fx fy cx cy {:.9g} {:.9g} {:.9g} {:.9g}\n"
        "# clouds in the {} frame; T_model_view (p_model = T * p_view), 4x4 row-major; visible "
        "fraction of the mesh area\n",
        r.views.size(), opt.input, mesh.triangles.size(), p.resolution, p.resolution,
        opt.view_angle, sensor_name, r.center.x(), r.center.y(), r.center.z(), r.bounding_radius,
        r.distance, r.camera.fx, r.camera.fy, r.camera.cx, r.camera.cy,
        opt.model_frame ? "model" : "view (camera)");
    std::size_t points = 0, empty = 0;
    const CloudWriteOptions w = write_options(opt.encoding);
    for (std::size_t i = 0; i < r.views.size(); ++i) {
        const RenderedView& v = r.views[i];
        const std::string name = fmt::format("view_{:03d}.pcd", i);
        write_point_cloud(dir / name,
                          opt.model_frame ? transform_cloud(v.cloud, v.T_model_view) : v.cloud, w);
        poses += fmt::format("{}{} {:.6f}\n", name, matrix_row_major(v.T_model_view),
                             v.visible_fraction);
        const std::size_t n = v.cloud.size() - v.cloud.count_invalid();
        points += n;
        empty += n == 0 ? 1 : 0;
    }
    write_file_atomically(dir / "poses.txt", poses);
    say(fmt::format(
        "{}: {} views ({} x {}, sensor {}), {} points{}; render {:.3f} s ({} threads) -> {}",
        opt.input, r.views.size(), p.resolution, p.resolution, sensor_name, points,
        empty > 0 ? fmt::format(", {} views empty (out of the sensor's range?)", empty) : "",
        t_render, resolve_threads(opt.threads), dir.string()));
}

void run_turntable_frames(const RenderOptions& opt, const Mesh& mesh,
                          const std::filesystem::path& dir) {
    const std::string sensor_name = opt.sensor.empty() ? "kinect2" : opt.sensor;
    VirtualTurntableParams p;
    p.mesh_up = axis_by_name(opt.up);
    p.object_height = opt.height;
    p.wall_distance = opt.wall;
    p.table = !opt.no_table;
    p.sensor = sensor_by_name(sensor_name, kinect_v2_sensor().camera);
    p.seed = opt.seed;
    p.threads = opt.threads;
    VirtualTurntableCamera cam(mesh, p, std::filesystem::path(opt.input).filename().string());
    const Eigen::Vector3f o = cam.axis_origin_camera();
    const Eigen::Vector3f a = cam.axis_direction_camera();
    std::string poses = fmt::format(
        "# pointkit render --turntable: {} frames of {}, sensor {}\n"
        "# axis in the camera frame: origin {:.9g} {:.9g} {:.9g} direction {:.9g} {:.9g} {:.9g}; "
        "table radius {:.9g} m\n"
        "# T_table_camera{}\n"
        "# frame, table angle [deg], T_camera_object (p_camera = T * p_object, object as in "
        "object_placed.ply), 4x4 row-major\n",
        opt.frames, opt.input, sensor_name, o.x(), o.y(), o.z(), a.x(), a.y(), a.z(),
        cam.table_radius(), matrix_row_major(cam.T_table_camera()));
    write_mesh(dir / "object_placed.ply", cam.placed_object());
    ProgressBar bar;
    const auto cb = bar.callback();
    Stopwatch sw;
    const CloudWriteOptions w = write_options(opt.encoding);
    std::size_t points = 0;
    for (int i = 0; i < opt.frames; ++i) {
        const double angle = 2.0 * std::numbers::pi * i / opt.frames;
        const CameraFrame f = cam.capture(angle);
        const std::string name = fmt::format("frame_{:03d}.pcd", i);
        PointCloud cloud = f.cloud;
        if (!opt.organized) cloud = select(cloud, finite_indices(cloud));
        write_point_cloud(dir / name, cloud, w);
        const Eigen::Isometry3f T_camera_object =
            cam.T_table_camera().inverse() * VirtualTurntableCamera::T_table_object(angle);
        poses +=
            fmt::format("{} {:.6f}{}\n", name, angle / kDeg, matrix_row_major(T_camera_object));
        points += cloud.size() - cloud.count_invalid();
        report_progress(cb, static_cast<double>(i + 1) / opt.frames, "render frames");
    }
    bar.finish();
    write_file_atomically(dir / "poses.txt", poses);
    say(fmt::format(
        "{}: {} turntable frames ({} x {}, sensor {}), {} points; render {:.3f} s -> {}", opt.input,
        opt.frames, p.sensor.camera.width, p.sensor.camera.height, sensor_name, points,
        sw.seconds(), dir.string()));
}

void run_render(const RenderOptions& opt) {
    const Mesh mesh = read_mesh(opt.input);
    if (mesh.empty()) throw InvalidArgument(opt.input + ": the mesh has no triangles");
    const std::filesystem::path dir(opt.output);
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec || !std::filesystem::is_directory(dir))
        throw IoError(fmt::format("{}: cannot create the output folder", dir.string()));
    if (opt.turntable) {
        run_turntable_frames(opt, mesh, dir);
    } else {
        run_views(opt, mesh, dir);
    }
}

void add_render_command(CLI::App& app) {
    auto opt = std::make_shared<RenderOptions>();
    auto* sub = app.add_subcommand(
        "render",
        "Render depth views of a mesh from a tessellated sphere (training views, as PCL's "
        "RenderViewsTesselatedSphere) or, with --turntable, virtual turntable frames");
    sub->add_option("input", opt->input, "Mesh (.ply, .off, .obj, .stl)")
        ->required()
        ->check(CLI::ExistingFile);
    sub->add_option("-o,--output", opt->output,
                    "Output folder (view_NNN.pcd or frame_NNN.pcd + poses.txt)")
        ->required();
    auto* level =
        sub->add_option("--level", opt->level, "Icosahedron subdivisions (default 1: 80 views)")
            ->check(CLI::Range(0, 6));
    auto* views =
        sub->add_option("--views", opt->views, "Number of views: 20, 80, 320, ... (sets --level)")
            ->check(CLI::PositiveNumber);
    level->excludes(views);
    views->excludes(level);
    sub->add_flag("--use-vertices", opt->use_vertices,
                  "Cameras at the sphere's vertices (12, 42, 162, ...)");
    sub->add_option("--resolution", opt->resolution, "Square view size [pixels] (default 150)")
        ->check(CLI::Range(1, 8192));
    sub->add_option("--view-angle", opt->view_angle, "Field of view [deg] (default 57, as PCL)")
        ->check(CLI::Range(1.0, 179.0));
    sub->add_option("--distance", opt->distance,
                    "Camera distance from the centre [m] (default: fit the bounding sphere)")
        ->check(CLI::NonNegativeNumber);
    sub->add_option("--sensor", opt->sensor,
                    "ideal | kinect2 noise (default ideal; kinect2 with --turntable)")
        ->check(CLI::IsMember({"ideal", "kinect2"}));
    sub->add_flag("--organized", opt->organized, "Keep the image layout with NaN where no return");
    sub->add_flag("--model-frame", opt->model_frame, "Views: write points in the model's frame");
    sub->add_option("--seed", opt->seed, "Noise seed (view or frame i uses seed + i)");
    sub->add_option("-j,--threads", opt->threads, "Threads (0 = all cores)")
        ->check(CLI::NonNegativeNumber);
    sub->add_option("-e,--encoding", opt->encoding, "ascii | binary | compressed; default binary")
        ->check(CLI::IsMember({"ascii", "binary", "compressed"}));
    auto* tt = sub->add_flag("--turntable", opt->turntable,
                             "Virtual turntable frames: the mesh on a table before a wall");
    sub->add_option("--frames", opt->frames, "With --turntable: frames over one turn (default 36)")
        ->check(CLI::Range(1, 100000))
        ->needs(tt);
    sub->add_option("--up", opt->up,
                    "With --turntable: the mesh's up axis x|y|z|-x|-y|-z (default y)")
        ->check(CLI::IsMember({"x", "y", "z", "-x", "-y", "-z"}))
        ->needs(tt);
    sub->add_option("--height", opt->height, "With --turntable: scale the mesh to this height [m]")
        ->check(CLI::NonNegativeNumber)
        ->needs(tt);
    sub->add_option("--wall", opt->wall,
                    "With --turntable: wall distance behind the axis [m], 0 = none")
        ->check(CLI::NonNegativeNumber)
        ->needs(tt);
    sub->add_flag("--no-table", opt->no_table, "With --turntable: no table disc")->needs(tt);
    sub->callback([opt] { run_render(*opt); });
}

const CommandRegistration kRegistration{50, &add_render_command};

}  // namespace

}  // namespace pointkit::cli
