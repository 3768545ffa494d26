// Reading and writing datasets in the BOP format (https://bop.felk.cvut.cz, bop_toolkit
// docs/bop_datasets_format.md, "BOP-scenewise"):
//
//   <root>/camera.json                        sensor intrinsics (for simulation)
//   <root>/models[_TYPE]/models_info.json     per object: diameter, 3D box, symmetries
//   <root>/<split>/<scene 6 digits>/
//       scene_camera.json   per image: cam_K, depth_scale, [cam_R_w2c, cam_t_w2c], [view_level]
//       scene_gt.json       per image: list of {obj_id, cam_R_m2c, cam_t_m2c}   (optional)
//       scene_gt_info.json  per image: list of {bbox_obj, bbox_visib, px_count_*, visib_fract}
//                           (optional), one entry per scene_gt entry, same order
//       rgb/NNNNNN.png|jpg   depth/NNNNNN.png   mask/NNNNNN_GGGGGG.png   mask_visib/...
//
// Conventions:
//  - On disk: millimetres, rotations as 9 numbers row-major, JSON object keys are image ids
//    (or object ids) written as decimal strings. In memory: metres and RigidTransform.
//  - BOP's R_m2c, t_m2c map model points into the camera: p_C = R_m2c p_O + t_m2c, so they are
//    X_CO. Likewise R_w2c, t_w2c are X_CW.
//  - Rotations read from disk are projected onto SO(3): real BOP files store 6-8 decimals, so
//    they are slightly non-orthonormal, and some ground truth (LM-O's) deviates by ~1e-2.
//    Rotations that deviate more than rounding explains (kBopRoundingDeviation) are counted
//    (BopRotationRepairs) and reported in one warning per file; a matrix farther than
//    kBopMaxRotationDeviation from SO(3), or with a negative determinant (a reflection), is
//    rejected as corrupt.
//  - Rotations are written with the shortest decimal text that reads back to the same double
//    (at most 17 significant digits), translations in mm the same way.
//  - Reading is lenient about what the format allows (integers written as 5.0, extra keys that
//    other writers add) and strict about what it does not (missing keys, wrong types, an image
//    present in one file and not in the other). Every error names the file, the image id and
//    the field.
//  - Ids (scene, image, object, ground-truth index) are in [0, 999999]: file names have 6 digits.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "graspose/camera/pinhole_camera.h"
#include "graspose/geometry/rigid_transform.h"

namespace graspose::io {

/// Largest accepted deviation from SO(3) of a rotation read from a BOP file: max-abs entry of
/// R^T R - I and |det R - 1|. Files written with 6 decimals deviate by ~1e-6, LM-O's ground
/// truth by up to ~1.4e-2 (image 708 of scene 2, a rotation stored with few digits); 0.1 still
/// projects to a rotation within ~3 degrees of the matrix, while a scaled matrix, a sheared
/// one or a reflection fails.
inline constexpr double kBopMaxRotationDeviation = 0.1;

/// Deviation from SO(3) that rounding to 6 decimals cannot explain (it gives at most ~3e-6):
/// rotations deviating more are projected too, but counted and reported.
inline constexpr double kBopRoundingDeviation = 1e-5;

/// Rotations a reader projected onto SO(3) that deviated more than kBopRoundingDeviation.
struct BopRotationRepairs {
  /// How many.
  int64_t count = 0;
  /// The largest deviation among them (0 when count is 0).
  double largest_deviation = 0.0;
  /// Where the largest one was ("scene_gt.json (image 708, entry 1): cam_R_m2c").
  std::string largest_where;

  /// Records one projected rotation.
  void Add(double deviation, const std::string& where);
  /// Adds another file's counts.
  void Merge(const BopRotationRepairs& other);
  /// "3 rotations were not orthonormal and were projected onto SO(3) (largest deviation
  /// 0.0137 at ...)", for warnings.
  std::string Describe() const;
};

/// Why a 3x3 matrix read from a BOP file is not accepted as a rotation (see
/// kBopMaxRotationDeviation), as the text after the field name; nullopt when it is accepted.
/// Its deviation (max |R^T R - I|, |det R - 1|; infinite for non-finite entries) goes to
/// `deviation`.
std::optional<std::string> BopRotationProblem(const Eigen::Matrix3d& R, double* deviation);

/// Largest id that fits BOP's 6-digit file names.
inline constexpr int kBopMaxId = 999999;

/// The 6-digit, zero-padded text of an id ("000042"). Throws std::invalid_argument if `id` is
/// outside [0, kBopMaxId].
std::string BopIdString(int id);

/// The file name of object `obj_id`'s model in a BOP models folder ("obj_000042.ply"). Throws
/// std::invalid_argument for a bad id.
std::string BopModelFileName(int obj_id);

// ---------------------------------------------------------------------------------------------
// Objects: models/models_info.json

/// A continuous rotational symmetry of an object model: the model looks the same after any
/// rotation about `axis` through the point `offset_m`.
struct BopContinuousSymmetry {
  /// Rotation axis in the model frame O (unit length in BOP files; finite, non-zero).
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
  /// A point on the axis, model frame O (m). BOP stores it in mm ("offset").
  Eigen::Vector3d offset_m = Eigen::Vector3d::Zero();
};

/// One entry of models_info.json.
struct BopObjectInfo {
  /// Object id (the key in models_info.json), in [0, kBopMaxId].
  int obj_id = 0;
  /// Largest distance between two model vertices (m). BOP: "diameter" (mm).
  double diameter_m = 0.0;
  /// Minimum corner of the model's axis-aligned 3D box in frame O (m). BOP: min_x/y/z (mm).
  Eigen::Vector3d min_m = Eigen::Vector3d::Zero();
  /// Size of that box along x, y, z (m). BOP: size_x/y/z (mm).
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();
  /// Discrete symmetries: transforms S of the model frame such that the model posed at
  /// X_CO * S looks identical to the model at X_CO (translation in m). BOP:
  /// "symmetries_discrete", 4x4 row-major, translation in mm. The identity is not listed.
  std::vector<geometry::RigidTransform> symmetries_discrete;
  /// Continuous symmetries. BOP: "symmetries_continuous", [{"axis": [..], "offset": [..]}].
  std::vector<BopContinuousSymmetry> symmetries_continuous;

  /// True when the object has any listed symmetry (discrete or continuous).
  bool IsSymmetric() const {
    return !symmetries_discrete.empty() || !symmetries_continuous.empty();
  }
};

/// Reads models_info.json: object id -> info. Throws std::runtime_error if the file cannot be
/// read and std::invalid_argument naming the file, object id and field for bad content
/// (malformed JSON, missing or mistyped field, a key that is not an id, a symmetry rotation
/// rejected by BopRotationProblem, a non-positive diameter). Symmetry rotations that were
/// projected (BopRotationRepairs) are reported in one warning.
std::map<int, BopObjectInfo> ReadBopModelsInfo(const std::filesystem::path& path);

/// Writes models_info.json atomically. Throws std::invalid_argument if a map key differs from
/// its entry's obj_id or an id is out of range, std::runtime_error if the write fails.
void WriteBopModelsInfo(const std::filesystem::path& path,
                        const std::map<int, BopObjectInfo>& objects);

// ---------------------------------------------------------------------------------------------
// Sensor: <root>/camera.json is read and written by io/camera_file.h (ReadBopCameraJson,
// WriteBopCameraJson), the one place that knows camera file formats.

// ---------------------------------------------------------------------------------------------
// Scenes

/// Per-image camera of scene_camera.json.
struct BopCameraEntry {
  /// The intrinsic matrix K (px), BOP "cam_K" (9 numbers, row-major). Validated on read and
  /// write: finite, fx = K(0,0) > 0, fy = K(1,1) > 0, K(1,0) = K(2,0) = K(2,1) = 0, K(2,2) = 1.
  /// K(0,1) (skew) is kept as read.
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  /// Millimetres per depth-image unit (BOP "depth_scale"), finite and > 0; 1 when absent.
  double depth_scale_mm = 1.0;
  /// Pose of the world frame W in the camera frame C (BOP cam_R_w2c, cam_t_w2c in mm); both
  /// keys are present or both absent.
  std::optional<geometry::RigidTransform> X_CW;
  /// BOP "view_level" of rendered training views (optional).
  std::optional<int> view_level;

  /// The intrinsics for an image of `width_px` x `height_px` (the file does not store the
  /// size). Throws std::invalid_argument if K has a non-zero skew (PinholeCamera has none) or
  /// the result fails Intrinsics::ValidateOrThrow.
  camera::Intrinsics ToIntrinsics(int width_px, int height_px) const;
  /// An entry with K from `intrinsics` (distortion must be zero: BOP has no field for it;
  /// throws std::invalid_argument otherwise).
  static BopCameraEntry FromIntrinsics(const camera::Intrinsics& intrinsics,
                                       double depth_scale_mm = 1.0);
};

/// One annotated object instance of scene_gt.json.
struct BopGtEntry {
  /// Object id, in [0, kBopMaxId].
  int obj_id = 0;
  /// Pose of the object model frame O in the camera frame C (m). BOP: cam_R_m2c, cam_t_m2c (mm).
  geometry::RigidTransform X_CO;
};

/// A 2D box in pixels: top-left corner (x, y) and size. BOP writes [-1, -1, -1, -1] when the
/// object is not visible at all.
struct BopBoxPx {
  int x = -1;       ///< Left column of the box (px).
  int y = -1;       ///< Top row of the box (px).
  int width = -1;   ///< Width (px).
  int height = -1;  ///< Height (px).

  /// Exact equality.
  bool operator==(const BopBoxPx& other) const {
    return x == other.x && y == other.y && width == other.width && height == other.height;
  }
  /// Exact inequality.
  bool operator!=(const BopBoxPx& other) const { return !(*this == other); }
};

/// Meta information about one ground-truth pose, from scene_gt_info.json.
struct BopGtInfo {
  /// Box of the whole object silhouette (as if nothing occluded it).
  BopBoxPx bbox_obj;
  /// Box of the visible part of the silhouette.
  BopBoxPx bbox_visib;
  /// Pixels in the object silhouette (>= 0).
  int px_count_all = 0;
  /// Silhouette pixels with a valid (non-zero) depth measurement (>= 0).
  int px_count_valid = 0;
  /// Pixels of the visible part of the silhouette (>= 0).
  int px_count_visib = 0;
  /// px_count_visib / px_count_all, in [0, 1] (0 when px_count_all is 0).
  double visib_fract = 0.0;

  /// Exact equality (visib_fract compared bit for bit: it round-trips exactly).
  bool operator==(const BopGtInfo& other) const {
    return bbox_obj == other.bbox_obj && bbox_visib == other.bbox_visib &&
           px_count_all == other.px_count_all && px_count_valid == other.px_count_valid &&
           px_count_visib == other.px_count_visib && visib_fract == other.visib_fract;
  }
  /// Exact inequality.
  bool operator!=(const BopGtInfo& other) const { return !(*this == other); }
};

/// Everything the three scene files say about one image.
struct BopImageEntry {
  /// The camera (scene_camera.json).
  BopCameraEntry camera;
  /// Annotated instances (scene_gt.json), in file order; the index is the GGGGGG of masks.
  std::vector<BopGtEntry> gt;
  /// Meta information per gt entry (scene_gt_info.json), same size and order as `gt`; nullopt
  /// when the scene has no scene_gt_info.json.
  std::optional<std::vector<BopGtInfo>> gt_info;
};

/// Paths inside a scene folder (whether or not the files exist).
/// rgb/NNNNNN<extension> (extension ".png" or ".jpg"). Throws std::invalid_argument for a bad
/// id.
std::filesystem::path BopRgbPath(const std::filesystem::path& scene_dir, int image_id,
                                 std::string_view extension = ".png");
/// depth/NNNNNN.png.
std::filesystem::path BopDepthPath(const std::filesystem::path& scene_dir, int image_id);
/// mask/NNNNNN_GGGGGG.png: silhouette of gt entry `gt_index` of the image.
std::filesystem::path BopMaskPath(const std::filesystem::path& scene_dir, int image_id,
                                  int gt_index);
/// mask_visib/NNNNNN_GGGGGG.png: visible part of the silhouette.
std::filesystem::path BopMaskVisibPath(const std::filesystem::path& scene_dir, int image_id,
                                       int gt_index);

/// A scene read from disk: per image id, the camera, ground truth and gt info.
class BopScene {
 public:
  /// A scene from its parts. Throws std::invalid_argument (naming `scene_dir` and the image
  /// id) if an image's gt_info size differs from its gt size, or only some images have
  /// gt_info, or an id is out of range.
  BopScene(std::filesystem::path scene_dir, int scene_id, std::map<int, BopImageEntry> images,
           bool has_gt, BopRotationRepairs rotation_repairs = {});

  /// The scene folder.
  const std::filesystem::path& scene_dir() const { return scene_dir_; }
  /// The scene id (the folder's name).
  int scene_id() const { return scene_id_; }
  /// False when the folder has no scene_gt.json (BOP test splits with private ground truth);
  /// every image's gt is then empty.
  bool has_gt() const { return has_gt_; }
  /// True when the folder has scene_gt_info.json (every image's gt_info is then set).
  bool has_gt_info() const { return has_gt_info_; }
  /// The rotations of scene_camera.json and scene_gt.json that reading projected onto SO(3)
  /// beyond rounding (see kBopRoundingDeviation).
  const BopRotationRepairs& rotation_repairs() const { return rotation_repairs_; }

  /// All images, by id (ascending).
  const std::map<int, BopImageEntry>& images() const { return images_; }
  /// The image ids, ascending.
  std::vector<int> image_ids() const;
  /// Number of images.
  size_t size() const { return images_.size(); }
  /// True if the scene has image `image_id`.
  bool HasImage(int image_id) const { return images_.count(image_id) != 0; }
  /// The entry of image `image_id`. Throws std::invalid_argument naming the scene folder and
  /// the id if there is none.
  const BopImageEntry& image(int image_id) const;

  /// The colour image of `image_id`: rgb/NNNNNN.png, else rgb/NNNNNN.jpg, else gray/NNNNNN.png
  /// or .tif (grey-only datasets such as ITODD), whichever exists first; nullopt if none does.
  std::optional<std::filesystem::path> FindColorImage(int image_id) const;
  /// depth/NNNNNN.png if it exists (depth is optional).
  std::optional<std::filesystem::path> FindDepthImage(int image_id) const;
  /// mask/NNNNNN_GGGGGG.png if it exists.
  std::optional<std::filesystem::path> FindMask(int image_id, int gt_index) const;
  /// mask_visib/NNNNNN_GGGGGG.png if it exists.
  std::optional<std::filesystem::path> FindMaskVisib(int image_id, int gt_index) const;

 private:
  std::filesystem::path scene_dir_;
  int scene_id_;
  std::map<int, BopImageEntry> images_;
  bool has_gt_;
  bool has_gt_info_;
  BopRotationRepairs rotation_repairs_;
};

/// Reads scene_camera.json (required), scene_gt.json and scene_gt_info.json (optional) of
/// `scene_dir`, whose name must be the scene id in 6 digits ("000001"). The files must agree:
/// scene_gt.json has the same image ids as scene_camera.json, scene_gt_info.json the same ids
/// and list lengths as scene_gt.json. Throws std::runtime_error if a file cannot be read and
/// std::invalid_argument naming the file, image id, entry and field for bad content. Rotations
/// projected beyond rounding are counted in BopScene::rotation_repairs() and reported in one
/// warning per scene.
BopScene ReadBopScene(const std::filesystem::path& scene_dir);

/// Writes a scene incrementally: add images, Flush() now and then (a checkpoint), and a job
/// that was interrupted can OpenForAppend() and continue after the last flushed image. Writing
/// half, reopening and writing the rest gives byte-identical files to writing all at once:
/// images loaded from disk are written back with their text unchanged.
///
/// Flush() rewrites scene_gt_info.json, scene_gt.json, then scene_camera.json, each
/// atomically, so the files on disk always hold whole images. An interruption between two of
/// the renames leaves ground truth for images that scene_camera.json does not list yet:
/// ReadBopScene() rejects that, and OpenForAppend() drops those images (with a warning) so the
/// resumed job writes them again.
///
/// Not thread-safe. The destructor does not flush (it must not throw): call Flush().
class BopSceneWriter {
 public:
  /// Starts a new, empty scene in `scene_dir` (created if needed; its name must be the scene
  /// id in 6 digits). Throws std::invalid_argument if the folder already has one of the three scene
  /// files (use OpenForAppend) or the name is not an id.
  static BopSceneWriter Create(const std::filesystem::path& scene_dir);
  /// Continues the scene in `scene_dir`: loads what earlier flushes wrote (see the class
  /// comment), or starts empty if there is nothing yet. Throws as ReadBopScene() for bad files.
  static BopSceneWriter OpenForAppend(const std::filesystem::path& scene_dir);

  /// Movable, not copyable (two writers of one folder would overwrite each other).
  BopSceneWriter(BopSceneWriter&&) = default;
  BopSceneWriter& operator=(BopSceneWriter&&) = default;
  BopSceneWriter(const BopSceneWriter&) = delete;
  BopSceneWriter& operator=(const BopSceneWriter&) = delete;

  /// Adds image `image_id`. Throws std::invalid_argument (naming the scene and image id) if
  /// the id exists or is out of range, an obj_id is out of range, the camera is invalid,
  /// gt_info's size differs from gt's, or gt_info is set for some images and not others.
  void AddImage(int image_id, BopImageEntry image);
  /// Writes the three files (scene_gt_info.json only when the images have gt_info). Throws
  /// std::runtime_error if a write fails; the files on disk then hold the previous flush.
  void Flush();

  /// True if image `image_id` was added (in this session or loaded by OpenForAppend).
  bool HasImage(int image_id) const { return images_.count(image_id) != 0; }
  /// One more than the largest image id so far (0 for an empty scene).
  int NextImageId() const;
  /// All images, by id.
  const std::map<int, BopImageEntry>& images() const { return images_; }
  /// Number of images.
  size_t size() const { return images_.size(); }
  /// True when images were added since the last Flush().
  bool has_unflushed_images() const { return unflushed_; }
  /// The scene folder.
  const std::filesystem::path& scene_dir() const { return scene_dir_; }
  /// The scene id (the folder's name).
  int scene_id() const { return scene_id_; }

  /// Where to write the colour image of `image_id` (rgb/NNNNNN<extension>, ".png" or ".jpg");
  /// creates the rgb/ folder. Throws std::invalid_argument for a bad id or extension.
  std::filesystem::path RgbPath(int image_id, std::string_view extension = ".png") const;
  /// depth/NNNNNN.png; creates the folder.
  std::filesystem::path DepthPath(int image_id) const;
  /// mask/NNNNNN_GGGGGG.png; creates the folder.
  std::filesystem::path MaskPath(int image_id, int gt_index) const;
  /// mask_visib/NNNNNN_GGGGGG.png; creates the folder.
  std::filesystem::path MaskVisibPath(int image_id, int gt_index) const;

 private:
  // One image's values in the three files, as one-line JSON texts; gt_info is empty when the
  // scene has no scene_gt_info.json. Images loaded by OpenForAppend keep the text they had on
  // disk, so appending never re-rounds what earlier runs (or other writers) wrote.
  struct SerializedImage {
    std::string camera;
    std::string gt;
    std::string gt_info;
  };

  BopSceneWriter(std::filesystem::path scene_dir, int scene_id);

  std::filesystem::path scene_dir_;
  int scene_id_;
  std::map<int, BopImageEntry> images_;
  std::map<int, SerializedImage> serialized_;
  bool unflushed_ = false;
};

// ---------------------------------------------------------------------------------------------
// Dataset level

/// `split_dir`/NNNNNN: the folder of scene `scene_id` in a split folder (`<root>/<split>`).
std::filesystem::path BopSceneDir(const std::filesystem::path& split_dir, int scene_id);

/// The scene ids of a split folder: its sub-folders named by 6 digits ("000001"), ascending.
/// Other entries (files, "README", "000001_old", "1") are ignored. Throws std::invalid_argument if
/// `split_dir` is not a folder.
std::vector<int> ListBopSceneIds(const std::filesystem::path& split_dir);

/// Scene files' names (for tools that copy or check them).
inline constexpr const char* kBopSceneCameraFile = "scene_camera.json";
inline constexpr const char* kBopSceneGtFile = "scene_gt.json";
inline constexpr const char* kBopSceneGtInfoFile = "scene_gt_info.json";

}  // namespace graspose::io
