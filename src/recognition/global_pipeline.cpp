// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/recognition/global_pipeline.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/core/transforms.hpp"
#include "pointkit/features/global_pfh.hpp"
#include "pointkit/features/normals.hpp"
#include "pointkit/features/vfh.hpp"
#include "pointkit/filters/voxel_grid.hpp"
#include "pointkit/registration/icp.hpp"
#include "pointkit/search/kdtree.hpp"

namespace pointkit {

namespace {

constexpr std::array<GlobalDescriptor, 6> kAllDescriptors = {
    GlobalDescriptor::kVfh, GlobalDescriptor::kCvfh, GlobalDescriptor::kOurCvfh,
    GlobalDescriptor::kEsf, GlobalDescriptor::kGrsd, GlobalDescriptor::kGlobalPfh};

void check_positive(float value, const char* who, const char* name) {
    if (!(value > 0.0f) || !std::isfinite(value)) {
        throw InvalidArgument(std::string(who) + ": " + name + " must be finite and > 0, got " +
                              std::to_string(value));
    }
}

void validate(const GlobalDescriptionParams& p, const char* who) {
    if (!(p.resolution >= 0.0f) || !std::isfinite(p.resolution)) {
        throw InvalidArgument(std::string(who) + ": resolution must be finite and >= 0, got " +
                              std::to_string(p.resolution));
    }
    check_positive(p.normal_radius, who, "normal_radius");
}

void progress(const ProgressCallback* cb, double fraction, std::string_view stage) {
    if (cb != nullptr) report_progress(*cb, fraction, stage);
}

/// Centroid (double sums) of the points with a finite position and normal, as VFH uses them.
Eigen::Vector3f described_centroid(const PointCloud& c) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    std::size_t n = 0;
    for (std::size_t i = 0; i < c.size(); ++i) {
        if (!is_finite(c.positions[i]) || !is_finite(c.normals[i])) continue;
        sum += c.positions[i].cast<double>();
        ++n;
    }
    if (n == 0) return Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
    return (sum / static_cast<double>(n)).cast<float>();
}

/// The rows of one descriptor and the centroid each was computed about.
GlobalSignature signature_of(const PointCloud& c, const KdTree& tree, GlobalDescriptor d,
                             const GlobalDescriptionParams& p, int threads) {
    GlobalSignature s;
    s.descriptor = d;
    const Eigen::Vector3f centroid = described_centroid(c);
    switch (d) {
        case GlobalDescriptor::kVfh:
            s.rows = compute_vfh(c, {.viewpoint = Eigen::Vector3f::Zero()}).descriptors;
            break;
        case GlobalDescriptor::kCvfh: {
            CvfhParams cp = p.cvfh;
            cp.threads = threads;
            CvfhResult r = compute_cvfh(c, cp);
            s.rows = std::move(r.descriptors);
            s.centroids = std::move(r.centroids);
            break;
        }
        case GlobalDescriptor::kOurCvfh: {
            OurCvfhParams op = p.our_cvfh;
            op.cvfh.threads = threads;
            OurCvfhResult r = compute_our_cvfh(c, op);
            s.rows = std::move(r.descriptors);
            // One centroid per region, region_axes frames (rows) per region.
            if (r.region_axes.size() == r.centroids.size()) {
                for (std::size_t g = 0; g < r.centroids.size(); ++g)
                    for (int a = 0; a < r.region_axes[g]; ++a)
                        s.centroids.push_back(r.centroids[g]);
            }
            break;
        }
        case GlobalDescriptor::kEsf:
            s.rows = compute_esf(c, p.esf).descriptors;
            break;
        case GlobalDescriptor::kGrsd: {
            GrsdParams gp = p.grsd;
            gp.threads = threads;
            s.rows = compute_grsd(c, tree, gp).descriptors;
            break;
        }
        case GlobalDescriptor::kGlobalPfh:
            s.rows = compute_global_pfh(c, {.threads = threads}).descriptors;
            break;
    }
    // Rows without a region of their own (one-row descriptors, CVFH's fallback row) use the
    // cluster's centroid.
    if (s.centroids.size() != s.rows.rows()) s.centroids.assign(s.rows.rows(), centroid);
    s.crh = Descriptors("crh", kCrhSize, s.rows.rows());
    for (std::size_t r = 0; r < s.rows.rows(); ++r) {
        std::span<float> out = s.crh.row(r);
        if (!s.rows.is_valid(r) || !is_finite(s.centroids[r])) {
            std::fill(out.begin(), out.end(), std::numeric_limits<float>::quiet_NaN());
            continue;
        }
        const DescriptorResult crh = compute_crh(c, s.centroids[r]);
        std::copy(crh.descriptors.row(0).begin(), crh.descriptors.row(0).end(), out.begin());
    }
    return s;
}

/// Isometry from a rigid 4 x 4 matrix.
Isometry3f to_isometry(const Eigen::Matrix4f& m) {
    Isometry3f T = Isometry3f::Identity();
    T.linear() = m.block<3, 3>(0, 0);
    T.translation() = m.block<3, 1>(0, 3);
    return T;
}

/// GlobalDetection::coverage: the fraction of `model`'s points whose normal faces the sensor
/// (at the origin of `cluster`'s frame) that have a `cluster` point within `distance` once the
/// model is placed by T_sensor_model.
double model_coverage(const PointCloud& model, const PointCloud& cluster,
                      const Isometry3f& T_sensor_model, float distance) {
    if (model.normals.size() != model.size() || cluster.empty()) return 0.0;
    const Eigen::Vector3f sensor = T_sensor_model.inverse().translation();  // model frame
    PointCloud visible;
    for (std::size_t i = 0; i < model.size(); ++i) {
        const Eigen::Vector3f& p = model.positions[i];
        const Eigen::Vector3f& n = model.normals[i];
        if (p.allFinite() && n.allFinite() && n.dot(sensor - p) > 0.0f)
            visible.positions.push_back(p);
    }
    if (visible.positions.empty()) return 0.0;
    visible.width = static_cast<uint32_t>(visible.positions.size());
    const KdTree tree(cluster);
    const AlignmentQuality q =
        evaluate_alignment(visible, tree, T_sensor_model.cast<double>(), distance, 1);
    return static_cast<double>(q.inliers) / static_cast<double>(visible.size());
}

/// A training row of the chosen descriptor.
struct TrainingRow {
    int model = 0;
    int view = 0;
    int row = 0;
    std::span<const float> values;
};

/// A cluster row matched to a training row.
struct Match {
    double distance = 0.0;
    int cluster_row = 0;
    int entry = 0;  ///< index into the training rows
};

}  // namespace

std::string_view to_string(GlobalDescriptor descriptor) {
    switch (descriptor) {
        case GlobalDescriptor::kVfh:
            return "vfh";
        case GlobalDescriptor::kCvfh:
            return "cvfh";
        case GlobalDescriptor::kOurCvfh:
            return "ourcvfh";
        case GlobalDescriptor::kEsf:
            return "esf";
        case GlobalDescriptor::kGrsd:
            return "grsd";
        case GlobalDescriptor::kGlobalPfh:
            return "gpfh";
    }
    return "?";
}

GlobalDescriptor global_descriptor_from_string(std::string_view name) {
    for (const GlobalDescriptor d : kAllDescriptors)
        if (to_string(d) == name) return d;
    throw InvalidArgument("unknown global descriptor '" + std::string(name) +
                          "' (vfh, cvfh, ourcvfh, esf, grsd, gpfh)");
}

std::span<const GlobalDescriptor> all_global_descriptors() { return kAllDescriptors; }

double global_l1_distance(std::span<const float> a, std::span<const float> b) {
    if (a.size() != b.size()) {
        throw InvalidArgument("global_l1_distance: rows of " + std::to_string(a.size()) + " and " +
                              std::to_string(b.size()) + " values");
    }
    double s = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i)
        s += std::fabs(static_cast<double>(a[i]) - static_cast<double>(b[i]));
    return std::isnan(s) ? std::numeric_limits<double>::infinity() : s;
}

const GlobalSignature* GlobalTrainingView::find(GlobalDescriptor descriptor) const {
    for (const auto& s : signatures)
        if (s.descriptor == descriptor) return &s;
    return nullptr;
}

GlobalDescription describe_global(const PointCloud& cloud,
                                  std::span<const GlobalDescriptor> descriptors,
                                  const GlobalDescriptionParams& params, int threads) {
    validate(params, "describe_global");
    cloud.validate();
    PointCloud c;
    for (const auto& p : cloud.positions)
        if (is_finite(p)) c.positions.push_back(p);
    if (c.positions.empty())
        throw InvalidArgument("describe_global: the cloud has no finite point");
    c.width = static_cast<uint32_t>(c.positions.size());
    if (params.resolution > 0.0f) {
        c = voxel_grid(
            c, {.leaf_size = Eigen::Vector3f::Constant(params.resolution), .threads = threads});
    }
    const KdTree tree(c);
    NormalResult n = compute_normals(
        c, tree,
        {.radius = params.normal_radius, .viewpoint = Eigen::Vector3f::Zero(), .threads = threads});
    c.normals = std::move(n.normals);
    c.curvatures = std::move(n.curvatures);
    GlobalDescription out;
    for (const GlobalDescriptor d : descriptors)
        out.signatures.push_back(signature_of(c, tree, d, params, threads));
    out.cloud = std::move(c);
    return out;
}

GlobalModel train_global_models(const Mesh& mesh, const std::string& name,
                                const GlobalTrainingParams& params) {
    validate(params.description, "train_global_models");
    if (params.descriptors.empty())
        throw InvalidArgument("train_global_models: descriptors is empty");
    if (params.min_view_points < 1) {
        throw InvalidArgument("train_global_models: min_view_points must be >= 1, got " +
                              std::to_string(params.min_view_points));
    }
    check_positive(params.model_resolution, "train_global_models", "model_resolution");
    ViewSphereParams vp = params.views;
    vp.organized = false;
    vp.normals = false;
    vp.progress = nullptr;
    if (vp.threads == 0) vp.threads = params.threads;
    progress(params.progress, 0.0, "rendering views");
    const ViewSphereResult rendered = render_view_sphere(mesh, vp);
    const auto n = static_cast<int64_t>(rendered.views.size());
    std::vector<GlobalTrainingView> slots(rendered.views.size());
    std::vector<char> kept(rendered.views.size(), 0);
    parallel_for(0, n,
                 [&](int64_t i) {
                     const RenderedView& view = rendered.views[static_cast<std::size_t>(i)];
                     if (finite_indices(view.cloud).size() < 3) return;
                     GlobalDescription d = describe_global(view.cloud, params.descriptors,
                                                           params.description, /*threads=*/1);
                     if (static_cast<int>(d.cloud.size()) < params.min_view_points) return;
                     GlobalTrainingView& v = slots[static_cast<std::size_t>(i)];
                     v.model = name;
                     v.T_model_view = view.T_model_view;
                     v.cloud = std::move(d.cloud);
                     v.signatures = std::move(d.signatures);
                     kept[static_cast<std::size_t>(i)] = 1;
                 },
                 {.threads = params.threads,
                  .grain = 1,
                  .progress = params.progress,
                  .stage = "describing views"});
    GlobalModel model;
    model.name = name;
    PointCloud fused;
    fused.normals.clear();
    for (std::size_t i = 0; i < slots.size(); ++i) {
        if (kept[i] == 0) continue;
        const PointCloud in_model = transform_cloud(slots[i].cloud, slots[i].T_model_view);
        fused.positions.insert(fused.positions.end(), in_model.positions.begin(),
                               in_model.positions.end());
        fused.normals.insert(fused.normals.end(), in_model.normals.begin(), in_model.normals.end());
        model.views.push_back(std::move(slots[i]));
    }
    fused.width = static_cast<uint32_t>(fused.positions.size());
    if (model.views.empty()) {
        throw InvalidArgument("train_global_models: no view of '" + name + "' has " +
                              std::to_string(params.min_view_points) +
                              " points or more after down-sampling (does the mesh render empty, "
                              "or is it not in metres?)");
    }
    model.cloud =
        voxel_grid(fused, {.leaf_size = Eigen::Vector3f::Constant(params.model_resolution),
                           .threads = params.threads});
    progress(params.progress, 1.0, "done");
    return model;
}

GlobalPipelineResult recognize_global(const PointCloud& scene, std::span<const GlobalModel> models,
                                      const GlobalPipelineParams& params) {
    constexpr const char* kWho = "recognize_global";
    validate(params.description, kWho);
    if (params.nn < 1)
        throw InvalidArgument("recognize_global: nn must be >= 1, got " +
                              std::to_string(params.nn));
    if (params.icp_iterations < 0) {
        throw InvalidArgument("recognize_global: icp_iterations must be >= 0, got " +
                              std::to_string(params.icp_iterations));
    }
    check_positive(params.icp_max_distance, kWho, "icp_max_distance");
    check_positive(params.inlier_threshold, kWho, "inlier_threshold");
    if (!(params.min_score >= 0.0f && params.min_score <= 1.0f)) {
        throw InvalidArgument("recognize_global: min_score must be in [0, 1], got " +
                              std::to_string(params.min_score));
    }
    if (!(params.min_coverage >= 0.0f && params.min_coverage <= 1.0f)) {
        throw InvalidArgument("recognize_global: min_coverage must be in [0, 1], got " +
                              std::to_string(params.min_coverage));
    }
    if (models.empty()) throw InvalidArgument("recognize_global: no models given");
    scene.validate();
    if (finite_indices(scene).empty())
        throw InvalidArgument("recognize_global: the scene has no finite point");

    // The training rows of the chosen descriptor.
    std::vector<TrainingRow> entries;
    for (std::size_t m = 0; m < models.size(); ++m) {
        if (models[m].cloud.empty()) {
            throw InvalidArgument("recognize_global: model '" + models[m].name +
                                  "' has no fused cloud");
        }
        for (std::size_t v = 0; v < models[m].views.size(); ++v) {
            const GlobalSignature* s = models[m].views[v].find(params.descriptor);
            if (s == nullptr) {
                throw InvalidArgument("recognize_global: model '" + models[m].name +
                                      "' was not trained with " +
                                      std::string(to_string(params.descriptor)));
            }
            for (std::size_t r = 0; r < s->rows.rows(); ++r) {
                if (!s->rows.is_valid(r)) continue;
                entries.push_back({static_cast<int>(m), static_cast<int>(v), static_cast<int>(r),
                                   s->rows.row(r)});
            }
        }
    }
    std::vector<KdTree> trees;
    trees.reserve(models.size());
    for (const auto& m : models) trees.emplace_back(m.cloud);
    // ICP's search structure over each model, built once for all its hypotheses and both passes.
    std::vector<IcpTarget> icp_targets;
    icp_targets.reserve(models.size());
    for (std::size_t m = 0; m < models.size(); ++m)
        icp_targets.emplace_back(models[m].cloud, trees[m]);

    // Work in the sensor frame: the view-dependent descriptors assume the camera at the origin.
    const Isometry3f T_scene_sensor =
        Eigen::Translation3f(scene.sensor_origin) * scene.sensor_orientation.normalized();
    const bool moved = !T_scene_sensor.matrix().isIdentity(0.0f);
    const PointCloud sensor_cloud =
        moved ? transform_cloud(scene, T_scene_sensor.inverse()) : scene;

    GlobalPipelineResult result;
    progress(params.progress, 0.0, "segmentation");
    TabletopParams tp = params.segmentation;
    if (tp.threads == 0) tp.threads = params.threads;
    tp.progress = nullptr;
    const TabletopResult seg = segment_tabletop(sensor_cloud, tp);
    result.plane_found = seg.success;
    if (!seg.success) {
        progress(params.progress, 1.0, "done");
        return result;
    }
    {
        // Plane coefficients back in the scene frame: n_s = R n, d_s = d - n_s . t.
        const Eigen::Vector3f nrm = T_scene_sensor.linear() * seg.plane.coefficients.head<3>();
        result.plane << nrm, seg.plane.coefficients[3] - nrm.dot(T_scene_sensor.translation());
    }

    const std::array<GlobalDescriptor, 1> chosen{params.descriptor};
    const std::size_t nclusters = seg.clusters.size();
    for (std::size_t ci = 0; ci < nclusters; ++ci) {
        progress(params.progress,
                 0.1 + 0.9 * static_cast<double>(ci) / static_cast<double>(nclusters), "clusters");
        GlobalCluster cluster;
        cluster.indices = seg.clusters[ci];
        PointCloud raw;
        raw.positions.reserve(cluster.indices.size());
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        for (const int i : cluster.indices) {
            raw.positions.push_back(sensor_cloud.positions[static_cast<std::size_t>(i)]);
            sum += scene.positions[static_cast<std::size_t>(i)].cast<double>();
        }
        raw.width = static_cast<uint32_t>(raw.positions.size());
        cluster.centroid = (sum / static_cast<double>(cluster.indices.size())).cast<float>();
        const GlobalDescription desc =
            describe_global(raw, chosen, params.description, params.threads);
        const GlobalSignature& sig = desc.signatures.front();
        cluster.points = desc.cloud.size();

        // The N nearest training rows per cluster row, pooled, sorted, de-duplicated.
        std::vector<Match> pool;
        for (std::size_t r = 0; r < sig.rows.rows(); ++r) {
            if (!sig.rows.is_valid(r)) continue;
            std::vector<Match> near;
            near.reserve(entries.size());
            for (std::size_t e = 0; e < entries.size(); ++e) {
                const double d = global_l1_distance(sig.rows.row(r), entries[e].values);
                if (std::isfinite(d)) near.push_back({d, static_cast<int>(r), static_cast<int>(e)});
            }
            const auto by_distance = [](const Match& a, const Match& b) {
                return a.distance != b.distance ? a.distance < b.distance : a.entry < b.entry;
            };
            const std::size_t k = std::min<std::size_t>(near.size(), params.nn);
            std::partial_sort(near.begin(), near.begin() + static_cast<std::ptrdiff_t>(k),
                              near.end(), by_distance);
            pool.insert(pool.end(), near.begin(), near.begin() + static_cast<std::ptrdiff_t>(k));
        }
        std::stable_sort(pool.begin(), pool.end(), [](const Match& a, const Match& b) {
            return a.distance != b.distance ? a.distance < b.distance : a.entry < b.entry;
        });
        std::vector<Match> matches;
        for (const Match& m : pool) {
            const bool seen = std::any_of(matches.begin(), matches.end(),
                                          [&](const Match& o) { return o.entry == m.entry; });
            if (!seen) matches.push_back(m);
            if (static_cast<int>(matches.size()) == params.nn) break;
        }

        // Roll hypotheses: T_sensor_model = T_sensor_view * T_model_view^-1.
        std::vector<GlobalDetection> hyps;
        for (const Match& m : matches) {
            const TrainingRow& e = entries[static_cast<std::size_t>(m.entry)];
            const GlobalModel& model = models[static_cast<std::size_t>(e.model)];
            const GlobalTrainingView& view = model.views[static_cast<std::size_t>(e.view)];
            const GlobalSignature& vs = *view.find(params.descriptor);
            const auto r = static_cast<std::size_t>(m.cluster_row);
            const auto vr = static_cast<std::size_t>(e.row);
            if (!sig.crh.is_valid(r) || !vs.crh.is_valid(vr)) continue;
            const std::vector<CrhRoll> rolls = align_crh(
                sig.crh.row(r), vs.crh.row(vr), sig.centroids[r], vs.centroids[vr], params.crh);
            for (const CrhRoll& roll : rolls) {
                GlobalDetection h;
                h.model = e.model;
                h.model_name = model.name;
                h.view = e.view;
                h.view_row = e.row;
                h.cluster = static_cast<int>(ci);
                h.descriptor_distance = m.distance;
                h.roll_deg = roll.angle_deg;
                // Kept in the sensor frame until the end.
                h.T_scene_model = to_isometry(roll.T_input_target) * view.T_model_view.inverse();
                hyps.push_back(std::move(h));
            }
        }

        // ICP of the cluster onto each hypothesis' model, then the inlier count.
        parallel_for(0, static_cast<int64_t>(hyps.size()),
                     [&](int64_t hi) {
                         GlobalDetection& h = hyps[static_cast<std::size_t>(hi)];
                         const auto mi = static_cast<std::size_t>(h.model);
                         Isometry3d T_model_cluster = h.T_scene_model.inverse().cast<double>();
                         if (params.icp_iterations > 0) {
                             TwoStageIcpParams ip;
                             ip.coarse.max_correspondence_distance = params.icp_max_distance;
                             ip.fine.max_correspondence_distance = 2.0f * params.inlier_threshold;
                             for (IcpParams* s : {&ip.coarse, &ip.fine}) {
                                 s->criteria.max_iterations = params.icp_iterations;
                                 s->threads = 1;
                                 s->record_history = false;
                             }
                             const IcpResult r =
                                 icp_two_stage(desc.cloud, icp_targets[mi], ip, T_model_cluster);
                             T_model_cluster = r.T_target_source;
                             h.icp_rmse = r.inlier_rmse;
                         }
                         const AlignmentQuality q = evaluate_alignment(
                             desc.cloud, trees[mi], T_model_cluster, params.inlier_threshold, 1);
                         h.inliers = q.inliers;
                         h.score = cluster.points > 0 ? static_cast<double>(q.inliers) /
                                                            static_cast<double>(cluster.points)
                                                      : 0.0;
                         h.T_scene_model = T_scene_sensor * T_model_cluster.inverse().cast<float>();
                     },
                     {.threads = params.threads, .grain = 1});
        std::stable_sort(hyps.begin(), hyps.end(),
                         [](const GlobalDetection& a, const GlobalDetection& b) {
                             if (a.inliers != b.inliers) return a.inliers > b.inliers;
                             return a.descriptor_distance < b.descriptor_distance;
                         });
        for (std::size_t k = 0; k < hyps.size(); ++k) hyps[k].rank = static_cast<int>(k);
        if (!hyps.empty()) {
            GlobalDetection& best = hyps.front();
            best.coverage = model_coverage(
                models[static_cast<std::size_t>(best.model)].cloud, desc.cloud,
                T_scene_sensor.inverse() * best.T_scene_model, params.inlier_threshold);
            if (best.score >= static_cast<double>(params.min_score) &&
                best.coverage >= static_cast<double>(params.min_coverage))
                result.detections.push_back(best);
        }
        cluster.hypotheses = std::move(hyps);
        result.clusters.push_back(std::move(cluster));
    }
    progress(params.progress, 1.0, "done");
    return result;
}

}  // namespace pointkit
