// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/surface/quadric_decimation.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <queue>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "pointkit/core/error.hpp"
#include "pointkit/surface/mesh_cleanup.hpp"
#include "surface/detail/edge_table.hpp"

namespace pointkit {

namespace {

using Vec3d = Eigen::Vector3d;

/// The quadric Q(v) = vᵀAv + 2bᵀv + c of a sum of weighted squared plane distances (Garland &
/// Heckbert, eq. 2), A symmetric.
struct Quadric {
    Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
    Vec3d b = Vec3d::Zero();
    double c = 0.0;

    /// w · (n·v + d)² for the plane n·v + d = 0 (|n| = 1).
    static Quadric plane(const Vec3d& n, double d, double w) {
        Quadric q;
        q.a = w * n * n.transpose();
        q.b = w * d * n;
        q.c = w * d * d;
        return q;
    }
    Quadric& operator+=(const Quadric& o) {
        a += o.a;
        b += o.b;
        c += o.c;
        return *this;
    }
    [[nodiscard]] double eval(const Vec3d& v) const {
        return std::max(0.0, v.dot(a * v) + 2.0 * b.dot(v) + c);
    }
};

/// A candidate collapse in the queue; valid while both ends keep the stamps it was made with.
struct Candidate {
    double cost;
    int lo, hi;  // lo < hi
    uint32_t stamp_lo, stamp_hi;
};
struct Costlier {
    bool operator()(const Candidate& x, const Candidate& y) const {
        if (x.cost != y.cost) return x.cost > y.cost;
        if (x.lo != y.lo) return x.lo > y.lo;
        return x.hi > y.hi;
    }
};

/// Relative invertibility threshold of A: |det A| > kInvertible · (trace A / 3)³ (Open3D's fixed
/// |det A| > 1e-4 depends on the units and the area weights and, for a mesh in metres, never
/// holds).
constexpr double kInvertible = 1e-6;
/// An optimum farther than this many edge lengths from the edge's midpoint is not trusted (an
/// ill-conditioned A in a nearly flat region); the best of the ends and the midpoint is used.
constexpr double kMaxOptimumDistance = 2.0;

class Decimator {
  public:
    Decimator(const Mesh& mesh, const QuadricDecimationParams& p) : params_(p) {
        const std::size_t nv = mesh.vertices.size();
        const std::size_t nt = mesh.triangles.size();
        pos_.resize(nv);
        for (std::size_t v = 0; v < nv; ++v) pos_[v] = mesh.vertices[v].cast<double>();
        tris_ = mesh.triangles;
        tri_dead_.assign(nt, 0);
        vert_dead_.assign(nv, 0);
        stamp_.assign(nv, 0);
        q_.assign(nv, Quadric{});
        std::vector<int> degree(nv + 1, 0);
        for (const auto& t : tris_)
            for (int c = 0; c < 3; ++c) ++degree[static_cast<std::size_t>(t[c])];
        vt_.resize(nv);
        for (std::size_t v = 0; v < nv; ++v) vt_[v].reserve(static_cast<std::size_t>(degree[v]));
        live_ = 0;
        for (std::size_t t = 0; t < nt; ++t) {
            const auto& tri = tris_[t];
            if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2]) {
                tri_dead_[t] = 1;  // repeated index: no plane, no topology
                continue;
            }
            ++live_;
            for (int c = 0; c < 3; ++c)
                vt_[static_cast<std::size_t>(tri[c])].push_back(static_cast<int>(t));
            Vec3d n;
            double area;
            plane_of(t, n, area);
            if (area <= 0.0) continue;
            const Quadric q =
                Quadric::plane(n, -n.dot(pos_[static_cast<std::size_t>(tri[0])]), area);
            for (int c = 0; c < 3; ++c) q_[static_cast<std::size_t>(tri[c])] += q;
        }
        // Boundary edges: a plane through the edge perpendicular to its triangle, weighted by
        // the triangle's area times boundary_weight, on both ends (Garland & Heckbert §6).
        boundary_vertex_.assign(nv, 0);
        const surface_detail::EdgeTable edges(mesh);
        for (std::size_t g = 0; g + 1 < edges.group_begin.size(); ++g) {
            if (edges.group_begin[g + 1] - edges.group_begin[g] != 1) continue;
            const auto& he = edges.half_edges[edges.group_begin[g]];
            const auto t = static_cast<std::size_t>(he.tri);
            if (tri_dead_[t]) continue;
            const int a = tris_[t][he.corner];
            const int b = tris_[t][(he.corner + 1) % 3];
            boundary_vertex_[static_cast<std::size_t>(a)] = 1;
            boundary_vertex_[static_cast<std::size_t>(b)] = 1;
            Vec3d n;
            double area;
            plane_of(t, n, area);
            const Vec3d e = pos_[static_cast<std::size_t>(b)] - pos_[static_cast<std::size_t>(a)];
            const Vec3d m = e.cross(n);
            if (area <= 0.0 || m.norm() == 0.0) continue;
            const Vec3d mn = m.normalized();
            const Quadric q = Quadric::plane(mn, -mn.dot(pos_[static_cast<std::size_t>(a)]),
                                             area * params_.boundary_weight);
            q_[static_cast<std::size_t>(a)] += q;
            q_[static_cast<std::size_t>(b)] += q;
        }
        for (std::size_t t = 0; t < nt; ++t) {
            if (tri_dead_[t]) continue;
            for (int c = 0; c < 3; ++c) push(tris_[t][c], tris_[t][(c + 1) % 3]);
        }
    }

    void run(std::size_t target, QuadricDecimationResult& out) {
        const std::size_t start = live_;
        std::size_t steps = 0;
        while (live_ > target && !queue_.empty()) {
            const Candidate cand = queue_.top();
            queue_.pop();
            const auto lo = static_cast<std::size_t>(cand.lo);
            const auto hi = static_cast<std::size_t>(cand.hi);
            if (vert_dead_[lo] || vert_dead_[hi] || stamp_[lo] != cand.stamp_lo ||
                stamp_[hi] != cand.stamp_hi)
                continue;
            if (cand.cost > params_.max_error) break;
            Vec3d target_pos;
            (void)optimum(cand.lo, cand.hi, target_pos);
            if (!link_ok(cand.lo, cand.hi)) {
                ++out.refused_topology;
                continue;
            }
            if (flips(cand.lo, cand.hi, target_pos)) {
                ++out.refused_flip;
                continue;
            }
            collapse(cand.lo, cand.hi, target_pos);
            ++out.collapses;
            out.max_cost = std::max(out.max_cost, cand.cost);
            if (params_.progress != nullptr && *params_.progress && (++steps & 4095u) == 0 &&
                start > target)
                report_progress(
                    *params_.progress,
                    static_cast<double>(start - live_) / static_cast<double>(start - target),
                    "quadric decimation");
        }
        out.reached_target = live_ <= target;
    }

    [[nodiscard]] Mesh result(const Mesh& in) const {
        Mesh m;
        std::vector<int> remap(pos_.size(), -1);
        for (std::size_t v = 0; v < pos_.size(); ++v) {
            // Vertices no triangle used in the input stay; collapsed ones go.
            if (vert_dead_[v]) continue;
            remap[v] = static_cast<int>(m.vertices.size());
            m.vertices.push_back(pos_[v].cast<float>());
            if (!in.colors.empty()) m.colors.push_back(in.colors[v]);
        }
        for (std::size_t t = 0; t < tris_.size(); ++t) {
            if (tri_dead_[t]) continue;
            const auto& tri = tris_[t];
            m.triangles.emplace_back(remap[static_cast<std::size_t>(tri[0])],
                                     remap[static_cast<std::size_t>(tri[1])],
                                     remap[static_cast<std::size_t>(tri[2])]);
        }
        if (!in.normals.empty()) return with_vertex_normals(m);
        return m;
    }

  private:
    void plane_of(std::size_t t, Vec3d& n, double& area) const {
        const auto& tri = tris_[t];
        const Vec3d& a = pos_[static_cast<std::size_t>(tri[0])];
        const Vec3d& b = pos_[static_cast<std::size_t>(tri[1])];
        const Vec3d& c = pos_[static_cast<std::size_t>(tri[2])];
        const Vec3d cr = (b - a).cross(c - a);
        const double len = cr.norm();
        area = 0.5 * len;
        n = len > 0.0 ? Vec3d(cr / len) : Vec3d::Zero();
    }

    /// The contraction point of edge (u, v) and its cost: A⁻¹b when A is well conditioned and
    /// the optimum lies near the edge, else the best of the two ends and the midpoint.
    double optimum(int u, int v, Vec3d& x) const {
        Quadric q = q_[static_cast<std::size_t>(u)];
        q += q_[static_cast<std::size_t>(v)];
        const Vec3d& pu = pos_[static_cast<std::size_t>(u)];
        const Vec3d& pv = pos_[static_cast<std::size_t>(v)];
        const double tr = q.a.trace() / 3.0;
        if (tr > 0.0 && std::abs(q.a.determinant()) > kInvertible * tr * tr * tr) {
            const Vec3d opt = -q.a.ldlt().solve(q.b);
            const Vec3d mid = 0.5 * (pu + pv);
            if (opt.allFinite() && (opt - mid).norm() <= kMaxOptimumDistance * (pu - pv).norm()) {
                x = opt;
                return q.eval(opt);
            }
        }
        const Vec3d mid = 0.5 * (pu + pv);
        const double cu = q.eval(pu);
        const double cv = q.eval(pv);
        const double cm = q.eval(mid);
        if (cm <= cu && cm <= cv) {
            x = mid;
            return cm;
        }
        x = cu <= cv ? pu : pv;
        return std::min(cu, cv);
    }

    void push(int u, int v) {
        const int lo = std::min(u, v);
        const int hi = std::max(u, v);
        Vec3d x;
        const double cost = optimum(lo, hi, x);
        queue_.push({cost, lo, hi, stamp_[static_cast<std::size_t>(lo)],
                     stamp_[static_cast<std::size_t>(hi)]});
    }

    /// The other vertices of u's live triangles, sorted, unique.
    void ring(int u, std::vector<int>& out) const {
        out.clear();
        for (const int t : vt_[static_cast<std::size_t>(u)]) {
            if (tri_dead_[static_cast<std::size_t>(t)]) continue;
            for (int c = 0; c < 3; ++c) {
                const int w = tris_[static_cast<std::size_t>(t)][c];
                if (w != u) out.push_back(w);
            }
        }
        std::sort(out.begin(), out.end());
        out.erase(std::unique(out.begin(), out.end()), out.end());
    }

    /// The link condition (Dey et al.; Hoppe et al. 1993): the collapse keeps the mesh
    /// manifold when the common neighbours of u and v are exactly the apexes of the triangles
    /// on edge uv (two inside, one on a boundary), and an interior edge between two boundary
    /// vertices is not collapsed (it would pinch the surface).
    bool link_ok(int u, int v) {
        int apex_count = 0;
        int apexes[2] = {-1, -1};
        for (const int t : vt_[static_cast<std::size_t>(u)]) {
            if (tri_dead_[static_cast<std::size_t>(t)]) continue;
            const auto& tri = tris_[static_cast<std::size_t>(t)];
            if (tri[0] != v && tri[1] != v && tri[2] != v) continue;
            if (apex_count == 2) return false;  // a non-manifold edge: leave it
            for (int c = 0; c < 3; ++c)
                if (tri[c] != u && tri[c] != v) apexes[apex_count] = tri[c];
            ++apex_count;
        }
        if (apex_count == 0) return false;
        const bool boundary_edge = apex_count == 1;
        if (!boundary_edge && boundary_vertex_[static_cast<std::size_t>(u)] &&
            boundary_vertex_[static_cast<std::size_t>(v)])
            return false;
        ring(u, ring_u_);
        ring(v, ring_v_);
        common_.clear();
        std::set_intersection(ring_u_.begin(), ring_u_.end(), ring_v_.begin(), ring_v_.end(),
                              std::back_inserter(common_));
        if (static_cast<int>(common_.size()) != apex_count) return false;
        for (const int w : common_)
            if (w != apexes[0] && w != apexes[1]) return false;
        // A closed tetrahedron (or smaller) would collapse to a flat pair of triangles.
        if (!boundary_edge && ring_u_.size() <= 3 && ring_v_.size() <= 3) return false;
        return true;
    }

    /// Whether moving u and v to x turns a surviving triangle around either by more than 90°
    /// or makes it degenerate.
    bool flips(int u, int v, const Vec3d& x) const {
        for (const int end : {u, v}) {
            for (const int t : vt_[static_cast<std::size_t>(end)]) {
                if (tri_dead_[static_cast<std::size_t>(t)]) continue;
                const auto& tri = tris_[static_cast<std::size_t>(t)];
                const bool has_u = tri[0] == u || tri[1] == u || tri[2] == u;
                const bool has_v = tri[0] == v || tri[1] == v || tri[2] == v;
                if (has_u && has_v) continue;  // removed by the collapse
                Vec3d p[3];
                for (int c = 0; c < 3; ++c) p[c] = pos_[static_cast<std::size_t>(tri[c])];
                const Vec3d before = (p[1] - p[0]).cross(p[2] - p[0]);
                for (int c = 0; c < 3; ++c)
                    if (tri[c] == end) p[c] = x;
                const Vec3d after = (p[1] - p[0]).cross(p[2] - p[0]);
                if (after.squaredNorm() == 0.0) return true;
                if (before.squaredNorm() > 0.0 && !(before.dot(after) > 0.0)) return true;
            }
        }
        return false;
    }

    /// v goes into u at x.
    void collapse(int u, int v, const Vec3d& x) {
        const auto uu = static_cast<std::size_t>(u);
        const auto vv = static_cast<std::size_t>(v);
        for (const int t : vt_[vv]) {
            const auto tt = static_cast<std::size_t>(t);
            if (tri_dead_[tt]) continue;
            auto& tri = tris_[tt];
            if (tri[0] == u || tri[1] == u || tri[2] == u) {
                tri_dead_[tt] = 1;
                --live_;
                continue;
            }
            for (int c = 0; c < 3; ++c)
                if (tri[c] == v) tri[c] = u;
            vt_[uu].push_back(t);
        }
        vt_[vv].clear();
        vt_[vv].shrink_to_fit();
        // Drop dead triangles from u's list so that it stays short.
        auto& list = vt_[uu];
        list.erase(std::remove_if(list.begin(), list.end(),
                                  [&](int t) { return tri_dead_[static_cast<std::size_t>(t)]; }),
                   list.end());
        pos_[uu] = x;
        q_[uu] += q_[vv];
        boundary_vertex_[uu] = boundary_vertex_[uu] | boundary_vertex_[vv];
        vert_dead_[vv] = 1;
        ++stamp_[uu];
        // Every edge at u has a new cost (its old entries die with u's old stamp); edges
        // elsewhere keep theirs.
        ring(u, ring_u_);
        for (const int w : ring_u_) push(u, w);
    }

    const QuadricDecimationParams& params_;
    std::vector<Vec3d> pos_;
    std::vector<Eigen::Vector3i> tris_;
    std::vector<char> tri_dead_, vert_dead_, boundary_vertex_;
    std::vector<uint32_t> stamp_;
    std::vector<Quadric> q_;
    std::vector<std::vector<int>> vt_;
    std::priority_queue<Candidate, std::vector<Candidate>, Costlier> queue_;
    std::size_t live_ = 0;
    std::vector<int> ring_u_, ring_v_, common_;
};

}  // namespace

QuadricDecimationResult decimate_quadric(const Mesh& mesh, const QuadricDecimationParams& params) {
    auto fail = [](const std::string& what) { throw InvalidArgument("decimate_quadric: " + what); };
    if (params.target_triangles == 0 && !(params.target_ratio > 0.0 && params.target_ratio <= 1.0))
        fail("set target_triangles > 0 or target_ratio in (0, 1] (got ratio " +
             std::to_string(params.target_ratio) + ")");
    if (!(params.boundary_weight >= 0.0) || !std::isfinite(params.boundary_weight))
        fail("boundary_weight must be >= 0 (got " + std::to_string(params.boundary_weight) + ")");
    if (std::isnan(params.max_error)) fail("max_error must not be NaN");
    mesh.validate();
    for (const auto& v : mesh.vertices)
        if (!v.allFinite()) fail("the mesh has a non-finite vertex");
    const std::size_t target =
        params.target_triangles > 0
            ? params.target_triangles
            : static_cast<std::size_t>(
                  std::llround(params.target_ratio * static_cast<double>(mesh.triangles.size())));
    QuadricDecimationResult out;
    if (mesh.triangles.size() <= target) {
        out.mesh = mesh;
        out.reached_target = true;
        return out;
    }
    Decimator d(mesh, params);
    d.run(target, out);
    out.mesh = d.result(mesh);
    if (params.progress != nullptr) report_progress(*params.progress, 1.0, "quadric decimation");
    return out;
}

}  // namespace pointkit
