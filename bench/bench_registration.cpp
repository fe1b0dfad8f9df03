// SPDX-License-Identifier: BSD-3-Clause
// ICP rows: point-to-point and point-to-plane ICP in pointkit, PCL (IterativeClosestPoint /
// IterativeClosestPointWithNormals) and Open3D (RegistrationICP) on the same clouds, the same
// start, max correspondence distance and iteration budget.
// - milk scene down-sampled at 5 mm (normals r = 25 mm), source = the scene moved by 0.1 rad about
//   its centroid and 1 cm, target = the scene; max distance 5 cm, at most 50 iterations.
// - Stanford bunny bun045 -> bun000 (each down-sampled at 2 mm), start = bun.conf ground truth
//   perturbed by 0.05 rad / 5 mm; max distance 1 cm, at most 50 iterations.
// Every library does the same work inside the timed call: pointkit builds its target k-d tree
// there (its API takes a prebuilt tree, which an application reuses across calls, but Open3D's
// RegistrationICP cannot be given one and PCL rebuilds its own when the target is set), and
// every library is given the same precomputed normals (both clouds carry them; only
// point-to-plane reads the target's). The check column prints the final RMSE at the max
// distance (each library's own figure) and the iterations. The ", 30 iterations" rows turn
// every stopping test off so that the three do the same number of iterations.
// The last row is global alignment (FPFH + RANSAC with pre-rejection) against PCL's
// SampleConsensusPrerejective, see add_prerejective_case.

// PCL's registration templates (Umeyama, symmetric point-to-plane) trip GCC 12's SSE bounds
// analysis when instantiated here; not our code.
#pragma GCC diagnostic ignored "-Warray-bounds"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuse-after-free"

#include <cmath>
#include <cstdlib>
#include <memory>
#include <numbers>
#include <string>

#include <fmt/core.h>
#include <open3d/pipelines/registration/GeneralizedICP.h>
#include <open3d/pipelines/registration/Registration.h>
#include <open3d/pipelines/registration/TransformationEstimation.h>
#include <pcl/registration/gicp.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/sample_consensus_prerejective.h>

#include "../tests/support/bunny_conf.hpp"
#include "../tests/support/prerejective_case.hpp"
#include "bench_common.hpp"
#include "oracle_convert.hpp"
#include "pointkit/core/transforms.hpp"
#include "pointkit/features/normals.hpp"
#include "pointkit/filters/voxel_grid.hpp"
#include "pointkit/io/point_cloud_io.hpp"
#include "pointkit/registration/gicp.hpp"
#include "pointkit/registration/icp.hpp"
#include "pointkit/registration/sample_consensus_prerejective.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit::bench {

namespace {

constexpr const char* kMilkScene =
    "pcl-tutorials/correspondence_grouping/milk_cartoon_all_small_clorox.pcd";
constexpr const char* kBunnyDir = "stanford-bunny-scans";
constexpr int kMaxIterations = 50;
// Same stopping thresholds for all: PCL's transformation epsilon 1e-10 (translation^2, and
// 1 - 1e-10 for the rotation cosine), Open3D's relative fitness/RMSE 1e-6.
constexpr double kTranslationThreshold = 1e-5;       // [m]
constexpr double kRotationThreshold = 1.4142136e-5;  // acos(1 - 1e-10) [rad]
constexpr double kRelativeMse = 1e-6;
// PCL evaluates that rotation test on its float increment: cos = 0.5 * (trace - 1) with a float
// trace, which rounds to exactly 3 (cos = 1, test passed) for any angle below about 3.45e-4 rad
// (3 - angle^2 within half an ulp of 3, 2^-23). pointkit's double test is given that effective
// threshold in the converged ICP rows, so both stop on the same criterion.
constexpr double kPclEffectiveRotationThreshold = 3.45e-4;  // [rad]

/// Exposes the iteration count PCL keeps protected.
template <typename Base>
struct Counted : Base {
    [[nodiscard]] int iterations() const { return this->nr_iterations_; }
};
using PclIcp = Counted<pcl::IterativeClosestPoint<pcl::PointNormal, pcl::PointNormal>>;
using PclIcpNormals =
    Counted<pcl::IterativeClosestPointWithNormals<pcl::PointNormal, pcl::PointNormal>>;

/// Iterations of the fixed-budget rows: every library runs exactly this many (all stopping
/// tests off), which compares the cost of the same work where the stopping rules differ
/// (Open3D stops on absolute fitness and RMSE changes of 1e-6, far earlier than PCL's
/// transformation epsilon).
constexpr int kFixedIterations = 30;

/// Which stopping rules a row gives every library.
enum class Stop : uint8_t {
    kPcl,     ///< PCL's (transformation epsilon, Euclidean fitness epsilon); Open3D its own
    kFixed,   ///< none: exactly kFixedIterations
    kOpen3d,  ///< Open3D's (fitness and inlier RMSE change < 1e-6) in pointkit and Open3D; no PCL
};
/// Open3D's relative_fitness and relative_rmse (its defaults), in the converged rows.
constexpr double kOpen3dRelative = 1e-6;
/// Largest pose-entry difference between two Open3D runs that stopped at the same iteration.
constexpr double kSamePose = 1e-9;

open3d::pipelines::registration::RegistrationResult run_open3d(
    const open3d::geometry::PointCloud& src, const open3d::geometry::PointCloud& tgt, float max_d,
    const Eigen::Matrix4d& init, bool plane, int iterations, bool fixed) {
    using namespace open3d::pipelines::registration;
    const ICPConvergenceCriteria crit =
        fixed ? ICPConvergenceCriteria(0.0, 0.0, iterations)
              : ICPConvergenceCriteria(kOpen3dRelative, kOpen3dRelative, iterations);
    if (plane)
        return RegistrationICP(src, tgt, max_d, init, TransformationEstimationPointToPlane(), crit);
    return RegistrationICP(src, tgt, max_d, init, TransformationEstimationPointToPoint(), crit);
}

template <typename Reg>
int run_pcl(Reg& reg, const pcl::PointCloud<pcl::PointNormal>::Ptr& src,
            const pcl::PointCloud<pcl::PointNormal>::Ptr& tgt, float max_d,
            const Eigen::Matrix4d& init, Eigen::Matrix4f& T, bool fixed = false) {
    reg.setInputSource(src);
    reg.setInputTarget(tgt);
    reg.setMaxCorrespondenceDistance(max_d);
    if (fixed) {
        reg.setMaximumIterations(kFixedIterations);
        reg.setTransformationEpsilon(0.0);
        reg.setTransformationRotationEpsilon(2.0);  // cos(angle) >= 2 never holds
        reg.setEuclideanFitnessEpsilon(0.0);
        reg.getConvergeCriteria()->setAbsoluteMSE(0.0);
    } else {
        reg.setMaximumIterations(kMaxIterations);
        reg.setTransformationEpsilon(kTranslationThreshold * kTranslationThreshold);
        reg.setTransformationRotationEpsilon(std::cos(kRotationThreshold));
        reg.setEuclideanFitnessEpsilon(kRelativeMse);
    }
    pcl::PointCloud<pcl::PointNormal> aligned;
    reg.align(aligned, init.cast<float>());
    T = reg.getFinalTransformation();
    return reg.iterations();
}

Isometry3d offset_about(const Eigen::Vector3d& centroid, double angle, double shift) {
    const Eigen::Vector3d axis = Eigen::Vector3d(1.0, -2.0, 1.5).normalized();
    Isometry3d T = Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
    T.translation() =
        centroid - T.linear() * centroid + shift * Eigen::Vector3d(1, 1, -1).normalized();
    return T;
}

Eigen::Vector3d centroid_of(const PointCloud& c) {
    Eigen::Vector3d s = Eigen::Vector3d::Zero();
    int n = 0;
    for (const auto& p : c.positions)
        if (is_finite(p)) {
            s += p.cast<double>();
            ++n;
        }
    return n > 0 ? Eigen::Vector3d(s / n) : s;
}

struct Pair {
    std::string dataset;
    std::shared_ptr<PointCloud> source, target;  // finite points with finite normals
    Isometry3d T_init = Isometry3d::Identity();
    float max_distance = 0.05f;
};

PointCloud keep_valid(const PointCloud& c) {
    Indices keep;
    for (std::size_t i = 0; i < c.size(); ++i)
        if (is_finite(c.positions[i]) && is_finite(c.normals[i]))
            keep.push_back(static_cast<int>(i));
    return select(c, keep);
}

void add_pair_cases(const Context& ctx, const Pair& pair, std::vector<Case>& cases) {
    const int threads = ctx.threads;
    auto pk_tree = std::make_shared<KdTree>(*pair.target);
    auto pcl_src = to_pcl_point_normal(*pair.source);
    auto pcl_tgt = to_pcl_point_normal(*pair.target);
    auto o3_src = std::make_shared<open3d::geometry::PointCloud>();
    auto o3_tgt = std::make_shared<open3d::geometry::PointCloud>();
    for (auto [from, to] : {std::pair{pair.source, o3_src}, std::pair{pair.target, o3_tgt}}) {
        for (std::size_t i = 0; i < from->size(); ++i) {
            to->points_.push_back(from->positions[i].cast<double>());
            to->normals_.push_back(from->normals[i].cast<double>());
        }
    }
    const Eigen::Matrix4d init = pair.T_init.matrix();
    const float max_d = pair.max_distance;
    for (const Stop stop : {Stop::kPcl, Stop::kFixed, Stop::kOpen3d})
        for (IcpMethod method : {IcpMethod::kPointToPoint, IcpMethod::kPointToPlane}) {
            const bool plane = method == IcpMethod::kPointToPlane;
            const bool fixed = stop == Stop::kFixed;
            const std::string name =
                stop == Stop::kPcl ? fmt::format("ICP {} d={} m", to_string(method), max_d)
                : stop == Stop::kFixed
                    ? fmt::format("ICP {} d={} m, {} iterations", to_string(method), max_d,
                                  kFixedIterations)
                    : fmt::format("ICP {} d={} m, Open3D's stop", to_string(method), max_d);
            Case c{name, pair.dataset, {}, {}, {}};
            auto pk_out = std::make_shared<IcpResult>();
            const IcpCriteria criteria =
                stop == Stop::kFixed ? IcpCriteria{.max_iterations = kFixedIterations,
                                                   .translation_threshold = 0.0,
                                                   .rotation_threshold = 0.0,
                                                   .relative_mse = 0.0,
                                                   .absolute_mse = 0.0}
                : stop == Stop::kPcl
                    ? IcpCriteria{.max_iterations = kMaxIterations,
                                  .translation_threshold = kTranslationThreshold,
                                  .rotation_threshold = kPclEffectiveRotationThreshold,
                                  .relative_mse = kRelativeMse}
                    : IcpCriteria{.max_iterations = kMaxIterations,
                                  .translation_threshold = 0.0,
                                  .rotation_threshold = 0.0,
                                  .relative_mse = 0.0,
                                  .absolute_mse = 0.0,
                                  .relative_fitness = kOpen3dRelative,
                                  .relative_rmse = kOpen3dRelative};
            c.pointkit = Impl{{},
                              [=] {
                                  const KdTree tree(*pair.target);
                                  *pk_out = icp(*pair.source, *pair.target, tree,
                                                {.method = method,
                                                 .max_correspondence_distance = max_d,
                                                 .criteria = criteria,
                                                 .threads = threads,
                                                 .record_history = false},
                                                pair.T_init);
                              },
                              [=] {
                                  return fmt::format("rmse {:.3e} fit {:.3f} it {} ({})",
                                                     pk_out->inlier_rmse, pk_out->fitness,
                                                     pk_out->iterations, to_string(pk_out->stop));
                              }};
            auto pcl_rmse = std::make_shared<double>(0.0);
            auto pcl_it = std::make_shared<int>(0);
            auto pcl_T = std::make_shared<Eigen::Matrix4f>(Eigen::Matrix4f::Identity());
            if (stop != Stop::kOpen3d)
                c.pcl = Impl{
                    {},
                    [=] {
                        if (plane) {
                            PclIcpNormals reg;
                            *pcl_it = run_pcl(reg, pcl_src, pcl_tgt, max_d, init, *pcl_T, fixed);
                        } else {
                            PclIcp reg;
                            *pcl_it = run_pcl(reg, pcl_src, pcl_tgt, max_d, init, *pcl_T, fixed);
                        }
                    },
                    [=] {
                        // Same evaluation as pointkit's (RMSE of the pairs within max distance).
                        Isometry3d T;
                        T.matrix() = pcl_T->cast<double>();
                        const auto q = evaluate_alignment(*pair.source, *pk_tree, T, max_d);
                        return fmt::format("rmse {:.3e} fit {:.3f} it {}", q.inlier_rmse, q.fitness,
                                           *pcl_it);
                    }};
            auto o3_out = std::make_shared<open3d::pipelines::registration::RegistrationResult>();
            c.open3d = Impl{
                {},
                [=] {
                    *o3_out = run_open3d(*o3_src, *o3_tgt, max_d, init, plane,
                                         fixed ? kFixedIterations : kMaxIterations, fixed);
                },
                [=] {
                    // Open3D 0.16 does not report its iteration count: the smallest budget that
                    // gives the same pose (runs stop at the same point for any larger budget;
                    // with 2 threads Open3D's sums are not bitwise reproducible, hence a
                    // tolerance far below one converged step).
                    int lo = fixed ? kFixedIterations : 1;
                    int hi = fixed ? kFixedIterations : kMaxIterations;
                    while (lo < hi) {
                        const int mid = (lo + hi) / 2;
                        const auto r = run_open3d(*o3_src, *o3_tgt, max_d, init, plane, mid, fixed);
                        if ((r.transformation_ - o3_out->transformation_).cwiseAbs().maxCoeff() <
                            kSamePose)
                            hi = mid;
                        else
                            lo = mid + 1;
                    }
                    return fmt::format("rmse {:.3e} fit {:.3f} it {}", o3_out->inlier_rmse_,
                                       o3_out->fitness_, lo);
                }};
            cases.push_back(std::move(c));
        }
    // Generalized ICP (plane-to-plane, covariances of 20 neighbours, epsilon 1e-3) in all three;
    // each builds its target tree and computes both clouds' covariances inside the timed call.
    Case g{fmt::format("GICP d={} m", max_d), pair.dataset, {}, {}, {}};
    auto gk_out = std::make_shared<IcpResult>();
    g.pointkit =
        Impl{{},
             [=] {
                 const KdTree tree(*pair.target);
                 *gk_out = gicp(*pair.source, *pair.target, tree,
                                {.max_correspondence_distance = max_d,
                                 .criteria = {.max_iterations = kMaxIterations,
                                              .translation_threshold = kTranslationThreshold,
                                              .rotation_threshold = kRotationThreshold,
                                              .relative_mse = kRelativeMse},
                                 .threads = threads,
                                 .record_history = false},
                                pair.T_init);
             },
             [=] {
                 return fmt::format("rmse {:.3e} fit {:.3f} it {} ({})", gk_out->inlier_rmse,
                                    gk_out->fitness, gk_out->iterations, to_string(gk_out->stop));
             }};
    auto gp_T = std::make_shared<Eigen::Matrix4f>(Eigen::Matrix4f::Identity());
    auto gp_it = std::make_shared<int>(0);
    g.pcl = Impl{
        {},
        [=] {
            Counted<pcl::GeneralizedIterativeClosestPoint<pcl::PointNormal, pcl::PointNormal>> reg;
            reg.setInputSource(pcl_src);
            reg.setInputTarget(pcl_tgt);
            reg.setMaxCorrespondenceDistance(max_d);
            reg.setMaximumIterations(kMaxIterations);
            // Not squared, unlike the ICP rows: GICP's own convergence test compares each
            // element of the transform's change with these epsilons directly.
            reg.setTransformationEpsilon(kTranslationThreshold);
            reg.setRotationEpsilon(kRotationThreshold);
            pcl::PointCloud<pcl::PointNormal> aligned;
            reg.align(aligned, init.cast<float>());
            *gp_T = reg.getFinalTransformation();
            *gp_it = reg.iterations();
        },
        [=] {
            Isometry3d T;
            T.matrix() = gp_T->cast<double>();
            const auto q = evaluate_alignment(*pair.source, *pk_tree, T, max_d);
            return fmt::format("rmse {:.3e} fit {:.3f} it {}", q.inlier_rmse, q.fitness, *gp_it);
        }};
    auto go_out = std::make_shared<open3d::pipelines::registration::RegistrationResult>();
    g.open3d = Impl{
        {},
        [=] {
            using namespace open3d::pipelines::registration;
            *go_out = RegistrationGeneralizedICP(
                *o3_src, *o3_tgt, max_d, init, TransformationEstimationForGeneralizedICP(),
                ICPConvergenceCriteria(1e-6, 1e-6, kMaxIterations));
        },
        [=] {
            return fmt::format("rmse {:.3e} fit {:.3f}", go_out->inlier_rmse_, go_out->fitness_);
        }};
    cases.push_back(std::move(g));
}

/// Global alignment without an initial guess (tests/support/prerejective_case.hpp): pointkit's
/// sample_consensus_prerejective and pcl::SampleConsensusPrerejective on the same FPFH features
/// and settings (10000 hypotheses), bun045 -> bun000 at 5 mm. Both build their target search
/// trees inside the timed call; the check prints the pose error against bun.conf and the
/// inlier fraction. (Open3D's RANSAC-on-features has a different hypothesis test, so no
/// Open3D column.)
void add_prerejective_case(const Context& ctx, std::vector<Case>& cases) {
    auto c = std::make_shared<testing::PrerejectiveCase>(
        testing::make_prerejective_case(ctx.data(kBunnyDir)));
    const int threads = ctx.threads;
    const auto error_of = [c](const Isometry3d& T) {
        const PoseDifference d = pose_difference(T, c->T_target_source_truth);
        return fmt::format("{:.2f} deg {:.2f} mm", d.angle * 180.0 / std::numbers::pi,
                           d.translation * 1e3);
    };
    Case k{"SampleConsensusPrerejective FPFH, 10000 hypotheses",
           fmt::format("bunny 045->000 5 mm {}/{}", c->source.size(), c->target.size()),
           {},
           {},
           {}};
    auto pk_out = std::make_shared<PrerejectiveResult>();
    k.pointkit = Impl{
        {},
        [=] {
            const KdTree tree(c->target);
            PrerejectiveParams params = c->params;
            params.threads = threads;
            *pk_out = sample_consensus_prerejective(c->source, c->source_features, c->target,
                                                    c->target_features, tree, params);
        },
        [=] {
            return fmt::format("{} inliers {:.3f}",
                               error_of(pk_out->T_target_source.cast<double>()), pk_out->fitness);
        }};
    auto pcl_T = std::make_shared<Eigen::Matrix4f>(Eigen::Matrix4f::Identity());
    auto pcl_fraction = std::make_shared<float>(0.0f);
    k.pcl = Impl{{},
                 [=] {
                     const testing::PclPrerejectiveOutcome out =
                         testing::run_pcl_prerejective(*c, 1u);
                     *pcl_T = out.T_target_source;
                     *pcl_fraction = out.inlier_fraction;
                 },
                 [=] {
                     Isometry3d T;
                     T.matrix() = pcl_T->cast<double>();
                     return fmt::format("{} inliers {:.3f}", error_of(T), *pcl_fraction);
                 }};
    cases.push_back(std::move(k));
}

void add_cases(const Context& ctx, std::vector<Case>& cases) {
    if (ctx.has_data(kMilkScene)) {
        const PointCloud scene = read_point_cloud(ctx.data(kMilkScene));
        PointCloud cloud = voxel_grid(scene, {.leaf_size = Eigen::Vector3f::Constant(0.005f)});
        cloud = keep_valid(with_normals(cloud, {.radius = 0.025f}));
        Pair p;
        p.target = std::make_shared<PointCloud>(cloud);
        const Isometry3d offset = offset_about(centroid_of(cloud), 0.1, 0.01);
        p.source = std::make_shared<PointCloud>(transform_cloud(cloud, offset.cast<float>()));
        p.dataset = fmt::format("milk scene 5 mm {}k", cloud.size() / 1000);
        p.max_distance = 0.05f;
        add_pair_cases(ctx, p, cases);
    }
    const std::string conf = std::string(kBunnyDir) + "/bun.conf";
    if (ctx.has_data(conf) && ctx.has_data(std::string(kBunnyDir) + "/bun000.ply")) {
        Isometry3d T_gt;
        if (!testing::bunny_relative_pose(testing::parse_bunny_conf(ctx.data(conf)), "bun000.ply",
                                          "bun045.ply", T_gt))
            return;
        auto load = [&](const char* name) {
            PointCloud c = read_point_cloud(ctx.data(std::string(kBunnyDir) + "/" + name));
            c = voxel_grid(c, {.leaf_size = Eigen::Vector3f::Constant(0.002f)});
            c = with_normals(c, {.k = 10, .viewpoint = Eigen::Vector3f(0, 0, 1)});
            return keep_valid(c);
        };
        Pair p;
        p.target = std::make_shared<PointCloud>(load("bun000.ply"));
        p.source = std::make_shared<PointCloud>(load("bun045.ply"));
        p.T_init = offset_about(T_gt * centroid_of(*p.source), 0.05, 0.005) * T_gt;
        p.dataset = fmt::format("bunny 045->000 2 mm {}k/{}k", p.source->size() / 1000,
                                p.target->size() / 1000);
        p.max_distance = 0.01f;
        add_pair_cases(ctx, p, cases);
        add_prerejective_case(ctx, cases);
    }
}

const Registrar kRegistrar("registration", add_cases);

}  // namespace

}  // namespace pointkit::bench
