// Evaluation of automatic labels against ground truth (`graspose eval-labels`).
//
// Both sides are BOP scenes with matching image ids: the labels from `capture` (image id = the
// frame's index in the input) and the exact ground truth from `sim-capture` (same ids). For
// each ground-truth image we report whether it was labelled and, if so, the translation error
// |p_est - p_gt| and the geodesic rotation error of X_CO for the evaluated object.
//
// The simulated session also writes, per image, how many board markers are fully visible
// (kVisibleMarkersFile in the ground-truth scene folder). When it is there, the summary also
// reports the labelled fraction among frames showing at least `min_visible_markers` markers —
// the "at least 95% of the frames that show 4 or more markers are labelled".
#pragma once

#include <filesystem>
#include <map>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <vector>

#include "graspose/core/statistics.h"

namespace graspose::rigid {

/// File in a ground-truth scene folder: {"<image_id>": <fully visible markers>, ...}.
inline constexpr const char* kVisibleMarkersFile = "visible_markers.json";

/// One ground-truth image.
struct LabelFrameError {
  int scene_id = 0;
  int image_id = 0;
  /// Whether the labels have this image with the evaluated object.
  bool labelled = false;
  /// Fully visible markers in the ground truth, or -1 when unknown.
  int visible_markers = -1;
  /// Translation error (m) and rotation error (rad); 0 when not labelled.
  double translation_error_m = 0;
  double rotation_error_rad = 0;
};

/// Settings of EvaluateLabels().
struct LabelEvalConfig {
  /// Object to evaluate; 0 means the only object in the ground truth (error if several).
  int obj_id = 0;
  /// Frames with at least this many fully visible markers count as "should be labelled", >= 1.
  int min_visible_markers = 4;
  /// Throws std::invalid_argument naming the field if out of range.
  void ValidateOrThrow() const;
};

/// The result of EvaluateLabels().
struct LabelEvalResult {
  int obj_id = 0;
  /// Ground-truth images, and how many of them are labelled.
  int gt_frames = 0;
  int labelled_frames = 0;
  /// labelled_frames / gt_frames (0 if none).
  double labelled_fraction = 0;
  /// Label images with no ground truth (a sign the two datasets do not match).
  int labelled_without_gt = 0;
  /// Frames with >= min_visible_markers, and how many of them are labelled; nullopt when the
  /// ground truth has no kVisibleMarkersFile.
  std::optional<int> eligible_frames;
  std::optional<int> eligible_labelled;
  /// Errors over labelled frames, in millimetres and degrees.
  core::ErrorStats translation_mm;
  core::ErrorStats rotation_deg;
  /// Every ground-truth frame, in (scene, image) order.
  std::vector<LabelFrameError> frames;
};

/// Compares labels with ground truth. Each path is a BOP split folder (NNNNNN scenes) or a
/// single scene folder; scenes are matched by id. Throws std::invalid_argument naming the
/// folder if the ground truth has no scenes, the object is ambiguous or absent, and as
/// ReadBopScene() for bad files.
LabelEvalResult EvaluateLabels(const std::filesystem::path& labels,
                               const std::filesystem::path& ground_truth,
                               const LabelEvalConfig& config = {});

/// The summary (no per-frame list) as JSON.
nlohmann::json ToJson(const LabelEvalResult& result);
/// Writes the per-frame CSV atomically: scene_id,image_id,labelled,visible_markers,
/// translation_error_mm,rotation_error_deg.
void WriteLabelEvalCsv(const std::filesystem::path& path, const LabelEvalResult& result);

}  // namespace graspose::rigid
