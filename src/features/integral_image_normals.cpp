// SPDX-License-Identifier: BSD-3-Clause
// Integral-image normals (Holzer et al., IROS 2012) with pcl::IntegralImageNormalEstimation's
// conventions: depth-change map, chamfer distance map, window side min(distance, smoothing size),
// the four estimation methods and the two border policies.
#include "pointkit/features/integral_image_normals.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "core/detail/symmetric_eigen3.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"

namespace pointkit {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
/// Chamfer weights of the distance transform (PCL's 3x3 mask: 1 across an edge, 1.4 diagonally).
constexpr float kStraightStep = 1.0f;
constexpr float kDiagonalStep = 1.4f;
/// A window must be wider than this [pixels] to give a normal (PCL's rule).
constexpr float kMinWindow = 2.0f;
/// Depth-dependent smoothing adds z / kDepthSmoothingDivisor pixels (z in metres; PCL's rule).
constexpr float kDepthSmoothingDivisor = 10.0f;
/// Rows handed to a thread at a time (a row of a VGA image is 640 windows).
constexpr int64_t kRowGrain = 4;
/// Doubles per column block in the vertical pass of the integral image.
constexpr int64_t kColumnBlock = 1024;

/// Summed-area table of `channels` doubles per pixel: entry (r, c) of the (h + 1) x (w + 1) table
/// holds the sum over rows < r and columns < c (Crow, SIGGRAPH 1984), so any axis-aligned
/// rectangle sums in four look-ups.
class IntegralImage {
  public:
    IntegralImage(int width, int height, int channels)
        : width_(width),
          height_(height),
          channels_(channels),
          stride_(static_cast<std::size_t>(width + 1) * static_cast<std::size_t>(channels)),
          data_(stride_ * static_cast<std::size_t>(height + 1), 0.0) {}

    /// The `channels` values of pixel (row, col), to be filled before accumulate().
    double* pixel(int row, int col) {
        return data_.data() + static_cast<std::size_t>(row + 1) * stride_ +
               static_cast<std::size_t>(col + 1) * static_cast<std::size_t>(channels_);
    }

    /// Prefix sums along each row (rows in parallel), then down each column (column blocks in
    /// parallel): the same additions in the same order for any thread count.
    void accumulate_row(int row) {
        double* r = data_.data() + static_cast<std::size_t>(row + 1) * stride_;
        const auto c = static_cast<std::size_t>(channels_);
        for (std::size_t i = 2 * c; i < stride_; ++i) r[i] += r[i - c];
    }
    void accumulate_columns(int threads) {
        const auto blocks = static_cast<int64_t>((stride_ + kColumnBlock - 1) / kColumnBlock);
        parallel_for(0, blocks,
                     [&](int64_t b) {
                         const std::size_t begin = static_cast<std::size_t>(b) * kColumnBlock;
                         const std::size_t end = std::min(stride_, begin + kColumnBlock);
                         for (int row = 2; row <= height_; ++row) {
                             double* cur = data_.data() + static_cast<std::size_t>(row) * stride_;
                             const double* prev = cur - stride_;
                             for (std::size_t i = begin; i < end; ++i) cur[i] += prev[i];
                         }
                     },
                     {.threads = threads, .grain = 1});
    }

    /// Adds the sums over columns [x0, x1) and rows [y0, y1) to out[0..channels). The rectangle
    /// is clipped to the image (PCL would read outside its table).
    void add_sum(int x0, int y0, int x1, int y1, double* out) const {
        x0 = std::clamp(x0, 0, width_);
        x1 = std::clamp(x1, 0, width_);
        y0 = std::clamp(y0, 0, height_);
        y1 = std::clamp(y1, 0, height_);
        if (x0 >= x1 || y0 >= y1) return;
        const auto c = static_cast<std::size_t>(channels_);
        const double* ul = data_.data() + static_cast<std::size_t>(y0) * stride_ +
                           static_cast<std::size_t>(x0) * c;
        const double* ur = ul + static_cast<std::size_t>(x1 - x0) * c;
        const double* ll = ul + static_cast<std::size_t>(y1 - y0) * stride_;
        const double* lr = ll + static_cast<std::size_t>(x1 - x0) * c;
        for (std::size_t k = 0; k < c; ++k) out[k] += lr[k] + ul[k] - ur[k] - ll[k];
    }

  private:
    int width_;
    int height_;
    int channels_;
    std::size_t stride_;
    std::vector<double> data_;
};

/// Fills an integral image with fill(row, col, double* values) per pixel and accumulates it.
template <typename Fill>
IntegralImage build_integral(int width, int height, int channels, int threads, const Fill& fill) {
    IntegralImage image(width, height, channels);
    parallel_for(0, height,
                 [&](int64_t r) {
                     const int row = static_cast<int>(r);
                     for (int col = 0; col < width; ++col) fill(row, col, image.pixel(row, col));
                     image.accumulate_row(row);
                 },
                 {.threads = threads, .grain = kRowGrain});
    image.accumulate_columns(threads);
    return image;
}

/// PCL's sumArea: calls f(x0, y0, x1, y1) for the parts of the window [sx, ex) x [sy, ey)
/// reflected into the image. Reproduced branch for branch for parity, including its quirks: a
/// window that passes the right or bottom border drops the last column or row, and one that
/// passes two opposite borders is not handled (the clipping of add_sum keeps that in bounds).
template <typename F>
void mirrored_sum(int sx, int sy, int ex, int ey, int w, int h, const F& f) {
    const int rx = w - (ex - (w - 1));  // first column of the right reflection
    const int ry = h - (ey - (h - 1));  // first row of the bottom reflection
    if (sx < 0) {
        if (sy < 0) {
            f(0, 0, ex, ey);
            f(0, 0, -sx, -sy);
            f(0, 0, -sx, ey);
            f(0, 0, ex, -sy);
        } else if (ey >= h) {
            f(0, sy, ex, h - 1);
            f(0, sy, -sx, h - 1);
            f(0, ry, ex, h - 1);
            f(0, ry, -sx, h - 1);
        } else {
            f(0, sy, ex, ey);
            f(0, sy, -sx, ey);
        }
    } else if (sy < 0) {
        if (ex >= w) {
            f(sx, 0, w - 1, ey);
            f(sx, 0, w - 1, -sy);
            f(rx, 0, w - 1, ey);
            f(rx, 0, w - 1, -sy);
        } else {
            f(sx, 0, ex, ey);
            f(sx, 0, ex, -sy);
        }
    } else if (ex >= w) {
        if (ey >= h) {
            f(sx, sy, w - 1, h - 1);
            f(sx, ry, w - 1, h - 1);
            f(rx, sy, w - 1, h - 1);
            f(rx, ry, w - 1, h - 1);
        } else {
            f(sx, sy, w - 1, ey);
            f(rx, sy, w - 1, ey);
        }
    } else if (ey >= h) {
        f(sx, sy, ex, h - 1);
        f(sx, ry, ex, h - 1);
    } else {
        f(sx, sy, ex, ey);
    }
}

void validate(const PointCloud& cloud, const IntegralImageNormalParams& p) {
    const std::string fn = "compute_integral_image_normals: ";
    if (!cloud.is_organized()) {
        throw InvalidArgument(fn + "the cloud is not organized (width " +
                              std::to_string(cloud.width) + ", height " +
                              std::to_string(cloud.height) + ")");
    }
    if (static_cast<std::size_t>(cloud.width) * cloud.height != cloud.size()) {
        throw InvalidArgument(fn + "width * height = " + std::to_string(cloud.width) + " * " +
                              std::to_string(cloud.height) + " but the cloud has " +
                              std::to_string(cloud.size()) + " points");
    }
    if (!(p.smoothing_size > 0.0f && std::isfinite(p.smoothing_size))) {
        throw InvalidArgument(fn + "smoothing_size must be finite and > 0, got " +
                              std::to_string(p.smoothing_size));
    }
    if (!(p.max_depth_change_factor > 0.0f && std::isfinite(p.max_depth_change_factor))) {
        throw InvalidArgument(fn + "max_depth_change_factor must be finite and > 0, got " +
                              std::to_string(p.max_depth_change_factor));
    }
    const auto m = static_cast<int>(p.method);
    if (m < 0 || m > static_cast<int>(IntegralNormalMethod::kSimple3dGradient)) {
        throw InvalidArgument(fn + "unknown method " + std::to_string(m));
    }
    const auto b = static_cast<int>(p.border);
    if (b < 0 || b > static_cast<int>(IntegralBorderPolicy::kMirror)) {
        throw InvalidArgument(fn + "unknown border policy " + std::to_string(b));
    }
    if (p.method == IntegralNormalMethod::kSimple3dGradient &&
        p.border == IntegralBorderPolicy::kMirror) {
        throw InvalidArgument(fn +
                              "method kSimple3dGradient does not support the mirror border "
                              "policy (as PCL)");
    }
    if (p.viewpoint && !is_finite(*p.viewpoint)) {
        throw InvalidArgument(fn + "viewpoint must be finite");
    }
}

/// Pixels at a depth discontinuity (0) or not (1), exactly PCL's depth-change map: the pair
/// (p, right neighbour) and the pair (p, lower neighbour) are checked for every p outside the
/// last row and the last column, with the threshold of p, and a failing pair marks both pixels.
/// Computed per pixel (each pixel looks at the pairs it belongs to) so rows run in parallel.
std::vector<uint8_t> depth_change_map(const PointCloud& cloud, float factor, int threads) {
    const int w = static_cast<int>(cloud.width);
    const int h = static_cast<int>(cloud.height);
    const auto z = [&](int r, int c) {
        return cloud.positions[static_cast<std::size_t>(r) * cloud.width + c].z();
    };
    // The pair (a, b) is a discontinuity when |za - zb| > 2 * factor * (|za| + 1) (PCL's
    // depth-dependent threshold, evaluated in float in PCL's order) or either is non-finite.
    const auto jump = [&](float za, float zb) {
        const float threshold = factor * (std::abs(za) + 1.0f) * 2.0f;
        return std::fabs(za - zb) > threshold || !std::isfinite(za) || !std::isfinite(zb);
    };
    std::vector<uint8_t> smooth(cloud.size(), 1);
    parallel_for(0, h,
                 [&](int64_t rr) {
                     const int r = static_cast<int>(rr);
                     for (int c = 0; c < w; ++c) {
                         bool edge = false;
                         if (r < h - 1 && c < w - 1)
                             edge = jump(z(r, c), z(r, c + 1)) || jump(z(r, c), z(r + 1, c));
                         if (!edge && c >= 1 && r < h - 1) edge = jump(z(r, c - 1), z(r, c));
                         if (!edge && r >= 1 && c < w - 1) edge = jump(z(r - 1, c), z(r, c));
                         smooth[static_cast<std::size_t>(r) * cloud.width + c] = edge ? 0 : 1;
                     }
                 },
                 {.threads = threads, .grain = kRowGrain * 8});
    return smooth;
}

/// Chamfer distance [pixels] of each pixel to the nearest discontinuity (Borgefors 1986, PCL's
/// two passes with weights 1 and 1.4, in float as PCL). The passes walk the image as one flat
/// array, as PCL's pointer arithmetic does, so the diagonal neighbours of the first and last
/// columns are the other end of the adjacent row; reproduced for identical window sizes.
/// Sequential: each pixel depends on the ones before it.
std::vector<float> distance_map(const std::vector<uint8_t>& smooth, int w, int h) {
    const auto n = static_cast<std::ptrdiff_t>(smooth.size());
    const auto far = static_cast<float>(w + h);
    std::vector<float> d(smooth.size());
    for (std::ptrdiff_t i = 0; i < n; ++i) d[i] = smooth[i] != 0 ? far : 0.0f;
    const std::ptrdiff_t sw = w;
    for (std::ptrdiff_t r = 1; r < h; ++r) {
        for (std::ptrdiff_t c = 1; c < w; ++c) {
            const std::ptrdiff_t i = r * sw + c;
            const float up_left = d[i - sw - 1] + kDiagonalStep;
            const float up = d[i - sw] + kStraightStep;
            const float up_right = d[i - sw + 1] + kDiagonalStep;
            const float left = d[i - 1] + kStraightStep;
            const float m = std::min(std::min(up_left, up), std::min(left, up_right));
            if (m < d[i]) d[i] = m;
        }
    }
    for (std::ptrdiff_t r = h - 2; r >= 0; --r) {
        for (std::ptrdiff_t c = w - 2; c >= 0; --c) {
            const std::ptrdiff_t i = r * sw + c;
            const float low_left = d[i + sw - 1] + kDiagonalStep;
            const float low = d[i + sw] + kStraightStep;
            const float low_right = d[i + sw + 1] + kDiagonalStep;
            const float right = d[i + 1] + kStraightStep;
            const float m = std::min(std::min(low_left, low), std::min(right, low_right));
            if (m < d[i]) d[i] = m;
        }
    }
    return d;
}

/// Flips n so that dot(viewpoint - p, n) >= 0, in float as PCL's flipNormalTowardsViewpoint.
Eigen::Vector3f facing(const Eigen::Vector3f& n, const Eigen::Vector3f& p,
                       const Eigen::Vector3f& vp) {
    const float d = (vp.x() - p.x()) * n.x() + (vp.y() - p.y()) * n.y() + (vp.z() - p.z()) * n.z();
    return d < 0.0f ? Eigen::Vector3f(-n) : n;
}

/// Everything a per-pixel estimator needs.
struct Frame {
    const PointCloud& cloud;
    int w;
    int h;
    bool mirror;
    Eigen::Vector3f viewpoint;
    Eigen::Vector3d mean;  // subtracted from positions in the covariance images
};

/// Sums of all channels of `image` over the window [sx, ex) x [sy, ey), reflected or clipped.
template <std::size_t C>
std::array<double, C> window_sum(const Frame& f, const IntegralImage& image, int sx, int sy, int ex,
                                 int ey) {
    std::array<double, C> out{};
    if (f.mirror) {
        mirrored_sum(sx, sy, ex, ey, f.w, f.h, [&](int x0, int y0, int x1, int y1) {
            image.add_sum(x0, y0, x1, y1, out.data());
        });
    } else {
        image.add_sum(sx, sy, ex, ey, out.data());
    }
    return out;
}

struct Estimate {
    Eigen::Vector3f normal = Eigen::Vector3f::Constant(kNaN);
    float curvature = kNaN;
};

// Channels of the covariance image: n, x, y, z, xx, xy, xz, yy, yz, zz (relative to the mean).
constexpr int kCovChannels = 10;
// Channels of the gradient image: n_dx, dx (3), n_dy, dy (3).
constexpr int kGradChannels = 8;
// Channels of the depth image: n, z.
constexpr int kDepthChannels = 2;
// Channels of the position image: n, x, y, z (not shifted).
constexpr int kXyzChannels = 4;

Estimate covariance_normal(const Frame& f, const IntegralImage& image, int x, int y, int s,
                           const Eigen::Vector3f& p) {
    const int sx = x - s / 2;
    const int sy = y - s / 2;
    const auto m = window_sum<kCovChannels>(f, image, sx, sy, sx + s, sy + s);
    Estimate e;
    const double n = m[0];
    if (n == 0.0) return e;
    // Scatter matrix sum((p - c)(p - c)^T) = sum(p p^T) - sum(p) sum(p)^T / n: Holzer et al.,
    // eq. (3), from the first- and second-order integral images.
    const Eigen::Vector3d s1(m[1], m[2], m[3]);
    Eigen::Matrix3d cov;
    cov << m[4], m[5], m[6], m[5], m[7], m[8], m[6], m[8], m[9];
    cov -= s1 * s1.transpose() / n;
    const detail::SmallestEigen eig = detail::smallest_eigen(cov);
    // Surface variation (PCL: |l0 / trace| when l0 > 0, else 0).
    e.curvature = eig.value > 0.0 ? static_cast<float>(std::abs(eig.value / cov.trace())) : 0.0f;
    if (eig.defined) e.normal = facing(eig.vector.cast<float>(), p, f.viewpoint);
    return e;
}

Estimate gradient_normal(const Frame& f, const IntegralImage& image, int x, int y, int s,
                         const Eigen::Vector3f& p) {
    const int sx = x - s / 2;
    const int sy = y - s / 2;
    const auto m = window_sum<kGradChannels>(f, image, sx, sy, sx + s, sy + s);
    Estimate e;
    if (m[0] == 0.0 || m[4] == 0.0) return e;
    const Eigen::Vector3d gx(m[1], m[2], m[3]);
    const Eigen::Vector3d gy(m[5], m[6], m[7]);
    // Holzer et al., eq. (2): the normal is the cross product of the smoothed tangents.
    const Eigen::Vector3d n = gy.cross(gx);
    const double len2 = n.squaredNorm();
    if (len2 == 0.0 || !std::isfinite(len2)) return e;
    e.normal = facing((n / std::sqrt(len2)).cast<float>(), p, f.viewpoint);
    return e;
}

/// Column/row of a neighbour of the depth-change method: reflected as PCL's mirror policy
/// (negative -> -v, past the end -> 2 * size - 1 - v), and kept in the image either way.
int neighbour_coord(int v, int size, bool mirror) {
    if (mirror) {
        if (v < 0) v = -v;
        if (v >= size) v = size - (v - (size - 1));
    }
    return std::clamp(v, 0, size - 1);
}

Estimate depth_change_normal(const Frame& f, const IntegralImage& image, int x, int y, int s,
                             const Eigen::Vector3f& p) {
    const int half = s / 2;
    const int quarter = s / 4;
    // Mean depth of the left, right, upper and lower half windows (Holzer et al., section III-B).
    const auto l =
        window_sum<kDepthChannels>(f, image, x - half, y - quarter, x, y - quarter + half);
    const auto r =
        window_sum<kDepthChannels>(f, image, x + 1, y - quarter, x + 1 + half, y - quarter + half);
    const auto u =
        window_sum<kDepthChannels>(f, image, x - quarter, y - half, x - quarter + half, y);
    const auto d =
        window_sum<kDepthChannels>(f, image, x - quarter, y + 1, x - quarter + half, y + 1 + half);
    Estimate e;
    if (l[0] == 0.0 || r[0] == 0.0 || u[0] == 0.0 || d[0] == 0.0) return e;
    // The x and y extents come from single points s/4 + 1 pixels left, right, above and below
    // (Holzer et al.'s tangents). PCL takes the upper and lower ones at (x -+ 1, y -+ s/4), off
    // the column and the row of the half windows whose depths it pairs them with, which tilts
    // its normals by up to 15 degrees on a plane sloping 20 degrees away from the camera; here
    // the vertical pair is the horizontal one transposed.
    const auto at = [&](int col, int row) -> const Eigen::Vector3f& {
        return f.cloud.at(static_cast<uint32_t>(neighbour_coord(row, f.h, f.mirror)),
                          static_cast<uint32_t>(neighbour_coord(col, f.w, f.mirror)));
    };
    const Eigen::Vector3f& pl = at(x - quarter - 1, y);
    const Eigen::Vector3f& pr = at(x + quarter + 1, y);
    const Eigen::Vector3f& pu = at(x, y - quarter - 1);
    const Eigen::Vector3f& pd = at(x, y + quarter + 1);
    const Eigen::Vector3d tx(double{pr.x()} - pl.x(), double{pr.y()} - pl.y(),
                             r[1] / r[0] - l[1] / l[0]);
    const Eigen::Vector3d ty(double{pd.x()} - pu.x(), double{pd.y()} - pu.y(),
                             d[1] / d[0] - u[1] / u[0]);
    const Eigen::Vector3d n = tx.cross(ty);
    const double len2 = n.squaredNorm();
    if (len2 == 0.0 || !std::isfinite(len2)) return e;
    e.normal = facing((n / std::sqrt(len2)).cast<float>(), p, f.viewpoint);
    return e;
}

Estimate simple_gradient_normal(const Frame& f, const IntegralImage& image, int x, int y, int s,
                                const Eigen::Vector3f& p) {
    const int half = s / 2;
    const int sx = x - half;
    const int sy = y - half;
    // Differences of the sums of the columns x +- s/2 over the window's rows and of the rows
    // y +- s/2 over its columns (invalid points count as zero, as PCL).
    const auto right = window_sum<kXyzChannels>(f, image, x + half, sy, x + half + 1, sy + s);
    const auto left = window_sum<kXyzChannels>(f, image, sx, sy, sx + 1, sy + s);
    const auto low = window_sum<kXyzChannels>(f, image, sx, y + half, sx + s, y + half + 1);
    const auto top = window_sum<kXyzChannels>(f, image, sx, sy, sx + s, sy + 1);
    const Eigen::Vector3d gx(right[1] - left[1], right[2] - left[2], right[3] - left[3]);
    const Eigen::Vector3d gy(low[1] - top[1], low[2] - top[2], low[3] - top[3]);
    const Eigen::Vector3d n = gy.cross(gx);
    Estimate e;
    const double len2 = n.squaredNorm();
    if (len2 == 0.0 || !std::isfinite(len2)) return e;
    e.normal = facing((n / std::sqrt(len2)).cast<float>(), p, f.viewpoint);
    return e;
}

/// The integral image the method reads.
IntegralImage method_image(const Frame& f, IntegralNormalMethod method, int threads) {
    const auto& pts = f.cloud.positions;
    const auto w = static_cast<std::size_t>(f.w);
    const auto point = [&](int row, int col) -> const Eigen::Vector3f& {
        return pts[static_cast<std::size_t>(row) * w + static_cast<std::size_t>(col)];
    };
    switch (method) {
        case IntegralNormalMethod::kCovarianceMatrix:
            return build_integral(f.w, f.h, kCovChannels, threads, [&](int r, int c, double* v) {
                const Eigen::Vector3f& q = point(r, c);
                if (!is_finite(q)) return;
                const Eigen::Vector3d d = q.cast<double>() - f.mean;
                v[0] = 1.0;
                v[1] = d.x();
                v[2] = d.y();
                v[3] = d.z();
                v[4] = d.x() * d.x();
                v[5] = d.x() * d.y();
                v[6] = d.x() * d.z();
                v[7] = d.y() * d.y();
                v[8] = d.y() * d.z();
                v[9] = d.z() * d.z();
            });
        case IntegralNormalMethod::kAverage3dGradient:
            // Central differences inside the outer ring of pixels; zero (and counted) on it, as
            // PCL's zero-initialised difference images.
            return build_integral(f.w, f.h, kGradChannels, threads, [&](int r, int c, double* v) {
                v[0] = 1.0;
                v[4] = 1.0;
                if (r < 1 || r > f.h - 2 || c < 1 || c > f.w - 2) return;
                const Eigen::Vector3d dx =
                    point(r, c + 1).cast<double>() - point(r, c - 1).cast<double>();
                const Eigen::Vector3d dy =
                    point(r + 1, c).cast<double>() - point(r - 1, c).cast<double>();
                if (std::isfinite(dx.sum())) {
                    v[1] = dx.x();
                    v[2] = dx.y();
                    v[3] = dx.z();
                } else {
                    v[0] = 0.0;
                }
                if (std::isfinite(dy.sum())) {
                    v[5] = dy.x();
                    v[6] = dy.y();
                    v[7] = dy.z();
                } else {
                    v[4] = 0.0;
                }
            });
        case IntegralNormalMethod::kAverageDepthChange:
            return build_integral(f.w, f.h, kDepthChannels, threads, [&](int r, int c, double* v) {
                const float z = point(r, c).z();
                if (!std::isfinite(z)) return;
                v[0] = 1.0;
                v[1] = z;
            });
        case IntegralNormalMethod::kSimple3dGradient:
            return build_integral(f.w, f.h, kXyzChannels, threads, [&](int r, int c, double* v) {
                const Eigen::Vector3f& q = point(r, c);
                if (!is_finite(q)) return;
                v[0] = 1.0;
                v[1] = q.x();
                v[2] = q.y();
                v[3] = q.z();
            });
    }
    return IntegralImage(0, 0, 1);  // unreachable: validate() rejects unknown methods
}

/// Mean of the finite positions, in double, sequentially (so it is the same for any thread
/// count); zero when there is none.
Eigen::Vector3d finite_mean(const PointCloud& cloud) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    std::size_t n = 0;
    for (const auto& p : cloud.positions) {
        if (!is_finite(p)) continue;
        sum += p.cast<double>();
        ++n;
    }
    return n > 0 ? Eigen::Vector3d(sum / static_cast<double>(n)) : Eigen::Vector3d::Zero();
}

}  // namespace

NormalResult compute_integral_image_normals(const PointCloud& organized,
                                            const IntegralImageNormalParams& params) {
    validate(organized, params);
    const int w = static_cast<int>(organized.width);
    const int h = static_cast<int>(organized.height);
    const int threads = params.threads;

    NormalResult result;
    result.viewpoint = params.viewpoint.value_or(organized.sensor_origin);
    result.normals.assign(organized.size(), Eigen::Vector3f::Constant(kNaN));
    result.curvatures.assign(organized.size(), kNaN);

    const bool mirror = params.border == IntegralBorderPolicy::kMirror;
    const Frame frame{organized,
                      w,
                      h,
                      mirror,
                      result.viewpoint,
                      params.method == IntegralNormalMethod::kCovarianceMatrix
                          ? finite_mean(organized)
                          : Eigen::Vector3d::Zero()};
    const std::vector<float> distance =
        distance_map(depth_change_map(organized, params.max_depth_change_factor, threads), w, h);
    const IntegralImage image = method_image(frame, params.method, threads);

    // kIgnore: no normal within `border` pixels of the image border (PCL: int(smoothing size)).
    const int border = mirror ? 0 : static_cast<int>(params.smoothing_size);
    const bool interior = w > 2 * border && h > 2 * border;

    parallel_for(0, h,
                 [&](int64_t rr) {
                     const int y = static_cast<int>(rr);
                     if (!interior || y < border || y >= h - border) return;
                     for (int x = border; x < w - border; ++x) {
                         const std::size_t i = static_cast<std::size_t>(y) * organized.width +
                                               static_cast<std::size_t>(x);
                         const Eigen::Vector3f& p = organized.positions[i];
                         if (!std::isfinite(p.z())) continue;
                         const float wanted =
                             params.depth_dependent_smoothing
                                 ? params.smoothing_size + p.z() / kDepthSmoothingDivisor
                                 : params.smoothing_size;
                         const float smoothing = std::min(distance[i], wanted);
                         if (!(smoothing > kMinWindow)) continue;
                         const int s = static_cast<int>(smoothing);
                         Estimate e;
                         switch (params.method) {
                             case IntegralNormalMethod::kCovarianceMatrix:
                                 e = covariance_normal(frame, image, x, y, s, p);
                                 break;
                             case IntegralNormalMethod::kAverage3dGradient:
                                 e = gradient_normal(frame, image, x, y, s, p);
                                 break;
                             case IntegralNormalMethod::kAverageDepthChange:
                                 e = depth_change_normal(frame, image, x, y, s, p);
                                 break;
                             case IntegralNormalMethod::kSimple3dGradient:
                                 e = simple_gradient_normal(frame, image, x, y, s, p);
                                 break;
                         }
                         result.normals[i] = e.normal;
                         result.curvatures[i] = e.curvature;
                     }
                 },
                 {.threads = threads,
                  .grain = kRowGrain,
                  .progress = params.progress,
                  .stage = "integral image normals"});

    for (const auto& n : result.normals) result.invalid += is_finite(n) ? 0 : 1;
    return result;
}

}  // namespace pointkit
