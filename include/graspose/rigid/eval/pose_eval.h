// Evaluation of 6-DoF pose estimates on a BOP dataset split (`graspose eval`, thesis 4.1.2):
// per object the 5cm/5deg rate (thesis Table 4.1), ADD(-S) at 10% of the diameter, the 2D
// projection error at 5 px, and the mean position (cm) and orientation (deg) errors (thesis
// Table 4.2). The predictions come as io::PosePrediction (bop_results.h, the BOP challenge
// results CSV that bop_toolkit scores).
//
// Predictions and ground truth are matched per (scene_id, im_id, obj_id). An image may hold
// several instances of an object; each ground-truth instance is matched to at most one
// prediction: the predictions of that (scene, image, object) in descending score order are
// assigned greedily to the unmatched ground-truth instance with the smallest translation error.
// A ground-truth instance without a prediction counts as a failure for every acceptance rate
// (5cm/5deg, ADD(-S), 2D) and is left out of the mean errors, which are over matched instances
// only. Instances whose visible fraction (scene_gt_info.json visib_fract) is below
// `min_visib_fract` are not evaluated (BOP convention: 0.1), and neither are objects outside
// `obj_ids` when that is non-empty.
//
// Model points (for ADD, ADD-S and the 2D projection): the vertices of models/obj_NNNNNN.ply
// in the dataset root when it exists (BOP models are in mm), else the 8 corners of the
// models_info.json 3D box, and the result says so per object (`model_points_source` "mesh" or
// "box_corners"). The diameter is models_info's. ADD-S is used for objects that models_info
// marks symmetric (discrete or continuous symmetries) and ADD for the others.
#pragma once

#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "graspose/geometry/rigid_transform.h"
#include "graspose/io/bop_results.h"

namespace graspose::rigid {

/// What EvaluatePoses measures.
struct PoseEvalConfig {
  /// Objects to evaluate; empty means every object with ground truth in the split.
  std::vector<int> obj_ids;
  /// Ground-truth instances with visib_fract below this are skipped, in [0, 1]. Without
  /// scene_gt_info.json every instance is evaluated. Default 0.1 (BOP).
  double min_visib_fract = 0.1;
  /// The 5cm/5deg thresholds (m, deg), > 0.
  double max_translation_m = 0.05;
  double max_rotation_deg = 5.0;
  /// ADD(-S) acceptance as a fraction of the diameter, > 0. Default 0.1.
  double add_fraction = 0.1;
  /// 2D projection acceptance (px), > 0. Default 5.
  double projection_2d_px = 5.0;

  /// Throws std::invalid_argument naming the field if a value is out of range.
  void ValidateOrThrow() const;
};

/// Results for one object (or, in PoseEvalResult::overall, all objects pooled).
struct ObjectPoseEval {
  /// Object id (0 for the pooled row).
  int obj_id = 0;
  /// Ground-truth instances evaluated, and how many had a matching prediction.
  int instances = 0;
  int matched = 0;
  /// Acceptance rates in [0, 1] over `instances` (unmatched count as failures).
  double rate_5cm5deg = 0.0;
  double rate_add = 0.0;
  double rate_proj2d = 0.0;
  /// Mean errors over matched instances (0 when none): position in cm, orientation in deg,
  /// ADD(-S) in mm, 2D projection in px.
  double mean_position_error_cm = 0.0;
  double mean_orientation_error_deg = 0.0;
  double mean_add_mm = 0.0;
  double mean_proj2d_px = 0.0;
  /// Median position (cm) and orientation (deg) errors over matched instances.
  double median_position_error_cm = 0.0;
  double median_orientation_error_deg = 0.0;
  /// "ADD-S" (symmetric) or "ADD".
  std::string add_metric = "ADD";
  /// "mesh" or "box_corners" (see the file comment); "" for the pooled row.
  std::string model_points_source;
  /// Diameter used for the ADD threshold (m).
  double diameter_m = 0.0;
};

/// One evaluated ground-truth instance, for per-image reports.
struct InstancePoseEval {
  int scene_id = 0;
  int im_id = 0;
  int obj_id = 0;
  /// Index of the instance in the image's scene_gt.json list.
  int gt_index = 0;
  /// Whether a prediction was matched; the errors below are 0 when not.
  bool matched = false;
  double score = 0.0;
  double position_error_m = 0.0;
  double orientation_error_deg = 0.0;
  double add_error_m = 0.0;
  double proj2d_px = 0.0;
  bool ok_5cm5deg = false;
  bool ok_add = false;
  bool ok_proj2d = false;
  /// The camera's elevation above the object's x-y plane seen from its origin (deg, in
  /// [-90, 90]), from the true pose: 90 looks straight down the object's z axis (down on an
  /// object standing on a table, for graspose's object frame). Set for every instance.
  double view_elevation_deg = 0.0;
};

/// Where the rotation fails, from the matched instances of a PoseEvalResult.
struct RotationBreakdown {
  /// Upper bounds (deg) of the orientation-error classes: [0, 5), [5, 15), [15, 45),
  /// [45, 90), [90, 135), [135, 180]. The last holds the flips: a rotation by about 180 deg
  /// about some axis (front taken for back), a failure of another kind than a large error.
  static constexpr std::array<double, 6> kClassUpperDeg = {5, 15, 45, 90, 135, 180};
  /// Matched instances per class.
  std::array<int, 6> classes{};
  /// Per band of view elevation: [-90, 0), [0, 20), [20, 40), [40, 60), [60, 90].
  struct Band {
    double low_deg = 0.0;
    double high_deg = 0.0;
    /// Instances evaluated in the band, and matched.
    int instances = 0;
    int matched = 0;
    /// Median orientation error (deg) of the matched ones (0 when none).
    double median_orientation_error_deg = 0.0;
    /// Fraction of the band's instances within the 5cm/5deg thresholds.
    double rate_5cm5deg = 0.0;
    /// Matched instances with an orientation error of 135 deg or more.
    int flips = 0;
  };
  std::vector<Band> bands;
};

/// Everything EvaluatePoses found.
struct PoseEvalResult {
  /// The split evaluated and the config used.
  std::filesystem::path split_dir;
  PoseEvalConfig config;
  /// What the split tests, named plainly in the report's title ("new session, no board",
  /// "same session, unseen backgrounds"): the split's kPoseEvalProtocolFile when it has one
  /// (EvaluatePoses reads it), else empty; callers may set it.
  std::string protocol;
  /// Per object, ascending obj_id.
  std::vector<ObjectPoseEval> objects;
  /// All objects pooled (obj_id 0; rates over all instances, means over all matched ones).
  ObjectPoseEval overall;
  /// Every evaluated instance, in (scene, image, gt index) order.
  std::vector<InstancePoseEval> instances;
  /// Predictions that matched no evaluated ground truth (wrong image, object, or a duplicate).
  int unmatched_predictions = 0;
  /// Mean time per image over predictions with a known time (s); -1 if none known.
  double mean_time_s = -1.0;
};

/// Evaluates `predictions` against the ground truth of the BOP split `split_dir` (its scenes
/// NNNNNN/ with scene_gt.json; models_info.json and models/obj_NNNNNN.ply are looked up under
/// models/, then models_eval/ and models_cad/, of `split_dir` itself when one of those holds a
/// models_info.json (sim-capture's ground_truth/ folder), else of its parent (BOP datasets)).
/// Throws std::invalid_argument for an invalid config, a split without scenes or ground truth,
/// an object without a models_info.json entry (naming the file and the id), or bad files (as
/// io::ReadBopScene); std::runtime_error if a file cannot be read.
PoseEvalResult EvaluatePoses(const std::filesystem::path& split_dir,
                             const std::vector<io::PosePrediction>& predictions,
                             const PoseEvalConfig& config = {});

/// A split's file naming what it tests: {"protocol": "new session, no board"}.
inline constexpr const char* kPoseEvalProtocolFile = "protocol.json";

/// Writes `split_dir`/kPoseEvalProtocolFile atomically.
void WritePoseEvalProtocol(const std::filesystem::path& split_dir, const std::string& protocol);

/// The breakdown of `result`'s instances (all objects pooled).
RotationBreakdown BreakdownRotations(const PoseEvalResult& result);

/// The result as JSON: config, per-object rows, overall row, counts, mean time and the
/// rotation breakdown (not the per-instance list).
nlohmann::json ToJson(const PoseEvalResult& result);

/// Markdown tables: one like thesis Table 4.1 (object, instances, 5cm/5deg %, ADD(-S) 10% %,
/// 2D 5 px %), one like Table 4.2 (object, mean position error cm, mean orientation error deg),
/// with the pooled "all" row, where the rotation fails (error classes, flips apart, and the
/// error by view elevation), and a note for every object whose ADD used box corners. Object
/// names come from `names` (obj_id -> name) when given, else "obj_000001".
std::string ToMarkdown(const PoseEvalResult& result, const std::map<int, std::string>& names = {});

/// Writes eval.json (ToJson), eval.md (ToMarkdown) and instances.csv (one line per evaluated
/// instance: scene_id,im_id,obj_id,gt_index,matched,score,position_error_m,
/// orientation_error_deg,add_error_m,proj2d_px,ok_5cm5deg,ok_add,ok_proj2d) into `out_dir`
/// (created), each atomically. Throws std::runtime_error if a write fails.
void WritePoseEvalReport(const std::filesystem::path& out_dir, const PoseEvalResult& result,
                         const std::map<int, std::string>& names = {});

}  // namespace graspose::rigid
