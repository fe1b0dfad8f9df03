// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/keypoints/narf_keypoint.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "features/detail/narf_math.hpp"
#include "features/detail/range_image_ops.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"

namespace pointkit {

namespace {

constexpr int kBins = 18;  // PCL's angle_histogram_size

void require(bool ok, const std::string& message) {
    if (!ok) throw InvalidArgument(message);
}

/// pcl nkdGetScores: the negative (distance to high surface change) and positive (this
/// direction's) contributions of a neighbour. From optimal_distance on (most neighbours) the
/// quotient rounds to >= 1, so the negative is exactly 1 (no change to the running minimum,
/// which starts at 1) and the division is skipped.
inline void scores(float distance_factor, float surface_change, float pixel_distance,
                   float optimal_distance, float& negative, float& positive) {
    if (distance_factor >= optimal_distance) {
        negative = 1.0f;
    } else {
        negative = 1.0f - 0.5f * surface_change *
                              std::max(1.0f - distance_factor / optimal_distance, 0.0f);
        negative = std::pow(negative, 2.0f);
    }
    positive = pixel_distance < 2.0f ? surface_change : surface_change * (1.0f - distance_factor);
}

inline int histogram_cell(float angle) {
    const float d90 = range_image_deg2rad(90.0f);
    const float d180 = range_image_deg2rad(180.0f);
    // std::lrint of the (integral) floor, without the libm call.
    return std::min(kBins - 1, static_cast<int>(static_cast<long>(
                                   std::floor((angle + d90) / d180 * static_cast<float>(kBins)))));
}

/// The histogram cell of a surface-change direction: pcl nkdGetDirectionAngle (the direction's
/// angle in the viewer frame, 0.5 normAngle(2 acos(v)), folded to [-90, 90) deg) binned, without
/// the acos where the answer is clear. With a = acos(v) (v the x of the rotated direction's unit
/// xy), the cell is (floor(a / 10 deg) + 9) mod 18: cell edges lie at v = cos(k 10 deg), k = 0..18,
/// and the cell changes by at least 18 / pi per radian of a, so by at least 5.7 per unit of v. Away
/// from the edges by kMargin in v the float pipeline's error (a few 1e-7 in a, a few 1e-6 in the
/// cell coordinate) cannot cross one, and counting the edges beyond v gives the cell; closer to an
/// edge, or for v outside [-1, 1] or NaN, the exact computation decides.
class DirectionCells {
  public:
    DirectionCells() {
        for (int k = 0; k < kEdges; ++k)
            edges_[static_cast<std::size_t>(k)] = static_cast<float>(
                std::cos(static_cast<double>(k) * std::numbers::pi / static_cast<double>(kBins)));
        // Bucket of x: floor((x + 1) kScale), monotonic in x (so is the float rounding), so an
        // edge in a higher bucket than x's is beyond x, one in a lower bucket is not; buckets
        // are narrower than the edges' spacing (at least 1 - cos 10 deg), so at most one edge
        // k >= 1 shares x's bucket.
        same_.fill(-2.0f);
        for (int k = 1; k < kEdges; ++k) {
            const int b = bucket(edges_[static_cast<std::size_t>(k)]);
            same_[static_cast<std::size_t>(b)] = edges_[static_cast<std::size_t>(k)];
            for (int j = 0; j < b; ++j) ++above_[static_cast<std::size_t>(j)];
        }
    }

    [[nodiscard]] int cell(const Eigen::Vector3f& direction,
                           const Eigen::Affine3f& rotation) const {
        const Eigen::Vector3f rotated = rotation * direction;
        Eigen::Vector2f v(rotated[0], rotated[1]);
        v.normalize();
        const float x = v[0];
        if (!(x >= -1.0f && x <= 1.0f)) [[unlikely]]
            return exact(x);
        const auto b = static_cast<std::size_t>(bucket(x));
        // edges k >= 1 with cos(k 10 deg) > x, i.e. floor(a / 10 deg)
        const int beyond = above_[b] + (same_[b] > x ? 1 : 0);
        // The edges on either side of x are the nearest ones (edge 0 is 1, edge 18 is -1).
        const float upper = edges_[static_cast<std::size_t>(beyond)];
        const float lower = edges_[static_cast<std::size_t>(std::min(beyond + 1, kEdges - 1))];
        if (upper - x <= kMargin || x - lower <= kMargin) [[unlikely]]
            return exact(x);
        return (beyond + kBins / 2) % kBins;
    }

  private:
    static constexpr int kEdges = kBins + 1;
    static constexpr float kMargin = 1e-4f;
    static constexpr float kScale = 128.0f;
    static constexpr int kBuckets = 2 * static_cast<int>(kScale) + 1;  // x = 1 has its own

    static int bucket(float x) { return static_cast<int>((x + 1.0f) * kScale); }
    static int exact(float x) {
        return histogram_cell(0.5f * detail::norm_angle(2.0f * std::acos(x)));
    }

    std::array<float, kEdges> edges_{};
    std::array<float, kBuckets> same_{};  // the edge k >= 1 in the bucket, or -2
    std::array<int, kBuckets> above_{};   // edges k >= 1 in higher buckets
};

const DirectionCells& direction_cells() {
    static const DirectionCells cells;
    return cells;
}

/// sqrt of the largest h_i h_j a(i, j) over bin pairs, a = the bins' angle difference over 90 deg
/// folded to [0, 1].
inline float angle_change(const std::array<float, kBins>& h) {
    float value = 0.0f;
    for (int c1 = 0; c1 < kBins - 1; ++c1) {
        if (h[static_cast<std::size_t>(c1)] == 0.0f) continue;
        for (int c2 = c1 + 1; c2 < kBins; ++c2) {
            if (h[static_cast<std::size_t>(c2)] == 0.0f) continue;
            float diff = 2.0f * static_cast<float>(c2 - c1) / static_cast<float>(kBins);
            diff = diff <= 1.0f ? diff : 2.0f - diff;
            value = std::max(
                value, h[static_cast<std::size_t>(c1)] * h[static_cast<std::size_t>(c2)] * diff);
        }
    }
    return std::sqrt(value);
}

inline float straight_edge_value(float interest, const std::array<float, kBins>& h) {
    float best = 0.0f;
    for (float v : h) best = std::max(best, v);
    return 0.5f * (interest + best);
}

/// The kept elements of one histogram cell for the sparse interest image's overhead pixels: per
/// element x, y, z, score, pixel x, pixel y (and two pad floats).
class CellElements {
  public:
    static constexpr std::size_t kStride = 8;

    void clear() { data_.clear(); }

    void push(const Eigen::Vector3f& p, float s, int x, int y) {
        data_.insert(data_.end(), {p[0], p[1], p[2], s, static_cast<float>(x),
                                   static_cast<float>(y), 0.0f, 0.0f});
    }

    [[nodiscard]] const float* begin() const { return data_.data(); }
    [[nodiscard]] const float* end() const { return data_.data() + data_.size(); }

  private:
    std::vector<float> data_;
};

/// angle_change() of four histograms at once (h[b][l]: cell b of histogram l), the same
/// operations lane by lane (the maximum does not depend on the order; skipping empty cells,
/// whose products are +0, changes nothing).
inline std::array<float, 4> angle_change4(const std::array<std::array<float, 4>, kBins>& h) {
    std::array<float, 4> result{};
#if defined(__SSE2__)
    static const std::array<float, kBins> kDiff = [] {
        std::array<float, kBins> d{};
        for (int k = 1; k < kBins; ++k) {
            float diff = 2.0f * static_cast<float>(k) / static_cast<float>(kBins);
            d[static_cast<std::size_t>(k)] = diff <= 1.0f ? diff : 2.0f - diff;
        }
        return d;
    }();
    __m128 value = _mm_setzero_ps();
    for (std::size_t c1 = 0; c1 + 1 < kBins; ++c1) {
        const __m128 h1 = _mm_loadu_ps(h[c1].data());
        for (std::size_t c2 = c1 + 1; c2 < kBins; ++c2)
            value = _mm_max_ps(
                _mm_mul_ps(_mm_mul_ps(h1, _mm_loadu_ps(h[c2].data())), _mm_set1_ps(kDiff[c2 - c1])),
                value);
    }
    _mm_storeu_ps(result.data(), _mm_sqrt_ps(value));
#else
    for (std::size_t l = 0; l < 4; ++l) {
        std::array<float, kBins> one{};
        for (std::size_t b = 0; b < kBins; ++b) one[b] = h[b][l];
        result[l] = angle_change(one);
    }
#endif
    return result;
}

/// pcl nkdGetScores of every kept element for up to four pixels at once (`count` of them; point
/// q[l], pixel (x[l], y[l])): per cell the maximum positive score into h[l] (from +0), over all
/// cells the minimum negative one into negative[l] (from 1). The scalar code's operations, pixel
/// by pixel in the lanes; the maxima and minima do not depend on the order (no signed zero
/// decides: the maxima start at +0 and take a value only when it is larger; NaN never enters).
/// `reciprocal` (1 / optimal_distance) replaces the division when exact: optimal_distance a
/// power of two, so both round the same quotient.
inline void score_pixels(const std::array<CellElements, kBins>& cells, const Eigen::Vector3f* q,
                         const int* x, const int* y, int count, float radius_reciprocal,
                         float optimal_distance, float reciprocal, bool use_reciprocal,
                         std::array<std::array<float, 4>, kBins>& h,
                         std::array<float, 4>& negative) {
#if defined(__SSE2__)
    alignas(16) std::array<float, 4> lx{};
    alignas(16) std::array<float, 4> ly{};
    alignas(16) std::array<float, 4> lz{};
    alignas(16) std::array<float, 4> lpx{};
    alignas(16) std::array<float, 4> lpy{};
    for (int l = 0; l < 4; ++l) {
        const int src = std::min(l, count - 1);  // padding lanes repeat the last pixel
        const auto sl = static_cast<std::size_t>(l);
        lx[sl] = q[src][0];
        ly[sl] = q[src][1];
        lz[sl] = q[src][2];
        lpx[sl] = static_cast<float>(x[src]);
        lpy[sl] = static_cast<float>(y[src]);
    }
    const __m128 qx = _mm_load_ps(lx.data());
    const __m128 qy = _mm_load_ps(ly.data());
    const __m128 qz = _mm_load_ps(lz.data());
    const __m128 px = _mm_load_ps(lpx.data());
    const __m128 py = _mm_load_ps(lpy.data());
    const __m128 rr = _mm_set1_ps(radius_reciprocal);
    const __m128 opt = _mm_set1_ps(optimal_distance);
    const __m128 inv = _mm_set1_ps(reciprocal);
    const __m128 one = _mm_set1_ps(1.0f);
    const __m128 two = _mm_set1_ps(2.0f);
    const __m128 half = _mm_set1_ps(0.5f);
    const __m128 zero = _mm_setzero_ps();
    const __m128 abs_mask = _mm_castsi128_ps(_mm_set1_epi32(0x7fffffff));
    __m128 neg4 = one;
    alignas(16) std::array<float, 4> out{};
    for (std::size_t b = 0; b < kBins; ++b) {
        __m128 hv4 = zero;
        for (const float* d = cells[b].begin(); d != cells[b].end(); d += CellElements::kStride) {
            const __m128 v = _mm_loadu_ps(d);
            const __m128 u = _mm_loadu_ps(d + 4);
            const __m128 dx = _mm_sub_ps(_mm_shuffle_ps(v, v, 0x00), qx);
            const __m128 dy = _mm_sub_ps(_mm_shuffle_ps(v, v, 0x55), qy);
            const __m128 dz = _mm_sub_ps(_mm_shuffle_ps(v, v, 0xaa), qz);
            const __m128 s = _mm_shuffle_ps(v, v, 0xff);
            // (e.p - q).norm(): Eigen sums x^2 + (y^2 + z^2).
            const __m128 distance = _mm_sqrt_ps(
                _mm_add_ps(_mm_mul_ps(dx, dx), _mm_add_ps(_mm_mul_ps(dy, dy), _mm_mul_ps(dz, dz))));
            const __m128 df = _mm_mul_ps(rr, distance);
            // pixel distance (max of |dx|, |dy| in pixels, exact in float) < 2
            const __m128 near = _mm_and_ps(
                _mm_cmplt_ps(_mm_and_ps(_mm_sub_ps(_mm_shuffle_ps(u, u, 0x00), px), abs_mask), two),
                _mm_cmplt_ps(_mm_and_ps(_mm_sub_ps(_mm_shuffle_ps(u, u, 0x55), py), abs_mask),
                             two));
            const __m128 far_positive = _mm_mul_ps(s, _mm_sub_ps(one, df));
            const __m128 positive =
                _mm_or_ps(_mm_and_ps(near, s), _mm_andnot_ps(near, far_positive));
            // std::max(1 - df / opt, 0.0f) is max_ps(0, .) (NaN passes as in std::max).
            const __m128 quotient = use_reciprocal ? _mm_mul_ps(df, inv) : _mm_div_ps(df, opt);
            const __m128 m = _mm_max_ps(zero, _mm_sub_ps(one, quotient));
            __m128 n = _mm_sub_ps(one, _mm_mul_ps(_mm_mul_ps(half, s), m));
            n = _mm_mul_ps(n, n);
            hv4 = _mm_max_ps(positive, hv4);  // std::max(hv, positive)
            neg4 = _mm_min_ps(n, neg4);       // std::min(negative, n)
        }
        _mm_storeu_ps(h[b].data(), _mm_add_ps(hv4, zero));
    }
    _mm_store_ps(out.data(), neg4);
    for (std::size_t l = 0; l < 4; ++l) negative[l] = out[l];
#else
    for (int l = 0; l < count; ++l) {
        const auto sl = static_cast<std::size_t>(l);
        negative[sl] = 1.0f;
        for (std::size_t b = 0; b < kBins; ++b) {
            float hv = 0.0f;
            for (const float* d = cells[b].begin(); d != cells[b].end();
                 d += CellElements::kStride) {
                const float dx = d[0] - q[l][0];
                const float dy = d[1] - q[l][1];
                const float dz = d[2] - q[l][2];
                const float s = d[3];
                const float df = radius_reciprocal * std::sqrt(dx * dx + (dy * dy + dz * dz));
                const bool near = std::fabs(d[4] - static_cast<float>(x[l])) < 2.0f &&
                                  std::fabs(d[5] - static_cast<float>(y[l])) < 2.0f;
                const float positive = near ? s : s * (1.0f - df);
                const float quotient = use_reciprocal ? df * reciprocal : df / optimal_distance;
                float n = 1.0f - 0.5f * s * std::max(1.0f - quotient, 0.0f);
                n = n * n;
                hv = std::max(hv, positive);
                negative[sl] = std::min(negative[sl], n);
            }
            h[b][sl] = hv;
        }
    }
#endif
}

struct Context {
    const RangeImage& image;
    const NarfKeypointParams& params;
    const RangeImageBorders& borders;
    int w;
    int h;
    /// Per pixel: a finite range and neither a shadow border nor a veil point.
    std::vector<uint8_t> usable_mask;

    Context(const RangeImage& im, const NarfKeypointParams& p, const RangeImageBorders& b)
        : image(im), params(p), borders(b), w(im.width()), h(im.height()), usable_mask(im.size()) {
        for (std::size_t i = 0; i < usable_mask.size(); ++i)
            usable_mask[i] = std::isfinite(image.ranges()[i]) &&
                             !(borders.traits[i] & (kShadowBorder | kVeilPoint));
    }

    [[nodiscard]] bool usable(std::size_t i) const { return usable_mask[i] != 0; }
};

/// pcl: calculateCompleteInterestImage (single scale).
std::vector<float> complete_interest_image(const Context& c) {
    const RangeImage& image = c.image;
    const std::size_t n = image.size();
    std::vector<float> interest(n, 0.0f);
    const float search_radius = 0.5f * c.params.support_size;
    const float radius_squared = search_radius * search_radius;
    const float radius_reciprocal = 1.0f / search_radius;
    const auto& pts = image.points();
    const DirectionCells& cells = direction_cells();
    // PCL floods out from each pixel over the 8-neighbourhood: a usable pixel is expanded (and
    // contributes) when it lies within 2 pixels or within the search radius, so the contributing
    // set is the 8-connected component of expandable pixels around the centre. Contributions
    // are combined by max (per histogram cell, from +0) and min (from 1), which do not depend on
    // the order (all values are >= +0, so no signed zero or NaN decides), so the component is
    // filled span by span instead of pixel by pixel.
    parallel_for(
        0, static_cast<int64_t>(n),
        [&](int64_t idx) {
            thread_local std::vector<uint32_t> stamp;  // == generation: in the component
            thread_local uint32_t generation = 0;
            thread_local std::vector<std::pair<int, int>> seeds;
            const auto index = static_cast<std::size_t>(idx);
            if (!c.usable(index)) return;
            if (stamp.size() != n) {
                stamp.assign(n, 0);
                generation = 0;
            }
            if (++generation == 0) {
                std::fill(stamp.begin(), stamp.end(), 0);
                generation = 1;
            }
            const uint32_t g = generation;
            const int y = static_cast<int>(index) / c.w;
            const int x = static_cast<int>(index) - y * c.w;
            const Eigen::Vector3f& point = pts[index];
            const Eigen::Affine3f rotation = detail::rotation_to_viewer_frame(image, point);
            float negative = 1.0f;
            std::array<float, kBins> histogram{};
            auto pixel_distance = [&](int x2, int y2) {
                return static_cast<float>(std::max(std::abs(x2 - x), std::abs(y2 - y)));
            };
            auto expandable = [&](int x2, int y2, std::size_t i2) {
                if (!c.usable(i2)) return false;
                return pixel_distance(x2, y2) <= 2.0f ||
                       detail::squared_distance(point, pts[i2]) <= radius_squared;
            };
            auto contribute = [&](int x2, int y2, std::size_t i2) {
                const float s = c.borders.surface_change_scores[i2];
                if (s < c.params.min_surface_change_score) return;
                const float d2 = detail::squared_distance(point, pts[i2]);
                const float distance_factor = radius_reciprocal * std::sqrt(d2);
                float positive = 0.0f;
                float current_negative = 0.0f;
                scores(distance_factor, s, pixel_distance(x2, y2),
                       c.params.optimal_distance_to_high_surface_change, current_negative,
                       positive);
                const int cell = cells.cell(c.borders.surface_change_directions[i2], rotation);
                float& hv = histogram[static_cast<std::size_t>(cell)];
                hv = std::max(hv, positive);
                negative = std::min(negative, current_negative);
            };
            // Seeds are marked when pushed; popping one grows its span over unmarked
            // expandable pixels of its row, then seeds the runs of unmarked expandable
            // pixels in the rows above and below, from one left of the span to one
            // right of it (8-connectivity).
            seeds.clear();
            seeds.emplace_back(x, y);
            stamp[index] = g;
            while (!seeds.empty()) {
                const auto [sx, sy] = seeds.back();
                seeds.pop_back();
                const std::size_t row = static_cast<std::size_t>(sy) * c.w;
                int left = sx;
                while (left > 0 && stamp[row + left - 1] != g &&
                       expandable(left - 1, sy, row + left - 1)) {
                    --left;
                    stamp[row + left] = g;
                }
                int right = sx;
                while (right + 1 < c.w && stamp[row + right + 1] != g &&
                       expandable(right + 1, sy, row + right + 1)) {
                    ++right;
                    stamp[row + right] = g;
                }
                for (int x2 = left; x2 <= right; ++x2)
                    contribute(x2, sy, row + static_cast<std::size_t>(x2));
                const int x_begin = std::max(0, left - 1);
                const int x_end = std::min(right + 1, c.w - 1);
                for (const int y2 : {sy - 1, sy + 1}) {
                    if (y2 < 0 || y2 >= c.h) continue;
                    const std::size_t row2 = static_cast<std::size_t>(y2) * c.w;
                    bool in_run = false;
                    for (int x2 = x_begin; x2 <= x_end; ++x2) {
                        const std::size_t i2 = row2 + static_cast<std::size_t>(x2);
                        if (stamp[i2] == g || !expandable(x2, y2, i2)) {
                            in_run = false;
                            continue;
                        }
                        if (in_run) continue;  // the run's seed grows over it
                        in_run = true;
                        stamp[i2] = g;
                        seeds.emplace_back(x2, y2);
                    }
                }
            }
            float value = negative * angle_change(histogram);
            if (c.params.add_points_on_straight_edges)
                value = straight_edge_value(value, histogram);
            interest[index] = value;
        },
        {.threads = c.params.threads, .grain = 64});
    return interest;
}

/// A row span of flood(): pixels x0..x1 of row y.
struct Span {
    int y;
    int x0;
    int x1;
};

/// Calls visit(i0, i1) for the pixel indices [i0, i1] of each row span of the 8-connected
/// component of (x, y) among the pixels `expandable(x2, y2, i2)` accepts ((x, y) must be one),
/// once per pixel, asking
/// `expandable` once per pixel it reaches. `stamp` (image-sized) marks the component's pixels
/// with 2 g and the rejected ones with 2 g + 1.
template <class Expandable, class Visit>
void flood(int w, int h, int x, int y, std::vector<uint32_t>& stamp, uint32_t g,
           std::vector<Span>& spans, Expandable&& expandable, Visit&& visit) {
    const uint32_t inside = 2 * g;
    const uint32_t rejected = 2 * g + 1;
    // Whether pixel i2 is an expandable one not yet reached (and marks it either way).
    auto take = [&](int x2, int y2, std::size_t i2) {
        const uint32_t s = stamp[i2];
        if (s == inside || s == rejected) return false;
        const bool ok = expandable(x2, y2, i2);
        stamp[i2] = ok ? inside : rejected;
        return ok;
    };
    // A new span through the marked pixel (x2, y2), grown to both sides, visited and queued.
    auto grow = [&](int x2, int y2, int right_from) {
        const std::size_t row = static_cast<std::size_t>(y2) * static_cast<std::size_t>(w);
        int left = x2;
        while (left > 0 && take(left - 1, y2, row + static_cast<std::size_t>(left - 1))) --left;
        int right = right_from;
        while (right + 1 < w && take(right + 1, y2, row + static_cast<std::size_t>(right + 1)))
            ++right;
        visit(row + static_cast<std::size_t>(left), row + static_cast<std::size_t>(right));
        spans.push_back({y2, left, right});
    };
    spans.clear();
    stamp[static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x)] =
        inside;
    grow(x, y, x);
    // A popped span's pixels are in the component: the new expandable pixels of the rows above
    // and below, from one left of it to one right of it (8-connectivity), form runs, each of
    // which becomes a span (grown beyond the scanned range where it reaches its ends).
    while (!spans.empty()) {
        const Span sp = spans.back();
        spans.pop_back();
        const int x_begin = std::max(0, sp.x0 - 1);
        const int x_end = std::min(sp.x1 + 1, w - 1);
        for (const int y2 : {sp.y - 1, sp.y + 1}) {
            if (y2 < 0 || y2 >= h) continue;
            const std::size_t row2 = static_cast<std::size_t>(y2) * static_cast<std::size_t>(w);
            for (int x2 = x_begin; x2 <= x_end; ++x2) {
                if (!take(x2, y2, row2 + static_cast<std::size_t>(x2))) continue;
                int run_end = x2;
                while (run_end < x_end &&
                       take(run_end + 1, y2, row2 + static_cast<std::size_t>(run_end + 1)))
                    ++run_end;
                // Only a run ending at x_end can grow to the right, only one starting at
                // x_begin to the left (its other neighbours were marked by the scan).
                grow(x2, y2, run_end);
                x2 = run_end + 1;  // rejected or outside: the loop steps past it
            }
        }
    }
}

/// Per pixel: a contributing one (usable, surface-change score >= min_surface_change_score)
/// whose point is farther than `distance` from every other contributing pixel's by the test the
/// thinning makes ((p1 - p2).norm() > distance). Elements of such pixels never thin each other
/// out, so among them the thinning keeps all, in any order. Sorted by x, a pair within
/// `distance` lies within a window of twice it (norm >= |dx| up to rounding; the floor keeps
/// squares of the window's width normal).
std::vector<uint8_t> isolated_contributors(const Context& c, float distance) {
    const auto& pts = c.image.points();
    const std::size_t n = c.image.size();
    std::vector<uint8_t> isolated(n, 0);
    std::vector<std::pair<float, int>> by_x;
    for (std::size_t i = 0; i < n; ++i) {
        if (!c.usable(i) || c.borders.surface_change_scores[i] < c.params.min_surface_change_score)
            continue;
        const Eigen::Vector3f& p = pts[i];
        // A non-finite point is "close" to everything (NaN compares false): never isolated.
        if (!p.allFinite()) continue;
        by_x.emplace_back(p[0], static_cast<int>(i));
        isolated[i] = 1;
    }
    std::sort(by_x.begin(), by_x.end());
    const float window = std::max(2.0f * distance, 1e-15f);
    for (std::size_t a = 0; a < by_x.size(); ++a) {
        const auto ia = static_cast<std::size_t>(by_x[a].second);
        const Eigen::Vector3f& pa = pts[ia];
        for (std::size_t b = a + 1; b < by_x.size() && !(by_x[b].first - by_x[a].first > window);
             ++b) {
            const auto ib = static_cast<std::size_t>(by_x[b].second);
            if ((pa - pts[ib]).norm() > distance) continue;
            isolated[ia] = 0;
            isolated[ib] = 0;
        }
    }
    return isolated;
}

/// Per-thread buffers of the sparse interest image.
struct SparseWorkspace {
    std::vector<uint32_t> stamp;  // flood() marks: 2 generation (+ 1)
    uint32_t generation = 0;
    std::vector<Span> spans;
    std::vector<uint8_t> touched;  // PCL's breadth-first search (the tie case)
    std::vector<int> queue;
    std::array<std::vector<std::pair<int, float>>, kBins> elements;
    std::array<CellElements, kBins> kept_elements;
    std::vector<uint8_t> still_valid;

    /// A fresh generation for flood() on an image of n pixels.
    uint32_t next_generation(std::size_t n) {
        if (stamp.size() != n) {
            stamp.assign(n, 0);
            generation = 0;
        }
        if (++generation >= (uint32_t{1} << 31)) {
            std::fill(stamp.begin(), stamp.end(), 0);
            generation = 1;
        }
        return generation;
    }
};

/// pcl: calculateSparseInterestImage. PCL visits the pixels in row-major order; a pixel not yet
/// finished is a centre: a breadth-first search from it collects the neighbourhood (the usable
/// pixels connected to it within 2 pixels or 1.5 support radii), and the still unfinished pixels
/// of its overhead (those within half a support radius) are computed from the neighbourhood's
/// thinned surface-change elements, or set to 0 when the neighbourhood's best possible value is
/// below min_interest_value (which zeroes finished ones too). So a pixel's value is 0 when any
/// zeroing centre's overhead covers it, else its first covering centre's.
///
/// Here the centres and each one's first-covered pixels are found in a first pass (row-major,
/// one thread), and the centres are then evaluated in parallel, each writing only its own
/// pixels; the zeroing is applied last. Which pixels a centre reaches does not depend on the
/// search order (a scanline flood fill finds the same component), and neither do the histogram
/// maxima nor the scores; the order of each histogram cell's elements matters only through the
/// thinning's std::sort on equal scores, so a centre with equal scores in a cell collects its
/// elements again in PCL's breadth-first order. The thinning drops an element only within its
/// distance (a distance compared with (support / 8)^2, so well under a millimetre at usual
/// supports) of a stronger one: a centre whose contributors are all isolated_contributors()
/// keeps every element, and needs neither the sort nor the pairwise thinning.
std::vector<float> sparse_interest_image(const Context& c) {
    const RangeImage& image = c.image;
    const std::size_t n = image.size();
    std::vector<float> interest(n, 0.0f);
    const float search_radius = 0.5f * c.params.support_size;
    const float radius_reciprocal = 1.0f / search_radius;
    const float increased_radius = 1.5f * search_radius;
    const float increased_radius_squared = increased_radius * increased_radius;
    const float radius_overhead = increased_radius - search_radius;
    const float radius_overhead_squared = radius_overhead * radius_overhead;
    const float min_relevant_distance = 0.25f * search_radius;
    const float min_relevant_distance_squared = std::pow(min_relevant_distance, 2.0f);
    const auto& pts = image.points();
    const DirectionCells& cells = direction_cells();
    const float optimal_distance = c.params.optimal_distance_to_high_surface_change;
    int exponent = 0;
    const bool use_reciprocal =
        std::frexp(optimal_distance, &exponent) == 0.5f && std::isnormal(1.0f / optimal_distance);
    const float optimal_reciprocal = 1.0f / optimal_distance;

    // A neighbourhood pixel of the centre at (x, y), point `point`: usable and within 2 pixels
    // or within the increased radius (PCL expands exactly these).
    auto expandable = [&](int x, int y, const Eigen::Vector3f& point, int x2, int y2,
                          std::size_t i2) {
        if (!c.usable(i2)) return false;
        const float pixel_distance =
            static_cast<float>(std::max(std::abs(x2 - x), std::abs(y2 - y)));
        return !(pixel_distance > 2.0f &&
                 detail::squared_distance(point, pts[i2]) > increased_radius_squared);
    };

    // Batches of centres: pass 1 (one thread, row-major) finds the next centres, each one's
    // overhead, first-covered ("own") pixels and contributing pixels (usable with a
    // surface-change score of at least min_surface_change_score); pass 2 evaluates them in
    // parallel, while pass 1 finds the next batch. A zeroing centre's overhead pixels are owned
    // by it or by earlier centres, so its zeroing is applied when its batch is done. Batches
    // bound the memory; few of them (some 6 on a 588 x 460 image at 5 cm) keep the threads'
    // meetings few, which matters on a busy machine. The first batches are smaller (from a
    // sixteenth of the others', doubling): only the first one is picked with no evaluation
    // alongside.
    constexpr std::size_t kBatchContributions = std::size_t{1} << 18;
    std::size_t batch_contributions = kBatchContributions / 16;
    constexpr std::size_t kTaskCentres = 8;
    struct Batch {
        std::vector<int> centres;
        std::vector<std::size_t> overhead_begin;  // centre k: overhead[overhead_begin[k] ..)
        std::vector<int> overhead;
        std::vector<std::size_t> own_begin;  // centre k: own[own_begin[k] ..)
        std::vector<int> own;
        std::vector<std::size_t> contribution_begin;  // centre k: contributions[...[k] ..)
        std::vector<int> contributions;
        std::vector<uint8_t> zeroing;
        std::vector<float> own_values;  // pass 2's value of own[i] (written per centre, so
                                        // threads do not share the image's cache lines)
        void clear() {
            centres.clear();
            overhead.clear();
            own.clear();
            contributions.clear();
            overhead_begin.assign(1, 0);
            own_begin.assign(1, 0);
            contribution_begin.assign(1, 0);
        }
    };
    std::vector<uint8_t> isolated;  // isolated_contributors(), made while the first batch is picked
    // Pass 1's per-pixel state: usable, contributing (usable with a surface-change score of at
    // least min_surface_change_score), covered by an earlier centre's overhead, and (for the
    // pixels the current centre's flood tested) within its overhead radius.
    enum : uint8_t { kUsable = 1, kContributing = 2, kCovered = 4, kInOverhead = 8 };
    std::vector<uint8_t> state(n);
    for (std::size_t i = 0; i < n; ++i) {
        if (!c.usable(i)) continue;
        state[i] = kUsable;
        if (!(c.borders.surface_change_scores[i] < c.params.min_surface_change_score))
            state[i] |= kContributing;
    }
    SparseWorkspace pass1;
    std::size_t index = 0;
    // Pass 1: the next batch of centres from `index` on.
    auto fill = [&](Batch& batch) {
        batch.clear();
        for (; index < n && batch.contributions.size() < batch_contributions; ++index) {
            if ((state[index] & (kUsable | kCovered)) != kUsable) continue;
            const int y = static_cast<int>(index) / c.w;
            const int x = static_cast<int>(index) - y * c.w;
            const Eigen::Vector3f& point = pts[index];
            const uint32_t g = pass1.next_generation(n);
            // expandable(), noting whether the pixel lies within the overhead radius.
            auto expandable_keep = [&](int x2, int y2, std::size_t i2) {
                uint8_t& st = state[i2];
                if (!(st & kUsable)) return false;
                const float pixel_distance =
                    static_cast<float>(std::max(std::abs(x2 - x), std::abs(y2 - y)));
                const float d2 = detail::squared_distance(point, pts[i2]);
                st = static_cast<uint8_t>((st & ~kInOverhead) |
                                          (d2 > radius_overhead_squared ? 0 : kInOverhead));
                return !(pixel_distance > 2.0f && d2 > increased_radius_squared);
            };
            {
                uint8_t& st = state[index];  // the centre: squared distance 0 (or NaN)
                const float d2 = detail::squared_distance(point, point);
                st = static_cast<uint8_t>((st & ~kInOverhead) |
                                          (d2 > radius_overhead_squared ? 0 : kInOverhead));
            }
            flood(c.w, c.h, x, y, pass1.stamp, g, pass1.spans, expandable_keep,
                  [&](std::size_t i0, std::size_t i1) {
                      for (std::size_t i2 = i0; i2 <= i1; ++i2) {
                          uint8_t& st = state[i2];
                          if (st & kContributing)
                              batch.contributions.push_back(static_cast<int>(i2));
                          if (!(st & kInOverhead)) continue;
                          batch.overhead.push_back(static_cast<int>(i2));
                          if (st & kCovered) continue;
                          st |= kCovered;
                          batch.own.push_back(static_cast<int>(i2));
                      }
                  });
            batch.centres.push_back(static_cast<int>(index));
            batch.overhead_begin.push_back(batch.overhead.size());
            batch.own_begin.push_back(batch.own.size());
            batch.contribution_begin.push_back(batch.contributions.size());
        }
        batch_contributions = std::min(2 * batch_contributions, kBatchContributions);
        batch.zeroing.assign(batch.centres.size(), 0);
        batch.own_values.resize(batch.own.size());
    };
    // Pass 2 for centre k of a batch.
    auto evaluate = [&](Batch& batch, std::size_t k) {
        thread_local SparseWorkspace ws;
        const auto centre = static_cast<std::size_t>(batch.centres[k]);
        const int y = static_cast<int>(centre) / c.w;
        const int x = static_cast<int>(centre) - y * c.w;
        const Eigen::Vector3f& point = pts[centre];
        const Eigen::Affine3f rotation = detail::rotation_to_viewer_frame(image, point);
        std::array<float, kBins> histogram{};
        for (auto& e : ws.elements) e.clear();
        auto contribute = [&](std::size_t i2) {
            const float s = c.borders.surface_change_scores[i2];
            if (s < c.params.min_surface_change_score) return;
            const int cell = cells.cell(c.borders.surface_change_directions[i2], rotation);
            float& hv = histogram[static_cast<std::size_t>(cell)];
            hv = std::max(hv, s);
            ws.elements[static_cast<std::size_t>(cell)].emplace_back(static_cast<int>(i2), s);
        };
        const std::size_t contribution_end = batch.contribution_begin[k + 1];
        bool all_isolated = true;
        for (std::size_t i = batch.contribution_begin[k]; i < contribution_end; ++i) {
            const auto i2 = static_cast<std::size_t>(batch.contributions[i]);
            all_isolated = all_isolated && isolated[i2] != 0;
            contribute(i2);
        }

        float maximum = angle_change(histogram);
        if (c.params.add_points_on_straight_edges)
            maximum = straight_edge_value(maximum, histogram);
        // No pixel within the support radius can exceed `maximum`.
        if (maximum < c.params.min_interest_value) {
            batch.zeroing[k] = 1;
            std::fill(
                batch.own_values.begin() + static_cast<std::ptrdiff_t>(batch.own_begin[k]),
                batch.own_values.begin() + static_cast<std::ptrdiff_t>(batch.own_begin[k + 1]),
                0.0f);
            return;
        }
        // The scores below combine the kept elements by max and min, so their order does not
        // matter (see score_pixels); with no two elements close, the thinning keeps all.
        if (all_isolated) {
            for (std::size_t b = 0; b < kBins; ++b) {
                auto& kept = ws.kept_elements[b];
                kept.clear();
                for (const auto& [i3, s3] : ws.elements[b]) {
                    const int y3 = i3 / c.w;
                    kept.push(pts[static_cast<std::size_t>(i3)], s3, i3 - y3 * c.w, y3);
                }
            }
        } else {
            auto by_score = [](const std::pair<int, float>& a, const std::pair<int, float>& b) {
                return a.second > b.second;
            };
            bool strict = true;  // no equal (or NaN) scores within a cell
            for (auto& e : ws.elements) {
                std::sort(e.begin(), e.end(), by_score);
                for (std::size_t i = 1; i < e.size() && strict; ++i)
                    strict = e[i - 1].second > e[i].second;
            }
            if (!strict) {
                // PCL's breadth-first order (unusable pixels are neither queued nor expanded),
                // then its sort.
                if (ws.touched.size() != n) ws.touched.assign(n, 0);
                for (auto& e : ws.elements) e.clear();
                auto& queue = ws.queue;
                queue.clear();
                queue.push_back(static_cast<int>(centre));
                ws.touched[centre] = 1;
                for (std::size_t q = 0; q < queue.size(); ++q) {
                    const auto i2 = static_cast<std::size_t>(queue[q]);
                    const int y2 = static_cast<int>(i2) / c.w;
                    const int x2 = static_cast<int>(i2) - y2 * c.w;
                    if (!expandable(x, y, point, x2, y2, i2)) continue;
                    for (int y3 = std::max(0, y2 - 1); y3 <= std::min(y2 + 1, c.h - 1); ++y3) {
                        for (int x3 = std::max(0, x2 - 1); x3 <= std::min(x2 + 1, c.w - 1); ++x3) {
                            const std::size_t i3 = image.index(x3, y3);
                            if (ws.touched[i3] || !c.usable(i3)) continue;
                            ws.touched[i3] = 1;
                            queue.push_back(static_cast<int>(i3));
                        }
                    }
                    contribute(i2);
                }
                for (int q : queue) ws.touched[static_cast<std::size_t>(q)] = 0;
                for (auto& e : ws.elements) std::sort(e.begin(), e.end(), by_score);
            }
            // Thin out close points of the same direction (strongest first). PCL compares the
            // distance (not its square) with the squared minimum; kept for parity.
            for (std::size_t b = 0; b < kBins; ++b) {
                const auto& e = ws.elements[b];
                auto& still_valid = ws.still_valid;
                still_valid.assign(e.size(), 1);
                for (std::size_t i = 0; i + 1 < e.size(); ++i) {
                    if (!still_valid[i]) continue;
                    const Eigen::Vector3f& p1 = pts[static_cast<std::size_t>(e[i].first)];
                    for (std::size_t j = i + 1; j < e.size(); ++j) {
                        if (!still_valid[j]) continue;
                        const Eigen::Vector3f& p2 = pts[static_cast<std::size_t>(e[j].first)];
                        if ((p1 - p2).norm() > min_relevant_distance_squared) continue;
                        still_valid[j] = 0;
                    }
                }
                auto& kept = ws.kept_elements[b];
                kept.clear();
                for (std::size_t i = 0; i < still_valid.size(); ++i) {
                    if (!still_valid[i]) continue;
                    const int i3 = e[i].first;
                    const int y3 = i3 / c.w;
                    kept.push(pts[static_cast<std::size_t>(i3)], e[i].second, i3 - y3 * c.w, y3);
                }
            }
        }
        const std::size_t own_begin = batch.own_begin[k];
        const std::size_t own_end = batch.own_begin[k + 1];
        for (std::size_t o = own_begin; o < own_end; o += 4) {
            const int count = static_cast<int>(std::min<std::size_t>(4, own_end - o));
            std::array<Eigen::Vector3f, 4> q;
            std::array<int, 4> qx{};
            std::array<int, 4> qy{};
            for (int l = 0; l < count; ++l) {
                const auto i2 =
                    static_cast<std::size_t>(batch.own[o + static_cast<std::size_t>(l)]);
                const int y2 = static_cast<int>(i2) / c.w;
                q[static_cast<std::size_t>(l)] = pts[i2];
                qx[static_cast<std::size_t>(l)] = static_cast<int>(i2) - y2 * c.w;
                qy[static_cast<std::size_t>(l)] = y2;
            }
            std::array<std::array<float, 4>, kBins> h2{};
            std::array<float, 4> negative{};
            score_pixels(ws.kept_elements, q.data(), qx.data(), qy.data(), count, radius_reciprocal,
                         optimal_distance, optimal_reciprocal, use_reciprocal, h2, negative);
            const std::array<float, 4> change = angle_change4(h2);
            for (int l = 0; l < count; ++l) {
                const auto sl = static_cast<std::size_t>(l);
                float value = negative[sl] * change[sl];
                if (c.params.add_points_on_straight_edges) {
                    float best = 0.0f;
                    for (std::size_t b = 0; b < kBins; ++b) best = std::max(best, h2[b][sl]);
                    value = 0.5f * (value + best);  // straight_edge_value
                }
                batch.own_values[o + sl] = value;
            }
        }
    };

    Batch current;
    Batch next;
    // The first batch is picked while the isolated contributors are found.
    parallel_for(0, 2,
                 [&](int64_t t) {
                     if (t == 0)
                         fill(current);
                     else
                         isolated = isolated_contributors(c, min_relevant_distance_squared);
                 },
                 {.threads = c.params.threads, .grain = 1});
    while (!current.centres.empty()) {
        const auto tasks =
            static_cast<int64_t>((current.centres.size() + kTaskCentres - 1) / kTaskCentres);
        // Task 0 is the next batch's pass 1, the others evaluate kTaskCentres centres each.
        parallel_for(0, 1 + tasks,
                     [&](int64_t t) {
                         if (t == 0) {
                             fill(next);
                             return;
                         }
                         const std::size_t begin = static_cast<std::size_t>(t - 1) * kTaskCentres;
                         const std::size_t end =
                             std::min(current.centres.size(), begin + kTaskCentres);
                         for (std::size_t k = begin; k < end; ++k) evaluate(current, k);
                     },
                     {.threads = c.params.threads, .grain = 1});
        for (std::size_t o = 0; o < current.own.size(); ++o)
            interest[static_cast<std::size_t>(current.own[o])] = current.own_values[o];
        for (std::size_t k = 0; k < current.centres.size(); ++k) {
            if (!current.zeroing[k]) continue;
            for (std::size_t o = current.overhead_begin[k]; o < current.overhead_begin[k + 1]; ++o)
                interest[static_cast<std::size_t>(current.overhead[o])] = 0.0f;
        }
        std::swap(current, next);
    }
    return interest;
}

}  // namespace

NarfKeypointResult detect_narf_keypoints(const RangeImage& image,
                                         const NarfKeypointParams& params) {
    require(params.support_size > 0.0f && std::isfinite(params.support_size),
            "NARF key points: support_size must be finite and > 0, got " +
                std::to_string(params.support_size));
    require(params.max_keypoints >= 0, "NARF key points: max_keypoints must be >= 0, got " +
                                           std::to_string(params.max_keypoints));
    require(params.min_distance_between_interest_points >= 0.0f,
            "NARF key points: min_distance_between_interest_points must be >= 0, got " +
                std::to_string(params.min_distance_between_interest_points));
    require(params.optimal_distance_to_high_surface_change > 0.0f,
            "NARF key points: optimal_distance_to_high_surface_change must be > 0, got " +
                std::to_string(params.optimal_distance_to_high_surface_change));
    require(params.min_interest_value >= 0.0f && params.min_interest_value <= 1.0f,
            "NARF key points: min_interest_value must be in [0, 1], got " +
                std::to_string(params.min_interest_value));
    require(params.min_surface_change_score >= 0.0f,
            "NARF key points: min_surface_change_score must be >= 0, got " +
                std::to_string(params.min_surface_change_score));

    NarfKeypointResult out;
    RangeImageBorderParams border_params = params.borders;
    border_params.surface_changes = true;
    if (border_params.threads == 0) border_params.threads = params.threads;
    out.borders = extract_range_image_borders(image, border_params);
    if (image.empty()) return out;

    const Context c(image, params, out.borders);
    out.interest_image =
        params.sparse_interest_image ? sparse_interest_image(c) : complete_interest_image(c);

    // pcl: calculateInterestPoints (no polynomial refinement).
    struct Candidate {
        Eigen::Vector3f p;
        float strength;
    };
    std::vector<Candidate> candidates;
    const auto& interest = out.interest_image;
    for (int y = 0; y < c.h; ++y) {
        for (int x = 0; x < c.w; ++x) {
            const std::size_t i = image.index(x, y);
            const float v = interest[i];
            if (!std::isfinite(image.ranges()[i]) || v < params.min_interest_value) continue;
            bool is_maximum = true;
            for (int y2 = y - 1; y2 <= y + 1 && is_maximum && params.do_non_maximum_suppression;
                 ++y2) {
                for (int x2 = x - 1; x2 <= x + 1; ++x2) {
                    if (!image.in_image(x2, y2)) continue;
                    if (interest[image.index(x2, y2)] <= v) continue;
                    is_maximum = false;
                    break;
                }
            }
            if (!is_maximum) continue;
            candidates.push_back({image.points()[i], v});
        }
    }
    out.candidates = candidates.size();
    std::sort(candidates.begin(), candidates.end(),
              [](const Candidate& a, const Candidate& b) { return a.strength > b.strength; });
    const float min_distance_squared =
        std::pow(params.min_distance_between_interest_points * params.support_size, 2.0f);
    std::vector<Candidate> chosen;
    std::vector<uint8_t> is_keypoint(image.size(), 0);
    for (const Candidate& cand : candidates) {
        if (params.max_keypoints > 0 && static_cast<int>(chosen.size()) >= params.max_keypoints)
            break;
        bool too_close = false;
        for (const Candidate& other : chosen) {
            if ((cand.p - other.p).squaredNorm() < min_distance_squared) {
                too_close = true;
                break;
            }
        }
        if (too_close) continue;
        chosen.push_back(cand);
        int px = 0;
        int py = 0;
        float r = 0.0f;
        image.project(cand.p, px, py, r);
        if (image.is_valid(px, py)) is_keypoint[image.index(px, py)] = 1;
    }
    for (std::size_t i = 0; i < is_keypoint.size(); ++i) {
        if (!is_keypoint[i]) continue;
        out.indices.push_back(static_cast<int>(i));
        out.positions.push_back(image.points()[i]);
        out.responses.push_back(interest[i]);
    }
    return out;
}

}  // namespace pointkit
