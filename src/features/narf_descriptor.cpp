// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/features/narf_descriptor.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "features/detail/narf_math.hpp"
#include "features/detail/range_image_ops.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace pointkit {

namespace {

constexpr int kPatchPixels = 10;  // NARF_DEFAULT_SURFACE_PATCH_PIXEL_SIZE
constexpr float kInf = std::numeric_limits<float>::infinity();

/// A neighbour of the upright frame's search: its point and squared distance to the query.
struct FrameNeighbor {
    Eigen::Vector3f p;
    float d2;
};

/// RunningCovariance3f::add of each neighbour with weight distance / max_dist, in order: the same
/// float operations with the running sums in registers (the struct's update, inlined in a loop,
/// is compiled to a store-to-load chain through memory).
void accumulate(const FrameNeighbor* neighbors, std::size_t n, float max_dist_reciprocal,
                detail::RunningCovariance3f& average) {
    int samples = average.samples;
    float weight_sum = average.weight_sum;
    float m0 = average.mean[0], m1 = average.mean[1], m2 = average.mean[2];
    const Eigen::Matrix3f& c = average.covariance;
    float c00 = c(0, 0), c01 = c(0, 1), c02 = c(0, 2), c11 = c(1, 1), c12 = c(1, 2), c22 = c(2, 2);
    for (std::size_t k = 0; k < n; ++k) {
        const float weight = std::sqrt(neighbors[k].d2) * max_dist_reciprocal;
        if (weight == 0.0f) continue;
        ++samples;
        weight_sum += weight;
        const float alpha = weight / weight_sum;
        const float beta = 1.0f - alpha;
        const Eigen::Vector3f& s = neighbors[k].p;
        const float d0 = s[0] - m0;
        const float d1 = s[1] - m1;
        const float d2 = s[2] - m2;
        c00 = (c00 + d0 * d0 * alpha) * beta;
        c01 = (c01 + d0 * d1 * alpha) * beta;
        c02 = (c02 + d0 * d2 * alpha) * beta;
        c11 = (c11 + d1 * d1 * alpha) * beta;
        c12 = (c12 + d1 * d2 * alpha) * beta;
        c22 = (c22 + d2 * d2 * alpha) * beta;
        m0 += d0 * alpha;
        m1 += d1 * alpha;
        m2 += d2 * alpha;
    }
    average.samples = samples;
    average.weight_sum = weight_sum;
    average.mean = Eigen::Vector3f(m0, m1, m2);
    average.covariance << c00, c01, c02, c01, c11, c12, c02, c12, c22;
}

/// pcl::RangeImage::getNormalBasedUprightTransformation: frame with z along the local normal
/// (pointing away from the sensor), y as close to the world's y as possible, origin on the plane.
/// PCL walks square rings around the point's pixel until a ring has no valid pixel within
/// max_dist, adding each such pixel to a running covariance in walk order. The walk is done
/// first (branch-free: a pixel is always written and kept when it qualifies), the order-dependent
/// accumulation then runs over the kept pixels without unpredictable branches.
bool upright_frame(const RangeImage& image, const Eigen::Vector3f& point, float max_dist,
                   Eigen::Affine3f& frame, std::vector<detail::NeighborDistance>& scratch,
                   std::vector<detail::NeighborDistance>& sorted,
                   std::vector<FrameNeighbor>& neighbors) {
    int x = 0;
    int y = 0;
    float r = 0.0f;
    image.project(point, x, y, r);
    detail::RunningCovariance3f average;
    const float max_dist_squared = max_dist * max_dist;
    const float max_dist_reciprocal = 1.0f / max_dist;
    const auto& pts = image.points();
    const auto& ranges = image.ranges();
    const int width = image.width();
    const int height = image.height();
    std::size_t kept = 0;
    auto visit = [&](int x2, int y2) {
        const bool inside = (static_cast<unsigned>(x2) < static_cast<unsigned>(width)) &
                            (static_cast<unsigned>(y2) < static_cast<unsigned>(height));
        const std::size_t i = inside ? image.index(x2, y2) : 0;
        const Eigen::Vector3f& neighbor = pts[i];
        const float d2 = (neighbor - point).squaredNorm();
        const bool keep = inside & std::isfinite(ranges[i]) & (d2 <= max_dist_squared);
        neighbors[kept] = {neighbor, d2};
        kept += keep ? 1 : 0;
    };
    bool still_in_range = true;
    for (int radius = 1; still_in_range; ++radius) {
        // The ring's 8 * radius pixels (plus one spare slot for the unconditional write).
        if (neighbors.size() < kept + static_cast<std::size_t>(8 * radius) + 1)
            neighbors.resize(2 * (kept + static_cast<std::size_t>(8 * radius) + 1));
        const std::size_t before = kept;
        // PCL's walk: top row rightwards, right column down, bottom row leftwards, left column
        // up.
        for (int x2 = x - radius; x2 <= x + radius; ++x2) visit(x2, y - radius);
        for (int y2 = y - radius + 1; y2 <= y + radius; ++y2) visit(x + radius, y2);
        for (int x2 = x + radius - 1; x2 >= x - radius; --x2) visit(x2, y + radius);
        for (int y2 = y + radius - 1; y2 > y - radius; --y2) visit(x - radius, y2);
        still_in_range = kept != before;
    }
    accumulate(neighbors.data(), kept, max_dist_reciprocal, average);
    Eigen::Vector3f normal;
    Eigen::Vector3f point_on_plane;
    if (average.samples > 10) {
        Eigen::Vector3f values;
        normal = detail::symmetric_eigen3f_column(average.covariance, values, 0);
        if (normal.dot((average.mean - image.sensor_position()).normalized()) < 0.0f)
            normal *= -1.0f;
        point_on_plane = (normal.dot(average.mean) - normal.dot(point)) * normal + point;
    } else {
        detail::LocalSurface s;
        if (!detail::surface_information(image, x, y, 2, point, 15, 1, s, scratch, sorted))
            return false;
        normal = s.normal_no_jumps;
        point_on_plane = (normal.dot(s.mean_no_jumps) - normal.dot(point)) * normal + point;
    }
    frame = detail::frame_from_z_and_y(normal, Eigen::Vector3f(0.0f, 1.0f, 0.0f), point_on_plane);
    return true;
}

/// std::lrint of a float that floor or ceil made integral: the conversion is exact, so a plain
/// conversion gives the same value without the libm call.
inline int integral_to_int(float v) { return static_cast<int>(static_cast<long>(v)); }

/// max(0, std::ceil(v)) and min(size - 1, std::floor(v)) as ints, the lower and upper cell of a
/// triangle's range over `size` cells. v is first clamped to [-1, size], which changes neither
/// result's cell range (an empty range stays empty); there a truncation, one up or down where
/// it lies below or above v, is exact (baseline x86-64 has no single ceil/floor instruction).
inline int first_cell(float v, int size) {
    v = std::min(std::max(v, -1.0f), static_cast<float>(size));
    const int t = static_cast<int>(v);
    return std::max(0, t + (static_cast<float>(t) < v ? 1 : 0));
}
inline int last_cell(float v, int size) {
    v = std::min(std::max(v, -1.0f), static_cast<float>(size));
    const int t = static_cast<int>(v);
    return std::min(size - 1, t - (static_cast<float>(t) > v ? 1 : 0));
}

/// One surface triangle of the patch search: anchor pixel (x, y) and which of its two
/// triangles ((x, y), (x + 1, y + 1) and (x, y + 1) or (x + 1, y)).
struct PatchTriangle {
    int x;
    int y;
    int triangle;
};

/// The search of pcl::RangeImage::getInterpolatedSurfaceProjection. PCL walks square rings
/// around the query's pixel and stops after the first ring (of radius >= 2) none of whose
/// triangles reaches into the patch's cube; every triangle of the rings before it whose cell
/// range is not empty is rasterised into the patch (the minimum height per cell). The ring walk
/// order matters only for the stopping ring, so here the square is processed row by row: each
/// pixel's tests are computed once (inside the cube's slab in z, beyond each of its four sides in
/// x and y, and its first and last cell in x and y), and a triangle's tests combine its corners'
/// (PCL's first cell of the smallest coordinate is the smallest first cell: first_cell is
/// monotonic), 16 anchors at a time.
class PatchSearch {
  public:
    /// Runs the search for the frame `pose` (query pixel (middle_x, middle_y)); `triangles`
    /// receives the triangles to rasterise.
    void run(const RangeImage& image, const Eigen::Affine3f& pose, int middle_x, int middle_y,
             float max_dist, float world2cell_factor, float world2cell_offset, int pixel_size) {
        image_ = &image;
        pose_ = &pose;
        mx_ = middle_x;
        my_ = middle_y;
        max_dist_ = max_dist;
        factor_ = world2cell_factor;
        offset_ = world2cell_offset;
        size_ = pixel_size;
        found_.clear();
        ring_reaches_.clear();
        // Start from the previous query's stopping ring (neighbouring queries are alike); only
        // the amount of work depends on it.
        int radius = std::max(2, last_radius_);
        rectangle(mx_ - radius, mx_ + radius, my_ - radius, my_ + radius);
        int stop = stopping_ring(radius);
        while (stop < 0) {
            const int grown = radius + std::max(2, radius / 4);
            rectangle(mx_ - grown, mx_ + grown, my_ - grown, my_ - radius - 1);
            rectangle(mx_ - grown, mx_ + grown, my_ + radius + 1, my_ + grown);
            rectangle(mx_ - grown, mx_ - radius - 1, my_ - radius, my_ + radius);
            rectangle(mx_ + radius + 1, mx_ + grown, my_ - radius, my_ + radius);
            radius = grown;
            stop = stopping_ring(radius);
        }
        last_radius_ = stop;
        // Triangles of the stopping ring and beyond are not PCL's (the stopping ring has none
        // that covers a cell: covering a cell centre implies reaching the cube).
        triangles.clear();
        for (const Found& f : found_)
            if (f.ring < stop) triangles.push_back(f.t);
    }

    /// The triangles to rasterise, in row-major order of their anchors.
    std::vector<PatchTriangle> triangles;

    /// Position of a triangle in PCL's ring walk (for the order-sensitive case).
    [[nodiscard]] static std::int64_t walk_order(const PatchTriangle& t, int middle_x,
                                                 int middle_y) {
        const int dx = t.x - middle_x;
        const int dy = t.y - middle_y;
        const int r = std::max(std::abs(dx), std::abs(dy));
        int i = 0;
        if (dy == -r)
            i = dx + r;
        else if (dx == r)
            i = 2 * r + dy + r;
        else if (dy == r)
            i = 4 * r + r - dx;
        else
            i = 6 * r + r - dy;
        return (static_cast<std::int64_t>(r) * 8 * (r + 1) + i) * 2 + t.triangle;
    }

  private:
    struct Found {
        PatchTriangle t;
        int ring;
    };

    /// A pixel's tests: bit kSlab when valid with |z| <= max_dist, kBelowX / kAboveX /
    /// kBelowY / kAboveY when x < -max_dist / x > max_dist / y < ... / y > ... (in the query's
    /// frame); first and last cell in x and y plus 1 (in [0, size + 1]).
    static constexpr std::uint8_t kSlab = 1;
    static constexpr std::uint8_t kBelowX = 2;
    static constexpr std::uint8_t kAboveX = 4;
    static constexpr std::uint8_t kBelowY = 8;
    static constexpr std::uint8_t kAboveY = 16;
    struct Row {
        std::vector<std::uint8_t> bits, first_x, last_x, first_y, last_y;
        void resize(std::size_t n) {
            for (auto* v : {&bits, &first_x, &last_x, &first_y, &last_y})
                if (v->size() < n) v->resize(n);
        }
    };

    /// Frame points of pixels x0..x0 + n - 1 of row y into px_, py_, pz_ (invalid pixels:
    /// x = y = 0, z = +inf).
    void frame_points(int y, int x0, int n) {
        const RangeImage& image = *image_;
        const auto& pts = image.points();
        float* px = px_.data();
        float* py = py_.data();
        float* pz = pz_.data();
        auto invalid = [&](int k) {
            px[k] = 0.0f;
            py[k] = 0.0f;
            pz[k] = kInf;
        };
        const bool row_inside = y >= 0 && y < image.height();
        // Pixels [begin, end) of the span lie in the image.
        const int begin = row_inside ? std::clamp(-x0, 0, n) : n;
        const int end = row_inside ? std::clamp(image.width() - x0, begin, n) : n;
        for (int k = 0; k < begin; ++k) invalid(k);
        int k = begin;
#if defined(__SSE2__)
        // Four pixels at a time, the same float operations as Eigen's Affine3f * Vector3f
        // (((l0 p0 + l1 p1) + l2 p2) + t per row): SSE2 has no fused multiply-add.
        const Eigen::Matrix4f& t = pose_->matrix();
        const std::size_t row_start = image.index(0, row_inside ? y : 0);
        const float* ranges = image.ranges().data() + row_start;
        const float* points = pts.empty() ? nullptr : pts[0].data() + 3 * row_start;
        const __m128i exponent = _mm_set1_epi32(0x7f800000);
        const __m128 inf = _mm_set1_ps(kInf);
        for (; k + 4 <= end; k += 4) {
            const int x = x0 + k;
            // Finite range: exponent bits not all set.
            const __m128 valid = _mm_castsi128_ps(_mm_xor_si128(
                _mm_cmpeq_epi32(
                    _mm_and_si128(_mm_loadu_si128(reinterpret_cast<const __m128i*>(ranges + x)),
                                  exponent),
                    exponent),
                _mm_set1_epi32(-1)));
            // Four packed xyz points to x, y and z vectors.
            const float* q = points + 3 * x;
            const __m128 v0 = _mm_loadu_ps(q);                                   // x0 y0 z0 x1
            const __m128 v1 = _mm_loadu_ps(q + 4);                               // y1 z1 x2 y2
            const __m128 v2 = _mm_loadu_ps(q + 8);                               // z2 x3 y3 z3
            const __m128 x_a = _mm_shuffle_ps(v0, v0, _MM_SHUFFLE(3, 0, 3, 0));  // x0 x1 x0 x1
            const __m128 x_b = _mm_shuffle_ps(v1, v2, _MM_SHUFFLE(1, 1, 2, 2));  // x2 x2 x3 x3
            const __m128 X = _mm_shuffle_ps(x_a, x_b, _MM_SHUFFLE(2, 0, 1, 0));
            const __m128 y_a = _mm_shuffle_ps(v0, v1, _MM_SHUFFLE(0, 0, 1, 1));  // y0 y0 y1 y1
            const __m128 y_b = _mm_shuffle_ps(v1, v2, _MM_SHUFFLE(2, 2, 3, 3));  // y2 y2 y3 y3
            const __m128 Y = _mm_shuffle_ps(y_a, y_b, _MM_SHUFFLE(2, 0, 2, 0));
            const __m128 z_a = _mm_shuffle_ps(v0, v1, _MM_SHUFFLE(1, 1, 2, 2));  // z0 z0 z1 z1
            const __m128 z_b = _mm_shuffle_ps(v2, v2, _MM_SHUFFLE(3, 3, 0, 0));  // z2 z2 z3 z3
            const __m128 Z = _mm_shuffle_ps(z_a, z_b, _MM_SHUFFLE(2, 0, 2, 0));
            auto row_of = [&](int r) {
                return _mm_add_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(_mm_set1_ps(t(r, 0)), X),
                                                        _mm_mul_ps(_mm_set1_ps(t(r, 1)), Y)),
                                             _mm_mul_ps(_mm_set1_ps(t(r, 2)), Z)),
                                  _mm_set1_ps(t(r, 3)));
            };
            _mm_storeu_ps(px + k, _mm_and_ps(valid, row_of(0)));
            _mm_storeu_ps(py + k, _mm_and_ps(valid, row_of(1)));
            _mm_storeu_ps(pz + k,
                          _mm_or_ps(_mm_and_ps(valid, row_of(2)), _mm_andnot_ps(valid, inf)));
        }
#endif
        for (; k < end; ++k) {
            const int x = x0 + k;
            if (std::isfinite(image.ranges()[image.index(x, y)])) {
                const Eigen::Vector3f p = *pose_ * pts[image.index(x, y)];
                px[k] = p[0];
                py[k] = p[1];
                pz[k] = p[2];
            } else {
                invalid(k);
            }
        }
        for (k = end; k < n; ++k) invalid(k);
    }

    /// Tests of pixels x0..x0 + n - 1 of row y into `row`.
    void fill_row(int y, int x0, int n, Row& row) {
        frame_points(y, x0, n);
        const float* px = px_.data();
        const float* py = py_.data();
        const float* pz = pz_.data();
        const float m = max_dist_;
        int k = 0;
#if defined(__SSE2__)
        const __m128 vm = _mm_set1_ps(m);
        const __m128 minus_m = _mm_set1_ps(-m);
        const __m128 abs_mask = _mm_castsi128_ps(_mm_set1_epi32(0x7fffffff));
        const __m128 f = _mm_set1_ps(factor_);
        const __m128 o = _mm_set1_ps(offset_);
        auto bit = [](__m128 mask, int value) {
            return _mm_and_si128(_mm_castps_si128(mask), _mm_set1_epi32(value));
        };
        auto store4 = [](std::uint8_t* out, __m128i v) {  // the low bytes of four ints
            v = _mm_packs_epi32(v, v);
            v = _mm_packus_epi16(v, v);
            const int word = _mm_cvtsi128_si32(v);
            std::memcpy(out, &word, 4);
        };
        for (; k + 4 <= n; k += 4) {
            const __m128 x = _mm_loadu_ps(px + k);
            const __m128 yv = _mm_loadu_ps(py + k);
            const __m128 z = _mm_loadu_ps(pz + k);
            const __m128i bits =
                _mm_or_si128(_mm_or_si128(bit(_mm_cmple_ps(_mm_and_ps(z, abs_mask), vm), kSlab),
                                          _mm_or_si128(bit(_mm_cmplt_ps(x, minus_m), kBelowX),
                                                       bit(_mm_cmpgt_ps(x, vm), kAboveX))),
                             _mm_or_si128(bit(_mm_cmplt_ps(yv, minus_m), kBelowY),
                                          bit(_mm_cmpgt_ps(yv, vm), kAboveY)));
            const __m128 cx = _mm_add_ps(_mm_mul_ps(f, x), o);
            const __m128 cy = _mm_add_ps(_mm_mul_ps(f, yv), o);
            const __m128i one = _mm_set1_epi32(1);
            store4(&row.bits[static_cast<std::size_t>(k)], bits);
            store4(&row.first_x[static_cast<std::size_t>(k)], _mm_add_epi32(first_cells(cx), one));
            store4(&row.last_x[static_cast<std::size_t>(k)], _mm_add_epi32(last_cells(cx), one));
            store4(&row.first_y[static_cast<std::size_t>(k)], _mm_add_epi32(first_cells(cy), one));
            store4(&row.last_y[static_cast<std::size_t>(k)], _mm_add_epi32(last_cells(cy), one));
        }
#endif
        for (; k < n; ++k) {
            const float x = px[k];
            const float yv = py[k];
            const auto i = static_cast<std::size_t>(k);
            row.bits[i] = static_cast<std::uint8_t>(
                (std::fabs(pz[k]) <= m ? kSlab : 0) | (x < -m ? kBelowX : 0) |
                (x > m ? kAboveX : 0) | (yv < -m ? kBelowY : 0) | (yv > m ? kAboveY : 0));
            const float cx = factor_ * x + offset_;
            const float cy = factor_ * yv + offset_;
            row.first_x[i] = static_cast<std::uint8_t>(first_cell(cx, size_) + 1);
            row.last_x[i] = static_cast<std::uint8_t>(last_cell(cx, size_) + 1);
            row.first_y[i] = static_cast<std::uint8_t>(first_cell(cy, size_) + 1);
            row.last_y[i] = static_cast<std::uint8_t>(last_cell(cy, size_) + 1);
        }
    }

    /// Tests the triangles anchored at [x0, x1] x [y0, y1] (an empty range does nothing).
    void rectangle(int x0, int x1, int y0, int y1) {
        if (x1 < x0 || y1 < y0) return;
        const int n = x1 - x0 + 1;
        const auto padded = static_cast<std::size_t>(n + 32);  // test_sixteen reads past n
        a_.resize(padded);
        b_.resize(padded);
        for (auto* v : {&px_, &py_, &pz_})
            if (v->size() < padded) v->resize(padded);
        if (reach_.size() < padded) {
            reach_.resize(padded);
            cover_.resize(padded);
        }
        const int needed = std::max({std::abs(x0 - mx_), std::abs(x1 - mx_), std::abs(y0 - my_),
                                     std::abs(y1 - my_)}) +
                           1;
        if (ring_reaches_.size() < static_cast<std::size_t>(needed))
            ring_reaches_.resize(static_cast<std::size_t>(needed), 0);
        fill_row(y0, x0, n + 1, a_);
        for (int y = y0; y <= y1; ++y) {
            fill_row(y + 1, x0, n + 1, b_);
            test_row(n);
            record_row(y, x0, n);
            std::swap(a_, b_);
        }
    }

    /// reach_[k] / cover_[k]: bit t set when triangle t of anchor k (row a_ = y, row b_ =
    /// y + 1) reaches the cube / covers a cell centre. Triangle 0 is (x, y), (x + 1, y + 1),
    /// (x, y + 1), triangle 1 (x, y), (x + 1, y + 1), (x + 1, y).
    void test_row(int n) {
        int k = 0;
#if defined(__SSE2__)
        for (; k + 16 <= n; k += 16) test_sixteen(k);
#endif
        for (; k < n; ++k) test_one(k);
    }

    void test_one(int k) {
        const auto i = static_cast<std::size_t>(k);
        const std::uint8_t both = a_.bits[i] & b_.bits[i + 1];
        std::uint8_t reach = 0;
        std::uint8_t cover = 0;
        for (int t = 0; t <= 1; ++t) {
            const Row& third_row = t == 0 ? b_ : a_;
            const std::size_t j = t == 0 ? i : i + 1;
            if ((both & third_row.bits[j]) != kSlab) continue;  // not in the slab, or outside
            reach |= static_cast<std::uint8_t>(1 << t);
            const int first_x = std::min({a_.first_x[i], b_.first_x[i + 1], third_row.first_x[j]});
            const int last_x = std::max({a_.last_x[i], b_.last_x[i + 1], third_row.last_x[j]});
            const int first_y = std::min({a_.first_y[i], b_.first_y[i + 1], third_row.first_y[j]});
            const int last_y = std::max({a_.last_y[i], b_.last_y[i + 1], third_row.last_y[j]});
            if (first_x <= last_x && first_y <= last_y) cover |= static_cast<std::uint8_t>(1 << t);
        }
        reach_[i] = reach;
        cover_[i] = cover;
    }

#if defined(__SSE2__)
    /// test_one for anchors k..k+15.
    void test_sixteen(int k) {
        const auto i = static_cast<std::size_t>(k);
        auto load = [](const std::vector<std::uint8_t>& v, std::size_t at) {
            return _mm_loadu_si128(reinterpret_cast<const __m128i*>(v.data() + at));
        };
        // a <= b for unsigned bytes.
        auto at_most = [](__m128i a, __m128i b) { return _mm_cmpeq_epi8(_mm_max_epu8(a, b), b); };
        const __m128i both = _mm_and_si128(load(a_.bits, i), load(b_.bits, i + 1));
        const __m128i first_x = _mm_min_epu8(load(a_.first_x, i), load(b_.first_x, i + 1));
        const __m128i last_x = _mm_max_epu8(load(a_.last_x, i), load(b_.last_x, i + 1));
        const __m128i first_y = _mm_min_epu8(load(a_.first_y, i), load(b_.first_y, i + 1));
        const __m128i last_y = _mm_max_epu8(load(a_.last_y, i), load(b_.last_y, i + 1));
        const __m128i slab = _mm_set1_epi8(static_cast<char>(kSlab));
        __m128i reach = _mm_setzero_si128();
        __m128i cover = _mm_setzero_si128();
        for (int t = 0; t <= 1; ++t) {
            const Row& third_row = t == 0 ? b_ : a_;
            const std::size_t j = t == 0 ? i : i + 1;
            const __m128i reaches =
                _mm_cmpeq_epi8(_mm_and_si128(both, load(third_row.bits, j)), slab);
            const __m128i covers = _mm_and_si128(
                _mm_and_si128(at_most(_mm_min_epu8(first_x, load(third_row.first_x, j)),
                                      _mm_max_epu8(last_x, load(third_row.last_x, j))),
                              at_most(_mm_min_epu8(first_y, load(third_row.first_y, j)),
                                      _mm_max_epu8(last_y, load(third_row.last_y, j)))),
                reaches);
            const __m128i bit = _mm_set1_epi8(static_cast<char>(1 << t));
            reach = _mm_or_si128(reach, _mm_and_si128(reaches, bit));
            cover = _mm_or_si128(cover, _mm_and_si128(covers, bit));
        }
        _mm_storeu_si128(reinterpret_cast<__m128i*>(reach_.data() + i), reach);
        _mm_storeu_si128(reinterpret_cast<__m128i*>(cover_.data() + i), cover);
    }

    /// first_cell of four values (the same float operations: std::min(a, b) is
    /// _mm_min_ps(b, a), std::max(a, b) is _mm_max_ps(b, a)).
    [[nodiscard]] __m128i first_cells(__m128 v) const {
        v = _mm_min_ps(_mm_set1_ps(static_cast<float>(size_)), _mm_max_ps(_mm_set1_ps(-1.0f), v));
        const __m128i t = _mm_cvttps_epi32(v);
        // t + (t < v), then max(0, .).
        const __m128i up = _mm_sub_epi32(t, _mm_castps_si128(_mm_cmplt_ps(_mm_cvtepi32_ps(t), v)));
        return _mm_andnot_si128(_mm_cmplt_epi32(up, _mm_setzero_si128()), up);
    }

    /// last_cell of four values.
    [[nodiscard]] __m128i last_cells(__m128 v) const {
        v = _mm_min_ps(_mm_set1_ps(static_cast<float>(size_)), _mm_max_ps(_mm_set1_ps(-1.0f), v));
        const __m128i t = _mm_cvttps_epi32(v);
        // t - (t > v), then min(size - 1, .).
        const __m128i down =
            _mm_add_epi32(t, _mm_castps_si128(_mm_cmpgt_ps(_mm_cvtepi32_ps(t), v)));
        const __m128i top = _mm_set1_epi32(size_ - 1);
        const __m128i above = _mm_cmpgt_epi32(down, top);
        return _mm_or_si128(_mm_and_si128(above, top), _mm_andnot_si128(above, down));
    }
#endif

    /// Marks the rings the row's triangles reach and keeps those that cover a cell.
    void record_row(int y, int x0, int n) {
        const int dy = std::abs(y - my_);
        const std::uint8_t* reach = reach_.data();
        const std::uint8_t* cover = cover_.data();
        // Anchors with |dx| <= |dy| lie on ring |dy|, the others on ring |dx|.
        const int inner_begin = std::clamp(mx_ - dy - x0, 0, n);
        const int inner_end = std::clamp(mx_ + dy + 1 - x0, 0, n);
        std::uint8_t inner = 0;
        for (int k = inner_begin; k < inner_end; ++k) inner |= reach[k];
        if (inner != 0) ring_reaches_[static_cast<std::size_t>(dy)] = 1;
        for (int k = 0; k < inner_begin; ++k)
            ring_reaches_[static_cast<std::size_t>(mx_ - x0 - k)] |=
                static_cast<std::uint8_t>(reach[k] != 0);
        for (int k = inner_end; k < n; ++k)
            ring_reaches_[static_cast<std::size_t>(x0 + k - mx_)] |=
                static_cast<std::uint8_t>(reach[k] != 0);
        for (int k = 0; k < n; ++k) {
            if (cover[k] == 0) [[likely]]
                continue;
            const int x = x0 + k;
            const int ring = std::max(dy, std::abs(x - mx_));
            for (int t = 0; t <= 1; ++t)
                if ((cover[k] >> t) & 1) found_.push_back({{x, y, t}, ring});
        }
    }

    /// PCL's stopping ring (the first of radius >= 2 that no triangle reaches), or -1 when it
    /// lies beyond `radius`.
    [[nodiscard]] int stopping_ring(int radius) const {
        for (int r = 2; r <= radius; ++r)
            if (ring_reaches_[static_cast<std::size_t>(r)] == 0) return r;
        return -1;
    }

    const RangeImage* image_ = nullptr;
    const Eigen::Affine3f* pose_ = nullptr;
    int mx_ = 0;
    int my_ = 0;
    float max_dist_ = 0.0f;
    float factor_ = 0.0f;
    float offset_ = 0.0f;
    int size_ = 0;
    int last_radius_ = 2;
    std::vector<float> px_, py_, pz_;
    Row a_, b_;
    std::vector<std::uint8_t> reach_, cover_;
    std::vector<std::uint8_t> ring_reaches_;
    std::vector<Found> found_;
};

/// Rasterises one triangle (PCL's barycentric test of each cell centre, then the interpolated
/// height, the smallest per cell). Returns true when it wrote a zero height (whose sign can
/// depend on the order of equal heights).
bool rasterise(const Eigen::Vector3f& p1, const Eigen::Vector3f& p2, const Eigen::Vector3f& p3,
               float world2cell_factor, float world2cell_offset, int pixel_size,
               std::vector<float>& patch) {
    const float c1x = world2cell_factor * p1[0] + world2cell_offset;
    const float c1y = world2cell_factor * p1[1] + world2cell_offset;
    const float c1z = p1[2];
    const float c2x = world2cell_factor * p2[0] + world2cell_offset;
    const float c2y = world2cell_factor * p2[1] + world2cell_offset;
    const float c2z = p2[2];
    const float c3x = world2cell_factor * p3[0] + world2cell_offset;
    const float c3y = world2cell_factor * p3[1] + world2cell_offset;
    const float c3z = p3[2];
    const int min_cx = first_cell(std::min(c1x, std::min(c2x, c3x)), pixel_size);
    const int max_cx = last_cell(std::max(c1x, std::max(c2x, c3x)), pixel_size);
    const int min_cy = first_cell(std::min(c1y, std::min(c2y, c3y)), pixel_size);
    const int max_cy = last_cell(std::max(c1y, std::max(c2y, c3y)), pixel_size);
    const Eigen::Vector2f cell1(c1x, c1y);
    const Eigen::Vector2f cell2(c2x, c2y);
    const Eigen::Vector2f cell3(c3x, c3y);
    const Eigen::Vector2f v0 = cell3 - cell1;
    const Eigen::Vector2f v1 = cell2 - cell1;
    const float dot00 = v0.dot(v0);
    const float dot01 = v0.dot(v1);
    const float dot11 = v1.dot(v1);
    const float inv_denom = 1.0f / (dot00 * dot11 - dot01 * dot01);
    bool zero = false;
    for (int cx = min_cx; cx <= max_cx; ++cx) {
        for (int cy = min_cy; cy <= max_cy; ++cy) {
            const Eigen::Vector2f current(static_cast<float>(cx), static_cast<float>(cy));
            const Eigen::Vector2f v2 = current - cell1;
            const float dot02 = v0.dot(v2);
            const float dot12 = v1.dot(v2);
            const float u = (dot11 * dot02 - dot01 * dot12) * inv_denom;
            const float v = (dot00 * dot12 - dot01 * dot02) * inv_denom;
            // PCL compares in double.
            const bool inside = (static_cast<double>(u) > -0.01) &&
                                (static_cast<double>(v) >= -0.01) &&
                                (static_cast<double>(u + v) <= 1.01);
            if (!inside) continue;
            const float value = c1z + u * (c3z - c1z) + v * (c2z - c1z);
            zero |= value == 0.0f;
            float& cell = patch[static_cast<std::size_t>(cy * pixel_size + cx)];
            cell = std::isinf(cell) ? value : std::min(cell, value);
        }
    }
    return zero;
}

/// pcl::RangeImage::getInterpolatedSurfaceProjection: heights (z in `pose`'s frame) of the
/// image's surface on a pixel_size^2 grid of side world_size; -inf unknown, +inf background.
std::vector<float> surface_patch(const RangeImage& image, const Eigen::Affine3f& pose,
                                 int pixel_size, float world_size, PatchSearch& search) {
    const float max_dist = 0.5f * world_size;
    const float cell_size = world_size / static_cast<float>(pixel_size);
    const float world2cell_factor = 1.0f / cell_size;
    const float world2cell_offset = 0.5f * static_cast<float>(pixel_size) - 0.5f;
    const float cell2world_factor = cell_size;
    const float cell2world_offset = -max_dist + 0.5f * cell_size;
    const Eigen::Affine3f inverse_pose = pose.inverse(Eigen::Isometry);
    std::vector<float> patch(static_cast<std::size_t>(pixel_size * pixel_size), -kInf);

    int middle_x = 0;
    int middle_y = 0;
    float r = 0.0f;
    image.project(inverse_pose.translation(), middle_x, middle_y, r);
    search.run(image, pose, middle_x, middle_y, max_dist, world2cell_factor, world2cell_offset,
               pixel_size);
    const auto& pts = image.points();
    auto corners = [&](const PatchTriangle& t, Eigen::Vector3f& p1, Eigen::Vector3f& p2,
                       Eigen::Vector3f& p3) {
        p1 = pose * pts[image.index(t.x, t.y)];
        p2 = pose * pts[image.index(t.x + 1, t.y + 1)];
        p3 = t.triangle == 0 ? pose * pts[image.index(t.x, t.y + 1)]
                             : pose * pts[image.index(t.x + 1, t.y)];
    };
    bool zero = false;
    for (const PatchTriangle& t : search.triangles) {
        Eigen::Vector3f p1, p2, p3;
        corners(t, p1, p2, p3);
        zero |= rasterise(p1, p2, p3, world2cell_factor, world2cell_offset, pixel_size, patch);
    }
    if (zero) {
        // Equal heights are interchangeable except +0 and -0: redo in PCL's ring order.
        std::sort(search.triangles.begin(), search.triangles.end(),
                  [&](const PatchTriangle& a, const PatchTriangle& b) {
                      return PatchSearch::walk_order(a, middle_x, middle_y) <
                             PatchSearch::walk_order(b, middle_x, middle_y);
                  });
        std::fill(patch.begin(), patch.end(), -kInf);
        for (const PatchTriangle& t : search.triangles) {
            Eigen::Vector3f p1, p2, p3;
            corners(t, p1, p2, p3);
            rasterise(p1, p2, p3, world2cell_factor, world2cell_offset, pixel_size, patch);
        }
    }
    // Unknown cells next to known ones whose continuation lies in front of the image surface
    // are background (+inf), and so are their unknown neighbours (in PCL's order).
    for (int cy = 0; cy < pixel_size; ++cy) {
        for (int cx = 0; cx < pixel_size; ++cx) {
            float& value = patch[static_cast<std::size_t>(cy * pixel_size + cx)];
            if (!std::isinf(value)) continue;
            bool background = false;
            for (int y2 = cy - 1; y2 <= cy + 1 && !background; ++y2) {
                for (int x2 = cx - 1; x2 <= cx + 1; ++x2) {
                    if (x2 < 0 || x2 >= pixel_size || y2 < 0 || y2 >= pixel_size ||
                        (x2 == cx && y2 == cy))
                        continue;
                    const float neighbor = patch[static_cast<std::size_t>(y2 * pixel_size + x2)];
                    if (!std::isfinite(neighbor)) continue;
                    const float pos_x = static_cast<float>(cx) + 0.6f * static_cast<float>(cx - x2);
                    const float pos_y = static_cast<float>(cy) + 0.6f * static_cast<float>(cy - y2);
                    Eigen::Vector3f fake(cell2world_factor * pos_x + cell2world_offset,
                                         cell2world_factor * pos_y + cell2world_offset, neighbor);
                    fake = inverse_pose * fake;
                    if (image.range_difference(fake) > max_dist) {
                        value = kInf;
                        background = true;
                        break;
                    }
                }
            }
            if (!background) continue;
            for (int y2 = cy - 1; y2 <= cy + 1; ++y2) {
                for (int x2 = cx - 1; x2 <= cx + 1; ++x2) {
                    if (x2 < 0 || x2 >= pixel_size || y2 < 0 || y2 >= pixel_size ||
                        (x2 == cx && y2 == cy))
                        continue;
                    float& n = patch[static_cast<std::size_t>(y2 * pixel_size + x2)];
                    if (std::isinf(n) && n < 0) n = kInf;
                }
            }
        }
    }
    return patch;
}

/// pcl::Narf::getBlurredSurfacePatch: nearest-neighbour upsampling to new_size^2 (infinite
/// cells at half the world size) and a box blur of radius `blur` through an integral image.
std::vector<float> blurred_patch(const std::vector<float>& patch, int old_size, int new_size,
                                 int blur, float world_size) {
    const float new_to_old = static_cast<float>(old_size) / static_cast<float>(new_size);
    std::vector<float> integral(static_cast<std::size_t>(new_size * new_size));
    auto at = [&](int x, int y) -> float& {
        return integral[static_cast<std::size_t>(y * new_size + x)];
    };
    for (int y = 0; y < new_size; ++y) {
        for (int x = 0; x < new_size; ++x) {
            const int ox = integral_to_int(std::floor(new_to_old * static_cast<float>(x)));
            const int oy = integral_to_int(std::floor(new_to_old * static_cast<float>(y)));
            float v = patch[static_cast<std::size_t>(oy * old_size + ox)];
            if (std::isinf(v)) v = 0.5f * world_size;
            float left = 0;
            float top_left = 0;
            float top = 0;
            if (x > 0) {
                left = at(x - 1, y);
                if (y > 0) top_left = at(x - 1, y - 1);
            }
            if (y > 0) top = at(x, y - 1);
            v += left + top - top_left;
            at(x, y) = v;
        }
    }
    std::vector<float> out(integral.size());
    for (int y = 0; y < new_size; ++y) {
        for (int x = 0; x < new_size; ++x) {
            const int top = std::max(-1, y - blur - 1);
            const int right = std::min(new_size - 1, x + blur);
            const int bottom = std::min(new_size - 1, y + blur);
            const int left = std::max(-1, x - blur - 1);
            const int count = (right - left) * (bottom - top);
            const float normalization = 1.0f / static_cast<float>(count);
            float tl = 0;
            float tr = 0;
            const float br = at(right, bottom);
            float bl = 0;
            if (left >= 0) {
                bl = at(left, bottom);
                if (top >= 0) tl = at(left, top);
            }
            if (top >= 0) tr = at(right, top);
            out[static_cast<std::size_t>(y * new_size + x)] = normalization * (br + tl - bl - tr);
        }
    }
    return out;
}

/// pcl::Narf::extractDescriptor on a (blurred) patch of `size`^2 cells.
void star_descriptor(const std::vector<float>& patch, int size, float world_size, float rotation,
                     float* out) {
    constexpr float kFirstWeight = 2.0f;  // the last beam point weighs 1
    const int beam_points =
        static_cast<int>(std::lrint(std::ceil(0.5f * static_cast<float>(size))));
    const float weight_factor = -2.0f * (kFirstWeight - 1.0f) /
                                ((kFirstWeight + 1.0f) * static_cast<float>(beam_points - 1));
    const float weight_offset = 2.0f * kFirstWeight / (kFirstWeight + 1.0f);
    const float angle_step = range_image_deg2rad(360.0f) / static_cast<float>(kNarfDescriptorSize);
    const float cell_size = world_size / static_cast<float>(size);
    const float cell_factor = 1.0f / cell_size;
    const float cell_offset = 0.5f * (world_size - cell_size);
    const float max_dist = 0.5f * world_size;
    const float beam_factor = (max_dist - 0.5f * cell_size) / static_cast<float>(beam_points);
    std::array<float, 64> beam{};
    for (int d = 0; d < kNarfDescriptorSize; ++d) {
        const float angle = static_cast<float>(d) * angle_step + rotation;
        const float fx = std::sin(angle) * beam_factor;
        const float fy = -std::cos(angle) * beam_factor;
        for (int b = 0; b <= beam_points; ++b) {
            const float bx = fx * static_cast<float>(b);
            const float by = fy * static_cast<float>(b);
            const int cx = detail::round_half_even(cell_factor * (bx + cell_offset));
            const int cy = detail::round_half_even(cell_factor * (by + cell_offset));
            float v = patch[static_cast<std::size_t>(cy * size + cx)];
            if (!std::isfinite(v)) v = v > 0.0f ? max_dist : -kInf;
            beam[static_cast<std::size_t>(b)] = v;
        }
        float cell = 0.0f;
        for (int b = 0; b < beam_points; ++b) {
            const float weight = weight_factor * static_cast<float>(b) + weight_offset;
            const float diff =
                beam[static_cast<std::size_t>(b + 1)] - beam[static_cast<std::size_t>(b)];
            cell += weight * diff;
        }
        out[d] = std::atan2(cell, max_dist) / range_image_deg2rad(180.0f);  // in [-0.5, 0.5]
    }
}

/// The weights of pcl::Narf::getRotations: (1 - |angle_s - angle_d| / pi)^2 for candidate
/// orientation s and descriptor cell d (the same float expressions, computed once).
struct RotationWeights {
    static constexpr int kSteps = std::max(kNarfDescriptorSize, 36);
    std::array<float, static_cast<std::size_t>(kSteps* kNarfDescriptorSize)> w{};
    std::array<float, static_cast<std::size_t>(kSteps)> angle{};
    RotationWeights() {
        const float step1 = range_image_deg2rad(360.0f) / static_cast<float>(kSteps);
        const float step2 = range_image_deg2rad(360.0f) / static_cast<float>(kNarfDescriptorSize);
        for (int s = 0; s < kSteps; ++s) {
            angle[static_cast<std::size_t>(s)] = static_cast<float>(s) * step1;
            for (int d = 0; d < kNarfDescriptorSize; ++d) {
                const float angle2 = static_cast<float>(d) * step2;
                w[static_cast<std::size_t>(s * kNarfDescriptorSize + d)] = std::pow(
                    1.0f -
                        std::fabs(detail::norm_angle(angle[static_cast<std::size_t>(s)] - angle2)) /
                            range_image_deg2rad(180.0f),
                    2.0f);
            }
        }
    }
};

const RotationWeights& rotation_weights() {
    static const RotationWeights weights;
    return weights;
}

/// pcl::Narf::getRotations: dominant orientations of a descriptor, strongest first. PCL keeps
/// the candidates in a std::multimap by score (equal scores in insertion order); `scored` is
/// the same sequence as a stably sorted vector.
void dominant_rotations(const float* descriptor, std::vector<float>& rotations,
                        std::vector<float>& strengths,
                        std::vector<std::pair<float, float>>& scored) {
    const RotationWeights& table = rotation_weights();
    const float min_angle_between = range_image_deg2rad(70.0f);
    const float normalization = 1.0f / static_cast<float>(kNarfDescriptorSize);
    scored.clear();
    for (int s = 0; s < RotationWeights::kSteps; ++s) {
        const float* w = &table.w[static_cast<std::size_t>(s * kNarfDescriptorSize)];
        float score = 0.0f;
        for (int d = 0; d < kNarfDescriptorSize; ++d) score += descriptor[d] * w[d];
        score = normalization * score + 0.5f;
        scored.emplace_back(score, table.angle[static_cast<std::size_t>(s)]);
    }
    std::stable_sort(scored.begin(), scored.end(),
                     [](const std::pair<float, float>& a, const std::pair<float, float>& b) {
                         return a.first < b.first;
                     });
    const float min_score = scored.front().first;
    const float max_score = scored.back().first;
    const float threshold = max_score - 0.2f * (max_score - min_score);
    // multimap::erase(begin, upper_bound(threshold)): every score <= threshold goes.
    const auto kept =
        std::upper_bound(scored.begin(), scored.end(), threshold,
                         [](float t, const std::pair<float, float>& e) { return t < e.first; });
    scored.erase(scored.begin(), kept);
    while (!scored.empty()) {
        const std::pair<float, float> best = scored.back();  // the last of the highest scores
        scored.pop_back();
        rotations.push_back(best.second);
        strengths.push_back(best.first);
        // PCL compares the signed normalised difference (not its magnitude).
        std::erase_if(scored, [&](const std::pair<float, float>& e) {
            return detail::norm_angle(e.second - best.second) < min_angle_between;
        });
    }
}

struct Feature {
    std::array<float, kNarfDescriptorSize> values;
    std::array<float, 6> pose;
};

std::array<float, 6> narf36_pose(const Eigen::Affine3f& transformation) {
    const Eigen::Affine3f t = transformation.inverse();
    return {t(0, 3),
            t(1, 3),
            t(2, 3),
            std::atan2(t(2, 1), t(2, 2)),
            static_cast<float>(std::asin(static_cast<double>(-t(2, 0)))),
            std::atan2(t(1, 0), t(0, 0))};
}

/// Per-thread buffers reused from query to query.
struct Workspace {
    std::vector<detail::NeighborDistance> scratch;
    std::vector<detail::NeighborDistance> sorted;
    PatchSearch patch_search;
    std::vector<FrameNeighbor> frame_neighbors;
    std::vector<float> rotations;
    std::vector<float> strengths;
    std::vector<std::pair<float, float>> scored;
};

/// All features PCL's extractFromRangeImageAndAddToList makes at pixel (x, y).
void features_at(const RangeImage& image, int x, int y, const NarfDescriptorParams& params,
                 std::vector<Feature>& out, Workspace& ws) {
    if (!image.is_valid(x, y)) return;
    const Eigen::Vector3f position =
        image.unproject(static_cast<float>(x), static_cast<float>(y), image.range(x, y));
    Eigen::Affine3f frame;
    if (!upright_frame(image, position, 0.5f * params.support_size, frame, ws.scratch, ws.sorted,
                       ws.frame_neighbors))
        return;
    const std::vector<float> patch =
        surface_patch(image, frame, kPatchPixels, params.support_size, ws.patch_search);
    const int size = 2 * kPatchPixels;
    const std::vector<float> blurred =
        blurred_patch(patch, kPatchPixels, size, 1, params.support_size);
    Feature f{};
    star_descriptor(blurred, size, params.support_size, 0.0f, f.values.data());
    if (!params.rotation_invariant) {
        f.pose = narf36_pose(frame);
        out.push_back(f);
        return;
    }
    std::vector<float>& rotations = ws.rotations;
    rotations.clear();
    ws.strengths.clear();
    dominant_rotations(f.values.data(), rotations, ws.strengths, ws.scored);
    for (float rotation : rotations) {
        Feature g{};
        const Eigen::Affine3f rotated =
            Eigen::AngleAxisf(-rotation, Eigen::Vector3f(0.0f, 0.0f, 1.0f)) * frame;
        star_descriptor(blurred, size, params.support_size, rotation, g.values.data());
        g.pose = narf36_pose(rotated);
        out.push_back(g);
        if (!params.all_rotations) break;
    }
}

}  // namespace

NarfDescriptorResult compute_narf_descriptors(const RangeImage& image,
                                              const NarfDescriptorParams& params,
                                              std::span<const int> queries) {
    if (!(params.support_size > 0.0f && std::isfinite(params.support_size)))
        throw InvalidArgument("NARF descriptor: support_size must be finite and > 0, got " +
                              std::to_string(params.support_size));
    for (int q : queries)
        if (q < 0 || static_cast<std::size_t>(q) >= image.size())
            throw InvalidArgument("NARF descriptor: query pixel " + std::to_string(q) +
                                  " is outside the " + std::to_string(image.width()) + " x " +
                                  std::to_string(image.height()) + " image");
    const bool all_pixels = queries.empty();
    const std::size_t n = all_pixels ? image.size() : queries.size();
    std::vector<std::vector<Feature>> per_query(n);
    parallel_for(0, static_cast<int64_t>(n),
                 [&](int64_t k) {
                     thread_local Workspace workspace;
                     const int pixel =
                         all_pixels ? static_cast<int>(k) : queries[static_cast<std::size_t>(k)];
                     const int y = pixel / image.width();
                     const int x = pixel - y * image.width();
                     features_at(image, x, y, params, per_query[static_cast<std::size_t>(k)],
                                 workspace);
                 },
                 {.threads = params.threads, .grain = 16});

    NarfDescriptorResult out;
    const bool one_per_query = !(params.rotation_invariant && params.all_rotations);
    std::size_t rows = 0;
    for (const auto& f : per_query) rows += one_per_query ? 1 : f.size();
    out.descriptors = Descriptors("narf", kNarfDescriptorSize, rows);
    out.query.reserve(rows);
    out.poses.reserve(rows);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    std::size_t row = 0;
    for (std::size_t k = 0; k < n; ++k) {
        const int q = static_cast<int>(k);  // the pixel itself when all pixels are described
        const auto& f = per_query[k];
        if (one_per_query && f.empty()) {
            out.descriptors.set_invalid(row++);
            out.query.push_back(q);
            out.poses.push_back({nan, nan, nan, nan, nan, nan});
            continue;
        }
        const std::size_t count = one_per_query ? 1 : f.size();
        for (std::size_t i = 0; i < count; ++i) {
            std::copy(f[i].values.begin(), f[i].values.end(), out.descriptors.row(row).begin());
            out.query.push_back(q);
            out.poses.push_back(f[i].pose);
            ++row;
        }
    }
    out.invalid = out.descriptors.count_invalid();
    return out;
}

}  // namespace pointkit
