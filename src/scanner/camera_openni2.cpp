// SPDX-License-Identifier: BSD-3-Clause
// The OpenNI2 camera (camera_openni2.hpp). Everything that touches OpenNI2 is inside
// POINTKIT_HAVE_OPENNI2; a build without it keeps the API and says so when it is used.
#include "pointkit/scanner/camera_openni2.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <thread>
#include <utility>

#include <fmt/core.h>

#include "pointkit/core/error.hpp"
#include "pointkit/scanner/depth_map_to_cloud.hpp"

#if POINTKIT_HAVE_OPENNI2
#include <OpenNI.h>
#endif

namespace pointkit {

#if POINTKIT_HAVE_OPENNI2

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

/// OpenNI2's last error as one line ("DeviceOpen: Couldn't open device 'x'").
std::string last_error() {
    std::string s = openni::OpenNI::getExtendedError();
    for (char& c : s)
        if (c == '\n' || c == '\t' || c == '\r') c = ' ';
    std::string out;
    for (char c : s)
        if (!(c == ' ' && (out.empty() || out.back() == ' '))) out += c;
    while (!out.empty() && out.back() == ' ') out.pop_back();
    return out.empty() ? "no detail from OpenNI2" : out;
}

/// Initialises OpenNI2 once per process; never shut down (see the class comment).
void ensure_initialized() {
    static const std::string error = [] {
        const openni::Status s = openni::OpenNI::initialize();
        return s == openni::STATUS_OK ? std::string() : last_error();
    }();
    if (!error.empty()) throw IoError("openni2: initialisation failed: " + error);
}

std::string pixel_format_name(openni::PixelFormat f) {
    switch (f) {
        case openni::PIXEL_FORMAT_DEPTH_1_MM:
            return "depth 1 mm";
        case openni::PIXEL_FORMAT_DEPTH_100_UM:
            return "depth 100 um";
        case openni::PIXEL_FORMAT_SHIFT_9_2:
            return "shift 9.2";
        case openni::PIXEL_FORMAT_SHIFT_9_3:
            return "shift 9.3";
        case openni::PIXEL_FORMAT_RGB888:
            return "rgb888";
        case openni::PIXEL_FORMAT_YUV422:
            return "yuv422";
        case openni::PIXEL_FORMAT_GRAY8:
            return "gray8";
        case openni::PIXEL_FORMAT_GRAY16:
            return "gray16";
        case openni::PIXEL_FORMAT_JPEG:
            return "jpeg";
        case openni::PIXEL_FORMAT_YUYV:
            return "yuyv";
    }
    return fmt::format("format {}", static_cast<int>(f));
}

OpenNI2VideoMode to_mode(const openni::VideoMode& m) {
    return {m.getResolutionX(), m.getResolutionY(), m.getFps(),
            pixel_format_name(m.getPixelFormat())};
}

bool is_depth_format(openni::PixelFormat f) {
    return f == openni::PIXEL_FORMAT_DEPTH_1_MM || f == openni::PIXEL_FORMAT_DEPTH_100_UM;
}

OpenNI2DeviceInfo to_info(const openni::DeviceInfo& d) {
    return {d.getUri(), d.getVendor(), d.getName(), d.getUsbVendorId(), d.getUsbProductId()};
}

std::vector<OpenNI2DeviceInfo> enumerate() {
    ensure_initialized();
    openni::Array<openni::DeviceInfo> list;
    openni::OpenNI::enumerateDevices(&list);
    std::vector<OpenNI2DeviceInfo> out;
    for (int i = 0; i < list.getSize(); ++i) out.push_back(to_info(list[i]));
    return out;
}

std::string attached_list() {
    const auto devices = enumerate();
    if (devices.empty()) return "none";
    std::string s;
    for (const auto& d : devices) s += (s.empty() ? "" : ", ") + d.uri;
    return s;
}

std::string modes_list(const std::vector<OpenNI2VideoMode>& modes) {
    std::string s;
    for (const auto& m : modes)
        s += fmt::format("{}{}x{}@{} {}", s.empty() ? "" : ", ", m.width, m.height, m.fps,
                         m.pixel_format);
    return s.empty() ? "none" : s;
}

}  // namespace

bool openni2_available() { return true; }

std::vector<OpenNI2DeviceInfo> list_openni2_devices() { return enumerate(); }

struct OpenNI2Camera::Impl {
    OpenNI2CameraParams params;
    openni::Device device;
    openni::VideoStream depth;
    openni::VideoStream color;
    bool depth_created = false;
    bool color_created = false;
    bool is_file = false;
    int file_frames = 0;
    OpenNI2DeviceInfo info;
    OpenNI2VideoMode mode;
    std::vector<OpenNI2VideoMode> modes;
    double meters_per_unit = 0.001;
    double hfov = 0.0;  // [rad]
    PinholeCamera camera;
    uint64_t delivered = 0;
    std::string name;  // for messages: "openni2 '<uri>'"

    bool started = false;

    ~Impl() {
        if (color_created) color.stop();
        if (depth_created) depth.stop();
        // A driver whose frame thread only looks at its running flag between frames (OpenNI2's
        // Dummy sleeps a frame period, then raises a frame) would still run on the freed stream
        // after destroy(): give it two frame periods to leave first, plus a quarter second for
        // a thread that is descheduled (two periods alone were too short once, in an ASan run at
        // load 5: the Dummy's thread read the destroyed stream). OpenNI2 offers no way to join it.
        if (started) {
            const int fps = std::max(mode.fps, 1);
            std::this_thread::sleep_for(std::chrono::milliseconds(2000 / fps + 250));
        }
        if (color_created) color.destroy();
        if (depth_created) depth.destroy();
        if (device.isValid()) device.close();
    }

    /// Waits for `stream` and reads its next frame.
    openni::VideoFrameRef read(openni::VideoStream& stream, const char* what) {
        openni::VideoStream* streams[] = {&stream};
        int ready = -1;
        const openni::Status s =
            openni::OpenNI::waitForAnyStream(streams, 1, &ready, params.timeout_ms);
        if (s == openni::STATUS_TIME_OUT)
            throw IoError(fmt::format("{}: no {} frame within {} ms (unplugged or stalled?)", name,
                                      what, params.timeout_ms));
        if (s != openni::STATUS_OK)
            throw IoError(
                fmt::format("{}: waiting for a {} frame failed: {}", name, what, last_error()));
        openni::VideoFrameRef f;
        if (stream.readFrame(&f) != openni::STATUS_OK || !f.isValid())
            throw IoError(
                fmt::format("{}: reading a {} frame failed: {}", name, what, last_error()));
        return f;
    }
};

OpenNI2Camera::OpenNI2Camera(OpenNI2CameraParams params) : impl_(std::make_unique<Impl>()) {
    Impl& m = *impl_;
    m.params = std::move(params);
    const OpenNI2CameraParams& p = m.params;
    if (p.timeout_ms <= 0)
        throw InvalidArgument(fmt::format("openni2: timeout_ms {} must be > 0", p.timeout_ms));
    if (p.discard_frames < 0)
        throw InvalidArgument(
            fmt::format("openni2: discard_frames {} must be >= 0", p.discard_frames));
    if (p.width < 0 || p.height < 0 || p.fps < 0 || (p.width == 0) != (p.height == 0))
        throw InvalidArgument(
            fmt::format("openni2: depth mode {}x{}@{} must give both width and height (or neither)",
                        p.width, p.height, p.fps));
    if (!(p.horizontal_fov_deg >= 0.0 && p.horizontal_fov_deg < 180.0))
        throw InvalidArgument(
            fmt::format("openni2: horizontal_fov_deg {} must be in (0, 180) (0 = the device's)",
                        p.horizontal_fov_deg));

    std::string uri = p.uri;
    if (uri.empty()) {
        const auto devices = enumerate();
        if (devices.empty())
            throw IoError(
                "openni2: no depth camera attached (OpenNI2 finds none: is it plugged in, "
                "powered, and readable by this user? see `pointkit devices`)");
        uri = devices.front().uri;
    } else {
        ensure_initialized();
    }
    m.name = "openni2 '" + uri + "'";
    if (m.device.open(uri.c_str()) != openni::STATUS_OK) {
        const std::string err = last_error();
        throw IoError(fmt::format("openni2: cannot open device '{}' ({}); attached: {}", uri, err,
                                  attached_list()));
    }
    m.info = to_info(m.device.getDeviceInfo());
    m.is_file = m.device.isFile();

    const openni::SensorInfo* depth_info = m.device.getSensorInfo(openni::SENSOR_DEPTH);
    if (depth_info == nullptr)
        throw IoError(fmt::format("{}: the device has no depth sensor", m.name));
    const auto& supported = depth_info->getSupportedVideoModes();
    for (int i = 0; i < supported.getSize(); ++i) m.modes.push_back(to_mode(supported[i]));

    if (m.depth.create(m.device, openni::SENSOR_DEPTH) != openni::STATUS_OK)
        throw IoError(fmt::format("{}: cannot create the depth stream: {}", m.name, last_error()));
    m.depth_created = true;

    if (p.width > 0) {
        // The wanted size (and rate), 1 mm before 100 um.
        int best = -1;
        for (int i = 0; i < supported.getSize(); ++i) {
            const openni::VideoMode& v = supported[i];
            if (v.getResolutionX() != p.width || v.getResolutionY() != p.height) continue;
            if (p.fps > 0 && v.getFps() != p.fps) continue;
            if (!is_depth_format(v.getPixelFormat())) continue;
            if (best < 0 || (v.getPixelFormat() == openni::PIXEL_FORMAT_DEPTH_1_MM &&
                             supported[best].getPixelFormat() != openni::PIXEL_FORMAT_DEPTH_1_MM))
                best = i;
        }
        if (best < 0)
            throw InvalidArgument(fmt::format(
                "{}: no depth mode {}x{}{} (the device has: {})", m.name, p.width, p.height,
                p.fps > 0 ? fmt::format("@{}", p.fps) : std::string(), modes_list(m.modes)));
        const openni::VideoMode current = m.depth.getVideoMode();
        const openni::VideoMode& want = supported[best];
        const bool same = current.getResolutionX() == want.getResolutionX() &&
                          current.getResolutionY() == want.getResolutionY() &&
                          current.getFps() == want.getFps() &&
                          current.getPixelFormat() == want.getPixelFormat();
        // Set only a change: some drivers (the Dummy) cannot set even their only mode.
        if (!same && m.depth.setVideoMode(want) != openni::STATUS_OK)
            throw IoError(fmt::format("{}: cannot set the depth mode {}x{}@{}: {}", m.name, p.width,
                                      p.height, supported[best].getFps(), last_error()));
    }
    const openni::VideoMode vm = m.depth.getVideoMode();
    m.mode = to_mode(vm);
    if (vm.getPixelFormat() == openni::PIXEL_FORMAT_DEPTH_100_UM)
        m.meters_per_unit = 0.0001;
    else if (vm.getPixelFormat() != openni::PIXEL_FORMAT_DEPTH_1_MM)
        throw InvalidArgument(
            fmt::format("{}: depth pixel format '{}' is not a depth in mm or "
                        "100 um; choose a mode (the device has: {})",
                        m.name, m.mode.pixel_format, modes_list(m.modes)));

    m.hfov = p.horizontal_fov_deg > 0.0 ? p.horizontal_fov_deg * kDeg
                                        : static_cast<double>(m.depth.getHorizontalFieldOfView());
    if (!(m.hfov > 0.0 && m.hfov < std::numbers::pi))
        throw InvalidArgument(fmt::format(
            "{}: the device reports no horizontal field of view; give it (horizontal_fov_deg, "
            "`--fov`; 58 for Kinect v1 / Xtion, 60 for Orbbec Astra)",
            m.name));
    m.camera = openni2_depth_intrinsics(static_cast<uint32_t>(m.mode.width),
                                        static_cast<uint32_t>(m.mode.height), m.hfov);

    if (p.color) {
        const openni::SensorInfo* color_info = m.device.getSensorInfo(openni::SENSOR_COLOR);
        if (color_info == nullptr)
            throw InvalidArgument(
                fmt::format("{}: colour asked for, but the device has no colour "
                            "sensor",
                            m.name));
        if (!m.device.isImageRegistrationModeSupported(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR))
            throw InvalidArgument(fmt::format(
                "{}: colour asked for, but the device cannot register depth to colour", m.name));
        const auto& cmodes = color_info->getSupportedVideoModes();
        int best = -1;
        for (int i = 0; i < cmodes.getSize(); ++i) {
            const openni::VideoMode& v = cmodes[i];
            if (v.getResolutionX() == m.mode.width && v.getResolutionY() == m.mode.height &&
                v.getPixelFormat() == openni::PIXEL_FORMAT_RGB888 &&
                (best < 0 || v.getFps() == m.mode.fps))
                best = i;
        }
        if (best < 0)
            throw InvalidArgument(fmt::format("{}: no RGB888 colour mode at the depth size {}x{}",
                                              m.name, m.mode.width, m.mode.height));
        if (m.color.create(m.device, openni::SENSOR_COLOR) != openni::STATUS_OK)
            throw IoError(
                fmt::format("{}: cannot create the colour stream: {}", m.name, last_error()));
        m.color_created = true;
        if (m.color.setVideoMode(cmodes[best]) != openni::STATUS_OK ||
            m.device.setImageRegistrationMode(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR) !=
                openni::STATUS_OK)
            throw IoError(
                fmt::format("{}: cannot set up registered colour: {}", m.name, last_error()));
        (void)m.device.setDepthColorSyncEnabled(true);  // best effort, as PCL's grabber
    }

    if (m.is_file) {
        if (openni::PlaybackControl* pc = m.device.getPlaybackControl()) {
            pc->setRepeatEnabled(false);
            m.file_frames = pc->getNumberOfFrames(m.depth);
        }
    }
    m.started = true;  // from here a driver thread may run (see ~Impl)
    if (m.depth.start() != openni::STATUS_OK)
        throw IoError(fmt::format("{}: cannot start the depth stream: {}", m.name, last_error()));
    if (m.color_created && m.color.start() != openni::STATUS_OK)
        throw IoError(fmt::format("{}: cannot start the colour stream: {}", m.name, last_error()));
}

OpenNI2Camera::~OpenNI2Camera() = default;

std::optional<CameraFrame> OpenNI2Camera::next_frame() {
    Impl& m = *impl_;
    if (m.is_file && m.file_frames > 0 && m.delivered >= static_cast<uint64_t>(m.file_frames))
        return std::nullopt;
    // A recording's frames are each a frame of the scan; a live device's newest frame may
    // predate the call (see discard_frames).
    const int drop = m.is_file ? 0 : m.params.discard_frames;
    openni::VideoFrameRef f = m.read(m.depth, "depth");
    for (int i = 0; i < drop; ++i) f = m.read(m.depth, "depth");
    if (f.getWidth() != m.mode.width || f.getHeight() != m.mode.height)
        throw IoError(fmt::format("{}: depth frame {}x{} differs from the mode {}x{}", m.name,
                                  f.getWidth(), f.getHeight(), m.mode.width, m.mode.height));
    const auto w = static_cast<uint32_t>(f.getWidth());
    const auto h = static_cast<uint32_t>(f.getHeight());
    const std::size_t stride = static_cast<std::size_t>(f.getStrideInBytes()) / sizeof(uint16_t);
    const std::size_t n = (static_cast<std::size_t>(h) - 1) * stride + w;
    if (stride < w || static_cast<std::size_t>(f.getDataSize()) < n * sizeof(uint16_t))
        throw IoError(fmt::format("{}: depth frame of {} bytes is too small for {}x{}", m.name,
                                  f.getDataSize(), w, h));
    const RawDepthMap map{
        .width = w,
        .height = h,
        .pixels = {static_cast<const uint16_t*>(f.getData()), n},
        .stride = stride,
        .meters_per_unit = m.meters_per_unit,
    };
    CameraFrame frame;
    if (m.color_created) {
        const openni::VideoFrameRef c = m.read(m.color, "colour");
        if (c.getWidth() != f.getWidth() || c.getHeight() != f.getHeight())
            throw IoError(fmt::format("{}: colour frame {}x{} differs from depth {}x{}", m.name,
                                      c.getWidth(), c.getHeight(), w, h));
        const std::size_t cstride = static_cast<std::size_t>(c.getStrideInBytes());
        const std::size_t cn = (static_cast<std::size_t>(h) - 1) * cstride + 3 * w;
        if (static_cast<std::size_t>(c.getDataSize()) < cn)
            throw IoError(fmt::format("{}: colour frame of {} bytes is too small for {}x{}", m.name,
                                      c.getDataSize(), w, h));
        frame.cloud =
            depth_map_to_cloud(map, m.camera, {.invalid_at_or_above = m.params.max_raw_depth},
                               {static_cast<const uint8_t*>(c.getData()), cn}, cstride);
    } else {
        frame.cloud =
            depth_map_to_cloud(map, m.camera, {.invalid_at_or_above = m.params.max_raw_depth});
    }
    frame.timestamp = static_cast<double>(f.getTimestamp()) * 1e-6;
    frame.index = m.delivered++;
    frame.source = fmt::format("{} #{}", m.info.uri, f.getFrameIndex());
    return frame;
}

std::optional<PinholeCamera> OpenNI2Camera::intrinsics() const { return impl_->camera; }

std::string OpenNI2Camera::description() const {
    const Impl& m = *impl_;
    std::string who = m.info.vendor;
    if (!m.info.name.empty()) who += (who.empty() ? "" : " ") + m.info.name;
    return fmt::format("openni2: {} ({}), depth {}x{}@{} {}, hfov {:.1f} deg{}",
                       who.empty() ? "device" : who, m.info.uri, m.mode.width, m.mode.height,
                       m.mode.fps, m.mode.pixel_format, m.hfov / kDeg,
                       m.color_created ? ", registered colour" : "");
}

const OpenNI2DeviceInfo& OpenNI2Camera::device() const { return impl_->info; }
const OpenNI2VideoMode& OpenNI2Camera::depth_mode() const { return impl_->mode; }
const std::vector<OpenNI2VideoMode>& OpenNI2Camera::depth_modes() const { return impl_->modes; }
bool OpenNI2Camera::has_color() const { return impl_->color_created; }

#else  // !POINTKIT_HAVE_OPENNI2

namespace {
[[noreturn]] void not_built() {
    throw InvalidArgument(
        "openni2: pointkit was built without OpenNI2 (install libopenni2-dev and configure "
        "with -DPOINTKIT_WITH_OPENNI2=ON)");
}
}  // namespace

bool openni2_available() { return false; }
std::vector<OpenNI2DeviceInfo> list_openni2_devices() { not_built(); }

struct OpenNI2Camera::Impl {
    OpenNI2DeviceInfo info;
    OpenNI2VideoMode mode;
    std::vector<OpenNI2VideoMode> modes;
};

OpenNI2Camera::OpenNI2Camera(OpenNI2CameraParams) { not_built(); }
OpenNI2Camera::~OpenNI2Camera() = default;
std::optional<CameraFrame> OpenNI2Camera::next_frame() { not_built(); }
std::optional<PinholeCamera> OpenNI2Camera::intrinsics() const { not_built(); }
std::string OpenNI2Camera::description() const { not_built(); }
const OpenNI2DeviceInfo& OpenNI2Camera::device() const { return impl_->info; }
const OpenNI2VideoMode& OpenNI2Camera::depth_mode() const { return impl_->mode; }
const std::vector<OpenNI2VideoMode>& OpenNI2Camera::depth_modes() const { return impl_->modes; }
bool OpenNI2Camera::has_color() const { return false; }

#endif

}  // namespace pointkit
