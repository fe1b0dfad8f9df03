// SPDX-License-Identifier: BSD-3-Clause
// pointkit features <vfh|cvfh|ourcvfh|esf|gfpfh|grsd|gpfh|crh> CLUSTER -o OUT: global
// descriptors of a whole cluster (one row, or one per region for CVFH / OUR-CVFH), written in
// the PCD layout PCL loads into its signature type. Adds its subcommands to `pointkit features`
// (registered after it); normals are computed when the input has none.

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "cli_common.hpp"
#include "pointkit/core/error.hpp"
#include "pointkit/core/parallel.hpp"
#include "pointkit/features/crh.hpp"
#include "pointkit/features/cvfh.hpp"
#include "pointkit/features/esf.hpp"
#include "pointkit/features/gfpfh.hpp"
#include "pointkit/features/global_pfh.hpp"
#include "pointkit/features/grsd.hpp"
#include "pointkit/features/normals.hpp"
#include "pointkit/features/vfh.hpp"
#include "pointkit/io/point_cloud_io.hpp"

namespace pointkit::cli {

namespace {

struct GlobalOptions {
    std::string name;
    std::string input;
    std::string output;
    float normal_radius = 0.01f;
    std::string viewpoint = "0,0,0";
    uint32_t seed = 1;
    int samples = 20000;
    double leaf = 0.01;
    float label_radius = 0.01f;
    float width = 0.01f;
    int threads = 0;
    std::string encoding = "binary";
};

struct GlobalOutput {
    Descriptors descriptors;
    std::string note;
};

using GlobalFunction =
    std::function<GlobalOutput(const PointCloud&, const GlobalOptions&, const ProgressCallback*)>;

struct GlobalEntry {
    const char* name;
    const char* help;
    bool needs_normals;
    GlobalFunction compute;
};

Eigen::Vector3f centroid_of(const PointCloud& c) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    std::size_t n = 0;
    for (const auto& p : c.positions)
        if (is_finite(p)) {
            sum += p.cast<double>();
            ++n;
        }
    if (n == 0) throw InvalidArgument("the cloud has no finite point");
    return (sum / static_cast<double>(n)).cast<float>();
}

const std::vector<GlobalEntry>& global_table() {
    static const std::vector<GlobalEntry> table = {
        {"vfh", "Viewpoint Feature Histogram, 308 bins (pcl::VFHSignature308)", true,
         [](const PointCloud& c, const GlobalOptions& o, const ProgressCallback*) {
             VfhParams p;
             p.viewpoint = parse_vector3(o.viewpoint, "--viewpoint");
             return GlobalOutput{compute_vfh(c, p).descriptors, "viewpoint " + o.viewpoint};
         }},
        {"cvfh", "Clustered VFH, 308 bins per smooth region (pcl::VFHSignature308)", true,
         [](const PointCloud& c, const GlobalOptions& o, const ProgressCallback*) {
             CvfhParams p;
             p.threads = o.threads;
             CvfhResult r = compute_cvfh(c, p);
             return GlobalOutput{std::move(r.descriptors),
                                 fmt::format("{} regions", r.regions.size())};
         }},
        {"ourcvfh", "OUR-CVFH, 308 bins per reference frame (pcl::VFHSignature308)", true,
         [](const PointCloud& c, const GlobalOptions& o, const ProgressCallback*) {
             OurCvfhParams p;
             p.cvfh.threads = o.threads;
             OurCvfhResult r = compute_our_cvfh(c, p);
             return GlobalOutput{std::move(r.descriptors),
                                 fmt::format("{} regions", r.regions.size())};
         }},
        {"esf", "Ensemble of Shape Functions, 640 bins (pcl::ESFSignature640)", false,
         [](const PointCloud& c, const GlobalOptions& o, const ProgressCallback*) {
             return GlobalOutput{compute_esf(c, {.seed = o.seed, .samples = o.samples}).descriptors,
                                 fmt::format("seed {}, {} samples", o.seed, o.samples)};
         }},
        {"gfpfh",
         "Global FPFH, 16 bins (pcl::GFPFHSignature16) from the file's labels, else RSD types",
         true,
         [](const PointCloud& c, const GlobalOptions& o, const ProgressCallback* cb) {
             std::vector<uint32_t> labels;
             std::string source;
             if (c.has_labels()) {
                 labels = c.labels;
                 source = "labels from the file";
             } else {
                 const KdTree tree(c);
                 labels = rsd_surface_labels(c, tree, o.label_radius, o.threads);
                 source = fmt::format("RSD surface types at r {:.4g} m", o.label_radius);
             }
             return GlobalOutput{
                 compute_gfpfh(c, labels,
                               {.leaf_size = o.leaf, .threads = o.threads, .progress = cb})
                     .descriptors,
                 fmt::format("leaf {:.4g} m, {}", o.leaf, source)};
         }},
        {"grsd", "Global RSD, 21 bins (pcl::GRSDSignature21)", true,
         [](const PointCloud& c, const GlobalOptions& o, const ProgressCallback*) {
             const KdTree tree(c);
             return GlobalOutput{
                 compute_grsd(c, tree, {.width = o.width, .threads = o.threads}).descriptors,
                 fmt::format("width {:.4g} m", o.width)};
         }},
        {"gpfh", "global PFH over every point pair, 125 bins (pcl::PFHSignature125)", true,
         [](const PointCloud& c, const GlobalOptions& o, const ProgressCallback* cb) {
             return GlobalOutput{
                 compute_global_pfh(c, {.threads = o.threads, .progress = cb}).descriptors,
                 "all point pairs"};
         }},
        {"crh", "camera-roll histogram about the centroid, 90 values (pcl::Histogram<90>)", true,
         [](const PointCloud& c, const GlobalOptions&, const ProgressCallback*) {
             return GlobalOutput{compute_crh(c, centroid_of(c)).descriptors,
                                 "camera at the origin"};
         }},
    };
    return table;
}

void run_global(const GlobalEntry& entry, const GlobalOptions& opt) {
    Stopwatch total;
    PointCloud cloud = read_point_cloud(opt.input);
    if (cloud.empty()) throw InvalidArgument(opt.input + ": the cloud has no points");
    ProgressBar bar;
    const auto cb = bar.callback();
    std::string normals_note = "no normals needed";
    if (entry.needs_normals) {
        normals_note = "normals from the file";
        if (!cloud.has_normals()) {
            const KdTree tree(cloud);
            const NormalResult n = compute_normals(
                cloud, tree,
                {.radius = opt.normal_radius, .threads = opt.threads, .progress = &cb});
            cloud.normals = n.normals;
            cloud.curvatures = n.curvatures;
            normals_note = fmt::format("normals r {:.4g} m", opt.normal_radius);
        }
    }
    GlobalOutput out;
    try {
        out = entry.compute(cloud, opt, &cb);
    } catch (const InvalidArgument& e) {
        throw InvalidArgument(opt.input + ": " + e.what());
    }
    bar.finish();
    const PcdEncoding encoding = opt.encoding == "ascii"        ? PcdEncoding::kAscii
                                 : opt.encoding == "compressed" ? PcdEncoding::kBinaryCompressed
                                                                : PcdEncoding::kBinary;
    write_descriptors(opt.output, out.descriptors, encoding);
    say(fmt::format("{}: {} points, {} ({}; {}): {} rows written, {} invalid (NaN), {:.3f} s -> {}",
                    opt.input, cloud.size(), entry.name, out.note, normals_note,
                    out.descriptors.rows(), out.descriptors.count_invalid(), total.seconds(),
                    opt.output));
}

void add_global_features(CLI::App& app) {
    const std::vector<CLI::App*> found =
        app.get_subcommands([](CLI::App* s) { return s->get_name() == "features"; });
    CLI::App* top = found.empty() ? nullptr : found.front();
    if (top == nullptr) top = app.add_subcommand("features", "");
    top->description(
        "Local descriptors (at all points or key points) and global descriptors of a cluster, "
        "written as PCL loads them");
    for (const auto& entry : global_table()) {
        auto opt = std::make_shared<GlobalOptions>();
        opt->name = entry.name;
        auto* sub = top->add_subcommand(entry.name, entry.help);
        sub->add_option("input", opt->input, "The cluster (.pcd, .ply); normals used if present")
            ->required()
            ->check(CLI::ExistingFile);
        sub->add_option("-o,--output", opt->output, "Descriptors (.pcd)")->required();
        if (entry.needs_normals)
            sub->add_option("--normal-radius", opt->normal_radius,
                            "Normal radius when the input has none [m] (default 0.01)")
                ->check(CLI::PositiveNumber);
        const std::string name = entry.name;
        if (name == "vfh")
            sub->add_option("--viewpoint", opt->viewpoint, "Sensor position x,y,z [m]");
        if (name == "esf") {
            sub->add_option("--seed", opt->seed, "Sampling seed (glibc rand, as PCL's srand)");
            sub->add_option("--samples", opt->samples, "Point triples (default 20000)")
                ->check(CLI::PositiveNumber);
        }
        if (name == "gfpfh") {
            sub->add_option("--leaf", opt->leaf, "Octree leaf [m] (default 0.01)")
                ->check(CLI::PositiveNumber);
            sub->add_option("--label-radius", opt->label_radius,
                            "RSD radius for surface-type labels when the file has none [m]")
                ->check(CLI::PositiveNumber);
        }
        if (name == "grsd")
            sub->add_option("--width", opt->width, "Voxel edge and RSD radius [m]")
                ->check(CLI::PositiveNumber);
        sub->add_option("-j,--threads", opt->threads, "Threads (0 = all cores)")
            ->check(CLI::NonNegativeNumber);
        sub->add_option("-e,--encoding", opt->encoding,
                        "ascii | binary | compressed; default binary")
            ->check(CLI::IsMember({"ascii", "binary", "compressed"}));
        const GlobalEntry* e = &entry;
        sub->callback([opt, e] { run_global(*e, *opt); });
    }
}

}  // namespace

void add_features_global_command(CLI::App& app);
void add_features_global_command(CLI::App& app) { add_global_features(app); }

namespace {
const CommandRegistration kRegistration{42, &add_features_global_command};
}  // namespace

}  // namespace pointkit::cli
