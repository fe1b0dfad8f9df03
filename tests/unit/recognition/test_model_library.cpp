// SPDX-License-Identifier: BSD-3-Clause
// The model library file: round trip (every array bitwise, the same bytes when saved again, the
// same detections as the LocalModels it was trained from), the empty library, every corruption
// the loader must name (bad magic, unsupported version, truncated, checksum mismatch, section out
// of bounds, inconsistent contents), incompatible recognition parameters, and lifetimes (views
// of a mapping outlive the object they came from through its copies).
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "pointkit/core/error.hpp"
#include "pointkit/recognition/model_library.hpp"
#include "recognition/detail/xxhash64.hpp"
#include "recognition_objects.hpp"

namespace pk = pointkit;
namespace fs = std::filesystem;

namespace {

pk::LocalTrainingParams small_training() {
    pk::LocalTrainingParams tp;
    tp.views.level = 0;  // 20 views
    return tp;
}

/// A cloud model: the bumpy mesh's vertices.
pk::PointCloud bumpy_cloud() {
    pk::PointCloud c;
    c.positions = pk::testing::make_bumpy_mesh().vertices;
    c.width = static_cast<uint32_t>(c.size());
    c.sensor_origin = Eigen::Vector3f(0.0f, 0.0f, -0.8f);
    return c;
}

/// A small library (one cloud model, one view, two global sets).
pk::ModelLibrary small_library() {
    pk::ModelLibraryBuilder b(small_training());
    b.add_cloud(bumpy_cloud(), "blob", "blob.pcd");
    pk::Descriptors vfh("vfh", 308, 2);
    for (std::size_t i = 0; i < vfh.data.size(); ++i) vfh.data[i] = static_cast<float>(i) * 0.5f;
    std::vector<float> crh(2 * pk::kCrhBins, 0.25f);
    b.set_global_descriptors(0, "vfh", vfh, crh);
    pk::Descriptors esf("esf", 640, 1);
    b.set_global_descriptors(0, "esf", esf);
    return b.build();
}

/// Library with the bumpy mesh's 20 views (trained once per test run).
const pk::ModelLibrary& mesh_library() {
    static const pk::ModelLibrary lib = [] {
        pk::ModelLibraryBuilder b(small_training());
        b.add_mesh(pk::testing::make_bumpy_mesh(), "bumpy", "bumpy.ply");
        b.add_cloud(bumpy_cloud(), "blob", "blob.pcd");
        pk::Descriptors cvfh("cvfh", 308, 3);
        cvfh.data.assign(cvfh.data.size(), 1.0f);
        const std::vector<Eigen::Vector3f> centroids = {
            {0.1f, 0.2f, 0.3f}, {0.4f, 0.5f, 0.6f}, {0.7f, 0.8f, 0.9f}};
        b.set_global_descriptors(4, "cvfh", cvfh, std::vector<float>(3 * pk::kCrhBins, 2.0f),
                                 centroids);
        return b.build();
    }();
    return lib;
}

class TempDir {
  public:
    TempDir() {
        path_ = fs::temp_directory_path() /
                ("pk_library_" + std::to_string(::getpid()) + "_" +
                 ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::remove_all(path_);
        fs::create_directories(path_);
    }
    ~TempDir() { fs::remove_all(path_); }
    TempDir(const TempDir&) = delete;
    TempDir& operator=(const TempDir&) = delete;
    [[nodiscard]] fs::path operator/(const std::string& name) const { return path_ / name; }

  private:
    fs::path path_;
};

std::string read_bytes(const fs::path& p) {
    std::string bytes(fs::file_size(p), '\0');
    std::ifstream(p, std::ios::binary)
        .read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    return bytes;
}

void write_bytes(const fs::path& p, const std::string& bytes) {
    std::ofstream(p, std::ios::binary) << bytes;
}

std::string bytes_of(const pk::ModelLibrary& lib) {
    const auto b = lib.bytes();
    return {reinterpret_cast<const char*>(b.data()), b.size()};
}

template <typename T>
T get(const std::string& s, std::size_t at) {
    T v;
    std::memcpy(&v, s.data() + at, sizeof v);
    return v;
}

template <typename T>
void set(std::string& s, std::size_t at, T v) {
    std::memcpy(s.data() + at, &v, sizeof v);
}

// The documented layout (docs/recognition.md): header fields and 80-byte table entries.
constexpr std::size_t kTableOffsetField = 48;
constexpr std::size_t kSectionCountField = 12;

/// Offset of the table entry of section `name`.
std::size_t entry_of(const std::string& s, const std::string& name) {
    const auto table = get<uint64_t>(s, kTableOffsetField);
    const auto count = get<uint32_t>(s, kSectionCountField);
    for (uint32_t i = 0; i < count; ++i) {
        const std::size_t e = table + i * 80;
        if (std::string(s.data() + e) == name) return e;
    }
    ADD_FAILURE() << "no section " << name;
    return 0;
}

/// XXH64 of the bytes [offset, offset + size) of `s` that lie inside it (a test that moves a
/// range out of bounds reseals it without reading past the buffer; the loader's bounds check
/// comes before the checksum).
uint64_t hash_inside(const std::string& s, uint64_t offset, uint64_t size) {
    if (offset >= s.size()) return 0;
    const auto n = static_cast<std::size_t>(std::min<uint64_t>(size, s.size() - offset));
    return pk::detail::xxhash64(s.data() + offset, n);
}

/// Recomputes the checksums of section `name` (when given), the JSON, the table and the header,
/// so a test reaches the check behind them.
void reseal(std::string& s, const std::string& section = {}) {
    if (!section.empty()) {
        const std::size_t e = entry_of(s, section);
        set<uint64_t>(s, e + 72,
                      hash_inside(s, get<uint64_t>(s, e + 56), get<uint64_t>(s, e + 64)));
    }
    set<uint64_t>(s, 40, hash_inside(s, get<uint64_t>(s, 24), get<uint64_t>(s, 32)));
    set<uint64_t>(s, 56, hash_inside(s, get<uint64_t>(s, 48), uint64_t{get<uint32_t>(s, 12)} * 80));
    set<uint64_t>(s, 64, pk::detail::xxhash64(s.data(), 64));
}

/// Loads `bytes` from a file and returns the IoError message ("" when it loads).
std::string load_error(const TempDir& dir, const std::string& bytes) {
    const fs::path p = dir / "lib.pkdb";
    write_bytes(p, bytes);
    try {
        (void)pk::load_model_library(p);
    } catch (const pk::IoError& e) {
        const std::string m = e.what();
        EXPECT_EQ(m.rfind(p.string() + ": ", 0), 0u) << m;  // names the file first
        EXPECT_EQ(m.find('\n'), std::string::npos) << m;    // one line
        return m;
    }
    return "";
}

template <typename T>
bool same_bits(std::span<const T> a, std::span<const T> b) {
    return a.size() == b.size() &&
           (a.empty() || std::memcmp(a.data(), b.data(), a.size_bytes()) == 0);
}

}  // namespace

TEST(ModelLibrary, Xxhash64MatchesTheReferenceVectors) {
    EXPECT_EQ(pk::detail::xxhash64("", 0), 0xEF46DB3751D8E999ULL);
    EXPECT_EQ(pk::detail::xxhash64("abc", 3), 0x44BC2CF5AD770999ULL);
    const std::string s = "Nobody inspects the spammish repetition";  // > 32 bytes: stripes
    EXPECT_EQ(pk::detail::xxhash64(s.data(), s.size()), 0xFBCEA83C8A378BF1ULL);
}

TEST(ModelLibrary, EmptyLibraryRoundTrips) {
    const TempDir dir;
    const pk::ModelLibrary empty;
    EXPECT_TRUE(empty.models().empty());
    EXPECT_EQ(empty.view_count(), 0u);
    EXPECT_FALSE(empty.memory_mapped());
    save_model_library(empty, dir / "empty.pkdb");
    const pk::ModelLibrary loaded = pk::load_model_library(dir / "empty.pkdb");
    EXPECT_TRUE(loaded.memory_mapped());
    EXPECT_EQ(loaded.view_count(), 0u);
    EXPECT_TRUE(loaded.global_descriptors().empty());
    EXPECT_EQ(bytes_of(loaded), bytes_of(empty));
    EXPECT_EQ(loaded.file(), (dir / "empty.pkdb").string());
    const pk::PointCloud scene = bumpy_cloud();
    EXPECT_TRUE(pk::recognize_local(scene, loaded).detections.empty());
    EXPECT_THROW((void)loaded.view(0), pk::InvalidArgument);
}

TEST(ModelLibrary, RoundTripIsIdentity) {
    const TempDir dir;
    const pk::ModelLibrary& built = mesh_library();
    const std::vector<pk::TrainedView> views =
        pk::train_local_views(pk::testing::make_bumpy_mesh(), "bumpy", built.training());
    const std::size_t nv = views.size();
    ASSERT_GE(nv, 10u);
    ASSERT_EQ(built.view_count(), nv + 1);
    ASSERT_EQ(built.models().size(), 2u);
    EXPECT_EQ(built.models()[0].name, "bumpy");
    EXPECT_EQ(built.models()[0].source, "bumpy.ply");
    EXPECT_EQ(built.models()[0].view_count, static_cast<int>(nv));
    EXPECT_EQ(built.models()[1].first_view, static_cast<int>(nv));
    EXPECT_EQ(built.descriptor_dim(), 352);

    save_model_library(built, dir / "lib.pkdb");
    const pk::ModelLibrary lib = pk::load_model_library(dir / "lib.pkdb");
    EXPECT_TRUE(lib.memory_mapped());
    EXPECT_EQ(bytes_of(lib), bytes_of(built));
    EXPECT_EQ(read_bytes(dir / "lib.pkdb"), bytes_of(built));
    save_model_library(lib, dir / "again.pkdb");  // saving what was loaded: the same bytes
    EXPECT_EQ(read_bytes(dir / "again.pkdb"), bytes_of(built));

    // Every array is the trained view's, bitwise.
    for (std::size_t i = 0; i < nv; ++i) {
        const pk::LibraryView v = lib.view(i);
        const pk::LocalModel& m = views[i].model;
        EXPECT_EQ(v.model, 0);
        EXPECT_TRUE(v.T_model_view.matrix() == views[i].T_model_view.matrix());
        EXPECT_TRUE(v.sensor_origin == m.cloud.sensor_origin);
        EXPECT_TRUE(same_bits<Eigen::Vector3f>(v.positions, m.cloud.positions)) << i;
        EXPECT_TRUE(same_bits<Eigen::Vector3f>(v.normals, m.cloud.normals)) << i;
        EXPECT_TRUE(same_bits<float>(v.curvatures, m.cloud.curvatures)) << i;
        EXPECT_TRUE(same_bits<Eigen::Vector3f>(v.keypoint_positions, m.keypoint_positions)) << i;
        EXPECT_TRUE(same_bits<float>(v.descriptors, m.descriptors.data)) << i;
        EXPECT_TRUE(same_bits<Eigen::Matrix3f>(v.frames, m.frames)) << i;
        ASSERT_EQ(v.keypoints.size(), m.keypoints.size());
        for (std::size_t k = 0; k < m.keypoints.size(); ++k)
            EXPECT_EQ(v.keypoints[k], m.keypoints[k]);
    }
    EXPECT_TRUE(lib.view(nv).T_model_view.matrix() == Eigen::Matrix4f::Identity());
    EXPECT_TRUE(lib.view(nv).sensor_origin == bumpy_cloud().sensor_origin);

    // Training parameters and global sets.
    EXPECT_EQ(lib.training_json(), built.training_json());
    EXPECT_EQ(lib.training().views.level, 0);
    EXPECT_EQ(lib.training().pipeline.descriptor_radius, 0.02f);
    ASSERT_EQ(lib.global_descriptors().size(), 1u);
    const pk::LibraryGlobalDescriptors* cvfh = lib.find_global("cvfh");
    ASSERT_NE(cvfh, nullptr);
    EXPECT_EQ(cvfh->dim, 308);
    EXPECT_EQ(cvfh->rows(), 3u);
    ASSERT_EQ(cvfh->view_offsets.size(), nv + 2);
    EXPECT_EQ(cvfh->view_offsets[4], 0u);
    EXPECT_EQ(cvfh->view_offsets[5], 3u);
    EXPECT_EQ(cvfh->view_offsets.back(), 3u);
    EXPECT_EQ(cvfh->crh.size(), 3u * pk::kCrhBins);
    EXPECT_EQ(cvfh->crh[0], 2.0f);
    ASSERT_EQ(cvfh->centroids.size(), 9u);
    EXPECT_EQ(cvfh->centroids[4], 0.5f);
    EXPECT_EQ(lib.find_global("vfh"), nullptr);
}

TEST(ModelLibrary, StoresTheGlobalPipelinesSignaturesByView) {
    const pk::Mesh object = pk::testing::make_bumpy_mesh();
    pk::ModelLibraryBuilder b(small_training());
    const int model = b.add_mesh(object, "bumpy", "bumpy.ply");
    pk::GlobalTrainingParams gp;
    gp.views = small_training().views;
    gp.descriptors = {pk::GlobalDescriptor::kVfh, pk::GlobalDescriptor::kEsf};
    const pk::GlobalModel trained = pk::train_global_models(object, "bumpy", gp);
    const int stored = b.add_global_signatures(model, trained);
    EXPECT_EQ(stored, static_cast<int>(trained.views.size()));  // the same view sphere
    const pk::ModelLibrary lib = b.build();
    const pk::LibraryGlobalDescriptors* vfh = lib.find_global("vfh");
    ASSERT_NE(vfh, nullptr);
    ASSERT_NE(lib.find_global("esf"), nullptr);
    EXPECT_EQ(vfh->rows(), trained.views.size());  // one VFH row per view
    // Each trained view's row sits in the library view with its pose.
    for (const pk::GlobalTrainingView& tv : trained.views) {
        bool found = false;
        for (std::size_t v = 0; v < lib.view_count() && !found; ++v) {
            if (!(lib.view(v).T_model_view.matrix() == tv.T_model_view.matrix())) continue;
            found = true;
            ASSERT_EQ(vfh->view_offsets[v + 1] - vfh->view_offsets[v], 1u);
            const std::size_t r = vfh->view_offsets[v];
            const pk::GlobalSignature* sig = tv.find(pk::GlobalDescriptor::kVfh);
            ASSERT_NE(sig, nullptr);
            EXPECT_EQ(0, std::memcmp(vfh->data.data() + r * 308, sig->rows.data.data(),
                                     308 * sizeof(float)));
            EXPECT_EQ(0, std::memcmp(vfh->crh.data() + r * pk::kCrhBins, sig->crh.data.data(),
                                     pk::kCrhBins * sizeof(float)));
            EXPECT_EQ(vfh->centroids[r * 3 + 2], sig->centroids[0].z());
        }
        EXPECT_TRUE(found);
    }
}

TEST(ModelLibrary, RecognisesAsTheModelsItWasTrainedFrom) {
    const pk::Mesh object = pk::testing::make_bumpy_mesh();
    const pk::PointCloud scene = pk::testing::render_scene(object, pk::testing::bumpy_scene_pose());
    pk::LocalTrainingParams tp = small_training();
    const std::vector<pk::LocalModel> models = pk::train_local_models(object, "bumpy", tp);
    const TempDir dir;
    pk::ModelLibraryBuilder b(tp);
    b.add_mesh(object, "bumpy", "bumpy.ply");
    save_model_library(b.build(), dir / "lib.pkdb");
    const pk::ModelLibrary lib = pk::load_model_library(dir / "lib.pkdb");

    pk::LocalPipelineParams p = tp.pipeline;
    const pk::LocalPipelineResult expected = pk::recognize_local(scene, models, p);
    ASSERT_EQ(expected.detections.size(), 1u);
    for (const int threads : {1, 2}) {
        p.threads = threads;
        const pk::LocalPipelineResult got = pk::recognize_local(scene, lib, p);
        ASSERT_EQ(got.detections.size(), 1u) << threads;
        const pk::Detection& d = got.detections[0];
        EXPECT_EQ(d.model, expected.detections[0].model);
        EXPECT_EQ(d.model_name, "bumpy");
        EXPECT_EQ(lib.view(static_cast<std::size_t>(d.model)).model, 0);
        EXPECT_TRUE(d.T_scene_model.matrix() == expected.detections[0].T_scene_model.matrix());
        EXPECT_EQ(d.score, expected.detections[0].score);
        EXPECT_EQ(d.inliers, expected.detections[0].inliers);
        EXPECT_EQ(got.correspondences, expected.correspondences);
        EXPECT_EQ(got.hypotheses.size(), expected.hypotheses.size());
    }
}

TEST(ModelLibrary, ViewsOutliveTheObjectThroughItsCopies) {
    const TempDir dir;
    save_model_library(small_library(), dir / "lib.pkdb");
    pk::ModelLibrary copy;
    {
        const pk::ModelLibrary lib = pk::load_model_library(dir / "lib.pkdb");
        copy = lib;
    }
    fs::remove(dir / "lib.pkdb");  // the mapping keeps the data
    const pk::LibraryView v = copy.view(0);
    ASSERT_FALSE(v.descriptors.empty());
    float sum = 0.0f;
    for (const float x : v.descriptors) sum += std::isfinite(x) ? x : 0.0f;
    EXPECT_GT(sum, 0.0f);
    EXPECT_EQ(copy.find_global("vfh")->data[3], 1.5f);
    EXPECT_EQ(copy.find_global("vfh")->crh[5], 0.25f);
    EXPECT_TRUE(std::isnan(copy.find_global("esf")->crh[0]));  // no CRH given: NaN
    EXPECT_TRUE(std::isnan(copy.find_global("esf")->centroids[0]));
}

TEST(ModelLibrary, MemoryLoaderValidatesAsTheFileLoader) {
    const std::string bytes = bytes_of(small_library());
    const pk::ModelLibrary lib = pk::load_model_library_from_memory(
        {reinterpret_cast<const std::byte*>(bytes.data()), bytes.size()}, "mem.pkdb");
    EXPECT_FALSE(lib.memory_mapped());
    EXPECT_EQ(lib.view_count(), 1u);
    std::string bad = bytes;
    bad[0] = 'X';
    try {
        (void)pk::load_model_library_from_memory(
            {reinterpret_cast<const std::byte*>(bad.data()), bad.size()}, "mem.pkdb");
        ADD_FAILURE() << "loaded a bad magic";
    } catch (const pk::IoError& e) {
        EXPECT_EQ(std::string(e.what()), "mem.pkdb: not a pointkit model library (bad magic)");
    }
}

TEST(ModelLibrary, CorruptFilesGiveOneLineErrors) {
    const TempDir dir;
    const std::string good = bytes_of(small_library());
    const pk::ModelLibrary lib = small_library();
    EXPECT_EQ(load_error(dir, good), "");

    std::string s = good;
    s[1] = 'x';
    EXPECT_NE(load_error(dir, s).find("bad magic"), std::string::npos);

    s = good;
    set<uint32_t>(s, 8, 2);
    EXPECT_NE(load_error(dir, s).find("unsupported format version 2 (this pointkit reads 1)"),
              std::string::npos);

    for (const std::size_t n : {std::size_t{0}, std::size_t{5}, std::size_t{60}, std::size_t{127},
                                good.size() / 2, good.size() - 1}) {
        EXPECT_NE(load_error(dir, good.substr(0, n)).find("truncated"), std::string::npos) << n;
    }
    EXPECT_NE(load_error(dir, good + "extra").find("after the end"), std::string::npos);

    // A flipped bit in the descriptors, the JSON, the table and the header.
    const auto* base = reinterpret_cast<const char*>(lib.bytes().data());
    const auto at = static_cast<std::size_t>(
        reinterpret_cast<const char*>(lib.view(0).descriptors.data()) - base);
    s = good;
    s[at + 17] ^= 0x10;
    EXPECT_NE(load_error(dir, s).find("checksum mismatch in section 'local.descriptors'"),
              std::string::npos);
    s = good;
    s[get<uint64_t>(good, 24) + 3] ^= 0x01;
    EXPECT_NE(load_error(dir, s).find("checksum mismatch in the header JSON"), std::string::npos);
    s = good;
    s[get<uint64_t>(good, 48) + 45] ^= 0x01;
    EXPECT_NE(load_error(dir, s).find("checksum mismatch in the section table"), std::string::npos);
    s = good;
    s[20] ^= 0x01;
    EXPECT_NE(load_error(dir, s).find("checksum mismatch in the file header"), std::string::npos);

    // Sections out of bounds (resealed, so the bounds check is what fails).
    s = good;
    set<uint64_t>(s, entry_of(s, "local.descriptors") + 56, uint64_t{1} << 40);
    reseal(s);
    EXPECT_NE(load_error(dir, s).find("section 'local.descriptors' out of bounds"),
              std::string::npos);
    s = good;
    set<uint64_t>(s, 48, good.size() - 10);
    reseal(s);
    EXPECT_NE(load_error(dir, s).find("section table out of bounds"), std::string::npos);
    s = good;
    set<uint64_t>(s, 32, good.size());
    reseal(s);
    EXPECT_NE(load_error(dir, s).find("header JSON out of bounds"), std::string::npos);
    s = good;
    set<uint64_t>(s, entry_of(s, "cloud.normals") + 48, 5);  // rows no longer match the bytes
    reseal(s);
    EXPECT_NE(load_error(dir, s).find("section 'cloud.normals' has an inconsistent size"),
              std::string::npos);

    // Inconsistent contents behind valid checksums.
    s = good;
    {
        const std::size_t e = entry_of(s, "keypoint.index");
        set<int32_t>(s, get<uint64_t>(s, e + 56), 1 << 30);
    }
    reseal(s, "keypoint.index");
    EXPECT_NE(load_error(dir, s).find("outside its view's cloud"), std::string::npos);
    s = good;
    std::memcpy(s.data() + entry_of(s, "view.points"), "view.pointz", 11);
    reseal(s);
    EXPECT_NE(load_error(dir, s).find("missing section 'view.points'"), std::string::npos);
    s = good;
    s[get<uint64_t>(good, 24)] = '[';  // not the JSON object any more
    reseal(s);
    EXPECT_NE(load_error(dir, s).find("malformed header"), std::string::npos);
    s = good;
    const std::size_t views_at = s.find("\"views\":1,", get<uint64_t>(good, 24));
    ASSERT_NE(views_at, std::string::npos);
    s[views_at + 8] = '7';
    reseal(s);
    EXPECT_NE(load_error(dir, s).find("malformed header"), std::string::npos);

    // Not a file, no file.
    EXPECT_THROW((void)pk::load_model_library(dir / "missing.pkdb"), pk::IoError);
    EXPECT_THROW((void)pk::load_model_library(dir / ""), pk::IoError);
}

TEST(ModelLibrary, IncompatibleRecognitionParametersNameTheFile) {
    const TempDir dir;
    save_model_library(small_library(), dir / "lib.pkdb");
    const pk::ModelLibrary lib = pk::load_model_library(dir / "lib.pkdb");
    pk::LocalPipelineParams p;
    EXPECT_NO_THROW(pk::check_library_compatible(lib, p));
    p.descriptor_radius = 0.03f;
    try {
        pk::check_library_compatible(lib, p);
        ADD_FAILURE() << "accepted another descriptor radius";
    } catch (const pk::IoError& e) {
        EXPECT_EQ(std::string(e.what()),
                  (dir / "lib.pkdb").string() +
                      ": trained with descriptor_radius 0.02, recognition asks for 0.03");
    }
    EXPECT_THROW((void)pk::recognize_local(bumpy_cloud(), lib, p), pk::IoError);
    const pk::LocalPipelineParams fixed = pk::with_library_params(lib, p);
    EXPECT_EQ(fixed.descriptor_radius, 0.02f);
    EXPECT_NO_THROW(pk::check_library_compatible(lib, fixed));
    p = {};
    p.normal_k = 12;
    EXPECT_THROW(pk::check_library_compatible(lib, p), pk::IoError);
    p = {};
    p.lrf_radius = 0.02f;
    EXPECT_THROW(pk::check_library_compatible(lib, p), pk::IoError);
    p = {};
    p.model_keypoint_radius = 0.005f;
    EXPECT_THROW(pk::check_library_compatible(lib, p), pk::IoError);
    // Libraries hold uniform key points; ISS asked for is named (and cannot be built).
    p = {};
    p.keypoints = pk::LocalKeypoints::kIss;
    try {
        pk::check_library_compatible(lib, p);
        ADD_FAILURE() << "accepted ISS key points";
    } catch (const pk::IoError& e) {
        EXPECT_NE(std::string(e.what()).find("trained with keypoints uniform, recognition asks "
                                             "for iss"),
                  std::string::npos)
            << e.what();
    }
    pk::LocalTrainingParams iss_training = small_training();
    iss_training.pipeline.keypoints = pk::LocalKeypoints::kIss;
    EXPECT_THROW(pk::ModelLibraryBuilder{iss_training}, pk::InvalidArgument);
}

TEST(ModelLibrary, BuilderRejectsBadInput) {
    pk::ModelLibraryBuilder b(small_training());
    EXPECT_THROW((void)b.add_view(pk::LocalModel{}, pk::Isometry3f::Identity()),
                 pk::InvalidArgument);
    EXPECT_THROW((void)b.add_cloud(pk::PointCloud{}, "none", "none.pcd"), pk::InvalidArgument);
    try {
        (void)b.add_mesh(pk::Mesh{}, "empty", "empty.ply");
        ADD_FAILURE() << "trained an empty mesh";
    } catch (const pk::InvalidArgument&) {
    }
    pk::LocalTrainingParams tp = small_training();
    tp.min_view_points = 100000000;  // every view too small: renders "empty"
    pk::ModelLibraryBuilder big(tp);
    try {
        (void)big.add_mesh(pk::testing::make_bumpy_mesh(), "bumpy", "bumpy.ply");
        ADD_FAILURE() << "trained a mesh without views";
    } catch (const pk::InvalidArgument& e) {
        EXPECT_NE(std::string(e.what()).find("'bumpy'"), std::string::npos) << e.what();
    }
    EXPECT_EQ(big.model_count(), 0u);  // nothing half-added

    b.add_cloud(bumpy_cloud(), "blob", "blob.pcd");
    pk::LocalModel no_frames = pk::prepare_local_model(
        bumpy_cloud(), "x", {.grouping = pk::GroupingMethod::kGeometricConsistency});
    EXPECT_THROW((void)b.add_view(no_frames, pk::Isometry3f::Identity()), pk::InvalidArgument);
    pk::Descriptors d("vfh", 308, 1);
    EXPECT_THROW(b.set_global_descriptors(1, "vfh", d), pk::InvalidArgument);  // no view 1
    EXPECT_THROW(b.set_global_descriptors(0, "", d), pk::InvalidArgument);
    EXPECT_THROW(b.set_global_descriptors(0, "vfh", d, std::vector<float>(3, 0.0f)),
                 pk::InvalidArgument);
    const std::vector<Eigen::Vector3f> two(2, Eigen::Vector3f::Zero());
    EXPECT_THROW(b.set_global_descriptors(0, "vfh", d, {}, two), pk::InvalidArgument);
    EXPECT_THROW((void)b.add_global_signatures(5, pk::GlobalModel{}), pk::InvalidArgument);
    b.set_global_descriptors(0, "vfh", d);
    EXPECT_THROW(b.set_global_descriptors(0, "vfh", pk::Descriptors("vfh", 10, 1)),
                 pk::InvalidArgument);
    pk::LocalTrainingParams bad = small_training();
    bad.pipeline.descriptor_radius = -1.0f;
    EXPECT_THROW((void)pk::ModelLibraryBuilder(bad), pk::InvalidArgument);
}
