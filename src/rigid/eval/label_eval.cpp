#include "graspose/rigid/eval/label_eval.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "graspose/core/error.h"
#include "graspose/core/math.h"
#include "graspose/geometry/pose_metrics.h"
#include "graspose/io/atomic_file.h"
#include "graspose/io/bop_dataset.h"
#include "graspose/io/json_config.h"

namespace graspose::rigid {
namespace fs = std::filesystem;
namespace {

constexpr double kRadToDeg = 180.0 / core::kPi;

// Scene folders of a split, or the folder itself when it is a scene.
std::map<int, fs::path> SceneDirs(const fs::path& path) {
  std::map<int, fs::path> scenes;
  if (fs::exists(path / io::kBopSceneCameraFile)) {
    scenes[io::ReadBopScene(path).scene_id()] = path;
    return scenes;
  }
  for (int id : io::ListBopSceneIds(path)) scenes[id] = io::BopSceneDir(path, id);
  return scenes;
}

std::map<int, int> ReadVisibleMarkers(const fs::path& scene_dir) {
  std::map<int, int> counts;
  const fs::path path = scene_dir / kVisibleMarkersFile;
  if (!fs::exists(path)) return counts;
  const nlohmann::json json = io::ReadJsonFile(path, "visible markers file");
  const io::JsonFields fields(json, path.string());
  for (const auto& [key, value] : json.items()) {
    counts[std::stoi(key)] = fields.Required<int>(key);
  }
  return counts;
}

// The pose of `obj_id` in an image, if annotated (the first instance).
const io::BopGtEntry* FindObject(const io::BopImageEntry& image, int obj_id) {
  for (const io::BopGtEntry& gt : image.gt) {
    if (gt.obj_id == obj_id) return &gt;
  }
  return nullptr;
}

}  // namespace

void LabelEvalConfig::ValidateOrThrow() const {
  GRASPOSE_CHECK_ARG(obj_id >= 0, "obj_id (" << obj_id << ") must be >= 0 (0: the only object)");
  GRASPOSE_CHECK_ARG(min_visible_markers >= 1,
                     "min_visible_markers (" << min_visible_markers << ") must be >= 1");
}

LabelEvalResult EvaluateLabels(const fs::path& labels, const fs::path& ground_truth,
                               const LabelEvalConfig& config) {
  config.ValidateOrThrow();
  const std::map<int, fs::path> gt_scenes = SceneDirs(ground_truth);
  GRASPOSE_CHECK_ARG(!gt_scenes.empty(), "ground truth " << ground_truth << " has no BOP scenes");
  const std::map<int, fs::path> label_scenes = SceneDirs(labels);

  LabelEvalResult result;
  result.obj_id = config.obj_id;
  std::vector<double> translation_mm, rotation_deg;
  bool any_visible_markers = false;
  int eligible = 0, eligible_labelled = 0;
  for (const auto& [scene_id, gt_dir] : gt_scenes) {
    const io::BopScene gt_scene = io::ReadBopScene(gt_dir);
    if (result.obj_id == 0) {
      std::set<int> ids;
      for (const auto& [image_id, image] : gt_scene.images()) {
        for (const io::BopGtEntry& gt : image.gt) ids.insert(gt.obj_id);
      }
      GRASPOSE_CHECK_ARG(ids.size() == 1, "ground truth " << gt_dir << " has " << ids.size()
                                                          << " objects: choose one with obj_id");
      result.obj_id = *ids.begin();
    }
    const std::map<int, int> visible = ReadVisibleMarkers(gt_dir);
    any_visible_markers = any_visible_markers || !visible.empty();
    std::optional<io::BopScene> label_scene;
    if (auto it = label_scenes.find(scene_id); it != label_scenes.end()) {
      label_scene = io::ReadBopScene(it->second);
    }
    for (const auto& [image_id, gt_image] : gt_scene.images()) {
      const io::BopGtEntry* gt = FindObject(gt_image, result.obj_id);
      if (gt == nullptr) continue;
      LabelFrameError frame;
      frame.scene_id = scene_id;
      frame.image_id = image_id;
      if (auto it = visible.find(image_id); it != visible.end()) frame.visible_markers = it->second;
      const io::BopGtEntry* label = nullptr;
      if (label_scene && label_scene->HasImage(image_id)) {
        label = FindObject(label_scene->image(image_id), result.obj_id);
      }
      if (label != nullptr) {
        frame.labelled = true;
        frame.translation_error_m = geometry::TranslationError(label->X_CO, gt->X_CO);
        frame.rotation_error_rad = geometry::RotationErrorRad(label->X_CO, gt->X_CO);
        translation_mm.push_back(frame.translation_error_m * 1000.0);
        rotation_deg.push_back(frame.rotation_error_rad * kRadToDeg);
        ++result.labelled_frames;
      }
      if (frame.visible_markers >= config.min_visible_markers) {
        ++eligible;
        if (frame.labelled) ++eligible_labelled;
      }
      result.frames.push_back(frame);
    }
    if (label_scene) {
      for (const auto& [image_id, image] : label_scene->images()) {
        if (!gt_scene.HasImage(image_id) && FindObject(image, result.obj_id) != nullptr) {
          ++result.labelled_without_gt;
        }
      }
    }
  }
  GRASPOSE_CHECK_ARG(!result.frames.empty(), "ground truth " << ground_truth << " has no image of "
                                                             << "object " << result.obj_id);
  result.gt_frames = static_cast<int>(result.frames.size());
  result.labelled_fraction = static_cast<double>(result.labelled_frames) / result.gt_frames;
  if (any_visible_markers) {
    result.eligible_frames = eligible;
    result.eligible_labelled = eligible_labelled;
  }
  result.translation_mm = core::ComputeErrorStats(translation_mm);
  result.rotation_deg = core::ComputeErrorStats(rotation_deg);
  return result;
}

nlohmann::json ToJson(const LabelEvalResult& result) {
  auto stats = [](const core::ErrorStats& s) {
    return nlohmann::json{
        {"count", s.count}, {"mean", s.mean}, {"median", s.median}, {"p95", s.p95}, {"max", s.max}};
  };
  nlohmann::json json = {{"obj_id", result.obj_id},
                         {"gt_frames", result.gt_frames},
                         {"labelled_frames", result.labelled_frames},
                         {"labelled_fraction", result.labelled_fraction},
                         {"labelled_without_gt", result.labelled_without_gt},
                         {"translation_error_mm", stats(result.translation_mm)},
                         {"rotation_error_deg", stats(result.rotation_deg)}};
  if (result.eligible_frames) {
    json["eligible_frames"] = *result.eligible_frames;
    json["eligible_labelled"] = *result.eligible_labelled;
    json["eligible_labelled_fraction"] =
        *result.eligible_frames > 0
            ? static_cast<double>(*result.eligible_labelled) / *result.eligible_frames
            : 0.0;
  }
  return json;
}

void WriteLabelEvalCsv(const fs::path& path, const LabelEvalResult& result) {
  std::ostringstream out;
  out << "scene_id,image_id,labelled,visible_markers,translation_error_mm,rotation_error_deg\n";
  out.precision(6);
  out << std::fixed;
  for (const LabelFrameError& frame : result.frames) {
    out << frame.scene_id << "," << frame.image_id << "," << (frame.labelled ? 1 : 0) << ","
        << frame.visible_markers << ",";
    if (frame.labelled) {
      out << frame.translation_error_m * 1000.0 << "," << frame.rotation_error_rad * kRadToDeg;
    } else {
      out << ",";
    }
    out << "\n";
  }
  io::WriteFileAtomically(path, out.str());
}

}  // namespace graspose::rigid
