// Cloth datasets, filmed as the thesis films them (3.3.2, 4.2.4): the held cloth turns about
// the vertical axis while the camera captures; after a full turn its shape changes (a new
// initial state: grasp a random point, regrasp the lowest) and it turns again.
//
// A dataset folder (one cloth):
//   cloth_dataset.json        {"format": "graspose_cloth_dataset_v1", "config": {...},
//                              "camera": intrinsics, "X_WC": pose, "frames": [...]}
//   frames/NNNNNN_depth.png   16-bit depth (mm) as the sensor model gives it (depth_sensor.h)
//   frames/NNNNNN_rgb.png     colour, for labels only
//   frames/NNNNNN_labels.png  8-bit: 0 background, 1 fold edge, 2 physical edge (colour
//                             labels: the painted hem), as the networks are trained
//   frames/NNNNNN_exact.png   the same from the simulator's exact border (for evaluation)
// Each frames[] entry: {"id", "round", "angle_deg", "z_ee_m" (the holder's depth in C),
// "X_CG" (the holder in C), "border_C" (the border loop, 3 x N, m), "corners_C" (4 x 3),
// "edge_pixels", "label_iou" (colour vs exact physical labels on V_d)}.
// Frames are written atomically and the JSON after every round, so an interrupted run resumes
// from its last whole round and gives the same files as one run.
#pragma once

#include <cstdint>
#include <filesystem>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>
#include <vector>

#include "graspose/camera/pinhole_camera.h"
#include "graspose/cloth/edges/depth_edges.h"
#include "graspose/cloth/labels/hem_labels.h"
#include "graspose/cloth/world/cloth_world.h"
#include "graspose/cloth/world/depth_sensor.h"
#include "graspose/core/progress.h"

namespace graspose::cloth {

/// The cloths of thesis 4.2.6 in simulation: "training" (painted, 42 x 42 cm), and the unseen
/// A (like the training cloth, its own texture), B (smaller and curling), C (larger,
/// rectangular) and D (short and square).
std::vector<std::string> BuiltinClothNames();
/// The spec of a built-in cloth. Throws std::invalid_argument listing the names otherwise.
ClothSpec BuiltinCloth(const std::string& name);

/// How a dataset is filmed.
struct ClothDatasetConfig {
  /// The world (its cloth is the one filmed).
  ClothWorldConfig world;
  /// Shape changes (rounds) and frames per full turn, each in [1, 10000] and [1, 360].
  int rounds = 4;
  int frames_per_turn = 24;
  /// Seconds to let the cloth settle after each turn step, in [0, 10], and after a regrasp.
  double settle_s = 0.3;
  double initial_settle_s = 3.0;
  /// Seed of every draw (grasp points, sensor noise), >= 0.
  int64_t seed = 1;
  /// The sensor, the edges and the labels.
  DepthSensorConfig sensor;
  DepthEdgeConfig edges;
  HemColourConfig hem;
  ExactHemConfig exact;

  /// Throws std::invalid_argument naming the field and value when one is out of range.
  void ValidateOrThrow() const;
};

/// Names every field for the config archives (io/config_archive.h).
template <typename Archive>
void Serialize(Archive& archive, ClothDatasetConfig& config);

/// The rooms' configs in the config archives (defined with the dataset's).
template <typename Archive>
void Serialize(Archive& archive, DepthSensorConfig& config);
template <typename Archive>
void Serialize(Archive& archive, HemColourConfig& config);
template <typename Archive>
void Serialize(Archive& archive, ExactHemConfig& config);

/// What a run did.
struct ClothDatasetSummary {
  std::filesystem::path out_dir;
  int frames = 0;           ///< frames in the dataset
  int frames_this_run = 0;  ///< written by this run
  int rounds = 0;
  /// Rounds whose regrasped point was a corner (thesis 4.2.1), and within one particle of one.
  int corner_regrasps = 0;
  int near_corner_regrasps = 0;
  /// Colour vs exact physical labels on V_d: mean IoU over the frames.
  double mean_label_iou = 0.0;
  /// Frames whose view had no edges or no cloth in the band (counted, not written).
  int skipped_frames = 0;
  bool interrupted = false;
  double elapsed_s = 0.0;
};
nlohmann::json ToJson(const ClothDatasetSummary& summary);

/// Films the dataset into `out_dir` (a run folder: a rerun with the same config resumes).
/// Throws std::invalid_argument for a bad config or a folder holding another run.
ClothDatasetSummary GenerateClothDataset(const ClothDatasetConfig& config,
                                         const std::filesystem::path& out_dir,
                                         const core::ProgressOptions& progress);

/// One frame of a dataset folder, as its JSON lists it.
struct ClothDatasetFrame {
  int id = 0;
  int round = 0;
  double angle_deg = 0.0;
  /// The holding gripper's depth in the camera (m).
  double z_ee_m = 0.0;
  /// frames/NNNNNN_{depth,labels,exact}.png.
  std::filesystem::path depth, labels, exact;
};

/// A dataset folder's index.
struct ClothDatasetIndex {
  std::filesystem::path dir;
  /// The filmed cloth's name.
  std::string cloth;
  camera::Intrinsics intrinsics;
  std::vector<ClothDatasetFrame> frames;
  /// Rounds filmed.
  int rounds = 0;
};

/// Reads `dir`/cloth_dataset.json. Throws std::runtime_error naming the folder when it is not a
/// cloth dataset (no such file, another format, no frames), and naming the field when one is
/// malformed.
ClothDatasetIndex ReadClothDataset(const std::filesystem::path& dir);

/// One look at the cloth world, as the datasets film it and the unfolding episodes see it.
struct ClothObservation {
  /// The exact render (colour for labels only, exact depth, the cloth's mask).
  ClothFrame frame;
  /// The sensor's reading (CV_16UC1, mm) and the holding gripper in C.
  cv::Mat depth_mm;
  geometry::RigidTransform X_CG;
  /// The band and edges V_d of the reading; empty when the view has none (`edges_error` says
  /// why: no cloth in the band, no edges).
  std::optional<DepthEdges> edges;
  std::string edges_error;
  /// Label images of V_d (0 background, 1 fold, 2 physical): from the painted hem's colour and
  /// from the simulator's border; empty without edges. Their agreement on physical pixels.
  cv::Mat colour_labels;
  cv::Mat exact_labels;
  LabelAgreement agreement;
  /// The border loop (ClothWorld::BorderLoop order) in W.
  Eigen::Matrix3Xd border_W;
};

/// Renders, reads the sensor (noise drawn from `sensor_seed`), finds the edges and labels them.
ClothObservation ObserveCloth(ClothWorld& world, const DepthSensorConfig& sensor,
                              const DepthEdgeConfig& edges, const HemColourConfig& hem,
                              const ExactHemConfig& exact, uint64_t sensor_seed);

/// Label values in NNNNNN_labels.png.
inline constexpr uint8_t kLabelBackground = 0;
inline constexpr uint8_t kLabelFold = 1;
inline constexpr uint8_t kLabelPhysical = 2;

}  // namespace graspose::cloth
