// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/render/sensor.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/core.h>

#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"

namespace pointkit {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr double kDeg = std::numbers::pi / 180.0;
/// Stand-in depth of a neighbour beyond the image border: not a discontinuity.
constexpr float kOutside = -1.0f;

/// SplitMix64 finaliser (Steele, Lea, Flood, "Fast Splittable Pseudorandom Number Generators",
/// OOPSLA 2014): a counter-based generator, so draw k of pixel i is the same on any thread.
uint64_t mix(uint64_t x) {
    x += 0x9E3779B97F4A7C15ull;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return x ^ (x >> 31);
}

/// Uniform in (0, 1) for (seed, pixel, draw).
double uniform(uint64_t seed, uint64_t pixel, uint64_t draw) {
    const uint64_t h = mix(mix(seed ^ mix(pixel)) + draw);
    return (static_cast<double>(h >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

/// Standard normal by Box-Muller from two uniforms.
double gaussian(uint64_t seed, uint64_t pixel, uint64_t draw) {
    const double u1 = uniform(seed, pixel, draw);
    const double u2 = uniform(seed, pixel, draw + 1);
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

enum Draw : uint64_t { kLateralX = 0, kLateralY = 2, kEdge = 4, kRandom = 5, kAxial = 6 };
enum Outcome : uint8_t { kKept, kNoReturn, kRange, kGrazing, kEdgeDrop, kRandomDrop };

}  // namespace

double SensorModel::axial_sigma(double z, double theta) const {
    const double t = std::clamp(theta, 0.0, std::numbers::pi / 2.0 - 1e-6);
    const double angular = t * t / ((std::numbers::pi / 2.0 - t) * (std::numbers::pi / 2.0 - t));
    const double s = axial_noise[0] + axial_noise[1] * z + axial_noise[2] * z * z +
                     axial_noise[3] * std::pow(std::max(z, 0.0), 1.5) * angular;
    return std::max(s, 0.0);
}

void SensorModel::validate() const {
    camera.validate();
    const auto fail = [&](const char* field, double v, const char* rule) {
        throw InvalidArgument(fmt::format("sensor {}: {} {} {}", name, field, v, rule));
    };
    if (!(min_range >= 0.0f)) fail("min_range", min_range, "must be >= 0");
    if (!(max_range > min_range)) fail("max_range", max_range, "must exceed min_range");
    for (const double a : axial_noise)
        if (!std::isfinite(a)) fail("axial_noise", a, "must be finite");
    if (!(lateral_noise >= 0.0 && std::isfinite(lateral_noise)))
        fail("lateral_noise", lateral_noise, "must be finite and >= 0");
    if (!(depth_resolution >= 0.0 && std::isfinite(depth_resolution)))
        fail("depth_resolution", depth_resolution, "must be finite and >= 0");
    if (!(max_incidence_angle > 0.0 && max_incidence_angle <= std::numbers::pi / 2.0))
        fail("max_incidence_angle", max_incidence_angle, "must be in (0, pi/2]");
    if (!(edge_threshold >= 0.0 && std::isfinite(edge_threshold)))
        fail("edge_threshold", edge_threshold, "must be finite and >= 0");
    if (!(edge_dropout >= 0.0 && edge_dropout <= 1.0))
        fail("edge_dropout", edge_dropout, "must be in [0, 1]");
    if (!(dropout >= 0.0 && dropout <= 1.0)) fail("dropout", dropout, "must be in [0, 1]");
}

SensorModel ideal_sensor(const PinholeCamera& camera) {
    SensorModel s;
    s.name = "ideal";
    s.camera = camera;
    return s;
}

SensorModel kinect_v2_sensor() {
    SensorModel s;
    s.name = "kinect2";
    s.camera = PinholeCamera::from_fov(512, 424, 70.6 * kDeg, 60.0 * kDeg);
    s.min_range = 0.5f;
    s.max_range = 4.5f;
    s.axial_noise = {1.5e-3, -0.5e-3, 0.3e-3, 0.1e-3};  // Fankhauser et al. 2015, [mm] -> [m]
    s.depth_resolution = 1e-3;
    s.max_incidence_angle = 80.0 * kDeg;
    s.edge_threshold = 0.05;
    s.edge_dropout = 0.5;
    return s;
}

SensorModel sensor_by_name(const std::string& name, const PinholeCamera& camera) {
    if (name == "ideal") return ideal_sensor(camera);
    if (name == "kinect2") return kinect_v2_sensor();
    throw InvalidArgument(fmt::format("unknown sensor '{}' (ideal | kinect2)", name));
}

SensorResult simulate_sensor(const DepthImage& clean, const SensorModel& sensor, uint64_t seed,
                             int threads) {
    sensor.validate();
    const PinholeCamera& cam = sensor.camera;
    const std::size_t pixels = static_cast<std::size_t>(cam.width) * cam.height;
    if (clean.width != cam.width || clean.height != cam.height || clean.depth.size() != pixels) {
        throw InvalidArgument(
            fmt::format("simulate_sensor: image {} x {} does not match sensor {} camera {} x {}",
                        clean.width, clean.height, sensor.name, cam.width, cam.height));
    }
    const bool needs_angle =
        sensor.axial_noise[3] != 0.0 || sensor.max_incidence_angle < std::numbers::pi / 2.0;
    const bool has_normals = clean.normals.size() == pixels;
    if (needs_angle && !has_normals) {
        throw InvalidArgument(fmt::format(
            "simulate_sensor: sensor {} needs surface normals (render with normals = true)",
            sensor.name));
    }
    const bool has_triangles = clean.triangles.size() == pixels;

    SensorResult result;
    DepthImage& out = result.image;
    out.width = clean.width;
    out.height = clean.height;
    out.depth.assign(pixels, kNaN);
    out.triangles.assign(pixels, -1);
    if (has_normals) out.normals.assign(pixels, Eigen::Vector3f::Constant(kNaN));
    std::vector<uint8_t> outcome(pixels, kNoReturn);

    const int w = static_cast<int>(cam.width);
    const int h = static_cast<int>(cam.height);
    const auto depth_at = [&](int u, int v) {
        if (u < 0 || v < 0 || u >= w || v >= h) return kOutside;
        return clean.depth[static_cast<std::size_t>(v) * cam.width + static_cast<std::size_t>(u)];
    };
    parallel_for(
        0, static_cast<int64_t>(pixels),
        [&](int64_t i) {
            const auto pix = static_cast<uint64_t>(i);
            const int u = static_cast<int>(i % w);
            const int v = static_cast<int>(i / w);
            int su = u, sv = v;
            if (sensor.lateral_noise > 0.0) {
                su = std::clamp(u + static_cast<int>(std::lround(sensor.lateral_noise *
                                                                 gaussian(seed, pix, kLateralX))),
                                0, w - 1);
                sv = std::clamp(v + static_cast<int>(std::lround(sensor.lateral_noise *
                                                                 gaussian(seed, pix, kLateralY))),
                                0, h - 1);
            }
            const std::size_t s =
                static_cast<std::size_t>(sv) * cam.width + static_cast<std::size_t>(su);
            const double z0 = clean.depth[s];
            if (!std::isfinite(z0)) return;
            double theta = 0.0;
            if (has_normals) {
                const Eigen::Vector3d n = clean.normals[s].cast<double>();
                const Eigen::Vector3d r = cam.ray(u, v).normalized();
                theta = std::acos(std::min(1.0, std::abs(n.dot(r)) / std::max(n.norm(), 1e-30)));
            }
            const auto idx = static_cast<std::size_t>(i);
            if (theta > sensor.max_incidence_angle) {
                outcome[idx] = kGrazing;
                return;
            }
            if (sensor.edge_threshold > 0.0 && sensor.edge_dropout > 0.0) {
                const double limit = sensor.edge_threshold * z0;
                bool edge = false;
                for (const auto& [du, dv] :
                     {std::pair{1, 0}, std::pair{-1, 0}, std::pair{0, 1}, std::pair{0, -1}}) {
                    const float zn = depth_at(su + du, sv + dv);
                    if (zn == kOutside) continue;
                    if (!std::isfinite(zn) || std::abs(static_cast<double>(zn) - z0) > limit) {
                        edge = true;
                        break;
                    }
                }
                if (edge && uniform(seed, pix, kEdge) < sensor.edge_dropout) {
                    outcome[idx] = kEdgeDrop;
                    return;
                }
            }
            if (sensor.dropout > 0.0 && uniform(seed, pix, kRandom) < sensor.dropout) {
                outcome[idx] = kRandomDrop;
                return;
            }
            double z = z0;
            const double sigma = sensor.axial_sigma(z0, theta);
            if (sigma > 0.0) z += sigma * gaussian(seed, pix, kAxial);
            if (sensor.depth_resolution > 0.0)
                z = std::round(z / sensor.depth_resolution) * sensor.depth_resolution;
            if (!(z >= sensor.min_range && z <= sensor.max_range)) {
                outcome[idx] = kRange;
                return;
            }
            out.depth[idx] = static_cast<float>(z);
            if (has_triangles) out.triangles[idx] = clean.triangles[s];
            if (has_normals) out.normals[idx] = clean.normals[s];
            outcome[idx] = kKept;
        },
        {.threads = threads, .grain = 4096});
    for (const uint8_t o : outcome) {
        result.returns += o == kKept ? 1 : 0;
        result.out_of_range += o == kRange ? 1 : 0;
        result.grazing += o == kGrazing ? 1 : 0;
        result.edge += o == kEdgeDrop ? 1 : 0;
        result.random += o == kRandomDrop ? 1 : 0;
    }
    return result;
}

SensorResult capture_depth(const Mesh& mesh, const SensorModel& sensor,
                           const Eigen::Isometry3f& T_mesh_camera, uint64_t seed,
                           RasterParams raster) {
    sensor.validate();
    raster.normals = true;
    const DepthImage clean = render_depth(mesh, sensor.camera, T_mesh_camera, raster);
    return simulate_sensor(clean, sensor, seed, raster.threads);
}

}  // namespace pointkit
