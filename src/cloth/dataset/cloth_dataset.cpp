#include "graspose/cloth/dataset/cloth_dataset.h"

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/core/log.h"
#include "graspose/core/math.h"
#include "graspose/core/process.h"
#include "graspose/core/random.h"
#include "graspose/io/camera_file.h"
#include "graspose/io/config_archive.h"
#include "graspose/io/image_io.h"
#include "graspose/io/json_config.h"
#include "graspose/io/pose_json.h"
#include "graspose/io/run_folder.h"

namespace graspose::cloth {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr const char* kFormat = "graspose_cloth_dataset_v1";
constexpr const char* kDatasetFile = "cloth_dataset.json";
constexpr const char* kConfigFile = "cloth_dataset_config.json";
constexpr uint64_t kRoundStream = 0x726f756e64;
constexpr uint64_t kSensorStream = 0x73656e736f72;

std::string FrameName(int id, const char* suffix) {
  char text[32];
  std::snprintf(text, sizeof(text), "%06d_%s.png", id, suffix);
  return text;
}

json PointsJson(const Eigen::Matrix3Xd& points) {
  json out = json::array();
  for (Eigen::Index k = 0; k < points.cols(); ++k) {
    out.push_back({points(0, k), points(1, k), points(2, k)});
  }
  return out;
}

// The label image: 0 background, 1 fold edge, 2 physical edge.
cv::Mat LabelImage(const cv::Mat& edges, const cv::Mat& physical) {
  cv::Mat labels(edges.size(), CV_8UC1, cv::Scalar(kLabelBackground));
  labels.setTo(kLabelFold, edges);
  labels.setTo(kLabelPhysical, physical);
  return labels;
}

}  // namespace

// ----- configs of the rooms below, for the run folder -----

template <typename Archive>
void Serialize(Archive& a, DepthSensorConfig& c) {
  a.Field("noise_base_m", c.noise_base_m);
  a.Field("noise_quadratic_per_m", c.noise_quadratic_per_m);
  a.Field("min_range_m", c.min_range_m);
  a.Field("max_range_m", c.max_range_m);
  a.Field("edge_jump_m", c.edge_jump_m);
  a.Field("edge_missing_probability", c.edge_missing_probability);
  a.Field("edge_flying_probability", c.edge_flying_probability);
}
template <typename Archive>
void Serialize(Archive& a, HemColourConfig& c) {
  a.Field("hue_tolerance_deg", c.hue_tolerance_deg);
  a.Field("min_saturation", c.min_saturation);
  a.Field("min_value", c.min_value);
  a.Field("label_radius_px", c.label_radius_px);
}
template <typename Archive>
void Serialize(Archive& a, ExactHemConfig& c) {
  a.Field("depth_tolerance_m", c.depth_tolerance_m);
  a.Field("thick_px", c.thick_px);
  a.Field("samples_per_px", c.samples_per_px);
}
GRASPOSE_INSTANTIATE_SERIALIZE(DepthSensorConfig);
GRASPOSE_INSTANTIATE_SERIALIZE(HemColourConfig);
GRASPOSE_INSTANTIATE_SERIALIZE(ExactHemConfig);
template <typename Archive>
void Serialize(Archive& a, ClothDatasetConfig& c) {
  a.Object("world", c.world);
  a.Field("rounds", c.rounds);
  a.Field("frames_per_turn", c.frames_per_turn);
  a.Field("settle_s", c.settle_s);
  a.Field("initial_settle_s", c.initial_settle_s);
  a.Field("seed", c.seed);
  a.Object("sensor", c.sensor);
  a.Object("edges", c.edges);
  a.Object("hem", c.hem);
  a.Object("exact", c.exact);
}
GRASPOSE_INSTANTIATE_SERIALIZE(ClothDatasetConfig);

// ----- built-in cloths -----

std::vector<std::string> BuiltinClothNames() { return {"training", "A", "B", "C", "D"}; }

ClothSpec BuiltinCloth(const std::string& name) {
  ClothSpec spec;
  spec.name = name;
  if (name == "training") return spec;
  if (name == "A") {  // like the training cloth, in red checks
    spec.width_m = 0.45;
    spec.base_rgb = {0.7, 0.15, 0.12};
    spec.pattern = "checker";
  } else if (name == "B") {  // smaller, light and elastic: it curls and hides its edges
    spec.width_m = 0.30;
    spec.height_m = 0.30;
    spec.mass_kg = 0.03;
    spec.stretch_timeconst_s = 0.012;
    spec.damping = 0.0008;
    spec.bending_length_m = 0.025;
    spec.base_rgb = {0.85, 0.75, 0.2};
    spec.pattern = "stripes";
  } else if (name == "C") {  // larger, rectangular
    spec.width_m = 0.60;
    spec.height_m = 0.42;
    spec.mass_kg = 0.12;
    spec.bending_length_m = 0.045;
    spec.base_rgb = {0.45, 0.45, 0.47};
  } else if (name == "D") {  // short and square
    spec.width_m = 0.27;
    spec.height_m = 0.27;
    spec.mass_kg = 0.04;
    spec.bending_length_m = 0.035;
    spec.base_rgb = {0.45, 0.2, 0.55};
    spec.pattern = "checker";
  } else {
    std::string names;
    for (const std::string& known : BuiltinClothNames()) {
      names += (names.empty() ? "" : ", ") + core::Quote(known);
    }
    GRASPOSE_THROW_ARG("cloth " << core::Quote(name) << " is not built in; expected one of "
                                << names);
  }
  return spec;
}

void ClothDatasetConfig::ValidateOrThrow() const {
  world.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(rounds >= 1 && rounds <= 10000,
                     "ClothDatasetConfig: rounds (" << rounds << ") must be in [1, 10000]");
  GRASPOSE_CHECK_ARG(
      frames_per_turn >= 1 && frames_per_turn <= 360,
      "ClothDatasetConfig: frames_per_turn (" << frames_per_turn << ") must be in [1, 360]");
  GRASPOSE_CHECK_ARG(
      settle_s >= 0.0 && settle_s <= 10.0 && initial_settle_s >= 0.0 && initial_settle_s <= 10.0,
      "ClothDatasetConfig: settle_s and initial_settle_s must be in [0, 10]");
  GRASPOSE_CHECK_ARG(seed >= 0, "ClothDatasetConfig: seed (" << seed << ") must be >= 0");
  sensor.ValidateOrThrow();
  edges.ValidateOrThrow();
  hem.ValidateOrThrow();
}

json ToJson(const ClothDatasetSummary& s) {
  return {{"out_dir", s.out_dir.string()},        {"frames", s.frames},
          {"frames_this_run", s.frames_this_run}, {"rounds", s.rounds},
          {"corner_regrasps", s.corner_regrasps}, {"near_corner_regrasps", s.near_corner_regrasps},
          {"mean_label_iou", s.mean_label_iou},   {"skipped_frames", s.skipped_frames},
          {"interrupted", s.interrupted},         {"elapsed_s", s.elapsed_s}};
}

// ----- filming -----

ClothObservation ObserveCloth(ClothWorld& world, const DepthSensorConfig& sensor,
                              const DepthEdgeConfig& edge_config, const HemColourConfig& hem,
                              const ExactHemConfig& exact, uint64_t sensor_seed) {
  ClothObservation look;
  look.frame = world.Render();
  look.depth_mm = SimulateDepthSensor(look.frame.depth_m, sensor, sensor_seed);
  look.X_CG = world.X_WC().inverse() * world.X_WG(Gripper::kHolder);
  const std::vector<int> loop = world.BorderLoop();
  const Eigen::Matrix3Xd all = world.ParticlePositions();
  look.border_W.resize(3, static_cast<Eigen::Index>(loop.size()));
  for (size_t i = 0; i < loop.size(); ++i)
    look.border_W.col(static_cast<Eigen::Index>(i)) = all.col(loop[i]);
  try {
    look.edges = ExtractDepthEdges(look.depth_mm, look.X_CG.translation().z(), edge_config);
  } catch (const std::invalid_argument& error) {
    look.edges_error = error.what();
    return look;
  }
  const cv::Mat hem_mask = SegmentHemColour(look.frame.rgb, world.config().cloth.hem_rgb, hem);
  const cv::Mat physical = LabelEdgesNear(look.edges->edges, hem_mask, hem.label_radius_px);
  const cv::Mat exact_hem =
      ExactHemMask(look.border_W, world.camera(), world.X_WC(), look.frame.depth_m, exact);
  const cv::Mat exact_physical = look.edges->edges & exact_hem;
  look.agreement = CompareLabels(physical, exact_physical);
  look.colour_labels = LabelImage(look.edges->edges, physical);
  look.exact_labels = LabelImage(look.edges->edges, exact_physical);
  return look;
}

ClothDatasetSummary GenerateClothDataset(const ClothDatasetConfig& config, const fs::path& out_dir,
                                         const core::ProgressOptions& progress) {
  const auto start = std::chrono::steady_clock::now();
  config.ValidateOrThrow();
  io::RunFolderOptions run;
  run.config_file = kConfigFile;
  run.what = "a cloth dataset";
  run.resolve = [](const json& stored, const std::string& source) {
    return io::WriteConfig(io::ReadConfig<ClothDatasetConfig>(stored, source));
  };
  const bool resumed = io::OpenRunFolder(out_dir, io::WriteConfig(config), run);
  const fs::path dataset_path = out_dir / kDatasetFile;
  json dataset;
  if (resumed && fs::exists(dataset_path)) {
    dataset = io::ReadJsonFile(dataset_path, "cloth dataset");
  } else {
    dataset = {{"format", kFormat},
               {"config", io::WriteConfig(config)},
               {"frames", json::array()},
               {"rounds", json::array()}};
  }

  ClothDatasetSummary summary;
  summary.out_dir = out_dir;
  const int done_rounds = static_cast<int>(dataset["rounds"].size());
  core::ProgressBar bar("filming " + config.world.cloth.name,
                        static_cast<int64_t>(config.rounds) * config.frames_per_turn, progress);
  bar.Set(static_cast<int64_t>(done_rounds) * config.frames_per_turn);
  for (int round = done_rounds; round < config.rounds; ++round) {
    if (core::InterruptRequested()) {
      summary.interrupted = true;
      break;
    }
    // Each round is a function of (seed, round) alone, so a resumed run films what one would.
    ClothWorld world(config.world);
    const uint64_t round_seed =
        core::Rng(static_cast<uint64_t>(config.seed)).Fork(kRoundStream).Fork(round).engine()();
    const InitialState initial = MakeInitialState(world, round_seed, config.initial_settle_s);
    if (round == done_rounds) {
      dataset["camera"] = {{"width", world.camera().intrinsics().width_px},
                           {"height", world.camera().intrinsics().height_px},
                           {"fx", world.camera().intrinsics().fx},
                           {"fy", world.camera().intrinsics().fy},
                           {"cx", world.camera().intrinsics().cx},
                           {"cy", world.camera().intrinsics().cy}};
      dataset["X_WC"] = io::PoseToJson(world.X_WC());
    }
    json frames = json::array();
    double iou_sum = 0.0;
    int iou_count = 0;
    const geometry::RigidTransform X_CW = world.X_WC().inverse();
    for (int k = 0; k < config.frames_per_turn; ++k) {
      const double angle_deg = 360.0 * k / config.frames_per_turn;
      if (k > 0) {
        world.TurnGripper(Gripper::kHolder, core::Radians(360.0 / config.frames_per_turn));
        world.Settle(config.settle_s);
      }
      const int id = static_cast<int>(dataset["frames"].size() + frames.size());
      const uint64_t sensor_seed = core::Rng(static_cast<uint64_t>(config.seed))
                                       .Fork(kSensorStream)
                                       .Fork(static_cast<uint64_t>(round * 1000 + k))
                                       .engine()();
      const ClothObservation look =
          ObserveCloth(world, config.sensor, config.edges, config.hem, config.exact, sensor_seed);
      if (!look.edges) {
        GRASPOSE_LOG(kWarning) << "cloth dataset: round " << round << " frame " << k
                               << " skipped: " << look.edges_error;
        ++summary.skipped_frames;
        bar.Advance(1);
        continue;
      }
      const LabelAgreement& agreement = look.agreement;
      iou_sum += agreement.iou;
      ++iou_count;
      const Eigen::Matrix3Xd& border = look.border_W;
      const Eigen::Matrix3Xd all = world.ParticlePositions();
      const geometry::RigidTransform& X_CG = look.X_CG;
      const DepthEdges& edges = *look.edges;
      const fs::path frames_dir = out_dir / "frames";
      io::WriteImage(frames_dir / FrameName(id, "depth"), look.depth_mm);
      io::WriteImage(frames_dir / FrameName(id, "rgb"), look.frame.rgb);
      io::WriteImage(frames_dir / FrameName(id, "labels"), look.colour_labels);
      io::WriteImage(frames_dir / FrameName(id, "exact"), look.exact_labels);
      Eigen::Matrix3Xd border_C = border;
      for (Eigen::Index i = 0; i < border.cols(); ++i)
        border_C.col(i) = X_CW * Eigen::Vector3d(border.col(i));
      Eigen::Matrix3Xd corners_C(3, 4);
      const std::array<int, 4> corners = world.CornerIndices();
      for (int c = 0; c < 4; ++c) corners_C.col(c) = X_CW * Eigen::Vector3d(all.col(corners[c]));
      frames.push_back({{"id", id},
                        {"round", round},
                        {"angle_deg", angle_deg},
                        {"z_ee_m", X_CG.translation().z()},
                        {"X_CG", io::PoseToJson(X_CG)},
                        {"border_C", PointsJson(border_C)},
                        {"corners_C", PointsJson(corners_C)},
                        {"edge_pixels", static_cast<int>(edges.pixels.size())},
                        {"physical_pixels", agreement.first},
                        {"label_iou", agreement.iou}});
      summary.frames_this_run += 1;
      bar.Advance(1);
    }
    for (json& frame : frames) dataset["frames"].push_back(std::move(frame));
    dataset["rounds"].push_back({{"round", round},
                                 {"first_particle", initial.first_particle},
                                 {"regrasped_particle", initial.regrasped_particle},
                                 {"is_corner", initial.is_corner},
                                 {"near_corner", initial.near_corner},
                                 {"mean_label_iou", iou_count > 0 ? iou_sum / iou_count : 0.0},
                                 {"simulated_s", world.time_s()},
                                 {"warnings", world.warning_count()}});
    io::WriteJsonFile(dataset_path, dataset);
  }
  bar.Finish();
  summary.frames = static_cast<int>(dataset["frames"].size());
  summary.rounds = static_cast<int>(dataset["rounds"].size());
  double iou = 0.0;
  for (const json& frame : dataset["frames"]) iou += frame.at("label_iou").get<double>();
  summary.mean_label_iou = summary.frames > 0 ? iou / summary.frames : 0.0;
  for (const json& r : dataset["rounds"]) {
    summary.corner_regrasps += r.at("is_corner").get<bool>() ? 1 : 0;
    summary.near_corner_regrasps += r.at("near_corner").get<bool>() ? 1 : 0;
  }
  summary.elapsed_s = core::SecondsSince(start);
  return summary;
}

ClothDatasetIndex ReadClothDataset(const fs::path& dir) {
  const fs::path file = dir / kDatasetFile;
  GRASPOSE_CHECK_RUNTIME(fs::is_regular_file(file),
                         "cloth dataset " << core::Quote(dir.string()) << ": " << kDatasetFile
                                          << " is missing (film one with graspose cloth "
                                             "generate)");
  const json dataset = io::ReadJsonFile(file, "cloth dataset");
  GRASPOSE_CHECK_RUNTIME(
      dataset.is_object() && dataset.value("format", "") == kFormat,
      "cloth dataset " << core::Quote(file.string()) << " is not a " << kFormat << " file");
  ClothDatasetIndex index;
  index.dir = dir;
  std::string field = "camera";
  try {
    const json& camera = dataset.at("camera");
    index.intrinsics.width_px = camera.at("width").get<int>();
    index.intrinsics.height_px = camera.at("height").get<int>();
    index.intrinsics.fx = camera.at("fx").get<double>();
    index.intrinsics.fy = camera.at("fy").get<double>();
    index.intrinsics.cx = camera.at("cx").get<double>();
    index.intrinsics.cy = camera.at("cy").get<double>();
    index.intrinsics.ValidateOrThrow();
    field = "config.world.cloth.name";
    index.cloth = dataset.at("config").at("world").at("cloth").at("name").get<std::string>();
    field = "rounds";
    index.rounds = static_cast<int>(dataset.at("rounds").size());
    const json& frames = dataset.at("frames");
    for (size_t i = 0; i < frames.size(); ++i) {
      field = "frames[" + std::to_string(i) + "]";
      ClothDatasetFrame frame;
      frame.id = frames[i].at("id").get<int>();
      frame.round = frames[i].at("round").get<int>();
      frame.angle_deg = frames[i].at("angle_deg").get<double>();
      frame.z_ee_m = frames[i].at("z_ee_m").get<double>();
      frame.depth = dir / "frames" / FrameName(frame.id, "depth");
      frame.labels = dir / "frames" / FrameName(frame.id, "labels");
      frame.exact = dir / "frames" / FrameName(frame.id, "exact");
      index.frames.push_back(std::move(frame));
    }
  } catch (const std::exception& error) {
    GRASPOSE_THROW_RUNTIME("cloth dataset " << core::Quote(file.string()) << ": field " << field
                                            << " is missing or malformed (" << error.what() << ")");
  }
  GRASPOSE_CHECK_RUNTIME(!index.frames.empty(),
                         "cloth dataset " << core::Quote(dir.string()) << " has no frames");
  return index;
}

}  // namespace graspose::cloth
