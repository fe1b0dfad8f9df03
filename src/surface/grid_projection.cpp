// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/surface/grid_projection.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "surface/detail/make_oriented.hpp"

namespace pointkit {

namespace {

/// PCL's bounding box margin in cells (getBoundingBox) and the minimum neighbourhood size of a
/// cell (reconstructPolygons: "pt_union_indices.size () > 10").
constexpr int kBoxMarginCells = 5;
constexpr std::size_t kMinUnionPoints = 10;
/// |d1| below this ends the bisection (findIntersection's "10e-3").
constexpr double kFlatDerivative = 10e-3;
/// Step of the finite differences as a fraction of the cell (getD1AtPoint: 0.01 · leaf).
constexpr double kDifferenceStep = 0.01;
/// Distance probed along the normal when projecting a cell centre, in cells (getProjection).
constexpr double kProjectionCells = 3.0;
constexpr int kKeyBias = 1 << 20;

using Vec3 = Eigen::Vector3f;

uint64_t cell_key(const Eigen::Vector3i& c) {
    return (static_cast<uint64_t>(c.x() + kKeyBias) << 42) |
           (static_cast<uint64_t>(c.y() + kKeyBias) << 21) |
           static_cast<uint64_t>(c.z() + kKeyBias);
}

struct Cell {
    Eigen::Vector3i index;
    std::vector<int> points;  ///< points inside, ascending
    bool occupied = false;    ///< holds points (PCL's occupied_cell_list_ before projection)
    bool evaluated = false;   ///< more than 10 points in its neighbourhood: field computed
    Vec3 surface_point;       ///< projected centre (the centre until evaluated)
    Vec3 corner_vector;       ///< field at the (-x, +y, +z) corner
};

/// The points of one cell's neighbourhood and PCL's scalar field over them (getMagAtPoint,
/// getVectorAtPoint, getD1AtPoint, getD2AtPoint, findIntersection), with PCL's float/double
/// mix so that the sign tests decide alike.
class Field {
  public:
    void configure(double leaf, double gaussian_scale, int max_level) {
        leaf_ = leaf;
        gaussian_scale_ = gaussian_scale;
        max_level_ = max_level;
    }

    void clear() {
        p_.clear();
        n_.clear();
    }
    void add(const Vec3& p, const Vec3& n) {
        p_.push_back(p);
        n_.push_back(n);
    }
    [[nodiscard]] std::size_t size() const { return p_.size(); }

    /// Σ exp(−|p − p_i|² / σ²) (getMagAtPoint).
    [[nodiscard]] double magnitude(const Vec3& p) const {
        double sum = 0.0;
        for (const Vec3& q : p_) {
            const auto d = static_cast<double>((q - p).norm());
            sum += std::exp(-(d * d) / gaussian_scale_);
        }
        return sum;
    }

    /// Directional derivative of the magnitude along `v` (its length scales the step, as in
    /// PCL, which sometimes passes an unnormalised vector).
    [[nodiscard]] double d1(const Vec3& p, const Vec3& v) const {
        const Vec3 step = v * static_cast<float>(kDifferenceStep * leaf_);
        return (magnitude(p + step) - magnitude(p - step)) / (2.0 * kDifferenceStep * leaf_);
    }
    [[nodiscard]] double d2(const Vec3& p, const Vec3& v) const {
        const Vec3 step = v * static_cast<float>(kDifferenceStep * leaf_);
        return (d1(p + step, v) - d1(p - step, v)) / (2.0 * kDifferenceStep * leaf_);
    }

    /// The vector field at p (getVectorAtPoint): the mean of the normals flipped to agree with
    /// the first one, weighted by exp(−|p − p_i|⁴ / σ²) and accumulated incrementally in float
    /// (pcl::VectorAverage), normalised, scaled by the weight sum and pointing down the
    /// magnitude's slope.
    [[nodiscard]] Vec3 vector_at(const Vec3& p) {
        w_.resize(p_.size());
        double sum = 0.0;
        for (std::size_t i = 0; i < p_.size(); ++i) {
            const auto d2 = static_cast<double>((p_[i] - p).squaredNorm());
            w_[i] = std::exp(-(d2 * d2) / gaussian_scale_);
            sum += w_[i];
        }
        const Vec3& ref = n_[0];
        Vec3 mean = Vec3::Zero();
        float accumulated = 0.0f;
        for (std::size_t i = 0; i < p_.size(); ++i) {
            const auto w = static_cast<float>(w_[i] / sum);
            if (w == 0.0f) continue;
            Vec3 v = n_[i];
            if (v.dot(ref) < 0.0f) v = -v;
            accumulated += w;
            const float alpha = w / accumulated;
            mean += (v - mean) * alpha;
        }
        mean.normalize();
        const double slope = d1(p, mean);
        mean *= static_cast<float>(sum);
        return slope > 0.0 ? Vec3(-mean) : mean;
    }

    /// Σ exp(−|p − p_i|² / σ²) n_i, the input normals as given (for the quad orientation).
    [[nodiscard]] Vec3 raw_normal(const Vec3& p) const {
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        for (std::size_t i = 0; i < p_.size(); ++i) {
            const auto d = static_cast<double>((p_[i] - p).squaredNorm());
            sum += std::exp(-d / gaussian_scale_) * n_[i].cast<double>();
        }
        return sum.cast<float>();
    }

    /// Bisection for the field's sign change between e0 and e1 (findIntersection).
    [[nodiscard]] Vec3 intersection(Vec3 e0, Vec3 e1, Vec3 v0, Vec3 v1, Vec3 start) {
        for (int level = 0;; ++level) {
            Vec3 v = vector_at(start);
            const double slope = d1(start, v);
            if (std::abs(slope) < kFlatDerivative || level == max_level_) return start;
            v.normalize();
            if (v.dot(v0) < 0.0f) {
                const Vec3 next = e0 + (start - e0) * 0.5f;
                e1 = start;
                v1 = v;
                start = next;
            } else if (v.dot(v1) < 0.0f) {
                const Vec3 next = start + (e1 - start) * 0.5f;
                e0 = start;
                v0 = v;
                start = next;
            } else {
                return start;
            }
        }
    }

    /// The cell centre moved to the surface along its normal (getProjection).
    [[nodiscard]] Vec3 projection(const Vec3& p) {
        const Vec3 v0 = vector_at(p).normalized();
        const float dist = static_cast<float>(leaf_ * kProjectionCells);
        const Vec3 e1 = d2(p, v0) > 0.0 ? Vec3(p + v0 * dist) : Vec3(p - v0 * dist);
        const Vec3 v1 = vector_at(e1);
        if (v1.dot(v0) < 0.0f) return intersection(p, e1, v0, v1, p + (e1 - p) * 0.5f);
        return p;
    }

    /// Whether the surface crosses the grid edge e0-e1 with field vectors v0, v1 there
    /// (isIntersected): the vectors point apart and the crossing is a maximum of the magnitude.
    /// `crossing` receives the crossing point.
    [[nodiscard]] bool crosses(const Vec3& e0, const Vec3& e1, Vec3 v0, Vec3 v1, Vec3& crossing) {
        const double l0 = v0.norm();
        const double l1 = v1.norm();
        v0.normalize();
        v1.normalize();
        if (!(v0.dot(v1) < 0.0f)) return false;
        const double ratio = l0 / (l0 + l1);
        const Vec3 start = e0 + (e1 - e0) * static_cast<float>(ratio);
        crossing = intersection(e0, e1, v0, v1, start);
        const Vec3 v = vector_at(crossing).normalized();
        return d2(crossing, v) < 0.0;
    }

  private:
    double leaf_ = 1.0;
    double gaussian_scale_ = 1.0;
    int max_level_ = 0;
    std::vector<Vec3> p_;
    std::vector<Vec3> n_;
    std::vector<double> w_;
};

void check_params(const GridProjectionParams& p) {
    auto fail = [](const std::string& what) { throw InvalidArgument("grid_projection: " + what); };
    if (!(p.resolution > 0.0) || !std::isfinite(p.resolution))
        fail("resolution must be > 0 (got " + std::to_string(p.resolution) + ")");
    if (p.padding_size < 1)
        fail("padding_size must be >= 1 (got " + std::to_string(p.padding_size) + ")");
    if (p.nearest_neighbors < 1)
        fail("nearest_neighbors must be >= 1 (got " + std::to_string(p.nearest_neighbors) + ")");
    if (p.max_binary_search_level < 0)
        fail("max_binary_search_level must be >= 0 (got " +
             std::to_string(p.max_binary_search_level) + ")");
}

/// Grid corners of a cell (getVertexFromCellCenter) used by createSurfaceForCell, in PCL's
/// order I_SHIFT_PT = {0, 4, 5, 7}: (−,+,−), (−,+,+), (−,−,+), (+,+,+); each is the
/// (−,+,+) corner of the cell at the given offset, which stores the field there.
constexpr int kCornerSigns[4][3] = {{-1, 1, -1}, {-1, 1, 1}, {-1, -1, 1}, {1, 1, 1}};
constexpr int kCornerOwner[4][3] = {{0, 0, -1}, {0, 0, 0}, {0, -1, 0}, {1, 0, 0}};
/// The three edges tested per cell (I_SHIFT_EDGE), as corner pairs, and the four cells around
/// each, in PCL's quad order (offsets from the cell).
constexpr int kEdges[3][2] = {{0, 1}, {1, 3}, {1, 2}};
constexpr int kQuadCells[3][4][3] = {
    {{-1, 1, 0}, {-1, 0, 0}, {0, 0, 0}, {0, 1, 0}},
    {{0, 1, 1}, {0, 1, 0}, {0, 0, 0}, {0, 0, 1}},
    {{-1, 0, 1}, {-1, 0, 0}, {0, 0, 0}, {0, 0, 1}},
};
/// The normal of PCL's quad of each edge by the right-hand rule: +z, −x, −y.
constexpr int kQuadNormal[3][3] = {{0, 0, 1}, {-1, 0, 0}, {0, -1, 0}};

}  // namespace

GridProjectionResult grid_projection(const PointCloud& cloud, const GridProjectionParams& params) {
    check_params(params);
    if (!cloud.positions.empty() && cloud.normals.size() != cloud.positions.size())
        throw InvalidArgument("grid_projection: the cloud has no normals");
    GridProjectionResult out;

    std::vector<int> usable;
    Vec3 lo = Vec3::Constant(std::numeric_limits<float>::max());
    Vec3 hi = Vec3::Constant(std::numeric_limits<float>::lowest());
    for (std::size_t i = 0; i < cloud.positions.size(); ++i) {
        if (!cloud.positions[i].allFinite() || !cloud.normals[i].allFinite()) continue;
        usable.push_back(static_cast<int>(i));
        lo = lo.cwiseMin(cloud.positions[i]);
        hi = hi.cwiseMax(cloud.positions[i]);
    }
    if (usable.empty()) return out;

    // getBoundingBox: scale into the unit box when larger, then a grid anchored 5 cells below
    // the minimum (truncated towards zero, as PCL's int cast).
    const double leaf = params.resolution;
    const float largest = (hi - lo).maxCoeff();
    const double scale = params.scale_to_unit_box && largest > 1.0f ? largest : 1.0;
    out.scale_factor = scale;
    std::vector<Vec3> pos(usable.size());
    std::vector<Vec3> nor(usable.size());
    for (std::size_t i = 0; i < usable.size(); ++i) {
        const auto s = static_cast<std::size_t>(usable[i]);
        pos[i] = scale == 1.0 ? cloud.positions[s]
                              : Vec3(cloud.positions[s] / static_cast<float>(scale));
        nor[i] = cloud.normals[s];
    }
    if (scale != 1.0) {
        lo /= static_cast<float>(scale);
        hi /= static_cast<float>(scale);
    }
    Vec3 origin;
    for (int a = 0; a < 3; ++a) {
        const double cells = static_cast<double>(hi[a]) / leaf - static_cast<double>(lo[a]) / leaf;
        if (!(cells < static_cast<double>(kKeyBias) / 2.0))
            throw InvalidArgument("grid_projection: resolution " + std::to_string(leaf) +
                                  " gives more than 2^19 cells along an axis");
        const int lower = static_cast<int>(static_cast<double>(lo[a]) / leaf - kBoxMarginCells);
        origin[a] = static_cast<float>(lower * leaf);
    }
    auto cell_of = [&](const Vec3& p) {
        Eigen::Vector3i c;
        for (int a = 0; a < 3; ++a) c[a] = static_cast<int>((p[a] - origin[a]) / leaf);
        return c;
    };
    auto centre_of = [&](const Eigen::Vector3i& c) {
        Vec3 x;
        for (int a = 0; a < 3; ++a)
            x[a] = origin[a] + static_cast<float>(c[a]) * static_cast<float>(leaf) +
                   static_cast<float>(leaf) / 2.0f;
        return x;
    };

    // Occupied cells, then their padding (fillPad: [c − p, c + p) per axis), in key order.
    std::unordered_map<uint64_t, int> lookup;
    std::vector<Cell> cells;
    auto cell_id = [&](const Eigen::Vector3i& c) -> int {
        const auto [it, inserted] = lookup.try_emplace(cell_key(c), static_cast<int>(cells.size()));
        if (inserted) {
            cells.emplace_back();
            cells.back().index = c;
        }
        return it->second;
    };
    for (std::size_t i = 0; i < pos.size(); ++i) {
        Cell& c = cells[static_cast<std::size_t>(cell_id(cell_of(pos[i])))];
        c.points.push_back(static_cast<int>(i));
        c.occupied = true;
    }
    const int pad = params.padding_size;
    const std::size_t occupied = cells.size();
    for (std::size_t o = 0; o < occupied; ++o) {
        const Eigen::Vector3i base = cells[o].index;
        for (int i = base.x() - pad; i < base.x() + pad; ++i)
            for (int j = base.y() - pad; j < base.y() + pad; ++j)
                for (int k = base.z() - pad; k < base.z() + pad; ++k)
                    (void)cell_id(Eigen::Vector3i(i, j, k));
    }
    std::sort(cells.begin(), cells.end(),
              [](const Cell& a, const Cell& b) { return cell_key(a.index) < cell_key(b.index); });
    for (std::size_t i = 0; i < cells.size(); ++i)
        lookup[cell_key(cells[i].index)] = static_cast<int>(i);
    for (Cell& c : cells) c.surface_point = centre_of(c.index);
    out.cells = cells.size();
    auto find = [&](const Eigen::Vector3i& c) -> const Cell* {
        const auto it = lookup.find(cell_key(c));
        return it == lookup.end() ? nullptr : &cells[static_cast<std::size_t>(it->second)];
    };

    const double gaussian_scale = std::pow((pad + 1) * leaf / 2.0, 2.0);
    auto gather = [&](const Eigen::Vector3i& base, Field& field) {
        field.clear();
        for (int i = base.x() - pad; i <= base.x() + pad; ++i)
            for (int j = base.y() - pad; j <= base.y() + pad; ++j)
                for (int k = base.z() - pad; k <= base.z() + pad; ++k) {
                    const Cell* c = find(Eigen::Vector3i(i, j, k));
                    if (c == nullptr) continue;
                    for (const int p : c->points) {
                        field.add(pos[static_cast<std::size_t>(p)],
                                  nor[static_cast<std::size_t>(p)]);
                    }
                }
    };
    const int threads = params.threads;
    const float half = static_cast<float>(leaf) / 2.0f;

    // Pass 1 (storeVectAndSurfacePoint): the field at each cell's (−,+,+) corner and its
    // centre projected on the surface.
    parallel_for(
        0, static_cast<int64_t>(cells.size()),
        [&](int64_t ci) {
            thread_local Field field;
            field.configure(leaf, gaussian_scale, params.max_binary_search_level);
            Cell& c = cells[static_cast<std::size_t>(ci)];
            gather(c.index, field);
            if (field.size() <= kMinUnionPoints) return;
            const Vec3 centre = c.surface_point;
            c.corner_vector = field.vector_at(centre + Vec3(-half, half, half));
            c.surface_point = field.projection(centre);
            c.evaluated = true;
        },
        {.threads = threads, .grain = 16, .progress = params.progress, .stage = "grid projection"});

    // Pass 2 (createSurfaceForCell): the three grid edges at each cell's (−,+,+) corner.
    struct CellQuads {
        int count = 0;
        std::array<std::array<int, 4>, 3> cells;
        std::array<bool, 3> flip;
    };
    std::vector<CellQuads> quads(cells.size());
    parallel_for(
        0, static_cast<int64_t>(cells.size()),
        [&](int64_t ci) {
            thread_local Field field;
            field.configure(leaf, gaussian_scale, params.max_binary_search_level);
            const Cell& c = cells[static_cast<std::size_t>(ci)];
            if (!c.evaluated) return;
            Vec3 corner[4];
            Vec3 vec[4];
            const Vec3 centre = centre_of(c.index);
            for (int q = 0; q < 4; ++q) {
                const Cell* owner =
                    find(c.index + Eigen::Vector3i(kCornerOwner[q][0], kCornerOwner[q][1],
                                                   kCornerOwner[q][2]));
                // PCL reads the vector of an occupied cell that was never evaluated
                // (uninitialised); pointkit skips the cell instead.
                if (owner == nullptr || !owner->evaluated) return;
                corner[q] = centre + half * Vec3(static_cast<float>(kCornerSigns[q][0]),
                                                 static_cast<float>(kCornerSigns[q][1]),
                                                 static_cast<float>(kCornerSigns[q][2]));
                vec[q] = owner->corner_vector;
            }
            gather(c.index, field);
            CellQuads& mine = quads[static_cast<std::size_t>(ci)];
            for (int e = 0; e < 3; ++e) {
                const int a = kEdges[e][0];
                const int b = kEdges[e][1];
                Vec3 crossing;
                if (!field.crosses(corner[a], corner[b], vec[a], vec[b], crossing)) continue;
                std::array<int, 4> around{};
                bool all = true;
                for (int k = 0; k < 4; ++k) {
                    const Eigen::Vector3i idx =
                        c.index + Eigen::Vector3i(kQuadCells[e][k][0], kQuadCells[e][k][1],
                                                  kQuadCells[e][k][2]);
                    const auto it = lookup.find(cell_key(idx));
                    if (it == lookup.end()) {
                        all = false;
                        break;
                    }
                    const Cell& cc = cells[static_cast<std::size_t>(it->second)];
                    if (!cc.occupied && !cc.evaluated) {
                        all = false;
                        break;
                    }
                    around[static_cast<std::size_t>(k)] = it->second;
                }
                if (!all) continue;
                const Vec3 axis(static_cast<float>(kQuadNormal[e][0]),
                                static_cast<float>(kQuadNormal[e][1]),
                                static_cast<float>(kQuadNormal[e][2]));
                const auto slot = static_cast<std::size_t>(mine.count++);
                mine.cells[slot] = around;
                mine.flip[slot] = params.orient && field.raw_normal(crossing).dot(axis) < 0.0f;
            }
        },
        {.threads = threads, .grain = 16, .progress = params.progress, .stage = "grid quads"});

    // Gather in cell order, in PCL's vertex order (orientation by the normals applied below).
    std::vector<Eigen::Vector4i> pcl_quads;
    std::vector<char> by_normals;
    for (const CellQuads& cq : quads) {
        for (int q = 0; q < cq.count; ++q) {
            const auto& cs = cq.cells[static_cast<std::size_t>(q)];
            pcl_quads.emplace_back(cs[0], cs[1], cs[2], cs[3]);
            by_normals.push_back(cq.flip[static_cast<std::size_t>(q)] ? 1 : 0);
        }
    }
    std::vector<Eigen::Vector4i> faces = pcl_quads;
    if (params.orient) {
        // The normals decide each quad; make_oriented then keeps two quads per edge and makes
        // them agree across shared edges (each piece by its majority, which follows the
        // normals), dropping the few that contradict an oriented neighbour.
        for (std::size_t q = 0; q < faces.size(); ++q)
            if (by_normals[q]) std::swap(faces[q][1], faces[q][3]);
        std::vector<int> kept;
        out.removed = surface_detail::make_oriented(faces, &kept).second;
        for (std::size_t q = 0; q < faces.size(); ++q)
            out.flipped += faces[q][1] != pcl_quads[static_cast<std::size_t>(kept[q])][1] ? 1 : 0;
    }
    // One vertex per cell used, numbered in order of first use.
    std::vector<int> vertex_of(cells.size(), -1);
    for (Eigen::Vector4i& quad : faces) {
        for (int k = 0; k < 4; ++k) {
            const auto id = static_cast<std::size_t>(quad[k]);
            if (vertex_of[id] < 0) {
                vertex_of[id] = static_cast<int>(out.mesh.vertices.size());
                out.mesh.vertices.push_back(
                    scale == 1.0 ? cells[id].surface_point
                                 : Vec3(cells[id].surface_point * static_cast<float>(scale)));
            }
            quad[k] = vertex_of[id];
        }
        out.mesh.triangles.emplace_back(quad[0], quad[1], quad[2]);
        out.mesh.triangles.emplace_back(quad[0], quad[2], quad[3]);
    }
    out.quads = std::move(faces);
    return out;
}

}  // namespace pointkit
