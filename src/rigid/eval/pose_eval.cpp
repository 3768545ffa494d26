#include "graspose/rigid/eval/pose_eval.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <iomanip>
#include <limits>
#include <set>
#include <sstream>
#include <string_view>
#include <system_error>
#include <tuple>
#include <utility>

#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/core/math.h"
#include "graspose/core/statistics.h"
#include "graspose/geometry/box.h"
#include "graspose/geometry/pose_metrics.h"
#include "graspose/geometry/rotation.h"
#include "graspose/io/atomic_file.h"
#include "graspose/io/bop_dataset.h"
#include "graspose/io/bop_results.h"
#include "graspose/io/json_config.h"
#include "graspose/io/ply.h"

namespace graspose::rigid {
namespace fs = std::filesystem;
namespace {

constexpr double kRadToDeg = 180.0 / core::kPi;
constexpr double kDegToRad = core::kPi / 180.0;
constexpr double kMillimetresPerMetre = 1e3;
constexpr double kCentimetresPerMetre = 1e2;
// BOP model files (obj_NNNNNN.ply) are in millimetres.
constexpr double kBopModelScaleToM = 1e-3;
// Where models_info.json and the meshes are looked up, in this order (see the header).
constexpr std::array<const char*, 3> kModelFolders = {"models", "models_eval", "models_cad"};
constexpr const char* kModelsInfoFile = "models_info.json";

// ----- numbers as text -----

// The shortest text that reads back to the same double. This is nlohmann's serializer, the one
// io/bop_dataset.cpp and io::WriteJsonFile write every number with, so the results CSV and the
// BOP and report JSON files agree digit for digit. `value` must be finite (JSON writes NaN and
// infinity as null).
std::string NumberText(double value) { return nlohmann::json(value).dump(); }

// NumberText, plus "inf" for an undefined (infinite) error in per-instance CSVs.
std::string CsvNumber(double value) {
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  return NumberText(value);
}

// ----- evaluation -----

// An object's model as the metrics need it.
struct ObjectModel {
  io::BopObjectInfo info;
  // [3, N] model points (m, frame O).
  Eigen::Matrix3Xd points_O;
  // "mesh" or "box_corners".
  std::string source;
  // Set for symmetric objects (ADD-S); built once per object.
  std::optional<geometry::AddSEvaluator> add_s;
};

// The dataset root: the split folder's parent (a trailing slash on the split is allowed), or
// the split itself when it holds the models (sim-capture's ground_truth/ is root and split).
fs::path DatasetRoot(const fs::path& split_dir) {
  fs::path split = fs::absolute(split_dir).lexically_normal();
  if (split.filename().empty()) split = split.parent_path();
  for (const char* folder : kModelFolders) {
    if (fs::is_regular_file(split / folder / kModelsInfoFile)) return split;
  }
  return split.parent_path();
}

std::optional<fs::path> FindModelFile(const fs::path& root, const std::string& name) {
  for (const char* folder : kModelFolders) {
    const fs::path candidate = root / folder / name;
    if (fs::is_regular_file(candidate)) return candidate;
  }
  return std::nullopt;
}

std::string SearchedFolders(const fs::path& root) {
  std::string text;
  for (const char* folder : kModelFolders) {
    if (!text.empty()) text += ", ";
    text += core::Quote((root / folder).string());
  }
  return text;
}

ObjectModel LoadObjectModel(const fs::path& root, const io::BopObjectInfo& info) {
  ObjectModel model;
  model.info = info;
  const std::string mesh_name = io::BopModelFileName(info.obj_id);
  if (const std::optional<fs::path> mesh_path = FindModelFile(root, mesh_name)) {
    const io::Mesh mesh = io::ReadPlyMesh(*mesh_path, kBopModelScaleToM);
    GRASPOSE_CHECK_ARG(mesh.vertices.cols() > 0,
                       core::Quote(mesh_path->string())
                           << ": the mesh has no vertices (ADD needs model points)");
    GRASPOSE_CHECK_ARG(mesh.vertices.allFinite(), core::Quote(mesh_path->string())
                                                      << ": a vertex is not finite");
    model.points_O = mesh.vertices;
    model.source = "mesh";
  } else {
    geometry::Box3 box;
    box.min_O = info.min_m;
    box.max_O = info.min_m + info.size_m;
    model.points_O = box.Corners();
    model.source = "box_corners";
  }
  if (info.IsSymmetric()) model.add_s.emplace(model.points_O);
  return model;
}

// True if every model point lies in front of the camera plane (z > 0 in C) at pose X_CO, the
// precondition of geometry::ProjectionError2D.
bool InFrontOfCamera(const geometry::RigidTransform& X_CO, const Eigen::Matrix3Xd& points_O) {
  return (X_CO.TransformPoints(points_O).row(2).array() > 0.0).all();
}

InstancePoseEval EvaluateMatch(const io::PosePrediction& prediction, const io::BopGtEntry& gt,
                               const ObjectModel& model, const Eigen::Matrix3d& K,
                               const PoseEvalConfig& config) {
  const geometry::RigidTransform& X_est = prediction.X_CO;
  const geometry::RigidTransform& X_gt = gt.X_CO;
  InstancePoseEval instance;
  instance.matched = true;
  instance.score = prediction.score;
  instance.position_error_m = geometry::TranslationError(X_est, X_gt);
  instance.orientation_error_deg = geometry::RotationErrorRad(X_est, X_gt) * kRadToDeg;
  instance.add_error_m = model.add_s.has_value() ? model.add_s->Error(X_est, X_gt)
                                                 : geometry::AddError(X_est, X_gt, model.points_O);
  // An estimate that puts part of the model on or behind the camera plane has no 2D
  // projection: its error is unbounded, so it fails the 2D test and stays out of the mean.
  instance.proj2d_px =
      InFrontOfCamera(X_est, model.points_O) && InFrontOfCamera(X_gt, model.points_O)
          ? geometry::ProjectionError2D(X_est, X_gt, model.points_O, K)
          : std::numeric_limits<double>::infinity();
  instance.ok_5cm5deg = geometry::WithinThresholds(X_est, X_gt, config.max_translation_m,
                                                   config.max_rotation_deg * kDegToRad);
  instance.ok_add = geometry::WithinAddThreshold(instance.add_error_m, model.info.diameter_m,
                                                 config.add_fraction);
  instance.ok_proj2d = instance.proj2d_px <= config.projection_2d_px;
  return instance;
}

// Running totals of one row of the result.
struct RowTotals {
  int instances = 0;
  int matched = 0;
  int ok_5cm5deg = 0;
  int ok_add = 0;
  int ok_proj2d = 0;
  std::vector<double> position_cm;
  std::vector<double> orientation_deg;
  std::vector<double> add_mm;
  std::vector<double> proj2d_px;

  void Add(const InstancePoseEval& instance) {
    ++instances;
    if (!instance.matched) return;
    ++matched;
    ok_5cm5deg += instance.ok_5cm5deg ? 1 : 0;
    ok_add += instance.ok_add ? 1 : 0;
    ok_proj2d += instance.ok_proj2d ? 1 : 0;
    position_cm.push_back(instance.position_error_m * kCentimetresPerMetre);
    orientation_deg.push_back(instance.orientation_error_deg);
    add_mm.push_back(instance.add_error_m * kMillimetresPerMetre);
    if (std::isfinite(instance.proj2d_px)) proj2d_px.push_back(instance.proj2d_px);
  }

  void FillRates(ObjectPoseEval* row) const {
    row->instances = instances;
    row->matched = matched;
    const auto rate = [this](int count) {
      return instances > 0 ? static_cast<double>(count) / instances : 0.0;
    };
    row->rate_5cm5deg = rate(ok_5cm5deg);
    row->rate_add = rate(ok_add);
    row->rate_proj2d = rate(ok_proj2d);
    const core::ErrorStats position = core::ComputeErrorStats(position_cm);
    const core::ErrorStats orientation = core::ComputeErrorStats(orientation_deg);
    row->mean_position_error_cm = position.mean;
    row->median_position_error_cm = position.median;
    row->mean_orientation_error_deg = orientation.mean;
    row->median_orientation_error_deg = orientation.median;
    row->mean_add_mm = core::ComputeErrorStats(add_mm).mean;
    row->mean_proj2d_px = core::ComputeErrorStats(proj2d_px).mean;
  }
};

// The ground-truth instances of one object in one image matched to its predictions: the
// predictions, by descending score (stable: ties keep the input order), each take the
// unmatched instance with the smallest translation error. Returns gt index -> prediction index.
// All the object's instances take part, also those below min_visib_fract: as in bop_toolkit, an
// estimate of a barely visible instance is matched to it (and then neither rewarded nor
// penalised) rather than stealing a visible instance of the same object.
std::map<int, size_t> MatchGreedily(const std::vector<io::PosePrediction>& predictions,
                                    std::vector<size_t> candidates, const io::BopImageEntry& image,
                                    int obj_id) {
  std::stable_sort(candidates.begin(), candidates.end(), [&predictions](size_t a, size_t b) {
    return predictions[a].score > predictions[b].score;
  });
  std::map<int, size_t> matches;
  for (size_t candidate : candidates) {
    int best = -1;
    double best_error = std::numeric_limits<double>::infinity();
    for (size_t k = 0; k < image.gt.size(); ++k) {
      const int gt_index = static_cast<int>(k);
      if (image.gt[k].obj_id != obj_id || matches.count(gt_index) != 0) continue;
      const double error =
          geometry::TranslationError(predictions[candidate].X_CO, image.gt[k].X_CO);
      if (best < 0 || error < best_error) {
        best = gt_index;
        best_error = error;
      }
    }
    if (best >= 0) matches.emplace(best, candidate);
  }
  return matches;
}

nlohmann::json RowToJson(const ObjectPoseEval& row) {
  return {{"obj_id", row.obj_id},
          {"instances", row.instances},
          {"matched", row.matched},
          {"rate_5cm5deg", row.rate_5cm5deg},
          {"rate_add", row.rate_add},
          {"rate_proj2d", row.rate_proj2d},
          {"mean_position_error_cm", row.mean_position_error_cm},
          {"mean_orientation_error_deg", row.mean_orientation_error_deg},
          {"mean_add_mm", row.mean_add_mm},
          {"mean_proj2d_px", row.mean_proj2d_px},
          {"median_position_error_cm", row.median_position_error_cm},
          {"median_orientation_error_deg", row.median_orientation_error_deg},
          {"add_metric", row.add_metric},
          {"model_points_source", row.model_points_source},
          {"diameter_m", row.diameter_m}};
}

// ----- Markdown -----

std::string ObjectName(int obj_id, const std::map<int, std::string>& names) {
  const auto it = names.find(obj_id);
  const std::string name = it != names.end() ? it->second : "obj_" + io::BopIdString(obj_id);
  // A '|' would end the table cell.
  std::string escaped;
  for (char c : name) {
    if (c == '|') escaped += '\\';
    escaped += c;
  }
  return escaped;
}

// A threshold for a column title: up to 6 significant digits, no trailing zeros ("5", "0.1").
std::string ShortNumber(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

using core::Fixed;
using core::Percent;

}  // namespace

// ----- evaluation -----

void PoseEvalConfig::ValidateOrThrow() const {
  for (size_t i = 0; i < obj_ids.size(); ++i) {
    GRASPOSE_CHECK_ARG(
        obj_ids[i] >= 0 && obj_ids[i] <= io::kBopMaxId,
        "obj_ids[" << i << "] (" << obj_ids[i] << ") must be in [0, " << io::kBopMaxId << "]");
  }
  GRASPOSE_CHECK_ARG(min_visib_fract >= 0.0 && min_visib_fract <= 1.0,
                     "min_visib_fract (" << min_visib_fract << ") must be in [0, 1]");
  const std::array<std::pair<const char*, double>, 4> positive = {{
      {"max_translation_m", max_translation_m},
      {"max_rotation_deg", max_rotation_deg},
      {"add_fraction", add_fraction},
      {"projection_2d_px", projection_2d_px},
  }};
  for (const auto& [name, value] : positive) {
    GRASPOSE_CHECK_ARG(std::isfinite(value) && value > 0.0,
                       name << " (" << value << ") must be a finite, positive value");
  }
}

PoseEvalResult EvaluatePoses(const fs::path& split_dir,
                             const std::vector<io::PosePrediction>& predictions,
                             const PoseEvalConfig& config) {
  config.ValidateOrThrow();
  const std::string split_name = "BOP split " + core::Quote(split_dir.string());
  const std::vector<int> scene_ids = io::ListBopSceneIds(split_dir);
  GRASPOSE_CHECK_ARG(!scene_ids.empty(), split_name << " has no scene folders (NNNNNN/)");
  std::vector<io::BopScene> scenes;
  std::set<int> gt_objects;
  for (int scene_id : scene_ids) {
    scenes.push_back(io::ReadBopScene(io::BopSceneDir(split_dir, scene_id)));
    const io::BopScene& scene = scenes.back();
    GRASPOSE_CHECK_ARG(scene.has_gt(), "BOP scene " << core::Quote(scene.scene_dir().string())
                                                    << " has no " << io::kBopSceneGtFile
                                                    << ": without ground truth it cannot be "
                                                       "evaluated");
    for (const auto& [image_id, image] : scene.images()) {
      for (const io::BopGtEntry& gt : image.gt) gt_objects.insert(gt.obj_id);
    }
  }
  GRASPOSE_CHECK_ARG(!gt_objects.empty(), split_name << " has no ground-truth instances");

  std::set<int> evaluated_objects;
  if (config.obj_ids.empty()) {
    evaluated_objects = gt_objects;
  } else {
    for (int obj_id : config.obj_ids) {
      GRASPOSE_CHECK_ARG(gt_objects.count(obj_id) != 0,
                         "obj_ids: object " << obj_id << " has no ground truth in " << split_name);
      evaluated_objects.insert(obj_id);
    }
  }

  const fs::path root = DatasetRoot(split_dir);
  const std::optional<fs::path> info_path = FindModelFile(root, kModelsInfoFile);
  GRASPOSE_CHECK_ARG(info_path.has_value(), "no " << kModelsInfoFile << " for " << split_name
                                                  << " in " << SearchedFolders(root));
  const std::map<int, io::BopObjectInfo> infos = io::ReadBopModelsInfo(*info_path);
  std::map<int, ObjectModel> models;
  for (int obj_id : evaluated_objects) {
    const auto it = infos.find(obj_id);
    GRASPOSE_CHECK_ARG(it != infos.end(), info_path->string()
                                              << ": has no entry for object " << obj_id
                                              << ", which the ground truth of " << split_name
                                              << " holds");
    models.emplace(obj_id, LoadObjectModel(root, it->second));
  }

  // Predictions by (scene, image, object).
  std::map<std::tuple<int, int, int>, std::vector<size_t>> by_image_object;
  for (size_t i = 0; i < predictions.size(); ++i) {
    const io::PosePrediction& p = predictions[i];
    by_image_object[{p.scene_id, p.im_id, p.obj_id}].push_back(i);
  }

  PoseEvalResult result;
  result.split_dir = split_dir;
  if (fs::is_regular_file(split_dir / kPoseEvalProtocolFile)) {
    const nlohmann::json protocol = io::ReadJsonFile(split_dir / kPoseEvalProtocolFile);
    io::JsonFields fields(protocol, (split_dir / kPoseEvalProtocolFile).string());
    result.protocol = fields.Required<std::string>("protocol");
  }
  result.config = config;
  std::map<int, RowTotals> object_totals;
  for (int obj_id : evaluated_objects) object_totals[obj_id];
  RowTotals overall_totals;
  int matched_predictions = 0;
  for (const io::BopScene& scene : scenes) {
    for (const auto& [image_id, image] : scene.images()) {
      // gt index -> matched prediction, over the evaluated objects in this image.
      std::map<int, size_t> matches;
      for (int obj_id : evaluated_objects) {
        const auto it = by_image_object.find({scene.scene_id(), image_id, obj_id});
        if (it == by_image_object.end()) continue;
        matches.merge(MatchGreedily(predictions, it->second, image, obj_id));
      }
      for (size_t k = 0; k < image.gt.size(); ++k) {
        const io::BopGtEntry& gt = image.gt[k];
        if (evaluated_objects.count(gt.obj_id) == 0) continue;
        if (image.gt_info.has_value() && (*image.gt_info)[k].visib_fract < config.min_visib_fract) {
          continue;
        }
        const int gt_index = static_cast<int>(k);
        InstancePoseEval instance;
        if (const auto match = matches.find(gt_index); match != matches.end()) {
          instance = EvaluateMatch(predictions[match->second], gt, models.at(gt.obj_id),
                                   image.camera.K, config);
          ++matched_predictions;
        }
        instance.scene_id = scene.scene_id();
        instance.im_id = image_id;
        {
          // The camera centre in O: p_OC = -R^T t.
          const Eigen::Vector3d p_OC = -(gt.X_CO.rotation().transpose() * gt.X_CO.translation());
          instance.view_elevation_deg =
              std::atan2(p_OC.z(), std::hypot(p_OC.x(), p_OC.y())) * kRadToDeg;
        }
        instance.obj_id = gt.obj_id;
        instance.gt_index = gt_index;
        object_totals.at(gt.obj_id).Add(instance);
        overall_totals.Add(instance);
        result.instances.push_back(instance);
      }
    }
  }
  result.unmatched_predictions = static_cast<int>(predictions.size()) - matched_predictions;

  std::set<std::string> add_metrics;
  for (const auto& [obj_id, totals] : object_totals) {
    const ObjectModel& model = models.at(obj_id);
    ObjectPoseEval row;
    row.obj_id = obj_id;
    totals.FillRates(&row);
    row.add_metric = model.add_s.has_value() ? "ADD-S" : "ADD";
    row.model_points_source = model.source;
    row.diameter_m = model.info.diameter_m;
    add_metrics.insert(row.add_metric);
    result.objects.push_back(row);
  }
  result.overall.obj_id = 0;
  overall_totals.FillRates(&result.overall);
  // The pooled row names its metric when every object uses the same one.
  result.overall.add_metric = add_metrics.size() == 1 ? *add_metrics.begin() : "ADD(-S)";
  result.overall.model_points_source = "";
  result.overall.diameter_m = 0.0;

  // bop_toolkit wants one time per image; should the estimates of an image disagree, the
  // image took at least the longest of them.
  std::map<std::pair<int, int>, double> image_times;
  for (const io::PosePrediction& p : predictions) {
    if (p.time_s < 0.0) continue;
    const auto [it, inserted] = image_times.emplace(std::make_pair(p.scene_id, p.im_id), p.time_s);
    if (!inserted) it->second = std::max(it->second, p.time_s);
  }
  if (!image_times.empty()) {
    double sum = 0.0;
    for (const auto& item : image_times) sum += item.second;
    result.mean_time_s = sum / static_cast<double>(image_times.size());
  }
  return result;
}

void WritePoseEvalProtocol(const fs::path& split_dir, const std::string& protocol) {
  io::WriteJsonFile(split_dir / kPoseEvalProtocolFile, nlohmann::json{{"protocol", protocol}});
}

RotationBreakdown BreakdownRotations(const PoseEvalResult& result) {
  RotationBreakdown breakdown;
  constexpr std::array<double, 6> kBandEdges = {-90, 0, 20, 40, 60, 90};
  std::vector<std::vector<double>> errors(kBandEdges.size() - 1);
  std::vector<int> within(kBandEdges.size() - 1, 0);
  for (size_t b = 0; b + 1 < kBandEdges.size(); ++b) {
    RotationBreakdown::Band band;
    band.low_deg = kBandEdges[b];
    band.high_deg = kBandEdges[b + 1];
    breakdown.bands.push_back(band);
  }
  for (const InstancePoseEval& instance : result.instances) {
    size_t b = 0;
    while (b + 1 < breakdown.bands.size() && instance.view_elevation_deg >= kBandEdges[b + 1]) ++b;
    RotationBreakdown::Band& band = breakdown.bands[b];
    ++band.instances;
    if (instance.ok_5cm5deg) ++within[b];
    if (!instance.matched) continue;
    ++band.matched;
    errors[b].push_back(instance.orientation_error_deg);
    size_t c = 0;
    while (c + 1 < RotationBreakdown::kClassUpperDeg.size() &&
           instance.orientation_error_deg >= RotationBreakdown::kClassUpperDeg[c]) {
      ++c;
    }
    ++breakdown.classes[c];
    if (instance.orientation_error_deg >= 135.0) ++band.flips;
  }
  for (size_t b = 0; b < breakdown.bands.size(); ++b) {
    RotationBreakdown::Band& band = breakdown.bands[b];
    if (!errors[b].empty())
      band.median_orientation_error_deg = core::ComputeErrorStats(errors[b]).median;
    band.rate_5cm5deg = band.instances > 0 ? static_cast<double>(within[b]) / band.instances : 0.0;
  }
  return breakdown;
}

namespace {

nlohmann::json BreakdownToJson(const RotationBreakdown& breakdown) {
  nlohmann::json classes = nlohmann::json::array();
  double low = 0.0;
  for (size_t c = 0; c < breakdown.classes.size(); ++c) {
    classes.push_back({{"low_deg", low},
                       {"high_deg", RotationBreakdown::kClassUpperDeg[c]},
                       {"matched", breakdown.classes[c]}});
    low = RotationBreakdown::kClassUpperDeg[c];
  }
  nlohmann::json bands = nlohmann::json::array();
  for (const RotationBreakdown::Band& band : breakdown.bands) {
    bands.push_back({{"low_deg", band.low_deg},
                     {"high_deg", band.high_deg},
                     {"instances", band.instances},
                     {"matched", band.matched},
                     {"median_orientation_error_deg", band.median_orientation_error_deg},
                     {"rate_5cm5deg", band.rate_5cm5deg},
                     {"flips", band.flips}});
  }
  return {{"error_classes", classes}, {"by_view_elevation", bands}};
}

}  // namespace

nlohmann::json ToJson(const PoseEvalResult& result) {
  nlohmann::json config = {{"obj_ids", result.config.obj_ids},
                           {"min_visib_fract", result.config.min_visib_fract},
                           {"max_translation_m", result.config.max_translation_m},
                           {"max_rotation_deg", result.config.max_rotation_deg},
                           {"add_fraction", result.config.add_fraction},
                           {"projection_2d_px", result.config.projection_2d_px}};
  nlohmann::json objects = nlohmann::json::array();
  for (const ObjectPoseEval& row : result.objects) objects.push_back(RowToJson(row));
  return {{"split_dir", result.split_dir.string()},
          {"protocol", result.protocol},
          {"config", std::move(config)},
          {"objects", std::move(objects)},
          {"overall", RowToJson(result.overall)},
          {"evaluated_instances", result.instances.size()},
          {"unmatched_predictions", result.unmatched_predictions},
          {"mean_time_s", result.mean_time_s},
          {"rotation_breakdown", BreakdownToJson(BreakdownRotations(result))}};
}

std::string ToMarkdown(const PoseEvalResult& result, const std::map<int, std::string>& names) {
  const PoseEvalConfig& config = result.config;
  const std::string pose_title = ShortNumber(config.max_translation_m * kCentimetresPerMetre) +
                                 "cm/" + ShortNumber(config.max_rotation_deg) + "deg";
  const std::string add_title = "ADD(-S) " + ShortNumber(config.add_fraction * 100.0) + "%";
  const std::string proj_title = "2D " + ShortNumber(config.projection_2d_px) + " px";
  std::ostringstream out;
  out << "# Pose evaluation" << (result.protocol.empty() ? "" : ": " + result.protocol) << "\n\n";
  out << "Split `" << result.split_dir.string() << "`: " << result.overall.instances
      << " ground-truth instances evaluated (visib_fract >= " << ShortNumber(config.min_visib_fract)
      << "), " << result.overall.matched << " matched; " << result.unmatched_predictions
      << " predictions matched no evaluated instance.";
  if (result.mean_time_s >= 0.0) {
    out << " Mean time per image: " << Fixed(result.mean_time_s, 3) << " s.";
  }
  out << "\n\n";

  const auto rates_row = [&out](const std::string& name, const ObjectPoseEval& row) {
    out << "| " << name << " | " << row.instances << " | " << Percent(row.rate_5cm5deg) << " | "
        << Percent(row.rate_add) << " | " << Percent(row.rate_proj2d) << " |\n";
  };
  out << "## Acceptance rates (thesis Table 4.1)\n\n";
  out << "| Object | Instances | " << pose_title << " (%) | " << add_title << " (%) | "
      << proj_title << " (%) |\n";
  out << "|---|---:|---:|---:|---:|\n";
  for (const ObjectPoseEval& row : result.objects) rates_row(ObjectName(row.obj_id, names), row);
  rates_row("all", result.overall);

  // Means are over matched instances; with none there is nothing to average.
  const auto errors_row = [&out](const std::string& name, const ObjectPoseEval& row) {
    out << "| " << name << " | " << row.matched << " | "
        << (row.matched > 0 ? Fixed(row.mean_position_error_cm, 2) : "n/a") << " | "
        << (row.matched > 0 ? Fixed(row.mean_orientation_error_deg, 2) : "n/a") << " |\n";
  };
  out << "\n## Mean errors over matched instances (thesis Table 4.2)\n\n";
  out << "| Object | Matched | Position error (cm) | Orientation error (deg) |\n";
  out << "|---|---:|---:|---:|\n";
  for (const ObjectPoseEval& row : result.objects) errors_row(ObjectName(row.obj_id, names), row);
  errors_row("all", result.overall);

  const RotationBreakdown breakdown = BreakdownRotations(result);
  if (result.overall.matched > 0) {
    out << "\n## Where the rotation fails (all objects)\n\n";
    out << "Matched instances by orientation error; flips (135-180 deg: front taken for back, "
           "or upside down) are a failure of their own kind.\n\n";
    out << "| < 5 deg | 5-15 | 15-45 | 45-90 | 90-135 | flips, 135-180 |\n";
    out << "|---:|---:|---:|---:|---:|---:|\n|";
    for (const int count : breakdown.classes) out << " " << count << " |";
    out << "\n\nBy the camera's elevation above the object's x-y plane (true pose):\n\n";
    out << "| Elevation (deg) | Instances | Median orientation error (deg) | " << pose_title
        << " (%) | Flips |\n";
    out << "|---|---:|---:|---:|---:|\n";
    for (const RotationBreakdown::Band& band : breakdown.bands) {
      if (band.instances == 0) continue;
      out << "| " << ShortNumber(band.low_deg) << " to " << ShortNumber(band.high_deg) << " | "
          << band.instances << " | "
          << (band.matched > 0 ? Fixed(band.median_orientation_error_deg, 1) : "n/a") << " | "
          << Percent(band.rate_5cm5deg) << " | " << band.flips << " |\n";
    }
  }

  std::vector<std::string> notes;
  std::vector<std::string> symmetric;
  for (const ObjectPoseEval& row : result.objects) {
    if (row.model_points_source == "box_corners") {
      notes.push_back(ObjectName(row.obj_id, names) + ": no mesh (obj_" +
                      io::BopIdString(row.obj_id) +
                      ".ply) was found, so ADD(-S) and the 2D projection use the 8 corners of "
                      "the models_info.json 3D box, a coarse stand-in for the model's points.");
    }
    if (row.add_metric == "ADD-S") symmetric.push_back(ObjectName(row.obj_id, names));
  }
  if (!symmetric.empty()) {
    std::string list;
    for (const std::string& name : symmetric) list += (list.empty() ? "" : ", ") + name;
    notes.push_back("ADD-S (symmetric objects): " + list + "; ADD for the others.");
  }
  if (!notes.empty()) {
    out << "\nNotes:\n\n";
    for (const std::string& note : notes) out << "- " << note << "\n";
  }
  return out.str();
}

void WritePoseEvalReport(const fs::path& out_dir, const PoseEvalResult& result,
                         const std::map<int, std::string>& names) {
  std::error_code error;
  fs::create_directories(out_dir, error);
  GRASPOSE_CHECK_RUNTIME(!error, "cannot create the report folder " << core::Quote(out_dir.string())
                                                                    << ": " << error.message());
  io::WriteJsonFile(out_dir / "eval.json", ToJson(result));
  io::WriteFileAtomically(out_dir / "eval.md", ToMarkdown(result, names));
  std::string csv =
      "scene_id,im_id,obj_id,gt_index,matched,score,position_error_m,orientation_error_deg,"
      "add_error_m,proj2d_px,ok_5cm5deg,ok_add,ok_proj2d,view_elevation_deg\n";
  for (const InstancePoseEval& i : result.instances) {
    csv += std::to_string(i.scene_id) + "," + std::to_string(i.im_id) + "," +
           std::to_string(i.obj_id) + "," + std::to_string(i.gt_index) + "," +
           (i.matched ? "1" : "0") + "," + CsvNumber(i.score) + "," +
           CsvNumber(i.position_error_m) + "," + CsvNumber(i.orientation_error_deg) + "," +
           CsvNumber(i.add_error_m) + "," + CsvNumber(i.proj2d_px) + "," +
           (i.ok_5cm5deg ? "1" : "0") + "," + (i.ok_add ? "1" : "0") + "," +
           (i.ok_proj2d ? "1" : "0") + "," + CsvNumber(i.view_elevation_deg) + "\n";
  }
  io::WriteFileAtomically(out_dir / "instances.csv", csv);
}

}  // namespace graspose::rigid
