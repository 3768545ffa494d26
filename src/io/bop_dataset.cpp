#include "graspose/io/bop_dataset.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include "graspose/core/error.h"
#include "graspose/core/log.h"
#include "graspose/geometry/rotation.h"
#include "graspose/io/atomic_file.h"
#include "graspose/io/json_config.h"
#include "graspose/io/pose_json.h"

namespace graspose::io {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// BOP files are in millimetres; graspose is in metres. Reading divides (rather than multiplying
// by 1e-3) so that a decimal such as 10.5 mm becomes exactly the double nearest 0.0105 m.
constexpr double kMillimetresPerMetre = 1e3;

// cam_K's fixed entries (0 and 1) are written as exact literals by every known writer; the
// tolerance only forgives float32 round trips.
constexpr double kIntrinsicMatrixFixedEntryTolerance = 1e-9;
// PinholeCamera has no skew: accept only a negligible one (px).
constexpr double kMaxSkewPx = 1e-6;
// The last row of a 4x4 symmetry transform must be (0, 0, 0, 1); same reasoning as cam_K.
constexpr double kHomogeneousRowTolerance = 1e-6;

constexpr const char* kCameraFile = kBopSceneCameraFile;
constexpr const char* kGtFile = kBopSceneGtFile;
constexpr const char* kGtInfoFile = kBopSceneGtInfoFile;

void CheckId(int id, const char* what) {
  GRASPOSE_CHECK_ARG(id >= 0 && id <= kBopMaxId, what << " (" << id << ") must be in [0, "
                                                      << kBopMaxId
                                                      << "] (BOP file names have 6 digits)");
}

bool IsDigits(const std::string& text) {
  return std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; });
}

// Scene folders are named by their id in exactly 6 digits, so BopSceneDir() finds them again.
bool IsSceneFolderName(const std::string& name) { return name.size() == 6 && IsDigits(name); }

// The scene id is the name of the scene folder ("000001"); a trailing slash is allowed.
int SceneIdFromFolder(const fs::path& scene_dir) {
  fs::path folder = scene_dir;
  if (folder.filename().empty()) folder = folder.parent_path();
  const std::string name = folder.filename().string();
  GRASPOSE_CHECK_ARG(IsSceneFolderName(name), "BOP scene folder "
                                                  << core::Quote(scene_dir.string())
                                                  << ": the folder name must be the scene id "
                                                     "in 6 digits, e.g. \"000001\"");
  return std::stoi(name);
}

// A JSON object key that is an image or object id: decimal digits only.
int ParseIdKey(const std::string& key, const std::string& file, const char* what) {
  const bool all_digits = !key.empty() && key.size() <= 6 && IsDigits(key);
  GRASPOSE_CHECK_ARG(all_digits, file << ": key " << core::Quote(key) << " is not " << what
                                      << " (expected a number in [0, " << kBopMaxId << "])");
  return std::stoi(key);
}

json ReadBopJson(const fs::path& path) {
  json document = ReadJsonFile(path, "BOP file");
  GRASPOSE_CHECK_ARG(document.is_object(), path.string()
                                               << ": expected a JSON object keyed by id, got "
                                               << JsonValueForMessage(document));
  return document;
}

// The object's items keyed by integer id, in id order; rejects the same id spelt twice.
std::map<int, const json*> ItemsById(const json& document, const std::string& file,
                                     const char* what) {
  std::map<int, const json*> items;
  for (const auto& item : document.items()) {
    const int id = ParseIdKey(item.key(), file, what);
    GRASPOSE_CHECK_ARG(items.emplace(id, &item.value()).second,
                       file << ": " << what << " " << id << " appears twice (key "
                            << core::Quote(item.key()) << ")");
  }
  return items;
}

Eigen::Vector3d ToVector3(const std::array<double, 3>& values) {
  return Eigen::Vector3d(values[0], values[1], values[2]);
}

// Projects a nearly orthonormal matrix read from `rotation_key` onto SO(3), rejecting one that is
// not near a rotation at all; one that deviates beyond rounding is counted in `repairs`.
geometry::RigidTransform PoseFromRotationAndTranslationMm(const JsonFields& fields,
                                                          const std::string& rotation_key,
                                                          const Eigen::Matrix3d& R,
                                                          const Eigen::Vector3d& t_mm,
                                                          BopRotationRepairs* repairs) {
  double deviation = 0.0;
  if (const auto problem = BopRotationProblem(R, &deviation)) {
    fields.ThrowFieldError(rotation_key, *problem + " (row-major 3x3 expected)");
  }
  if (deviation > kBopRoundingDeviation)
    repairs->Add(deviation, fields.source() + ": " + rotation_key);
  return geometry::RigidTransform::FromProjectedRotation(R, t_mm / kMillimetresPerMetre);
}

geometry::RigidTransform ReadPose(const JsonFields& fields, const std::string& rotation_key,
                                  const std::string& translation_key, BopRotationRepairs* repairs) {
  const Eigen::Matrix3d R = RowMajorMatrix3(fields.Required<std::array<double, 9>>(rotation_key));
  const Eigen::Vector3d t_mm = ToVector3(fields.Required<std::array<double, 3>>(translation_key));
  return PoseFromRotationAndTranslationMm(fields, rotation_key, R, t_mm, repairs);
}

json TranslationMmToJson(const Eigen::Vector3d& p_m) {
  const Eigen::Vector3d p_mm = p_m * kMillimetresPerMetre;
  return json::array({p_mm.x(), p_mm.y(), p_mm.z()});
}

// Throws naming `context` unless K is [fx s cx; 0 fy cy; 0 0 1] with finite entries, fx, fy > 0.
void CheckIntrinsicMatrix(const Eigen::Matrix3d& K, const std::string& context) {
  GRASPOSE_CHECK_ARG(K.allFinite(), context << ": cam_K has a non-finite entry");
  GRASPOSE_CHECK_ARG(K(0, 0) > 0 && K(1, 1) > 0, context << ": cam_K has fx (" << K(0, 0)
                                                         << ") or fy (" << K(1, 1)
                                                         << ") <= 0; both must be positive");
  const bool fixed_entries_ok = std::abs(K(1, 0)) <= kIntrinsicMatrixFixedEntryTolerance &&
                                std::abs(K(2, 0)) <= kIntrinsicMatrixFixedEntryTolerance &&
                                std::abs(K(2, 1)) <= kIntrinsicMatrixFixedEntryTolerance &&
                                std::abs(K(2, 2) - 1.0) <= kIntrinsicMatrixFixedEntryTolerance;
  GRASPOSE_CHECK_ARG(fixed_entries_ok,
                     context << ": cam_K must be [fx s cx, 0 fy cy, 0 0 1] (row-major); got "
                                "entries 3, 6, 7, 8 = "
                             << K(1, 0) << ", " << K(2, 0) << ", " << K(2, 1) << ", " << K(2, 2));
}

void CheckDepthScale(double depth_scale_mm, const std::string& context) {
  GRASPOSE_CHECK_ARG(std::isfinite(depth_scale_mm) && depth_scale_mm > 0,
                     context << ": depth_scale (" << depth_scale_mm
                             << ") must be a finite, positive number (mm per depth unit)");
}

void CheckBox(const BopBoxPx& box, const char* name, const std::string& context) {
  const bool empty = box.x == -1 && box.y == -1 && box.width == -1 && box.height == -1;
  GRASPOSE_CHECK_ARG(empty || (box.width >= 0 && box.height >= 0),
                     context << ": " << name << " [" << box.x << ", " << box.y << ", " << box.width
                             << ", " << box.height
                             << "] must have a non-negative size, or be [-1, -1, -1, -1]");
}

void CheckGtInfo(const BopGtInfo& info, const std::string& context) {
  CheckBox(info.bbox_obj, "bbox_obj", context);
  CheckBox(info.bbox_visib, "bbox_visib", context);
  GRASPOSE_CHECK_ARG(info.px_count_all >= 0 && info.px_count_valid >= 0 && info.px_count_visib >= 0,
                     context << ": pixel counts (px_count_all " << info.px_count_all
                             << ", px_count_valid " << info.px_count_valid << ", px_count_visib "
                             << info.px_count_visib << ") must be >= 0");
  GRASPOSE_CHECK_ARG(std::isfinite(info.visib_fract),
                     context << ": visib_fract (" << info.visib_fract << ") must be finite");
}

// ----- scene_camera.json -----

BopCameraEntry ReadCameraEntry(const JsonFields& fields, BopRotationRepairs* repairs) {
  if (fields.Has("cam_model")) {
    fields.ThrowFieldError("cam_model",
                           "BOP24 camera models (non-pinhole) are not supported; expected cam_K");
  }
  BopCameraEntry camera;
  camera.K = RowMajorMatrix3(fields.Required<std::array<double, 9>>("cam_K"));
  CheckIntrinsicMatrix(camera.K, fields.source());
  camera.depth_scale_mm = fields.ValueOr<double>("depth_scale", 1.0);
  CheckDepthScale(camera.depth_scale_mm, fields.source());
  const bool has_rotation = fields.Has("cam_R_w2c");
  const bool has_translation = fields.Has("cam_t_w2c");
  if (has_rotation != has_translation) {
    fields.ThrowFieldError(has_rotation ? "cam_t_w2c" : "cam_R_w2c",
                           std::string("missing, while ") +
                               (has_rotation ? "cam_R_w2c" : "cam_t_w2c") +
                               " is present (the camera pose needs both)");
  }
  if (has_rotation) camera.X_CW = ReadPose(fields, "cam_R_w2c", "cam_t_w2c", repairs);
  camera.view_level = fields.Optional<int>("view_level");
  return camera;
}

json CameraEntryToJson(const BopCameraEntry& camera) {
  json entry;
  json K = json::array();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) K.push_back(camera.K(r, c));
  }
  entry["cam_K"] = std::move(K);
  entry["depth_scale"] = camera.depth_scale_mm;
  if (camera.X_CW.has_value()) {
    entry["cam_R_w2c"] = RowMajorToJson(camera.X_CW->rotation());
    entry["cam_t_w2c"] = TranslationMmToJson(camera.X_CW->translation());
  }
  if (camera.view_level.has_value()) entry["view_level"] = *camera.view_level;
  return entry;
}

// ----- scene_gt.json -----

BopGtEntry ReadGtEntry(const JsonFields& fields, BopRotationRepairs* repairs) {
  BopGtEntry gt;
  gt.obj_id = fields.Required<int>("obj_id");
  if (gt.obj_id < 0 || gt.obj_id > kBopMaxId) {
    fields.ThrowFieldError("obj_id", "must be in [0, " + std::to_string(kBopMaxId) + "], got " +
                                         std::to_string(gt.obj_id));
  }
  gt.X_CO = ReadPose(fields, "cam_R_m2c", "cam_t_m2c", repairs);
  return gt;
}

json GtEntryToJson(const BopGtEntry& gt) {
  json entry;
  entry["obj_id"] = gt.obj_id;
  entry["cam_R_m2c"] = RowMajorToJson(gt.X_CO.rotation());
  entry["cam_t_m2c"] = TranslationMmToJson(gt.X_CO.translation());
  return entry;
}

// ----- scene_gt_info.json -----

BopBoxPx ReadBox(const JsonFields& fields, const std::string& key) {
  const auto values = fields.Required<std::array<int, 4>>(key);
  return BopBoxPx{values[0], values[1], values[2], values[3]};
}

BopGtInfo ReadGtInfo(const JsonFields& fields) {
  BopGtInfo info;
  info.bbox_obj = ReadBox(fields, "bbox_obj");
  info.bbox_visib = ReadBox(fields, "bbox_visib");
  info.px_count_all = fields.Required<int>("px_count_all");
  info.px_count_valid = fields.Required<int>("px_count_valid");
  info.px_count_visib = fields.Required<int>("px_count_visib");
  info.visib_fract = fields.Required<double>("visib_fract");
  CheckGtInfo(info, fields.source());
  return info;
}

json BoxToJson(const BopBoxPx& box) { return json::array({box.x, box.y, box.width, box.height}); }

json GtInfoToJson(const BopGtInfo& info) {
  json entry;
  entry["bbox_obj"] = BoxToJson(info.bbox_obj);
  entry["bbox_visib"] = BoxToJson(info.bbox_visib);
  entry["px_count_all"] = info.px_count_all;
  entry["px_count_valid"] = info.px_count_valid;
  entry["px_count_visib"] = info.px_count_visib;
  entry["visib_fract"] = info.visib_fract;
  return entry;
}

// ----- files keyed by id -----

std::string ImageContext(const fs::path& file, int image_id) {
  return file.string() + " (image " + std::to_string(image_id) + ")";
}

std::string EntryContext(const fs::path& file, int image_id, size_t entry) {
  return file.string() + " (image " + std::to_string(image_id) + ", entry " +
         std::to_string(entry) + ")";
}

// Each image's JSON value as read, so that a writer appending to a scene rewrites earlier
// images exactly as they were on disk (no re-rounding, extra keys of other writers kept).
struct ImageJson {
  json camera;
  json gt = json::array();
  std::optional<json> gt_info;
};

// Reads scene_camera.json; stores each image's raw value in `raw` unless it is null.
std::map<int, BopCameraEntry> ReadSceneCameraFile(const fs::path& path, std::map<int, json>* raw,
                                                  BopRotationRepairs* repairs) {
  const json document = ReadBopJson(path);
  std::map<int, BopCameraEntry> cameras;
  for (const auto& [image_id, value] : ItemsById(document, path.string(), "an image id")) {
    cameras.emplace(image_id,
                    ReadCameraEntry(JsonFields(*value, ImageContext(path, image_id)), repairs));
    if (raw != nullptr) raw->emplace(image_id, *value);
  }
  return cameras;
}

// Reads a file whose values are per-image lists of objects (scene_gt, scene_gt_info); stores
// each image's raw value in `raw` unless it is null.
template <typename Entry, typename ReadEntry>
std::map<int, std::vector<Entry>> ReadPerImageLists(const fs::path& path, ReadEntry read_entry,
                                                    std::map<int, json>* raw) {
  const json document = ReadBopJson(path);
  std::map<int, std::vector<Entry>> lists;
  for (const auto& [image_id, value] : ItemsById(document, path.string(), "an image id")) {
    if (raw != nullptr) raw->emplace(image_id, *value);
    GRASPOSE_CHECK_ARG(value->is_array(), ImageContext(path, image_id)
                                              << ": expected a list of objects, got "
                                              << JsonValueForMessage(*value));
    std::vector<Entry> entries;
    entries.reserve(value->size());
    for (size_t i = 0; i < value->size(); ++i) {
      entries.push_back(read_entry(JsonFields((*value)[i], EntryContext(path, image_id, i))));
    }
    lists.emplace(image_id, std::move(entries));
  }
  return lists;
}

// Writes {"<id>": <value>, ...} with one image per line in id order, like bop_toolkit's
// save_json, so that large scene files stay readable and diffable.
void WriteIdKeyedTexts(const fs::path& path, const std::map<int, std::string>& texts) {
  size_t size = 4;
  for (const auto& item : texts) size += item.second.size() + 16;
  std::string text;
  text.reserve(size);
  text += "{";
  bool first = true;
  for (const auto& [id, value] : texts) {
    text += first ? "\n" : ",\n";
    text += "  \"" + std::to_string(id) + "\": " + value;
    first = false;
  }
  text += first ? "}\n" : "\n}\n";
  WriteFileAtomically(path, text);
}

// One-line JSON text of `value`, checked for numbers that JSON cannot hold.
std::string OneLine(const json& value, const std::string& context) {
  CheckJsonNumbersFinite(value, "cannot write " + context);
  return value.dump();
}

void WriteIdKeyedFile(const fs::path& path, const std::map<int, json>& values) {
  std::map<int, std::string> texts;
  for (const auto& [id, value] : values) {
    texts.emplace(id, OneLine(value, path.string() + " (id " + std::to_string(id) + ")"));
  }
  WriteIdKeyedTexts(path, texts);
}

template <typename T>
std::set<int> KeysOf(const std::map<int, T>& map) {
  std::set<int> keys;
  for (const auto& item : map) keys.insert(item.first);
  return keys;
}

// Throws naming the first id of `a` that `b` lacks, and vice versa.
void CheckSameImages(const std::set<int>& a, const fs::path& a_file, const std::set<int>& b,
                     const fs::path& b_file) {
  for (int id : a) {
    GRASPOSE_CHECK_ARG(b.count(id) != 0, a_file.string() << ": image " << id << " has no entry in "
                                                         << b_file.string());
  }
  for (int id : b) {
    GRASPOSE_CHECK_ARG(a.count(id) != 0, b_file.string() << ": image " << id << " has no entry in "
                                                         << a_file.string());
  }
}

enum class ReadMode {
  // Files must agree exactly.
  kStrict,
  // Accept the states an interrupted BopSceneWriter::Flush() can leave (see the header).
  kRecoverInterruptedFlush,
};

// Reads a scene; fills `raw` (unless null) with each kept image's JSON values.
BopScene ReadScene(const fs::path& scene_dir, ReadMode mode, std::map<int, ImageJson>* raw) {
  const int scene_id = SceneIdFromFolder(scene_dir);
  const fs::path camera_path = scene_dir / kCameraFile;
  const fs::path gt_path = scene_dir / kGtFile;
  const fs::path gt_info_path = scene_dir / kGtInfoFile;
  const bool recover = mode == ReadMode::kRecoverInterruptedFlush;

  std::map<int, json> raw_cameras;
  std::map<int, json> raw_gts;
  std::map<int, json> raw_gt_infos;
  std::map<int, BopCameraEntry> cameras;
  BopRotationRepairs repairs;
  if (fs::exists(camera_path)) {
    cameras = ReadSceneCameraFile(camera_path, raw != nullptr ? &raw_cameras : nullptr, &repairs);
  } else {
    GRASPOSE_CHECK_ARG(
        recover, "BOP scene " << core::Quote(scene_dir.string()) << " has no " << kCameraFile);
  }
  const bool has_gt = fs::exists(gt_path);
  std::map<int, std::vector<BopGtEntry>> gts;
  if (has_gt) {
    gts = ReadPerImageLists<BopGtEntry>(
        gt_path, [&](const JsonFields& fields) { return ReadGtEntry(fields, &repairs); },
        raw != nullptr ? &raw_gts : nullptr);
  }
  const bool has_gt_info = fs::exists(gt_info_path);
  std::map<int, std::vector<BopGtInfo>> gt_infos;
  if (has_gt_info) {
    gt_infos = ReadPerImageLists<BopGtInfo>(gt_info_path, ReadGtInfo,
                                            raw != nullptr ? &raw_gt_infos : nullptr);
  }
  GRASPOSE_CHECK_ARG(!has_gt_info || has_gt || recover,
                     "BOP scene " << core::Quote(scene_dir.string()) << " has " << kGtInfoFile
                                  << " but no " << kGtFile);

  if (recover) {
    // Ground truth flushed for images that scene_camera.json does not list yet.
    auto drop_unlisted = [&](auto* lists, const fs::path& file) {
      for (auto it = lists->begin(); it != lists->end();) {
        if (cameras.count(it->first) == 0) {
          GRASPOSE_LOG(kWarning) << file.string() << ": dropping image " << it->first << ", which "
                                 << kCameraFile
                                 << " does not list (an interrupted flush); it must be written "
                                    "again";
          it = lists->erase(it);
        } else {
          ++it;
        }
      }
    };
    drop_unlisted(&gts, gt_path);
    drop_unlisted(&gt_infos, gt_info_path);
  }

  if (has_gt) CheckSameImages(KeysOf(gts), gt_path, KeysOf(cameras), camera_path);
  if (has_gt_info && (has_gt || !recover)) {
    CheckSameImages(KeysOf(gt_infos), gt_info_path, KeysOf(gts), gt_path);
    for (const auto& [image_id, infos] : gt_infos) {
      const size_t gt_count = gts.at(image_id).size();
      GRASPOSE_CHECK_ARG(infos.size() == gt_count,
                         ImageContext(gt_info_path, image_id)
                             << ": has " << infos.size() << " entries but " << gt_path.string()
                             << " has " << gt_count << " for this image (one per gt entry)");
    }
  }

  std::map<int, BopImageEntry> images;
  for (auto& [image_id, camera] : cameras) {
    BopImageEntry image;
    image.camera = std::move(camera);
    if (has_gt) image.gt = std::move(gts.at(image_id));
    if (has_gt && has_gt_info) image.gt_info = std::move(gt_infos.at(image_id));
    images.emplace(image_id, std::move(image));
    if (raw != nullptr) {
      ImageJson values;
      values.camera = std::move(raw_cameras.at(image_id));
      if (has_gt) values.gt = std::move(raw_gts.at(image_id));
      if (has_gt && has_gt_info) values.gt_info = std::move(raw_gt_infos.at(image_id));
      raw->emplace(image_id, std::move(values));
    }
  }
  return BopScene(scene_dir, scene_id, std::move(images), has_gt || recover, std::move(repairs));
}

void CheckImageEntry(const BopImageEntry& image, const std::string& context) {
  CheckIntrinsicMatrix(image.camera.K, context);
  CheckDepthScale(image.camera.depth_scale_mm, context);
  for (size_t i = 0; i < image.gt.size(); ++i) {
    CheckId(image.gt[i].obj_id, (context + ": gt entry " + std::to_string(i) + " obj_id").c_str());
  }
  if (image.gt_info.has_value()) {
    GRASPOSE_CHECK_ARG(image.gt_info->size() == image.gt.size(),
                       context << ": gt_info has " << image.gt_info->size()
                               << " entries but gt has " << image.gt.size()
                               << " (one per gt entry)");
    for (size_t i = 0; i < image.gt_info->size(); ++i) {
      CheckGtInfo((*image.gt_info)[i], context + ": gt_info entry " + std::to_string(i));
    }
  }
}

std::optional<fs::path> FirstExisting(std::initializer_list<fs::path> candidates) {
  for (const fs::path& candidate : candidates) {
    if (fs::is_regular_file(candidate)) return candidate;
  }
  return std::nullopt;
}

std::string ImageFileStem(int image_id) { return BopIdString(image_id); }

std::string MaskFileName(int image_id, int gt_index) {
  return BopIdString(image_id) + "_" + BopIdString(gt_index) + ".png";
}

fs::path WithFolderCreated(const fs::path& path) {
  std::error_code error;
  fs::create_directories(path.parent_path(), error);
  GRASPOSE_CHECK_RUNTIME(!error,
                         "cannot create folder " << path.parent_path() << ": " << error.message());
  return path;
}

// ----- models_info.json -----

BopObjectInfo ReadObjectInfo(const JsonFields& fields, int obj_id, BopRotationRepairs* repairs) {
  BopObjectInfo info;
  info.obj_id = obj_id;
  info.diameter_m = fields.Required<double>("diameter") / kMillimetresPerMetre;
  if (!(info.diameter_m > 0)) {
    fields.ThrowFieldError("diameter", "must be positive (mm), got " +
                                           JsonValueForMessage(fields.RequiredValue("diameter")));
  }
  const char* kAxes = "xyz";
  for (int axis = 0; axis < 3; ++axis) {
    const std::string suffix(1, kAxes[axis]);
    info.min_m[axis] = fields.Required<double>("min_" + suffix) / kMillimetresPerMetre;
    const double size_mm = fields.Required<double>("size_" + suffix);
    if (size_mm < 0) {
      fields.ThrowFieldError("size_" + suffix,
                             "must be >= 0 (mm), got " + JsonValueForMessage(size_mm));
    }
    info.size_m[axis] = size_mm / kMillimetresPerMetre;
  }
  const auto discrete = fields.Optional<std::vector<std::array<double, 16>>>("symmetries_discrete");
  if (discrete.has_value()) {
    for (size_t i = 0; i < discrete->size(); ++i) {
      const std::array<double, 16>& m = (*discrete)[i];
      const std::string key = "symmetries_discrete[" + std::to_string(i) + "]";
      const bool last_row_ok = std::abs(m[12]) <= kHomogeneousRowTolerance &&
                               std::abs(m[13]) <= kHomogeneousRowTolerance &&
                               std::abs(m[14]) <= kHomogeneousRowTolerance &&
                               std::abs(m[15] - 1.0) <= kHomogeneousRowTolerance;
      if (!last_row_ok) {
        fields.ThrowFieldError(key,
                               "the last row of the 4x4 row-major matrix must be "
                               "(0, 0, 0, 1)");
      }
      const Eigen::Matrix3d R =
          RowMajorMatrix3({m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]});
      const Eigen::Vector3d t_mm(m[3], m[7], m[11]);
      info.symmetries_discrete.push_back(
          PoseFromRotationAndTranslationMm(fields, key, R, t_mm, repairs));
    }
  }
  for (const JsonFields& symmetry : fields.OptionalObjectArray("symmetries_continuous")) {
    BopContinuousSymmetry continuous;
    continuous.axis = ToVector3(symmetry.Required<std::array<double, 3>>("axis"));
    if (!(continuous.axis.norm() > 0)) {
      symmetry.ThrowFieldError("axis", "must be a non-zero vector");
    }
    continuous.offset_m =
        ToVector3(symmetry.Required<std::array<double, 3>>("offset")) / kMillimetresPerMetre;
    info.symmetries_continuous.push_back(continuous);
  }
  return info;
}

json ObjectInfoToJson(const BopObjectInfo& info) {
  json entry;
  entry["diameter"] = info.diameter_m * kMillimetresPerMetre;
  const char* kAxes = "xyz";
  for (int axis = 0; axis < 3; ++axis) {
    const std::string suffix(1, kAxes[axis]);
    entry["min_" + suffix] = info.min_m[axis] * kMillimetresPerMetre;
    entry["size_" + suffix] = info.size_m[axis] * kMillimetresPerMetre;
  }
  if (!info.symmetries_discrete.empty()) {
    json list = json::array();
    for (const geometry::RigidTransform& S : info.symmetries_discrete) {
      const Eigen::Matrix3d& R = S.rotation();
      const Eigen::Vector3d t_mm = S.translation() * kMillimetresPerMetre;
      json m = json::array();
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) m.push_back(R(r, c));
        m.push_back(t_mm[r]);
      }
      for (double v : {0.0, 0.0, 0.0, 1.0}) m.push_back(v);
      list.push_back(std::move(m));
    }
    entry["symmetries_discrete"] = std::move(list);
  }
  if (!info.symmetries_continuous.empty()) {
    json list = json::array();
    for (const BopContinuousSymmetry& symmetry : info.symmetries_continuous) {
      const Eigen::Vector3d offset_mm = symmetry.offset_m * kMillimetresPerMetre;
      list.push_back({{"axis", {symmetry.axis.x(), symmetry.axis.y(), symmetry.axis.z()}},
                      {"offset", {offset_mm.x(), offset_mm.y(), offset_mm.z()}}});
    }
    entry["symmetries_continuous"] = std::move(list);
  }
  return entry;
}

}  // namespace

void BopRotationRepairs::Add(double deviation, const std::string& where) {
  ++count;
  if (deviation > largest_deviation) {
    largest_deviation = deviation;
    largest_where = where;
  }
}

void BopRotationRepairs::Merge(const BopRotationRepairs& other) {
  count += other.count;
  if (other.largest_deviation > largest_deviation) {
    largest_deviation = other.largest_deviation;
    largest_where = other.largest_where;
  }
}

std::string BopRotationRepairs::Describe() const {
  std::ostringstream text;
  text << count << (count == 1 ? " rotation was" : " rotations were")
       << " not orthonormal beyond rounding and " << (count == 1 ? "was" : "were")
       << " projected onto SO(3) (largest deviation " << largest_deviation << ", at "
       << largest_where << ")";
  return text.str();
}

std::optional<std::string> BopRotationProblem(const Eigen::Matrix3d& R, double* deviation) {
  *deviation = geometry::RotationDeviation(R);
  std::ostringstream message;
  if (R.allFinite() && R.determinant() < 0) {
    message << "is not a rotation matrix: its determinant is " << R.determinant()
            << ", negative (a reflection)";
    return message.str();
  }
  if (!(*deviation <= kBopMaxRotationDeviation)) {
    message << "is not a rotation matrix: its deviation from SO(3) (max |R^T R - I|, "
               "|det R - 1|) is "
            << *deviation << ", more than " << kBopMaxRotationDeviation;
    return message.str();
  }
  return std::nullopt;
}

std::string BopModelFileName(int obj_id) { return "obj_" + BopIdString(obj_id) + ".ply"; }

std::string BopIdString(int id) {
  CheckId(id, "BOP id");
  std::string text = std::to_string(id);
  return std::string(6 - text.size(), '0') + text;
}

// ----- models_info.json -----

std::map<int, BopObjectInfo> ReadBopModelsInfo(const fs::path& path) {
  const json document = ReadBopJson(path);
  std::map<int, BopObjectInfo> objects;
  BopRotationRepairs repairs;
  for (const auto& [obj_id, value] : ItemsById(document, path.string(), "an object id")) {
    const std::string context = path.string() + " (object " + std::to_string(obj_id) + ")";
    objects.emplace(obj_id, ReadObjectInfo(JsonFields(*value, context), obj_id, &repairs));
  }
  if (repairs.count > 0) GRASPOSE_LOG(kWarning) << path.string() << ": " << repairs.Describe();
  return objects;
}

void WriteBopModelsInfo(const fs::path& path, const std::map<int, BopObjectInfo>& objects) {
  std::map<int, json> values;
  for (const auto& [obj_id, info] : objects) {
    CheckId(obj_id, ("cannot write " + path.string() + ": object id").c_str());
    GRASPOSE_CHECK_ARG(info.obj_id == obj_id, "cannot write " << path.string() << ": entry "
                                                              << obj_id << " has obj_id "
                                                              << info.obj_id);
    GRASPOSE_CHECK_ARG(std::isfinite(info.diameter_m) && info.diameter_m > 0,
                       "cannot write " << path.string() << ": object " << obj_id
                                       << " has diameter_m " << info.diameter_m
                                       << "; it must be finite and positive");
    for (const BopContinuousSymmetry& symmetry : info.symmetries_continuous) {
      GRASPOSE_CHECK_ARG(symmetry.axis.allFinite() && symmetry.axis.norm() > 0,
                         "cannot write " << path.string() << ": object " << obj_id
                                         << " has a continuous symmetry with axis ["
                                         << symmetry.axis.transpose()
                                         << "]; it must be finite "
                                            "and non-zero");
    }
    values.emplace(obj_id, ObjectInfoToJson(info));
  }
  WriteIdKeyedFile(path, values);
}

// ----- BopCameraEntry -----

camera::Intrinsics BopCameraEntry::ToIntrinsics(int width_px, int height_px) const {
  CheckIntrinsicMatrix(K, "BOP camera");
  GRASPOSE_CHECK_ARG(std::abs(K(0, 1)) <= kMaxSkewPx, "BOP camera: cam_K has skew "
                                                          << K(0, 1)
                                                          << " px; PinholeCamera supports none");
  camera::Intrinsics intrinsics;
  intrinsics.width_px = width_px;
  intrinsics.height_px = height_px;
  intrinsics.fx = K(0, 0);
  intrinsics.fy = K(1, 1);
  intrinsics.cx = K(0, 2);
  intrinsics.cy = K(1, 2);
  intrinsics.ValidateOrThrow();
  return intrinsics;
}

BopCameraEntry BopCameraEntry::FromIntrinsics(const camera::Intrinsics& intrinsics,
                                              double depth_scale_mm) {
  GRASPOSE_CHECK_ARG(intrinsics.distortion.IsZero(),
                     "BOP cam_K cannot hold distortion coefficients; undistort the images "
                     "first or keep the calibration elsewhere");
  CheckDepthScale(depth_scale_mm, "BOP camera");
  BopCameraEntry entry;
  entry.K = intrinsics.K();
  entry.depth_scale_mm = depth_scale_mm;
  return entry;
}

// ----- paths -----

fs::path BopRgbPath(const fs::path& scene_dir, int image_id, std::string_view extension) {
  GRASPOSE_CHECK_ARG(extension == ".png" || extension == ".jpg",
                     "BOP colour image extension " << core::Quote(std::string(extension))
                                                   << " must be \".png\" or \".jpg\"");
  return scene_dir / "rgb" / (ImageFileStem(image_id) + std::string(extension));
}

fs::path BopDepthPath(const fs::path& scene_dir, int image_id) {
  return scene_dir / "depth" / (ImageFileStem(image_id) + ".png");
}

fs::path BopMaskPath(const fs::path& scene_dir, int image_id, int gt_index) {
  return scene_dir / "mask" / MaskFileName(image_id, gt_index);
}

fs::path BopMaskVisibPath(const fs::path& scene_dir, int image_id, int gt_index) {
  return scene_dir / "mask_visib" / MaskFileName(image_id, gt_index);
}

// ----- BopScene -----

BopScene::BopScene(fs::path scene_dir, int scene_id, std::map<int, BopImageEntry> images,
                   bool has_gt, BopRotationRepairs rotation_repairs)
    : scene_dir_(std::move(scene_dir)),
      scene_id_(scene_id),
      images_(std::move(images)),
      has_gt_(has_gt),
      has_gt_info_(false),
      rotation_repairs_(std::move(rotation_repairs)) {
  CheckId(scene_id_, ("BOP scene " + core::Quote(scene_dir_.string()) + ": scene id").c_str());
  size_t with_info = 0;
  for (const auto& [image_id, image] : images_) {
    const std::string context =
        "BOP scene " + core::Quote(scene_dir_.string()) + ", image " + std::to_string(image_id);
    CheckId(image_id, (context + ": image id").c_str());
    CheckImageEntry(image, context);
    GRASPOSE_CHECK_ARG(has_gt_ || (image.gt.empty() && !image.gt_info.has_value()),
                       context << ": has ground truth, but the scene is marked as having none");
    if (image.gt_info.has_value()) ++with_info;
  }
  GRASPOSE_CHECK_ARG(with_info == 0 || with_info == images_.size(),
                     "BOP scene " << core::Quote(scene_dir_.string()) << ": " << with_info << " of "
                                  << images_.size()
                                  << " images have gt_info; it must be all or none");
  has_gt_info_ = with_info > 0;
}

std::vector<int> BopScene::image_ids() const {
  std::vector<int> ids;
  ids.reserve(images_.size());
  for (const auto& item : images_) ids.push_back(item.first);
  return ids;
}

const BopImageEntry& BopScene::image(int image_id) const {
  const auto it = images_.find(image_id);
  GRASPOSE_CHECK_ARG(it != images_.end(), "BOP scene " << core::Quote(scene_dir_.string())
                                                       << " has no image " << image_id);
  return it->second;
}

std::optional<fs::path> BopScene::FindColorImage(int image_id) const {
  const std::string stem = ImageFileStem(image_id);
  return FirstExisting({scene_dir_ / "rgb" / (stem + ".png"), scene_dir_ / "rgb" / (stem + ".jpg"),
                        scene_dir_ / "gray" / (stem + ".png"),
                        scene_dir_ / "gray" / (stem + ".tif")});
}

std::optional<fs::path> BopScene::FindDepthImage(int image_id) const {
  return FirstExisting({BopDepthPath(scene_dir_, image_id)});
}

std::optional<fs::path> BopScene::FindMask(int image_id, int gt_index) const {
  return FirstExisting({BopMaskPath(scene_dir_, image_id, gt_index)});
}

std::optional<fs::path> BopScene::FindMaskVisib(int image_id, int gt_index) const {
  return FirstExisting({BopMaskVisibPath(scene_dir_, image_id, gt_index)});
}

BopScene ReadBopScene(const fs::path& scene_dir) {
  BopScene scene = ReadScene(scene_dir, ReadMode::kStrict, nullptr);
  if (scene.rotation_repairs().count > 0) {
    GRASPOSE_LOG(kWarning) << "BOP scene " << core::Quote(scene_dir.string()) << ": "
                           << scene.rotation_repairs().Describe();
  }
  return scene;
}

// ----- BopSceneWriter -----

BopSceneWriter::BopSceneWriter(fs::path scene_dir, int scene_id)
    : scene_dir_(std::move(scene_dir)), scene_id_(scene_id) {}

BopSceneWriter BopSceneWriter::Create(const fs::path& scene_dir) {
  const int scene_id = SceneIdFromFolder(scene_dir);
  for (const char* file : {kCameraFile, kGtFile, kGtInfoFile}) {
    GRASPOSE_CHECK_ARG(!fs::exists(scene_dir / file),
                       "BOP scene " << core::Quote(scene_dir.string()) << " already has " << file
                                    << "; use BopSceneWriter::OpenForAppend to continue it");
  }
  std::error_code error;
  fs::create_directories(scene_dir, error);
  GRASPOSE_CHECK_RUNTIME(!error,
                         "cannot create BOP scene folder " << scene_dir << ": " << error.message());
  return BopSceneWriter(scene_dir, scene_id);
}

BopSceneWriter BopSceneWriter::OpenForAppend(const fs::path& scene_dir) {
  const int scene_id = SceneIdFromFolder(scene_dir);
  if (!fs::exists(scene_dir)) {
    std::error_code error;
    fs::create_directories(scene_dir, error);
    GRASPOSE_CHECK_RUNTIME(
        !error, "cannot create BOP scene folder " << scene_dir << ": " << error.message());
    return BopSceneWriter(scene_dir, scene_id);
  }
  std::map<int, ImageJson> raw;
  BopScene scene = ReadScene(scene_dir, ReadMode::kRecoverInterruptedFlush, &raw);
  if (!fs::exists(scene_dir / kGtFile)) {
    GRASPOSE_CHECK_ARG(scene.size() == 0,
                       "BOP scene " << core::Quote(scene_dir.string()) << " has " << kCameraFile
                                    << " but no " << kGtFile
                                    << " (a split without ground truth); BopSceneWriter cannot "
                                       "append to it");
  }
  BopSceneWriter writer(scene_dir, scene_id);
  writer.images_ = scene.images();
  for (auto& [image_id, values] : raw) {
    SerializedImage& texts = writer.serialized_[image_id];
    texts.camera = values.camera.dump();
    texts.gt = values.gt.dump();
    if (values.gt_info.has_value()) texts.gt_info = values.gt_info->dump();
  }
  return writer;
}

void BopSceneWriter::AddImage(int image_id, BopImageEntry image) {
  const std::string context =
      "BOP scene " + core::Quote(scene_dir_.string()) + ", image " + std::to_string(image_id);
  CheckId(image_id, (context + ": image id").c_str());
  GRASPOSE_CHECK_ARG(images_.count(image_id) == 0, context << ": was already added");
  CheckImageEntry(image, context);
  if (!images_.empty()) {
    const bool scene_has_info = images_.begin()->second.gt_info.has_value();
    GRASPOSE_CHECK_ARG(image.gt_info.has_value() == scene_has_info,
                       context << (scene_has_info ? ": has no gt_info, but the scene's images do"
                                                  : ": has gt_info, but the scene's images do not")
                               << " (scene_gt_info.json needs it for every image)");
  }
  SerializedImage texts;
  texts.camera = OneLine(CameraEntryToJson(image.camera), context);
  json gt_list = json::array();
  for (const BopGtEntry& gt : image.gt) gt_list.push_back(GtEntryToJson(gt));
  texts.gt = OneLine(gt_list, context);
  if (image.gt_info.has_value()) {
    json info_list = json::array();
    for (const BopGtInfo& info : *image.gt_info) info_list.push_back(GtInfoToJson(info));
    texts.gt_info = OneLine(info_list, context);
  }
  serialized_.emplace(image_id, std::move(texts));
  images_.emplace(image_id, std::move(image));
  unflushed_ = true;
}

void BopSceneWriter::Flush() {
  std::map<int, std::string> cameras;
  std::map<int, std::string> gts;
  std::map<int, std::string> gt_infos;
  for (const auto& [image_id, texts] : serialized_) {
    cameras.emplace(image_id, texts.camera);
    gts.emplace(image_id, texts.gt);
    if (images_.at(image_id).gt_info.has_value()) gt_infos.emplace(image_id, texts.gt_info);
  }
  // scene_camera.json last: it is what makes an image count as written (see the header).
  const fs::path gt_info_path = scene_dir_ / kGtInfoFile;
  const bool with_info = !images_.empty() && images_.begin()->second.gt_info.has_value();
  if (with_info) {
    WriteIdKeyedTexts(gt_info_path, gt_infos);
  } else if (fs::exists(gt_info_path)) {
    // Only an interrupted first flush can leave it while the images have no gt_info.
    fs::remove(gt_info_path);
  }
  WriteIdKeyedTexts(scene_dir_ / kGtFile, gts);
  WriteIdKeyedTexts(scene_dir_ / kCameraFile, cameras);
  unflushed_ = false;
}

int BopSceneWriter::NextImageId() const {
  return images_.empty() ? 0 : images_.rbegin()->first + 1;
}

fs::path BopSceneWriter::RgbPath(int image_id, std::string_view extension) const {
  return WithFolderCreated(BopRgbPath(scene_dir_, image_id, extension));
}

fs::path BopSceneWriter::DepthPath(int image_id) const {
  return WithFolderCreated(BopDepthPath(scene_dir_, image_id));
}

fs::path BopSceneWriter::MaskPath(int image_id, int gt_index) const {
  return WithFolderCreated(BopMaskPath(scene_dir_, image_id, gt_index));
}

fs::path BopSceneWriter::MaskVisibPath(int image_id, int gt_index) const {
  return WithFolderCreated(BopMaskVisibPath(scene_dir_, image_id, gt_index));
}

// ----- dataset level -----

fs::path BopSceneDir(const fs::path& split_dir, int scene_id) {
  return split_dir / BopIdString(scene_id);
}

std::vector<int> ListBopSceneIds(const fs::path& split_dir) {
  GRASPOSE_CHECK_ARG(fs::is_directory(split_dir),
                     "BOP split folder " << core::Quote(split_dir.string()) << " does not exist");
  std::vector<int> ids;
  for (const fs::directory_entry& entry : fs::directory_iterator(split_dir)) {
    if (!entry.is_directory()) continue;
    const std::string name = entry.path().filename().string();
    if (IsSceneFolderName(name)) ids.push_back(std::stoi(name));
  }
  std::sort(ids.begin(), ids.end());
  return ids;
}

}  // namespace graspose::io
