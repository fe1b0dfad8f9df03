// SPDX-License-Identifier: BSD-3-Clause
#include "pointkit/recognition/model_library.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <new>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "pointkit/core/error.hpp"
#include "pointkit/io/atomic_file.hpp"
#include "recognition/detail/local_models.hpp"
#include "recognition/detail/xxhash64.hpp"

namespace pointkit {

static_assert(std::endian::native == std::endian::little,
              "the model library file is little-endian and viewed in place");
static_assert(kCrhBins == kCrhSize, "the library stores CRHs as features/crh.hpp computes them");
static_assert(sizeof(Eigen::Vector3f) == 3 * sizeof(float) && alignof(Eigen::Vector3f) == 4,
              "key point positions are viewed as Eigen::Vector3f in place");
static_assert(sizeof(Eigen::Matrix3f) == 9 * sizeof(float) && alignof(Eigen::Matrix3f) == 4,
              "frames are viewed as Eigen::Matrix3f in place");

namespace {

// ---- file layout (docs/recognition.md, "The model library file") ------------------------------

constexpr char kMagic[8] = {'P', 'K', 'D', 'B', '\r', '\n', '\x1a', '\n'};
constexpr std::size_t kHeaderSize = 128;
constexpr std::size_t kEntrySize = 80;
constexpr std::size_t kNameSize = 40;
constexpr std::size_t kAlign = 64;
constexpr uint64_t kMaxSections = 4096;
constexpr uint64_t kMaxJson = uint64_t{64} << 20;
constexpr int kPoseValues = 16;
constexpr int kMaxDim = 1 << 20;

// Header field offsets.
constexpr std::size_t kOffVersion = 8;
constexpr std::size_t kOffSectionCount = 12;
constexpr std::size_t kOffFileSize = 16;
constexpr std::size_t kOffJsonOffset = 24;
constexpr std::size_t kOffJsonSize = 32;
constexpr std::size_t kOffJsonChecksum = 40;
constexpr std::size_t kOffTableOffset = 48;
constexpr std::size_t kOffTableChecksum = 56;
constexpr std::size_t kOffHeaderChecksum = 64;  // XXH64 of bytes [0, 64)

enum class ElementType : uint32_t { kFloat32 = 1, kInt32 = 2, kUint64 = 3 };

std::size_t element_size(ElementType t) { return t == ElementType::kUint64 ? 8 : 4; }

const char* type_name(ElementType t) {
    switch (t) {
        case ElementType::kFloat32:
            return "float32";
        case ElementType::kInt32:
            return "int32";
        case ElementType::kUint64:
            return "uint64";
    }
    return "?";
}

// Fuzzing builds skip the checksum comparisons (the fuzzer could not forge XXH64), so it
// reaches the structural checks behind them; everything else is validated as in production.
#ifdef FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION
constexpr bool kVerifyChecksums = false;
#else
constexpr bool kVerifyChecksums = true;
#endif

std::size_t align_up(std::size_t n) { return (n + kAlign - 1) / kAlign * kAlign; }

template <typename T>
void put(std::string& out, std::size_t at, T value) {
    std::memcpy(out.data() + at, &value, sizeof value);
}

template <typename T>
T get(const std::byte* data, std::size_t at) {
    T v;
    std::memcpy(&v, data + at, sizeof v);
    return v;
}

// Section names.
constexpr const char* kViewModel = "view.model";
constexpr const char* kViewPose = "view.T_model_view";
constexpr const char* kViewSensor = "view.sensor_origin";
constexpr const char* kViewPoints = "view.points";
constexpr const char* kViewKeypoints = "view.keypoints";
constexpr const char* kPositions = "cloud.positions";
constexpr const char* kNormals = "cloud.normals";
constexpr const char* kCurvatures = "cloud.curvatures";
constexpr const char* kKeypointIndex = "keypoint.index";
constexpr const char* kKeypointPosition = "keypoint.position";
constexpr const char* kDescriptors = "local.descriptors";
constexpr const char* kFrames = "local.frames";
constexpr const char* kGlobalPrefix = "global.";
constexpr const char* kFusedPoints = "model.fused_points";
constexpr const char* kFusedPositions = "fused.positions";
constexpr const char* kFusedNormals = "fused.normals";

// ---- training parameters as JSON --------------------------------------------------------------

nlohmann::ordered_json training_to_json(const LocalTrainingParams& t) {
    nlohmann::ordered_json v;
    v["level"] = t.views.level;
    v["use_vertices"] = t.views.use_vertices;
    v["resolution"] = t.views.resolution;
    v["view_angle"] = t.views.view_angle;
    v["distance"] = static_cast<double>(t.views.distance);
    v["fit_margin"] = static_cast<double>(t.views.fit_margin);
    nlohmann::ordered_json j;
    j["views"] = v;
    j["min_view_points"] = t.min_view_points;
    j["normal_k"] = t.pipeline.normal_k;
    j["model_keypoint_radius"] = static_cast<double>(t.pipeline.model_keypoint_radius);
    j["descriptor_radius"] = static_cast<double>(t.pipeline.descriptor_radius);
    j["lrf_radius"] = static_cast<double>(t.pipeline.lrf_radius);
    return j;
}

/// Reads JSON values with range checks (a malformed header never reaches a conversion that
/// could overflow) and a message naming the key.
class JsonReader {
  public:
    explicit JsonReader(std::string file) : file_(std::move(file)) {}

    [[noreturn]] void fail(const std::string& what) const {
        throw IoError(file_ + ": malformed header: " + what);
    }
    const nlohmann::json& at(const nlohmann::json& j, const char* key) const {
        if (!j.is_object()) fail(std::string("expected an object holding '") + key + "'");
        const auto it = j.find(key);
        if (it == j.end()) fail(std::string("missing '") + key + "'");
        return *it;
    }
    int64_t integer(const nlohmann::json& j, const char* key, int64_t lo, int64_t hi) const {
        const nlohmann::json& v = at(j, key);
        int64_t x = 0;
        if (v.is_number_unsigned()) {
            const auto u = v.get<uint64_t>();
            if (u > static_cast<uint64_t>(hi)) fail(std::string("'") + key + "' out of range");
            x = static_cast<int64_t>(u);
        } else if (v.is_number_integer()) {
            x = v.get<int64_t>();
        } else {
            fail(std::string("'") + key + "' is not an integer");
        }
        if (x < lo || x > hi) fail(std::string("'") + key + "' out of range");
        return x;
    }
    double number(const nlohmann::json& j, const char* key) const {
        const nlohmann::json& v = at(j, key);
        if (!v.is_number()) fail(std::string("'") + key + "' is not a number");
        const auto x = v.get<double>();
        if (!std::isfinite(x) || std::abs(x) > 1e30)
            fail(std::string("'") + key + "' out of range");
        return x;
    }
    float real(const nlohmann::json& j, const char* key) const {
        return static_cast<float>(number(j, key));
    }
    std::string string(const nlohmann::json& j, const char* key) const {
        const nlohmann::json& v = at(j, key);
        if (!v.is_string()) fail(std::string("'") + key + "' is not a string");
        return v.get<std::string>();
    }
    bool boolean(const nlohmann::json& j, const char* key) const {
        const nlohmann::json& v = at(j, key);
        if (!v.is_boolean()) fail(std::string("'") + key + "' is not true or false");
        return v.get<bool>();
    }
    const nlohmann::json& array(const nlohmann::json& j, const char* key) const {
        const nlohmann::json& v = at(j, key);
        if (!v.is_array()) fail(std::string("'") + key + "' is not an array");
        return v;
    }

  private:
    std::string file_;
};

LocalTrainingParams training_from_json(const nlohmann::json& j, const JsonReader& r) {
    LocalTrainingParams t;
    const nlohmann::json& v = r.at(j, "views");
    t.views.level = static_cast<int>(r.integer(v, "level", 0, 6));
    t.views.use_vertices = r.boolean(v, "use_vertices");
    t.views.resolution = static_cast<uint32_t>(r.integer(v, "resolution", 1, 1 << 16));
    t.views.view_angle = r.number(v, "view_angle");
    t.views.distance = r.real(v, "distance");
    t.views.fit_margin = r.real(v, "fit_margin");
    t.min_view_points = static_cast<int>(r.integer(j, "min_view_points", 1, 1 << 30));
    t.pipeline.normal_k = static_cast<int>(r.integer(j, "normal_k", 3, 1 << 20));
    t.pipeline.model_keypoint_radius = r.real(j, "model_keypoint_radius");
    t.pipeline.descriptor_radius = r.real(j, "descriptor_radius");
    t.pipeline.lrf_radius = r.real(j, "lrf_radius");
    return t;
}

// ---- serialisation ----------------------------------------------------------------------------

struct SectionOut {
    std::string name;
    ElementType type;
    uint32_t columns;
    const void* data;
    uint64_t rows;
};

template <typename T>
SectionOut section(std::string name, ElementType type, uint32_t columns, const std::vector<T>& v) {
    return {std::move(name), type, columns, v.data(), columns > 0 ? v.size() / columns : 0};
}

std::string serialise(const std::string& json, const std::vector<SectionOut>& sections) {
    const std::size_t json_offset = kHeaderSize;
    const std::size_t table_offset = align_up(json_offset + json.size());
    std::size_t at = align_up(table_offset + sections.size() * kEntrySize);
    std::vector<std::size_t> offsets;
    for (const SectionOut& s : sections) {
        offsets.push_back(at);
        at = align_up(at + s.rows * s.columns * element_size(s.type));
    }
    std::string out(at, '\0');
    std::memcpy(out.data(), kMagic, sizeof kMagic);
    put<uint32_t>(out, kOffVersion, kModelLibraryVersion);
    put<uint32_t>(out, kOffSectionCount, static_cast<uint32_t>(sections.size()));
    put<uint64_t>(out, kOffFileSize, out.size());
    put<uint64_t>(out, kOffJsonOffset, json_offset);
    put<uint64_t>(out, kOffJsonSize, json.size());
    std::memcpy(out.data() + json_offset, json.data(), json.size());
    put<uint64_t>(out, kOffJsonChecksum, detail::xxhash64(json.data(), json.size()));
    for (std::size_t i = 0; i < sections.size(); ++i) {
        const SectionOut& s = sections[i];
        const std::size_t bytes = s.rows * s.columns * element_size(s.type);
        if (bytes > 0) std::memcpy(out.data() + offsets[i], s.data, bytes);
        const std::size_t e = table_offset + i * kEntrySize;
        std::memcpy(out.data() + e, s.name.data(), std::min(s.name.size(), kNameSize - 1));
        put<uint32_t>(out, e + 40, static_cast<uint32_t>(s.type));
        put<uint32_t>(out, e + 44, s.columns);
        put<uint64_t>(out, e + 48, s.rows);
        put<uint64_t>(out, e + 56, offsets[i]);
        put<uint64_t>(out, e + 64, bytes);
        put<uint64_t>(out, e + 72, detail::xxhash64(out.data() + offsets[i], bytes));
    }
    put<uint64_t>(out, kOffTableOffset, table_offset);
    put<uint64_t>(out, kOffTableChecksum,
                  detail::xxhash64(out.data() + table_offset, sections.size() * kEntrySize));
    put<uint64_t>(out, kOffHeaderChecksum, detail::xxhash64(out.data(), kOffHeaderChecksum));
    return out;
}

struct SectionIn {
    ElementType type;
    uint32_t columns;
    uint64_t rows;
    const std::byte* data;
};

}  // namespace

// ---- storage ----------------------------------------------------------------------------------

/// The bytes of a library and what keeps them alive: a read-only private mapping of the file, or
/// a 64-byte aligned heap copy.
struct ModelLibrary::Storage {
    const std::byte* data = nullptr;
    std::size_t size = 0;
    void* map = nullptr;
    std::size_t map_size = 0;
    std::byte* heap = nullptr;

    Storage() = default;
    Storage(const Storage&) = delete;
    Storage& operator=(const Storage&) = delete;
    ~Storage() {
        if (map != nullptr) ::munmap(map, map_size);
        if (heap != nullptr) ::operator delete (heap, std::align_val_t{kAlign});
    }

    static std::shared_ptr<const Storage> copy_of(const void* bytes, std::size_t n) {
        auto s = std::make_shared<Storage>();
        s->heap = static_cast<std::byte*>(
            ::operator new (std::max<std::size_t>(n, 1), std::align_val_t{kAlign}));
        if (n > 0) std::memcpy(s->heap, bytes, n);
        s->data = s->heap;
        s->size = n;
        return s;
    }
};

ModelLibrary parse_model_library(std::shared_ptr<const ModelLibrary::Storage> storage,
                                 std::string file);

namespace {

template <typename T>
std::span<const T> typed(const SectionIn& s) {
    return {reinterpret_cast<const T*>(s.data), static_cast<std::size_t>(s.rows * s.columns)};
}

}  // namespace

ModelLibrary parse_model_library(std::shared_ptr<const ModelLibrary::Storage> storage,
                                 std::string file) {
    const std::byte* const data = storage->data;
    const uint64_t size = storage->size;
    const auto fail = [&](const std::string& what) -> void { throw IoError(file + ": " + what); };
    if (size < sizeof kMagic || std::memcmp(data, kMagic, sizeof kMagic) != 0) {
        if (size < sizeof kMagic && std::memcmp(data, kMagic, size) == 0)
            fail("truncated (" + std::to_string(size) + " bytes; the header has " +
                 std::to_string(kHeaderSize) + ")");
        fail("not a pointkit model library (bad magic)");
    }
    if (size < kOffVersion + 4) fail("truncated (" + std::to_string(size) + " bytes)");
    const auto version = get<uint32_t>(data, kOffVersion);
    if (version != kModelLibraryVersion) {
        fail("unsupported format version " + std::to_string(version) + " (this pointkit reads " +
             std::to_string(kModelLibraryVersion) + ")");
    }
    if (size < kHeaderSize) {
        fail("truncated (" + std::to_string(size) + " bytes; the header has " +
             std::to_string(kHeaderSize) + ")");
    }
    if (kVerifyChecksums &&
        get<uint64_t>(data, kOffHeaderChecksum) != detail::xxhash64(data, kOffHeaderChecksum))
        fail("checksum mismatch in the file header");
    const auto file_size = get<uint64_t>(data, kOffFileSize);
    if (file_size > size) {
        fail("truncated (" + std::to_string(size) + " bytes; the header says " +
             std::to_string(file_size) + ")");
    }
    if (file_size < size) {
        fail(std::to_string(size - file_size) + " bytes after the end the header gives (" +
             std::to_string(file_size) + ")");
    }
    const auto in_bounds = [&](uint64_t offset, uint64_t n) {
        return offset <= size && n <= size - offset;
    };
    // Header JSON.
    const auto json_offset = get<uint64_t>(data, kOffJsonOffset);
    const auto json_size = get<uint64_t>(data, kOffJsonSize);
    if (json_size > kMaxJson || !in_bounds(json_offset, json_size))
        fail("header JSON out of bounds");
    if (kVerifyChecksums &&
        get<uint64_t>(data, kOffJsonChecksum) != detail::xxhash64(data + json_offset, json_size))
        fail("checksum mismatch in the header JSON");
    // Section table.
    const auto count = get<uint32_t>(data, kOffSectionCount);
    const auto table_offset = get<uint64_t>(data, kOffTableOffset);
    if (count > kMaxSections || !in_bounds(table_offset, uint64_t{count} * kEntrySize))
        fail("section table out of bounds");
    if (kVerifyChecksums &&
        get<uint64_t>(data, kOffTableChecksum) !=
            detail::xxhash64(data + table_offset, std::size_t{count} * kEntrySize))
        fail("checksum mismatch in the section table");
    std::map<std::string, SectionIn> sections;
    for (uint32_t i = 0; i < count; ++i) {
        const std::byte* e = data + table_offset + std::size_t{i} * kEntrySize;
        const char* name_chars = reinterpret_cast<const char*>(e);
        const std::size_t name_len = strnlen(name_chars, kNameSize);
        if (name_len == 0 || name_len == kNameSize)
            fail("section " + std::to_string(i) + " has no name");
        const std::string name(name_chars, name_len);
        const auto type_value = get<uint32_t>(e, 40);
        if (type_value < 1 || type_value > 3)
            fail("section '" + name + "' has an unknown element type " +
                 std::to_string(type_value));
        const auto type = static_cast<ElementType>(type_value);
        const auto columns = get<uint32_t>(e, 44);
        const auto rows = get<uint64_t>(e, 48);
        const auto offset = get<uint64_t>(e, 56);
        const auto bytes = get<uint64_t>(e, 64);
        if (columns == 0 || columns > static_cast<uint32_t>(kMaxDim) ||
            rows > size / (uint64_t{columns} * element_size(type)) ||
            bytes != rows * columns * element_size(type)) {
            fail("section '" + name + "' has an inconsistent size");
        }
        if (!in_bounds(offset, bytes)) {
            fail("section '" + name + "' out of bounds (offset " + std::to_string(offset) + ", " +
                 std::to_string(bytes) + " bytes, file " + std::to_string(size) + " bytes)");
        }
        if (offset % kAlign != 0) fail("section '" + name + "' is misaligned");
        if (kVerifyChecksums && get<uint64_t>(e, 72) != detail::xxhash64(data + offset, bytes))
            fail("checksum mismatch in section '" + name + "'");
        if (!sections.emplace(name, SectionIn{type, columns, rows, data + offset}).second)
            fail("duplicate section '" + name + "'");
    }

    ModelLibrary lib{ModelLibrary::Uninitialised{}};
    lib.file_ = file;
    const JsonReader r(file);
    nlohmann::json j;
    try {
        j = nlohmann::json::parse(reinterpret_cast<const char*>(data + json_offset),
                                  reinterpret_cast<const char*>(data + json_offset + json_size));
    } catch (const nlohmann::json::exception& e) {
        r.fail(std::string("not JSON (") + e.what() + ")");
    }
    if (r.string(j, "format") != "pointkit model library") r.fail("'format' is not a library");
    if (r.integer(j, "version", 0, 1 << 30) != kModelLibraryVersion)
        r.fail("'version' differs from the file's");
    const auto view_count = static_cast<uint64_t>(r.integer(j, "views", 0, 1 << 30));
    try {
        const nlohmann::json& local = r.at(j, "local");
        lib.descriptor_name_ = r.string(local, "descriptor");
        lib.descriptor_dim_ = static_cast<int>(r.integer(local, "dim", 1, kMaxDim));
        lib.training_ = training_from_json(r.at(j, "training"), r);
        try {
            detail::validate_local_params(lib.training_.pipeline);
        } catch (const InvalidArgument& e) {
            r.fail(std::string("bad training parameter (") + e.what() + ")");
        }
        int first = 0;
        for (const nlohmann::json& m : r.array(j, "models")) {
            LibraryModel lm;
            lm.name = r.string(m, "name");
            lm.source = r.string(m, "source");
            lm.first_view = first;
            lm.view_count = static_cast<int>(r.integer(m, "views", 0, 1 << 30));
            if (static_cast<uint64_t>(first) + static_cast<uint64_t>(lm.view_count) > view_count)
                r.fail("the models have more views than 'views'");
            first += lm.view_count;
            lib.models_.push_back(std::move(lm));
        }
        if (static_cast<uint64_t>(first) != view_count)
            r.fail("the models' views do not add up to 'views'");
    } catch (const nlohmann::json::exception& e) {
        r.fail(e.what());
    }

    // Sections: presence, types, shapes.
    const auto take = [&](const std::string& name, ElementType type, uint32_t columns,
                          uint64_t rows) -> SectionIn {
        const auto it = sections.find(name);
        if (it == sections.end()) fail("missing section '" + name + "'");
        const SectionIn s = it->second;
        if (s.type != type || s.columns != columns) {
            fail("section '" + name + "' holds " + type_name(s.type) + " x " +
                 std::to_string(s.columns) + ", expected " + type_name(type) + " x " +
                 std::to_string(columns));
        }
        if (s.rows != rows) {
            fail("section '" + name + "' has " + std::to_string(s.rows) + " rows, expected " +
                 std::to_string(rows));
        }
        sections.erase(it);
        return s;
    };
    const auto dim = static_cast<uint32_t>(lib.descriptor_dim_);
    lib.view_model_ = typed<int32_t>(take(kViewModel, ElementType::kInt32, 1, view_count));
    lib.view_pose_ = typed<float>(take(kViewPose, ElementType::kFloat32, kPoseValues, view_count));
    lib.view_sensor_ = typed<float>(take(kViewSensor, ElementType::kFloat32, 3, view_count));
    lib.view_points_ = typed<uint64_t>(take(kViewPoints, ElementType::kUint64, 1, view_count + 1));
    lib.view_keypoints_ =
        typed<uint64_t>(take(kViewKeypoints, ElementType::kUint64, 1, view_count + 1));
    const uint64_t points = lib.view_points_.back();
    const uint64_t keypoints = lib.view_keypoints_.back();
    lib.positions_ = typed<float>(take(kPositions, ElementType::kFloat32, 3, points));
    lib.normals_ = typed<float>(take(kNormals, ElementType::kFloat32, 3, points));
    lib.curvatures_ = typed<float>(take(kCurvatures, ElementType::kFloat32, 1, points));
    lib.keypoint_index_ = typed<int32_t>(take(kKeypointIndex, ElementType::kInt32, 1, keypoints));
    lib.keypoint_position_ =
        typed<float>(take(kKeypointPosition, ElementType::kFloat32, 3, keypoints));
    lib.descriptors_ = typed<float>(take(kDescriptors, ElementType::kFloat32, dim, keypoints));
    lib.frames_ = typed<float>(take(kFrames, ElementType::kFloat32, 9, keypoints));

    // Views: offsets monotone from 0, models contiguous and in order, key points in their view.
    for (const auto* offsets : {&lib.view_points_, &lib.view_keypoints_}) {
        if ((*offsets)[0] != 0) fail("view offsets do not start at 0");
        for (uint64_t v = 0; v < view_count; ++v)
            if ((*offsets)[v + 1] < (*offsets)[v]) fail("view offsets decrease");
    }
    for (std::size_t m = 0; m < lib.models_.size(); ++m) {
        const LibraryModel& lm = lib.models_[m];
        for (int v = lm.first_view; v < lm.first_view + lm.view_count; ++v) {
            if (lib.view_model_[static_cast<std::size_t>(v)] != static_cast<int32_t>(m))
                fail("view " + std::to_string(v) + " does not belong to model '" + lm.name + "'");
        }
    }
    for (uint64_t v = 0; v < view_count; ++v) {
        const uint64_t n = lib.view_points_[v + 1] - lib.view_points_[v];
        for (uint64_t k = lib.view_keypoints_[v]; k < lib.view_keypoints_[v + 1]; ++k) {
            const int32_t idx = lib.keypoint_index_[k];
            if (idx < 0 || static_cast<uint64_t>(idx) >= n)
                fail("key point " + std::to_string(k) + " is outside its view's cloud");
        }
        for (int i = 0; i < kPoseValues; ++i) {
            if (!std::isfinite(lib.view_pose_[v * kPoseValues + static_cast<uint64_t>(i)]))
                fail("view " + std::to_string(v) + " has a non-finite pose");
        }
    }

    // Global descriptor sets.
    try {
        for (const nlohmann::json& g : r.array(j, "global")) {
            LibraryGlobalDescriptors set;
            set.name = r.string(g, "name");
            set.dim = static_cast<int>(r.integer(g, "dim", 1, kMaxDim));
            const auto rows = static_cast<uint64_t>(r.integer(g, "rows", 0, int64_t{1} << 40));
            if (set.name.empty() || set.name.size() + 20 > kNameSize)
                r.fail("global descriptor name '" + set.name + "' is empty or too long");
            for (const auto& other : lib.globals_)
                if (other.name == set.name) r.fail("duplicate global set '" + set.name + "'");
            const std::string base = kGlobalPrefix + set.name;
            set.view_offsets =
                typed<uint64_t>(take(base + ".views", ElementType::kUint64, 1, view_count + 1));
            set.data = typed<float>(take(base + ".descriptors", ElementType::kFloat32,
                                         static_cast<uint32_t>(set.dim), rows));
            set.crh = typed<float>(take(base + ".crh", ElementType::kFloat32, kCrhBins, rows));
            set.centroids = typed<float>(take(base + ".centroids", ElementType::kFloat32, 3, rows));
            if (set.view_offsets[0] != 0 || set.view_offsets.back() != rows)
                fail("global set '" + set.name + "' has bad view offsets");
            for (uint64_t v = 0; v < view_count; ++v)
                if (set.view_offsets[v + 1] < set.view_offsets[v])
                    fail("global set '" + set.name + "' has bad view offsets");
            lib.globals_.push_back(std::move(set));
        }
    } catch (const nlohmann::json::exception& e) {
        r.fail(e.what());
    }
    // The global pipeline's fused model clouds (optional; their parameters in the header).
    try {
        if (j.contains("global_training")) {
            const nlohmann::json& g = r.at(j, "global_training");
            lib.global_training_.resolution = r.real(g, "resolution");
            lib.global_training_.normal_radius = r.real(g, "normal_radius");
            lib.global_training_.model_resolution = r.real(g, "model_resolution");
            const uint64_t models = lib.models_.size();
            lib.fused_points_ =
                typed<uint64_t>(take(kFusedPoints, ElementType::kUint64, 1, models + 1));
            if (lib.fused_points_[0] != 0) fail("fused model offsets do not start at 0");
            for (uint64_t m = 0; m < models; ++m)
                if (lib.fused_points_[m + 1] < lib.fused_points_[m])
                    fail("fused model offsets decrease");
            const uint64_t n = lib.fused_points_.back();
            lib.fused_positions_ = typed<float>(take(kFusedPositions, ElementType::kFloat32, 3, n));
            lib.fused_normals_ = typed<float>(take(kFusedNormals, ElementType::kFloat32, 3, n));
        }
    } catch (const nlohmann::json::exception& e) {
        r.fail(e.what());
    }
    if (!sections.empty()) fail("unknown section '" + sections.begin()->first + "'");
    lib.storage_ = std::move(storage);
    return lib;
}

// ---- ModelLibrary -----------------------------------------------------------------------------

ModelLibrary::ModelLibrary() { *this = ModelLibraryBuilder().build(); }

std::size_t ModelLibrary::view_count() const { return view_model_.size(); }

LibraryView ModelLibrary::view(std::size_t i) const {
    if (i >= view_count()) {
        throw InvalidArgument("ModelLibrary::view: index " + std::to_string(i) +
                              " >= " + std::to_string(view_count()) + " views");
    }
    LibraryView v;
    v.model = view_model_[i];
    Eigen::Matrix4f T;
    std::memcpy(T.data(), view_pose_.data() + i * kPoseValues, sizeof(float) * kPoseValues);
    v.T_model_view.matrix() = T;
    v.sensor_origin =
        Eigen::Vector3f(view_sensor_[i * 3], view_sensor_[i * 3 + 1], view_sensor_[i * 3 + 2]);
    const std::size_t p0 = view_points_[i];
    const std::size_t pn = view_points_[i + 1] - p0;
    const std::size_t k0 = view_keypoints_[i];
    const std::size_t kn = view_keypoints_[i + 1] - k0;
    const auto* pos = reinterpret_cast<const Eigen::Vector3f*>(positions_.data());
    const auto* nrm = reinterpret_cast<const Eigen::Vector3f*>(normals_.data());
    const auto* kpp = reinterpret_cast<const Eigen::Vector3f*>(keypoint_position_.data());
    const auto* frm = reinterpret_cast<const Eigen::Matrix3f*>(frames_.data());
    v.positions = {pos + p0, pn};
    v.normals = {nrm + p0, pn};
    v.curvatures = curvatures_.subspan(p0, pn);
    v.keypoints = keypoint_index_.subspan(k0, kn);
    v.keypoint_positions = {kpp + k0, kn};
    v.descriptors = descriptors_.subspan(k0 * static_cast<std::size_t>(descriptor_dim_),
                                         kn * static_cast<std::size_t>(descriptor_dim_));
    v.frames = {frm + k0, kn};
    return v;
}

PointCloud ModelLibrary::view_cloud(std::size_t i) const {
    const LibraryView v = view(i);
    PointCloud c;
    c.positions.assign(v.positions.begin(), v.positions.end());
    c.normals.assign(v.normals.begin(), v.normals.end());
    c.curvatures.assign(v.curvatures.begin(), v.curvatures.end());
    c.width = static_cast<uint32_t>(c.positions.size());
    c.height = 1;
    c.sensor_origin = v.sensor_origin;
    return c;
}

PointCloud ModelLibrary::global_model_cloud(std::size_t model) const {
    PointCloud c;
    c.normals.clear();
    if (fused_points_.empty() || model >= models_.size()) return c;
    const std::size_t p0 = fused_points_[model];
    const std::size_t pn = fused_points_[model + 1] - p0;
    const auto* pos = reinterpret_cast<const Eigen::Vector3f*>(fused_positions_.data());
    const auto* nrm = reinterpret_cast<const Eigen::Vector3f*>(fused_normals_.data());
    c.positions.assign(pos + p0, pos + p0 + pn);
    c.normals.assign(nrm + p0, nrm + p0 + pn);
    c.width = static_cast<uint32_t>(pn);
    c.height = 1;
    return c;
}

std::string ModelLibrary::training_json() const { return training_to_json(training_).dump(); }

const LibraryGlobalDescriptors* ModelLibrary::find_global(std::string_view name) const {
    for (const auto& g : globals_)
        if (g.name == name) return &g;
    return nullptr;
}

std::span<const std::byte> ModelLibrary::bytes() const { return {storage_->data, storage_->size}; }

bool ModelLibrary::memory_mapped() const { return storage_->map != nullptr; }

// ---- ModelLibraryBuilder ----------------------------------------------------------------------

struct ModelLibraryBuilder::State {
    LocalTrainingParams params;
    std::vector<LibraryModel> models;
    int dim = 0;
    std::vector<int32_t> view_model;
    std::vector<float> pose;
    std::vector<float> sensor;
    std::vector<uint64_t> points{0};
    std::vector<uint64_t> keypoints{0};
    std::vector<float> positions;
    std::vector<float> normals;
    std::vector<float> curvatures;
    std::vector<int32_t> keypoint_index;
    std::vector<float> keypoint_position;
    std::vector<float> descriptors;
    std::vector<float> frames;
    struct Global {
        std::string name;
        int dim = 0;
        struct Rows {
            std::vector<float> data, crh, centroids;
        };
        std::map<int, Rows> rows;  // by view
    };
    std::vector<Global> globals;
    // The global pipeline's fused model clouds, by model (x, y, z per point).
    bool has_global_training = false;
    LibraryGlobalTraining global_training;
    std::map<int, std::pair<std::vector<float>, std::vector<float>>> fused;

    /// Records the global training parameters; every model must use the same.
    void record_global_training(const GlobalTrainingParams& p, const char* who) {
        const LibraryGlobalTraining t{.resolution = p.description.resolution,
                                      .normal_radius = p.description.normal_radius,
                                      .model_resolution = p.model_resolution};
        if (has_global_training && (t.resolution != global_training.resolution ||
                                    t.normal_radius != global_training.normal_radius ||
                                    t.model_resolution != global_training.model_resolution)) {
            throw InvalidArgument(std::string(who) +
                                  ": global training parameters (resolution, normal_radius, "
                                  "model_resolution) differ from an earlier model's");
        }
        global_training = t;
        has_global_training = true;
    }
};

ModelLibraryBuilder::ModelLibraryBuilder(const LocalTrainingParams& params)
    : state_(std::make_unique<State>()) {
    detail::validate_local_params(params.pipeline);
    if (params.pipeline.descriptor != LocalDescriptor::kShot) {
        throw InvalidArgument("ModelLibraryBuilder: a model library stores SHOT descriptors, not " +
                              std::string(to_string(params.pipeline.descriptor)));
    }
    if (params.pipeline.keypoints != LocalKeypoints::kUniform) {
        throw InvalidArgument(
            "ModelLibraryBuilder: a model library stores uniform key points, not " +
            std::string(to_string(params.pipeline.keypoints)));
    }
    if (params.min_view_points < 1) {
        throw InvalidArgument("ModelLibraryBuilder: min_view_points must be >= 1, got " +
                              std::to_string(params.min_view_points));
    }
    state_->params = params;
    state_->params.pipeline.grouping = GroupingMethod::kHough3d;  // always compute the frames
}

ModelLibraryBuilder::~ModelLibraryBuilder() = default;
ModelLibraryBuilder::ModelLibraryBuilder(ModelLibraryBuilder&&) noexcept = default;
ModelLibraryBuilder& ModelLibraryBuilder::operator=(ModelLibraryBuilder&&) noexcept = default;

std::size_t ModelLibraryBuilder::model_count() const { return state_->models.size(); }
std::size_t ModelLibraryBuilder::view_count() const { return state_->view_model.size(); }

int ModelLibraryBuilder::add_model(std::string name, std::string source) {
    State& s = *state_;
    s.models.push_back(
        {std::move(name), std::move(source), static_cast<int>(s.view_model.size()), 0});
    return static_cast<int>(s.models.size()) - 1;
}

int ModelLibraryBuilder::add_view(const LocalModel& prepared, const Isometry3f& T_model_view) {
    State& s = *state_;
    if (s.models.empty()) throw InvalidArgument("ModelLibraryBuilder::add_view: no model yet");
    const std::size_t nk = prepared.keypoints.size();
    const std::size_t np = prepared.cloud.size();
    if (prepared.frames.size() != nk || prepared.keypoint_positions.size() != nk ||
        prepared.descriptors.rows() != nk) {
        throw InvalidArgument("ModelLibraryBuilder::add_view: view of '" + prepared.name +
                              "' lacks key point positions, descriptors or frames");
    }
    if (prepared.cloud.normals.size() != np || prepared.cloud.curvatures.size() != np) {
        throw InvalidArgument("ModelLibraryBuilder::add_view: view of '" + prepared.name +
                              "' has no normals or curvatures");
    }
    const int dim = prepared.descriptors.dim;
    if (nk > 0) {
        if (s.dim == 0) s.dim = dim;
        if (dim != s.dim) {
            throw InvalidArgument("ModelLibraryBuilder::add_view: view of '" + prepared.name +
                                  "' has descriptors of " + std::to_string(dim) +
                                  " values, the library " + std::to_string(s.dim));
        }
    }
    const int view = static_cast<int>(s.view_model.size());
    s.view_model.push_back(static_cast<int32_t>(s.models.size() - 1));
    s.models.back().view_count += 1;
    const Eigen::Matrix4f T = T_model_view.matrix();
    s.pose.insert(s.pose.end(), T.data(), T.data() + kPoseValues);
    const Eigen::Vector3f& o = prepared.cloud.sensor_origin;
    s.sensor.insert(s.sensor.end(), {o.x(), o.y(), o.z()});
    for (std::size_t i = 0; i < np; ++i) {
        const Eigen::Vector3f& p = prepared.cloud.positions[i];
        const Eigen::Vector3f& n = prepared.cloud.normals[i];
        s.positions.insert(s.positions.end(), {p.x(), p.y(), p.z()});
        s.normals.insert(s.normals.end(), {n.x(), n.y(), n.z()});
    }
    s.curvatures.insert(s.curvatures.end(), prepared.cloud.curvatures.begin(),
                        prepared.cloud.curvatures.end());
    s.points.push_back(s.positions.size() / 3);
    for (std::size_t k = 0; k < nk; ++k) {
        s.keypoint_index.push_back(prepared.keypoints[k]);
        const Eigen::Vector3f& p = prepared.keypoint_positions[k];
        s.keypoint_position.insert(s.keypoint_position.end(), {p.x(), p.y(), p.z()});
        const Eigen::Matrix3f& f = prepared.frames[k];
        s.frames.insert(s.frames.end(), f.data(), f.data() + 9);
    }
    s.descriptors.insert(s.descriptors.end(), prepared.descriptors.data.begin(),
                         prepared.descriptors.data.end());
    s.keypoints.push_back(s.keypoint_index.size());
    return view;
}

int ModelLibraryBuilder::add_mesh(const Mesh& mesh, std::string name, std::string source,
                                  const ProgressCallback* progress) {
    LocalTrainingParams params = state_->params;
    params.progress = progress;
    std::vector<TrainedView> views = train_local_views(mesh, name, params);
    const int model = add_model(std::move(name), std::move(source));
    for (const TrainedView& v : views) add_view(v.model, v.T_model_view);
    return model;
}

int ModelLibraryBuilder::add_cloud(const PointCloud& cloud, std::string name, std::string source) {
    LocalModel prepared = prepare_local_model(cloud, name, state_->params.pipeline);
    const int model = add_model(std::move(name), std::move(source));
    add_view(prepared, Isometry3f::Identity());
    return model;
}

void ModelLibraryBuilder::set_global_descriptors(int view, const std::string& name,
                                                 const Descriptors& rows,
                                                 std::span<const float> crh,
                                                 std::span<const Eigen::Vector3f> centroids) {
    State& s = *state_;
    if (view < 0 || static_cast<std::size_t>(view) >= s.view_model.size()) {
        throw InvalidArgument("ModelLibraryBuilder::set_global_descriptors: view " +
                              std::to_string(view) + " does not exist");
    }
    if (name.empty() || name.size() + 20 > kNameSize || name.find('\0') != std::string::npos) {
        throw InvalidArgument("ModelLibraryBuilder::set_global_descriptors: bad name '" + name +
                              "' (1 to " + std::to_string(kNameSize - 20) + " characters)");
    }
    if (rows.dim <= 0) {
        throw InvalidArgument("ModelLibraryBuilder::set_global_descriptors: '" + name +
                              "' has dimension " + std::to_string(rows.dim));
    }
    const std::size_t n = rows.rows();
    if (!crh.empty() && crh.size() != n * kCrhBins) {
        throw InvalidArgument("ModelLibraryBuilder::set_global_descriptors: '" + name + "' has " +
                              std::to_string(crh.size()) + " CRH values for " + std::to_string(n) +
                              " rows (needs " + std::to_string(kCrhBins) + " per row)");
    }
    if (!centroids.empty() && centroids.size() != n) {
        throw InvalidArgument("ModelLibraryBuilder::set_global_descriptors: '" + name + "' has " +
                              std::to_string(centroids.size()) + " centroids for " +
                              std::to_string(n) + " rows");
    }
    auto it = std::find_if(s.globals.begin(), s.globals.end(),
                           [&](const State::Global& g) { return g.name == name; });
    if (it == s.globals.end()) {
        s.globals.push_back({name, rows.dim, {}});
        it = s.globals.end() - 1;
    } else if (it->dim != rows.dim) {
        throw InvalidArgument("ModelLibraryBuilder::set_global_descriptors: '" + name + "' has " +
                              std::to_string(it->dim) + " values per row, got " +
                              std::to_string(rows.dim));
    }
    std::vector<float> histograms(crh.begin(), crh.end());
    if (crh.empty()) histograms.assign(n * kCrhBins, std::numeric_limits<float>::quiet_NaN());
    std::vector<float> c(n * 3, std::numeric_limits<float>::quiet_NaN());
    for (std::size_t i = 0; i < centroids.size(); ++i) {
        c[i * 3] = centroids[i].x();
        c[i * 3 + 1] = centroids[i].y();
        c[i * 3 + 2] = centroids[i].z();
    }
    it->rows[view] = {rows.data, std::move(histograms), std::move(c)};
}

void ModelLibraryBuilder::set_global_model_cloud(int model, const PointCloud& cloud,
                                                 const GlobalTrainingParams& params) {
    constexpr const char* kWho = "ModelLibraryBuilder::set_global_model_cloud";
    State& s = *state_;
    if (model < 0 || static_cast<std::size_t>(model) >= s.models.size())
        throw InvalidArgument(std::string(kWho) + ": model " + std::to_string(model) +
                              " does not exist");
    if (cloud.normals.size() != cloud.size())
        throw InvalidArgument(std::string(kWho) + ": the cloud has no normal per point");
    std::vector<float> positions, normals;
    positions.reserve(cloud.size() * 3);
    normals.reserve(cloud.size() * 3);
    for (std::size_t i = 0; i < cloud.size(); ++i) {
        const Eigen::Vector3f& p = cloud.positions[i];
        const Eigen::Vector3f& n = cloud.normals[i];
        if (!p.allFinite())
            throw InvalidArgument(std::string(kWho) + ": point " + std::to_string(i) +
                                  " is not finite");
        positions.insert(positions.end(), {p.x(), p.y(), p.z()});
        normals.insert(normals.end(), {n.x(), n.y(), n.z()});
    }
    s.record_global_training(params, kWho);
    s.fused[model] = {std::move(positions), std::move(normals)};
}

int ModelLibraryBuilder::add_global_signatures(int model, const GlobalModel& trained,
                                               const GlobalTrainingParams& params) {
    State& s = *state_;
    if (model < 0 || static_cast<std::size_t>(model) >= s.models.size()) {
        throw InvalidArgument("ModelLibraryBuilder::add_global_signatures: model " +
                              std::to_string(model) + " does not exist");
    }
    if (!trained.cloud.empty()) set_global_model_cloud(model, trained.cloud, params);
    const LibraryModel& m = s.models[static_cast<std::size_t>(model)];
    int stored = 0;
    for (const GlobalTrainingView& tv : trained.views) {
        const Eigen::Matrix4f T = tv.T_model_view.matrix();
        for (int v = m.first_view; v < m.first_view + m.view_count; ++v) {
            if (std::memcmp(s.pose.data() + static_cast<std::size_t>(v) * kPoseValues, T.data(),
                            sizeof(float) * kPoseValues) != 0)
                continue;
            for (const GlobalSignature& sig : tv.signatures) {
                set_global_descriptors(v, std::string(to_string(sig.descriptor)), sig.rows,
                                       sig.crh.data, sig.centroids);
            }
            ++stored;
            break;
        }
    }
    return stored;
}

ModelLibrary ModelLibraryBuilder::build() const {
    const State& s = *state_;
    const int dim = s.dim > 0 ? s.dim : 352;  // SHOT's (an empty library still names it)
    nlohmann::ordered_json j;
    j["format"] = "pointkit model library";
    j["version"] = kModelLibraryVersion;
    j["views"] = s.view_model.size();
    j["local"] = {{"descriptor", "shot"}, {"dim", dim}, {"frames", "board"}};
    nlohmann::ordered_json models = nlohmann::ordered_json::array();
    for (const LibraryModel& m : s.models)
        models.push_back({{"name", m.name}, {"source", m.source}, {"views", m.view_count}});
    j["models"] = models;
    std::vector<SectionOut> sections = {
        section(kViewModel, ElementType::kInt32, 1, s.view_model),
        section(kViewPose, ElementType::kFloat32, kPoseValues, s.pose),
        section(kViewSensor, ElementType::kFloat32, 3, s.sensor),
        section(kViewPoints, ElementType::kUint64, 1, s.points),
        section(kViewKeypoints, ElementType::kUint64, 1, s.keypoints),
        section(kPositions, ElementType::kFloat32, 3, s.positions),
        section(kNormals, ElementType::kFloat32, 3, s.normals),
        section(kCurvatures, ElementType::kFloat32, 1, s.curvatures),
        section(kKeypointIndex, ElementType::kInt32, 1, s.keypoint_index),
        section(kKeypointPosition, ElementType::kFloat32, 3, s.keypoint_position),
        section(kDescriptors, ElementType::kFloat32, static_cast<uint32_t>(dim), s.descriptors),
        section(kFrames, ElementType::kFloat32, 9, s.frames),
    };
    // Global sets: rows of every view in view order (kept alive until serialised).
    std::vector<std::vector<uint64_t>> offsets(s.globals.size());
    std::vector<std::vector<float>> data(s.globals.size());
    std::vector<std::vector<float>> crh(s.globals.size());
    std::vector<std::vector<float>> centroids(s.globals.size());
    nlohmann::ordered_json globals = nlohmann::ordered_json::array();
    for (std::size_t g = 0; g < s.globals.size(); ++g) {
        const State::Global& set = s.globals[g];
        offsets[g].push_back(0);
        for (std::size_t v = 0; v < s.view_model.size(); ++v) {
            const auto it = set.rows.find(static_cast<int>(v));
            if (it != set.rows.end()) {
                const State::Global::Rows& r = it->second;
                data[g].insert(data[g].end(), r.data.begin(), r.data.end());
                crh[g].insert(crh[g].end(), r.crh.begin(), r.crh.end());
                centroids[g].insert(centroids[g].end(), r.centroids.begin(), r.centroids.end());
            }
            offsets[g].push_back(data[g].size() / static_cast<std::size_t>(set.dim));
        }
        const std::string base = kGlobalPrefix + set.name;
        sections.push_back(section(base + ".views", ElementType::kUint64, 1, offsets[g]));
        sections.push_back(section(base + ".descriptors", ElementType::kFloat32,
                                   static_cast<uint32_t>(set.dim), data[g]));
        sections.push_back(section(base + ".crh", ElementType::kFloat32, kCrhBins, crh[g]));
        sections.push_back(section(base + ".centroids", ElementType::kFloat32, 3, centroids[g]));
        globals.push_back({{"name", set.name}, {"dim", set.dim}, {"rows", offsets[g].back()}});
    }
    j["global"] = globals;
    j["training"] = training_to_json(s.params);
    // Fused model clouds of the global pipeline (models without one: no points).
    std::vector<uint64_t> fused_points{0};
    std::vector<float> fused_positions, fused_normals;
    if (s.has_global_training) {
        for (std::size_t m = 0; m < s.models.size(); ++m) {
            const auto it = s.fused.find(static_cast<int>(m));
            if (it != s.fused.end()) {
                fused_positions.insert(fused_positions.end(), it->second.first.begin(),
                                       it->second.first.end());
                fused_normals.insert(fused_normals.end(), it->second.second.begin(),
                                     it->second.second.end());
            }
            fused_points.push_back(fused_positions.size() / 3);
        }
        j["global_training"] = {
            {"resolution", static_cast<double>(s.global_training.resolution)},
            {"normal_radius", static_cast<double>(s.global_training.normal_radius)},
            {"model_resolution", static_cast<double>(s.global_training.model_resolution)}};
        sections.push_back(section(kFusedPoints, ElementType::kUint64, 1, fused_points));
        sections.push_back(section(kFusedPositions, ElementType::kFloat32, 3, fused_positions));
        sections.push_back(section(kFusedNormals, ElementType::kFloat32, 3, fused_normals));
    }
    const std::string bytes = serialise(j.dump(), sections);
    return parse_model_library(ModelLibrary::Storage::copy_of(bytes.data(), bytes.size()), "");
}

// ---- files ------------------------------------------------------------------------------------

void save_model_library(const ModelLibrary& library, const std::filesystem::path& path) {
    const std::span<const std::byte> b = library.bytes();
    write_file_atomically(path, {reinterpret_cast<const char*>(b.data()), b.size()});
}

ModelLibrary load_model_library(const std::filesystem::path& path) {
    const std::string file = path.string();
    const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) throw IoError(file + ": cannot open (" + std::strerror(errno) + ")");
    struct stat st {};
    if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        ::close(fd);
        throw IoError(file + ": not a regular file");
    }
    const auto size = static_cast<std::size_t>(st.st_size);
    auto storage = std::make_shared<ModelLibrary::Storage>();
    if (size == 0) {
        ::close(fd);
        throw IoError(file + ": truncated (0 bytes; the header has " + std::to_string(kHeaderSize) +
                      ")");
    }
    void* map = ::mmap(nullptr, size, PROT_READ, MAP_PRIVATE, fd, 0);
    const int map_errno = errno;
    ::close(fd);
    if (map == MAP_FAILED) throw IoError(file + ": cannot map (" + std::strerror(map_errno) + ")");
    storage->map = map;
    storage->map_size = size;
    storage->data = static_cast<const std::byte*>(map);
    storage->size = size;
    return parse_model_library(std::move(storage), file);
}

ModelLibrary load_model_library_from_memory(std::span<const std::byte> bytes, std::string name) {
    return parse_model_library(ModelLibrary::Storage::copy_of(bytes.data(), bytes.size()),
                               std::move(name));
}

// ---- recognition ------------------------------------------------------------------------------

namespace {

std::string library_name(const ModelLibrary& library) {
    return library.file().empty() ? std::string("model library") : library.file();
}

}  // namespace

void check_library_compatible(const ModelLibrary& library, const LocalPipelineParams& params) {
    const LocalPipelineParams& t = library.training().pipeline;
    const auto mismatch = [&](const char* what, const std::string& trained,
                              const std::string& asked) {
        throw IoError(library_name(library) + ": trained with " + what + " " + trained +
                      ", recognition asks for " + asked);
    };
    const auto f = [](float x) {
        char buf[32];
        const auto end = std::to_chars(buf, buf + sizeof buf, x).ptr;
        return std::string(buf, end);
    };
    if (params.descriptor != LocalDescriptor::kShot)
        mismatch("descriptor", "shot", std::string(to_string(params.descriptor)));
    if (params.keypoints != LocalKeypoints::kUniform)
        mismatch("keypoints", "uniform", std::string(to_string(params.keypoints)));
    if (params.normal_k != t.normal_k)
        mismatch("normal_k", std::to_string(t.normal_k), std::to_string(params.normal_k));
    if (params.model_keypoint_radius != t.model_keypoint_radius)
        mismatch("model_keypoint_radius", f(t.model_keypoint_radius),
                 f(params.model_keypoint_radius));
    if (params.descriptor_radius != t.descriptor_radius)
        mismatch("descriptor_radius", f(t.descriptor_radius), f(params.descriptor_radius));
    if (params.lrf_radius != t.lrf_radius)
        mismatch("lrf_radius", f(t.lrf_radius), f(params.lrf_radius));
}

LocalPipelineParams with_library_params(const ModelLibrary& library, LocalPipelineParams params) {
    const LocalPipelineParams& t = library.training().pipeline;
    params.normal_k = t.normal_k;
    params.model_keypoint_radius = t.model_keypoint_radius;
    params.descriptor_radius = t.descriptor_radius;
    params.lrf_radius = t.lrf_radius;
    return params;
}

namespace {

std::string float_text(float x) {
    char buf[32];
    const auto end = std::to_chars(buf, buf + sizeof buf, x).ptr;
    return std::string(buf, end);
}

}  // namespace

void check_library_compatible(const ModelLibrary& library, const GlobalPipelineParams& params) {
    const std::string name = library_name(library);
    if (!library.has_global_models()) {
        throw IoError(name +
                      ": holds no fused model clouds for the global pipeline (train it with "
                      "'pointkit train --global ...' by this version)");
    }
    const std::string descriptor(to_string(params.descriptor));
    if (library.find_global(descriptor) == nullptr) {
        std::string have;
        for (const auto& g : library.global_descriptors())
            have += (have.empty() ? "" : ", ") + g.name;
        throw IoError(name + ": holds no global descriptor '" + descriptor + "' (it has " +
                      (have.empty() ? std::string("none") : have) + ")");
    }
    const LibraryGlobalTraining& t = library.global_training();
    const auto mismatch = [&](const char* what, float trained, float asked) {
        throw IoError(name + ": trained with " + what + " " + float_text(trained) +
                      ", recognition asks for " + float_text(asked));
    };
    if (params.description.resolution != t.resolution)
        mismatch("resolution", t.resolution, params.description.resolution);
    if (params.description.normal_radius != t.normal_radius)
        mismatch("normal_radius", t.normal_radius, params.description.normal_radius);
}

GlobalPipelineParams with_library_params(const ModelLibrary& library, GlobalPipelineParams params) {
    params.description.resolution = library.global_training().resolution;
    params.description.normal_radius = library.global_training().normal_radius;
    return params;
}

namespace {

/// The GlobalModels of `library` for `descriptor`, and per model the library view of each of
/// its GlobalModel views.
std::vector<GlobalModel> library_global_models(const ModelLibrary& library,
                                               GlobalDescriptor descriptor,
                                               std::vector<std::vector<int>>* view_of) {
    GlobalPipelineParams check;
    check.descriptor = descriptor;
    check = with_library_params(library, check);
    check_library_compatible(library, check);
    const std::string name(to_string(descriptor));
    const LibraryGlobalDescriptors& set = *library.find_global(name);
    std::vector<GlobalModel> out;
    if (view_of != nullptr) view_of->assign(library.models().size(), {});
    for (std::size_t m = 0; m < library.models().size(); ++m) {
        const LibraryModel& lm = library.models()[m];
        GlobalModel g;
        g.name = lm.name;
        g.cloud = library.global_model_cloud(m);
        for (int v = lm.first_view; v < lm.first_view + lm.view_count; ++v) {
            const auto vi = static_cast<std::size_t>(v);
            const uint64_t r0 = set.view_offsets[vi], r1 = set.view_offsets[vi + 1];
            if (r1 == r0) continue;
            const std::size_t rows = r1 - r0;
            const auto dim = static_cast<std::size_t>(set.dim);
            GlobalTrainingView tv;
            tv.model = lm.name;
            tv.T_model_view = library.view(vi).T_model_view;
            GlobalSignature sig;
            sig.descriptor = descriptor;
            sig.rows = Descriptors(name, set.dim, rows);
            std::copy_n(set.data.data() + r0 * dim, rows * dim, sig.rows.data.begin());
            sig.crh = Descriptors("crh", kCrhBins, rows);
            std::copy_n(set.crh.data() + r0 * kCrhBins, rows * kCrhBins, sig.crh.data.begin());
            for (std::size_t r = r0; r < r1; ++r)
                sig.centroids.emplace_back(set.centroids[r * 3], set.centroids[r * 3 + 1],
                                           set.centroids[r * 3 + 2]);
            tv.signatures.push_back(std::move(sig));
            g.views.push_back(std::move(tv));
            if (view_of != nullptr) (*view_of)[m].push_back(v);
        }
        if (g.views.empty() || g.cloud.empty()) {
            throw IoError(library_name(library) + ": model '" + lm.name + "' has no " +
                          (g.views.empty() ? "'" + name + "' rows" : "fused cloud") +
                          " for the global pipeline");
        }
        out.push_back(std::move(g));
    }
    return out;
}

}  // namespace

std::vector<GlobalModel> global_models_from_library(const ModelLibrary& library,
                                                    GlobalDescriptor descriptor) {
    return library_global_models(library, descriptor, nullptr);
}

GlobalPipelineResult recognize_global(const PointCloud& scene, const ModelLibrary& library,
                                      const GlobalPipelineParams& params) {
    check_library_compatible(library, params);
    std::vector<std::vector<int>> view_of;
    const std::vector<GlobalModel> models =
        library_global_models(library, params.descriptor, &view_of);
    GlobalPipelineResult r = recognize_global(scene, models, params);
    const auto remap = [&](GlobalDetection& d) {
        d.view = view_of[static_cast<std::size_t>(d.model)][static_cast<std::size_t>(d.view)];
    };
    for (GlobalCluster& c : r.clusters)
        for (GlobalDetection& h : c.hypotheses) remap(h);
    for (GlobalDetection& d : r.detections) remap(d);
    return r;
}

LocalPipelineResult recognize_local(const PointCloud& scene, const ModelLibrary& library,
                                    const LocalPipelineParams& params) {
    detail::validate_local_params(params);
    check_library_compatible(library, params);
    const std::size_t n = library.view_count();
    std::vector<detail::LocalModelRef> refs(n);
    for (std::size_t i = 0; i < n; ++i) {
        const LibraryView v = library.view(i);
        refs[i] = {.name = library.models()[static_cast<std::size_t>(v.model)].name,
                   .keypoint_positions = v.keypoint_positions,
                   .descriptors = {v.descriptors, library.descriptor_dim()},
                   .frames = v.frames,
                   .verification_cloud = nullptr};
    }
    // Verification clouds only for the views with a hypothesis.
    const detail::VerificationCloudMaker make = [&](std::size_t i) {
        return detail::make_verification_cloud(library.view_cloud(i),
                                               params.verification_resolution);
    };
    return detail::recognize_local_refs(scene, refs, params, make);
}

}  // namespace pointkit
