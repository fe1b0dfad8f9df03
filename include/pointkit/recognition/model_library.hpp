// SPDX-License-Identifier: BSD-3-Clause
#pragma once
/// @file
/// The model library: everything recognition needs from training (Aldoma et al., "Point Cloud
/// Library: Three-Dimensional Object Recognition and 6 DoF Pose Estimation", IEEE RAM 2012,
/// "Training"), in one versioned, checksummed binary file (.pkdb) that is memory-mapped on load.
///
/// A library holds models (name, source file, views) and, per view: the camera pose
/// T_model_view, the view cloud (positions, normals, curvatures, in the model frame), the key
/// points, their local descriptors (SHOT, one row per key point) with their BOARD frames, and any
/// number of named global descriptor sets (e.g. "vfh", "cvfh": rows of floats per view, each
/// with a 90-bin camera roll histogram), plus the training parameters (JSON in the header).
/// The file layout is documented in docs/recognition.md ("The model library file").

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "pointkit/core/descriptors.hpp"
#include "pointkit/core/mesh.hpp"
#include "pointkit/core/point_cloud.hpp"
#include "pointkit/core/types.hpp"
#include "pointkit/recognition/global_pipeline.hpp"
#include "pointkit/recognition/local_pipeline.hpp"
#include "pointkit/recognition/training.hpp"

namespace pointkit {

/// The file format version this pointkit writes and reads.
inline constexpr uint32_t kModelLibraryVersion = 1;
/// Values per camera roll histogram row (Aldoma et al., CRH: 90 bins of 4 degrees).
inline constexpr int kCrhBins = 90;

/// One model of a library. Its views are first_view .. first_view + view_count - 1.
struct LibraryModel {
    std::string name;    ///< e.g. the file stem ("milk")
    std::string source;  ///< the file it was trained from, as given
    int first_view = 0;
    int view_count = 0;
};

/// One training view, borrowed from the library (valid while the library object lives; the
/// arrays may live in the memory-mapped file).
struct LibraryView {
    int model = -1;  ///< index into ModelLibrary::models()
    Isometry3f T_model_view = Isometry3f::Identity();
    Eigen::Vector3f sensor_origin = Eigen::Vector3f::Zero();  ///< in the model frame
    std::span<const Eigen::Vector3f> positions;               ///< the view cloud, model frame [m]
    std::span<const Eigen::Vector3f> normals;                 ///< one per position
    std::span<const float> curvatures;                        ///< one per position
    std::span<const int32_t> keypoints;                       ///< indices into positions
    std::span<const Eigen::Vector3f> keypoint_positions;      ///< positions[keypoints[i]]
    std::span<const float> descriptors;       ///< keypoints.size() x descriptor_dim(), row-major
    std::span<const Eigen::Matrix3f> frames;  ///< BOARD frame per key point
};

/// One named set of global descriptors (e.g. "vfh", "cvfh") over all views: a view has any
/// number of rows (CVFH: one per smooth region), each with a kCrhBins-value camera roll
/// histogram. Borrowed from the library.
struct LibraryGlobalDescriptors {
    std::string name;
    int dim = 0;
    std::span<const uint64_t> view_offsets;  ///< view_count() + 1 entries; rows of view v are
                                             ///< view_offsets[v] .. view_offsets[v + 1] - 1
    std::span<const float> data;             ///< rows x dim, row-major
    std::span<const float> crh;              ///< rows x kCrhBins, row-major
    std::span<const float> centroids;        ///< rows x 3: the centroid each row was computed
                                             ///< about (view camera frame; NaN when not given)
    [[nodiscard]] std::size_t rows() const {
        return dim > 0 ? data.size() / static_cast<std::size_t>(dim) : 0;
    }
};

/// The global pipeline's training parameters of a library's fused model clouds (stored when
/// ModelLibraryBuilder::add_global_signatures or set_global_model_cloud was used). Recognition
/// from the library must describe clusters as the views were (resolution, normal_radius; the
/// descriptors' own parameters are GlobalDescriptionParams' defaults).
struct LibraryGlobalTraining {
    float resolution = 0.005f;        ///< GlobalDescriptionParams::resolution [m]
    float normal_radius = 0.02f;      ///< GlobalDescriptionParams::normal_radius [m]
    float model_resolution = 0.003f;  ///< voxel leaf of the fused model clouds [m]
};

/// A model library: immutable; copies share the same storage (a memory mapping or a buffer).
/// Build one with ModelLibraryBuilder, write it with save_model_library, read it with
/// load_model_library.
class ModelLibrary {
  public:
    /// An empty library (no models) with default training parameters.
    ModelLibrary();

    [[nodiscard]] const std::vector<LibraryModel>& models() const { return models_; }
    [[nodiscard]] std::size_t view_count() const;
    /// View `i` (< view_count()).
    [[nodiscard]] LibraryView view(std::size_t i) const;
    /// View `i` as a cloud (positions, normals, curvatures, sensor origin), a copy.
    [[nodiscard]] PointCloud view_cloud(std::size_t i) const;
    /// The local descriptor ("shot") and its dimension (352).
    [[nodiscard]] const std::string& descriptor_name() const { return descriptor_name_; }
    [[nodiscard]] int descriptor_dim() const { return descriptor_dim_; }
    /// The parameters the library was trained with (views, min_view_points and the model side
    /// of pipeline: normal_k, model_keypoint_radius, descriptor_radius, lrf_radius).
    [[nodiscard]] const LocalTrainingParams& training() const { return training_; }
    /// The training parameters as stored (JSON text).
    [[nodiscard]] std::string training_json() const;
    [[nodiscard]] const std::vector<LibraryGlobalDescriptors>& global_descriptors() const {
        return globals_;
    }
    /// The global descriptor set called `name`, or nullptr.
    [[nodiscard]] const LibraryGlobalDescriptors* find_global(std::string_view name) const;
    /// True when the library holds the global pipeline's fused model clouds (a library trained
    /// with global descriptors by this version; older ones hold the descriptor rows only).
    [[nodiscard]] bool has_global_models() const { return !fused_points_.empty(); }
    /// Their training parameters (meaningful when has_global_models()).
    [[nodiscard]] const LibraryGlobalTraining& global_training() const { return global_training_; }
    /// The fused cloud of model `model` (positions and normals, model frame; the global
    /// pipeline's ICP target), a copy; empty when the library has none for it.
    [[nodiscard]] PointCloud global_model_cloud(std::size_t model) const;
    /// The file the library was loaded from (or the name given to the memory loader; empty for
    /// a library just built).
    [[nodiscard]] const std::string& file() const { return file_; }
    /// The library's bytes, exactly as save_model_library writes them.
    [[nodiscard]] std::span<const std::byte> bytes() const;
    /// True when the arrays are viewed in a memory-mapped file.
    [[nodiscard]] bool memory_mapped() const;

    struct Storage;  ///< implementation detail (the bytes and what keeps them alive)

  private:
    struct Uninitialised {};
    explicit ModelLibrary(Uninitialised /*unused*/) {}
    friend ModelLibrary parse_model_library(std::shared_ptr<const Storage> storage,
                                            std::string file);

    std::shared_ptr<const Storage> storage_;
    std::string file_;
    std::vector<LibraryModel> models_;
    std::string descriptor_name_ = "shot";
    int descriptor_dim_ = 0;
    LocalTrainingParams training_ = {};
    std::vector<LibraryGlobalDescriptors> globals_;
    LibraryGlobalTraining global_training_ = {};
    std::span<const uint64_t> fused_points_;  // models + 1 prefix offsets (empty: none stored)
    std::span<const float> fused_positions_;
    std::span<const float> fused_normals_;
    // The arrays of every view, concatenated (see docs/recognition.md for the sections).
    std::span<const int32_t> view_model_;
    std::span<const float> view_pose_;    // 16 per view, column-major 4 x 4
    std::span<const float> view_sensor_;  // 3 per view
    std::span<const uint64_t> view_points_;
    std::span<const uint64_t> view_keypoints_;
    std::span<const float> positions_;
    std::span<const float> normals_;
    std::span<const float> curvatures_;
    std::span<const int32_t> keypoint_index_;
    std::span<const float> keypoint_position_;
    std::span<const float> descriptors_;
    std::span<const float> frames_;
};

/// Builds a ModelLibrary model by model, view by view.
class ModelLibraryBuilder {
  public:
    /// `params`: the training parameters (stored in the library; add_mesh and add_cloud use
    /// them). BOARD frames are always computed, so the library serves either grouping method.
    /// @throws InvalidArgument for a bad pipeline parameter.
    explicit ModelLibraryBuilder(const LocalTrainingParams& params = {});
    ~ModelLibraryBuilder();
    ModelLibraryBuilder(ModelLibraryBuilder&&) noexcept;
    ModelLibraryBuilder& operator=(ModelLibraryBuilder&&) noexcept;

    /// Starts a model; its views follow (add_view). Returns its index.
    int add_model(std::string name, std::string source);
    /// Adds a prepared view (prepare_local_model's result, in the model frame, with frames) to
    /// the last model. Returns the view's index.
    /// @throws InvalidArgument without a model, or for a view prepared without frames or with a
    ///         descriptor dimension other than the previous views'.
    int add_view(const LocalModel& prepared, const Isometry3f& T_model_view);
    /// Renders `mesh` on the view sphere of the training parameters and adds every view with
    /// enough points (train_local_views) as a new model. Returns the model's index. `progress`
    /// (optional) is called once per view and may cancel (throws Cancelled).
    /// @throws InvalidArgument naming `name` when no view has min_view_points points (a mesh
    ///         that renders empty); nothing is added then.
    int add_mesh(const Mesh& mesh, std::string name, std::string source,
                 const ProgressCallback* progress = nullptr);
    /// Adds a cloud (a scanned model, e.g. milk.pcd) as a model with one view at the identity.
    /// @throws InvalidArgument naming `name` when it has no finite point.
    int add_cloud(const PointCloud& cloud, std::string name, std::string source);
    /// Sets the rows of global descriptor set `name` for view `view` (replacing earlier rows):
    /// `rows` (any number of rows of one dimension per set) and their camera roll histograms
    /// (rows x kCrhBins values; empty = NaN histograms) and centroids (one per row, empty =
    /// NaN).
    /// @throws InvalidArgument for a bad view index, an empty or too long name, a dimension
    ///         other than the set's, or a CRH or centroid count of the wrong size.
    void set_global_descriptors(int view, const std::string& name, const Descriptors& rows,
                                std::span<const float> crh = {},
                                std::span<const Eigen::Vector3f> centroids = {});
    /// Stores the signatures of a global pipeline training (train_global_models of the same
    /// mesh, rendered with the same view sphere, with `params`) in the views of model `model`:
    /// each trained view goes to the library view with the same T_model_view, one set per
    /// descriptor (named as to_string, e.g. "vfh"), rows with their CRH and centroids; the fused
    /// model cloud (trained.cloud) goes with the model (set_global_model_cloud), so
    /// recognize_global can run from the library. Returns the number of trained views stored (a
    /// view the local training dropped has no library view).
    /// @throws InvalidArgument for a bad model index, or `params` other than an earlier model's.
    int add_global_signatures(int model, const GlobalModel& trained,
                              const GlobalTrainingParams& params = {});
    /// Stores `cloud` (positions and normals, model frame) as the global pipeline's fused cloud
    /// of model `model` (for a scanned cloud model: its describe_global cloud), trained with
    /// `params` (resolution, normal_radius, model_resolution are recorded).
    /// @throws InvalidArgument for a bad model index, a cloud without one normal per point or
    ///         with a non-finite point, or `params` other than an earlier model's.
    void set_global_model_cloud(int model, const PointCloud& cloud,
                                const GlobalTrainingParams& params = {});

    [[nodiscard]] std::size_t model_count() const;
    [[nodiscard]] std::size_t view_count() const;
    /// The library (serialised and parsed back: identical to what load_model_library returns
    /// for the saved file).
    [[nodiscard]] ModelLibrary build() const;

    struct State;

  private:
    std::unique_ptr<State> state_;
};

/// Writes `library` to `path` atomically (temporary file + rename).
/// @throws IoError naming the file.
void save_model_library(const ModelLibrary& library, const std::filesystem::path& path);

/// Memory-maps and validates a library file; the descriptor arrays are viewed in the mapping,
/// which lives as long as the library object (and its copies).
/// @throws IoError with a one-line message naming the file and the problem: cannot open, bad
///         magic, unsupported version, truncated, checksum mismatch, section out of bounds,
///         malformed header or inconsistent contents.
[[nodiscard]] ModelLibrary load_model_library(const std::filesystem::path& path);

/// As load_model_library, from bytes (copied); `name` names the input in errors.
[[nodiscard]] ModelLibrary load_model_library_from_memory(std::span<const std::byte> bytes,
                                                          std::string name);

/// Throws IoError naming the library file when `params` asks for a model-side parameter
/// (normal_k, model_keypoint_radius, descriptor_radius, lrf_radius) other than the library's.
void check_library_compatible(const ModelLibrary& library, const LocalPipelineParams& params);

/// `params` with the library's model-side parameters (see check_library_compatible).
[[nodiscard]] LocalPipelineParams with_library_params(const ModelLibrary& library,
                                                      LocalPipelineParams params);

/// Throws IoError naming the library file when recognize_global cannot use it with `params`:
/// no fused model clouds (trained without global descriptors, or by an older pointkit), no
/// descriptor set params.descriptor, or description parameters (resolution, normal_radius)
/// other than the training's.
void check_library_compatible(const ModelLibrary& library, const GlobalPipelineParams& params);

/// `params` with the library's global description parameters (resolution, normal_radius).
[[nodiscard]] GlobalPipelineParams with_library_params(const ModelLibrary& library,
                                                       GlobalPipelineParams params);

/// The library's models as GlobalModels for `descriptor` (one per library model, in order: the
/// views with rows of that set, their signature copied, and the fused cloud; the processed view
/// clouds are not stored, GlobalTrainingView::cloud stays empty).
/// @throws IoError as check_library_compatible, or naming a model without rows of the set.
[[nodiscard]] std::vector<GlobalModel> global_models_from_library(const ModelLibrary& library,
                                                                  GlobalDescriptor descriptor);

/// recognize_global against the models of `library` (global_models_from_library).
/// GlobalDetection::model is the library model, GlobalDetection::view the library view
/// (library.view(d.view)). Identical to recognize_global on the GlobalModels the library was
/// built from when every trained view has a library view.
/// @throws IoError when the parameters are incompatible (check_library_compatible), else as
///         recognize_global.
[[nodiscard]] GlobalPipelineResult recognize_global(const PointCloud& scene,
                                                    const ModelLibrary& library,
                                                    const GlobalPipelineParams& params = {});

/// recognize_local against every view of `library` (the descriptor arrays are used in place).
/// Detection::model is the view index; library.view(d.model).model is the model.
/// @throws IoError when the parameters are incompatible (check_library_compatible), else as
///         recognize_local.
[[nodiscard]] LocalPipelineResult recognize_local(const PointCloud& scene,
                                                  const ModelLibrary& library,
                                                  const LocalPipelineParams& params = {});

}  // namespace pointkit
