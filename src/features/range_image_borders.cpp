// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/features/range_image_borders.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "features/detail/narf_math.hpp"
#include "features/detail/range_image_ops.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"

namespace pointkit {

namespace {

using detail::LocalSurface;
using detail::PointRange;

/// The four image directions in which borders are searched, in PCL's order (left, right, top,
/// bottom), with the traits an obstacle border in that direction gives: the obstacle pixel's,
/// its shadow border's and the veil points' in between. `opposite` is the direction back.
struct Direction {
    int dx;
    int dy;
    int opposite;
    uint16_t obstacle;
    uint16_t shadow;
    uint16_t veil;
};
constexpr std::array<Direction, 4> kDirections{{
    {-1, 0, 1, kObstacleBorderLeft, kShadowBorderRight, kVeilPointRight},
    {1, 0, 0, kObstacleBorderRight, kShadowBorderLeft, kVeilPointLeft},
    {0, -1, 3, kObstacleBorderTop, kShadowBorderBottom, kVeilPointBottom},
    {0, 1, 2, kObstacleBorderBottom, kShadowBorderTop, kVeilPointTop},
}};

struct Extractor {
    const RangeImage& image;
    const RangeImageBorderParams& params;
    int w;
    int h;
    std::vector<LocalSurface> surfaces;
    std::array<std::vector<float>, 4> direction_scores;  ///< per direction (kDirections' order)

    Extractor(const RangeImage& im, const RangeImageBorderParams& p)
        : image(im), params(p), w(im.width()), h(im.height()) {}

    [[nodiscard]] ParallelOptions rows() const { return {.threads = params.threads, .grain = 4}; }

    /// pcl: extractLocalSurfaceStructure. The plane of all window points (PCL's `normal`,
    /// `neighborhood_mean`) is not used by anything PCL derives from the borders, so it is not
    /// computed.
    void local_surfaces() {
        surfaces.assign(image.size(), LocalSurface{});
        const int step = std::max(1, params.pixel_radius_plane_extraction / 2);
        const int closest = static_cast<int>(
            std::pow(static_cast<double>(params.pixel_radius_plane_extraction / step + 1), 2.0));
        parallel_for(
            0, h,
            [&](int64_t row) {
                std::vector<detail::NeighborDistance> scratch;
                std::vector<detail::NeighborDistance> sorted;
                const int y = static_cast<int>(row);
                for (int x = 0; x < w; ++x) {
                    const std::size_t i = image.index(x, y);
                    if (!std::isfinite(image.ranges()[i])) continue;
                    LocalSurface& s = surfaces[i];
                    s.valid = detail::surface_information(
                        image, x, y, params.pixel_radius_plane_extraction, image.points()[i],
                        closest, step, s, scratch, sorted);
                }
            },
            rows());
    }

    /// pcl: getNeighborDistanceChangeScore.
    [[nodiscard]] float distance_change_score(const LocalSurface& surface, int x, int y, int dx,
                                              int dy, int radius) const {
        const std::size_t i = image.index(x, y);
        const Eigen::Vector3f& p = image.points()[i];
        const float range = image.ranges()[i];
        const PointRange n = detail::point_average_1d(image, x + dx, y + dy, dx, dy, radius);
        if (std::isinf(n.range)) return n.range < 0.0f ? 0.0f : 1.0f;
        const float d2 = detail::squared_distance(n.p, p);
        if (d2 <= surface.max_neighbor_distance_squared) return 0.0f;
        float ret = 1.0f - std::sqrt(surface.max_neighbor_distance_squared / d2);
        if (n.range < range) ret = -ret;
        return ret;
    }

    /// pcl: extractBorderScoreImages.
    void border_scores() {
        const std::size_t n = image.size();
        for (auto& s : direction_scores) s.assign(n, 0.0f);
        const int r = params.pixel_radius_borders;
        parallel_for(
            0, h,
            [&](int64_t row) {
                const int y = static_cast<int>(row);
                for (int x = 0; x < w; ++x) {
                    const std::size_t i = image.index(x, y);
                    const LocalSurface& s = surfaces[i];
                    if (!s.valid) continue;
                    for (std::size_t d = 0; d < kDirections.size(); ++d)
                        direction_scores[d][i] =
                            distance_change_score(s, x, y, kDirections[d].dx, kDirections[d].dy, r);
                }
            },
            rows());
    }

    /// pcl: updatedScoresAccordingToNeighborValues, of the four directions' scores in one
    /// parallel pass (one meeting of the threads instead of four).
    void propagate_all() {
        std::array<std::vector<float>, 4> outs;
        for (auto& o : outs) o.resize(image.size());
        constexpr float kMaxBonus = 0.5f;
        const float min_p = params.minimum_border_probability;
        parallel_for(
            0, h,
            [&](int64_t row) {
                const int y = static_cast<int>(row);
                for (std::size_t d = 0; d < outs.size(); ++d) {
                    const std::vector<float>& scores = direction_scores[d];
                    std::vector<float>& out = outs[d];
                    for (int x = 0; x < w; ++x) {
                        const std::size_t i = image.index(x, y);
                        const float score = scores[i];
                        out[i] = score;
                        if (score + kMaxBonus * (1.0f - score) < min_p) continue;
                        float average = 0.0f;
                        float weight = 0.0f;
                        for (int y2 = y - 1; y2 <= y + 1; ++y2) {
                            for (int x2 = x - 1; x2 <= x + 1; ++x2) {
                                if (!image.in_image(x2, y2) || (x2 == x && y2 == y)) continue;
                                average += scores[image.index(x2, y2)];
                                weight += 1.0f;
                            }
                        }
                        average /= weight;
                        if (average * score < 0.0f) continue;
                        out[i] = score + kMaxBonus * average * (1.0f - std::abs(score));
                    }
                }
            },
            rows());
        direction_scores = std::move(outs);
    }

    /// pcl: changeScoreAccordingToShadowBorderValue. Returns the shadow border's pixel or -1.
    /// Only negative scores of the other direction are read and those are never modified, so
    /// the pixels can be processed in any order.
    int shadow_border(int x, int y, int dx, int dy, std::vector<float>& scores,
                      const std::vector<float>& other) const {
        float& score = scores[image.index(x, y)];
        if (score < params.minimum_border_probability) return -1;
        if (score == 1.0f && image.is_max_range(x + dx, y + dy))
            return static_cast<int>(image.index(x + dx, y + dy));
        int shadow = -1;
        float best = 0.0f;
        for (int k = 1; k <= params.pixel_radius_borders; ++k) {
            const int nx = x + k * dx;
            const int ny = y + k * dy;
            if (!image.in_image(nx, ny)) continue;
            const float s = other[image.index(nx, ny)];
            if (s < best) {
                shadow = static_cast<int>(image.index(nx, ny));
                best = s;
            }
        }
        if (shadow >= 0) {
            score *= std::max(0.9f, 1.0f - std::pow(1.0f + best, 3.0f));
            if (score >= params.minimum_border_probability) return shadow;
        }
        score = 0.0f;
        return -1;
    }

    /// pcl: checkIfMaximum.
    [[nodiscard]] bool is_maximum(int x, int y, int dx, int dy, const std::vector<float>& scores,
                                  int shadow) const {
        const float score = scores[image.index(x, y)];
        int nx = x - dx;
        int ny = y - dy;
        if (image.in_image(nx, ny) && scores[image.index(nx, ny)] > score) return false;
        for (int k = 1; k <= params.pixel_radius_borders; ++k) {
            nx = x + k * dx;
            ny = y + k * dy;
            if (!image.in_image(nx, ny)) continue;
            const int ni = static_cast<int>(image.index(nx, ny));
            if (ni == shadow) return true;
            if (scores[static_cast<std::size_t>(ni)] > score) return false;
        }
        return true;
    }
};

void require(bool ok, const std::string& message) {
    if (!ok) throw InvalidArgument(message);
}

}  // namespace

RangeImageBorders extract_range_image_borders(const RangeImage& image,
                                              const RangeImageBorderParams& params) {
    require(params.pixel_radius_borders >= 1,
            "range image borders: pixel_radius_borders must be >= 1, got " +
                std::to_string(params.pixel_radius_borders));
    require(params.pixel_radius_plane_extraction >= 1,
            "range image borders: pixel_radius_plane_extraction must be >= 1, got " +
                std::to_string(params.pixel_radius_plane_extraction));
    require(params.pixel_radius_border_direction >= 0,
            "range image borders: pixel_radius_border_direction must be >= 0, got " +
                std::to_string(params.pixel_radius_border_direction));
    require(params.pixel_radius_principal_curvature >= 1,
            "range image borders: pixel_radius_principal_curvature must be >= 1, got " +
                std::to_string(params.pixel_radius_principal_curvature));
    require(params.minimum_border_probability > 0.0f && params.minimum_border_probability <= 1.0f,
            "range image borders: minimum_border_probability must be in (0, 1], got " +
                std::to_string(params.minimum_border_probability));

    RangeImageBorders out;
    const std::size_t n = image.size();
    out.traits.assign(n, 0);
    if (n == 0) return out;

    Extractor ex(image, params);
    ex.local_surfaces();
    ex.border_scores();
    ex.propagate_all();

    const int w = ex.w;
    const int h = ex.h;
    // Shadow borders per pixel and direction (kDirections' order).
    std::vector<std::array<int, 4>> shadows(n, {-1, -1, -1, -1});
    parallel_for(
        0, h,
        [&](int64_t row) {
            const int y = static_cast<int>(row);
            for (int x = 0; x < w; ++x) {
                auto& s = shadows[image.index(x, y)];
                for (std::size_t d = 0; d < kDirections.size(); ++d) {
                    const Direction& dir = kDirections[d];
                    s[d] = ex.shadow_border(
                        x, y, dir.dx, dir.dy, ex.direction_scores[d],
                        ex.direction_scores[static_cast<std::size_t>(dir.opposite)]);
                }
            }
        },
        ex.rows());

    // Classification (pcl: classifyBorders): marks other pixels too, so one thread.
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            const int i = static_cast<int>(image.index(x, y));
            const auto& s = shadows[static_cast<std::size_t>(i)];
            for (std::size_t d = 0; d < kDirections.size(); ++d) {
                const Direction& dir = kDirections[d];
                const int shadow = s[d];
                if (shadow < 0 ||
                    !ex.is_maximum(x, y, dir.dx, dir.dy, ex.direction_scores[d], shadow))
                    continue;
                out.traits[static_cast<std::size_t>(i)] |= kObstacleBorder | dir.obstacle;
                out.traits[static_cast<std::size_t>(shadow)] |= kShadowBorder | dir.shadow;
                // The shadow lies 1..pixel_radius_borders steps along the direction.
                const int step = dir.dy * w + dir.dx;
                for (int k = i + step; k != shadow; k += step)
                    out.traits[static_cast<std::size_t>(k)] |= kVeilPoint | dir.veil;
            }
        }
    }
    for (uint16_t t : out.traits) {
        out.obstacle_borders += (t & kObstacleBorder) != 0;
        out.shadow_borders += (t & kShadowBorder) != 0;
        out.veil_points += (t & kVeilPoint) != 0;
    }
    if (!params.surface_changes) return out;

    // Border directions (pcl: calculateBorderDirection(s)).
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const Eigen::Vector3f kNaN3 = Eigen::Vector3f::Constant(nan);
    std::vector<Eigen::Vector3f> raw(n, kNaN3);
    parallel_for(
        0, h,
        [&](int64_t row) {
            const int y = static_cast<int>(row);
            for (int x = 0; x < w; ++x) {
                const std::size_t i = image.index(x, y);
                const uint16_t t = out.traits[i];
                if (!(t & kObstacleBorder)) continue;
                int dx = 0;
                int dy = 0;
                if (t & kObstacleBorderRight) ++dx;
                if (t & kObstacleBorderLeft) --dx;
                if (t & kObstacleBorderTop) --dy;
                if (t & kObstacleBorderBottom) ++dy;
                if (dx == 0 && dy == 0) continue;
                const Eigen::Vector3f& p = image.points()[i];
                Eigen::Vector3f neighbor = image.unproject(
                    static_cast<float>(x + dx), static_cast<float>(y + dy), image.ranges()[i]);
                const LocalSurface& s = ex.surfaces[i];
                if (s.valid) {
                    // The neighbouring ray's intersection with the local plane.
                    const Eigen::Vector3f sensor = image.sensor_position();
                    const Eigen::Vector3f viewing = neighbor - sensor;
                    const float lambda = s.normal_no_jumps.dot(s.mean_no_jumps - sensor) /
                                         s.normal_no_jumps.dot(viewing);
                    neighbor = lambda * viewing + sensor;
                }
                Eigen::Vector3f d = neighbor - p;
                d.normalize();
                raw[i] = d;
            }
        },
        ex.rows());
    out.border_directions.assign(n, kNaN3);
    const int radius = params.pixel_radius_border_direction;
    const int minimum_weight = radius + 1;
    const float min_cos = std::cos(range_image_deg2rad(120.0f));
    parallel_for(
        0, h,
        [&](int64_t row) {
            const int y = static_cast<int>(row);
            for (int x = 0; x < w; ++x) {
                const std::size_t i = image.index(x, y);
                const Eigen::Vector3f& d = raw[i];
                if (std::isnan(d.x())) continue;
                Eigen::Vector3f avg = d;
                float weight = 1.0f;
                for (int y2 = std::max(0, y - radius); y2 <= std::min(y + radius, h - 1); ++y2) {
                    for (int x2 = std::max(0, x - radius); x2 <= std::min(x + radius, w - 1);
                         ++x2) {
                        const std::size_t i2 = image.index(x2, y2);
                        const Eigen::Vector3f& d2 = raw[i2];
                        if (std::isnan(d2.x()) || i2 == i) continue;
                        if (d2.dot(d) < min_cos) continue;
                        const float between =
                            ex.distance_change_score(ex.surfaces[i], x, y, x2 - x, y2 - y, 1);
                        if (std::abs(between) >= 0.95f * params.minimum_border_probability)
                            continue;
                        avg += d2;
                        weight += 1.0f;
                    }
                }
                if (std::lrint(weight) < minimum_weight) continue;
                avg.normalize();
                out.border_directions[i] = avg;
            }
        },
        ex.rows());

    // Surface changes (pcl: calculateSurfaceChanges, calculateMainPrincipalCurvature).
    out.surface_change_scores.assign(n, 0.0f);
    out.surface_change_directions.assign(n, Eigen::Vector3f::Zero());
    const int curvature_radius = params.pixel_radius_principal_curvature;
    parallel_for(
        0, h,
        [&](int64_t row) {
            const int y = static_cast<int>(row);
            for (int x = 0; x < w; ++x) {
                const std::size_t i = image.index(x, y);
                const uint16_t t = out.traits[i];
                if (t & (kVeilPoint | kShadowBorder)) continue;
                if (!std::isnan(out.border_directions[i].x())) {
                    out.surface_change_scores[i] = 1.0f;
                    out.surface_change_directions[i] = out.border_directions[i];
                    continue;
                }
                if (!ex.surfaces[i].valid) continue;
                detail::RunningCovariance3f average;
                std::array<bool, 9> beams{};
                for (int step = 1; step <= curvature_radius; ++step) {
                    int beam = 0;
                    for (int y2 = y - step; y2 <= y + step; y2 += step) {
                        for (int x2 = x - step; x2 <= x + step; x2 += step) {
                            bool& valid = beams[static_cast<std::size_t>(beam++)];
                            if (step == 1)
                                valid = !(x2 == x && y2 == y);
                            else if (!valid)
                                continue;
                            if (!image.is_valid(x2, y2)) continue;
                            const std::size_t i2 = image.index(x2, y2);
                            if (out.traits[i2] & (kVeilPoint | kShadowBorder)) {
                                valid = false;
                                continue;
                            }
                            if (!ex.surfaces[i2].valid) continue;
                            average.add_unit(ex.surfaces[i2].normal_no_jumps);
                        }
                    }
                }
                if (average.samples < 3) continue;
                Eigen::Vector3f values;
                const Eigen::Vector3f main_direction =
                    detail::symmetric_eigen3f_column(average.covariance, values, 2);
                const float magnitude = std::sqrt(values[2]);
                out.surface_change_directions[i] = main_direction;
                if (std::isfinite(magnitude)) out.surface_change_scores[i] = magnitude;
            }
        },
        ex.rows());
    return out;
}

}  // namespace pointkit
