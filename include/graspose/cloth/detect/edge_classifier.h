// Classifying a depth frame's edges as physical (the hem) or fold, with a trained edge model
// (thesis 4.2.4.4): depth band, Canny edges V_d, the local detector on patches around V_d, the
// global detector on the window, and the fusion Y = beta * Y_local + (1 - beta) * Y_global
// (eq. 4.6). A pixel is physical when Y >= 0.5. Runs on the simulator's frames and on real
// 16-bit depth images alike.
//
// Model folder (written by `graspose cloth train`):
//   edge_model.json  {"format": "graspose_cloth_edge_model_v1", "edges": DepthEdgeConfig,
//                     "input": EdgeInputConfig, "global_net": GlobalEdgeNetConfig}
//   local/           learn/checkpoint.h model folder, manifest model "cloth_local_edges"
//   global/          model folder, manifest model "cloth_global_edges"
//
// Speed: the local detector costs ~33 MFLOP a patch and a frame has 1,000-4,000 edge pixels,
// so at most `max_local_patches` are classified (one per cell of a grid whose cell grows until
// the count fits) and every other edge pixel takes its cell's result. The accuracy this costs
// is measured in docs/BENCHMARKS.md ("Cloth edges").
#pragma once

#include <cstdint>
#include <filesystem>
#include <nlohmann/json_fwd.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "graspose/camera/pinhole_camera.h"
#include "graspose/cloth/detect/edge_input.h"
#include "graspose/cloth/detect/edge_networks.h"
#include "graspose/cloth/edges/depth_edges.h"

namespace graspose::cloth {

/// What a model folder stores besides its weights.
struct EdgeModelConfig {
  DepthEdgeConfig edges;
  EdgeInputConfig input;
  GlobalEdgeNetConfig global_net;

  void ValidateOrThrow() const;
};

/// Names every field for the config archives (io/config_archive.h).
template <typename Archive>
void Serialize(Archive& archive, EdgeModelConfig& config);

/// Manifest model names of the two detectors' folders.
inline constexpr const char* kLocalEdgeModelName = "cloth_local_edges";
inline constexpr const char* kGlobalEdgeModelName = "cloth_global_edges";
inline constexpr const char* kEdgeModelFile = "edge_model.json";

/// How a frame is classified.
struct EdgeClassifyOptions {
  /// Weight of the local detector in the fusion, in [0, 1]. Thesis: 0.6. 1 = local only,
  /// 0 = global only.
  double beta = 0.6;
  /// Most edge pixels the local detector classifies per frame (the others take the result of
  /// the nearest classified one in their grid cell), in [1, 100000]. Default 256: 109 ms a frame on
  /// 2 cores against 325 ms for every pixel, for 0.3 points of accuracy (docs/BENCHMARKS.md).
  int max_local_patches = 256;
  /// Patches per forward pass, in [1, 8192].
  int batch_size = 512;

  /// Throws std::invalid_argument naming the field and value when one is out of range.
  void ValidateOrThrow() const;
};

/// A classified frame.
struct ClassifiedEdges {
  /// The inputs (band, V_d, the detectors' images).
  EdgeFrame frame;
  /// Per V_d pixel (frame.edges.pixels order): the local, global and fused probability of
  /// being physical, and the decision (fused >= 0.5).
  std::vector<float> local;
  std::vector<float> global;
  std::vector<float> fused;
  std::vector<uint8_t> physical;
  /// Edge pixels the local detector ran on.
  int local_patches = 0;
  /// Seconds: edges (band + Canny), inputs, local detector, global detector.
  double edges_s = 0.0;
  double input_s = 0.0;
  double local_s = 0.0;
  double global_s = 0.0;

  int PhysicalCount() const;
};

/// The decisions of a fusion weight `beta` from the stored probabilities (no network runs).
std::vector<uint8_t> FuseEdges(const ClassifiedEdges& classified, double beta);

/// The indices of V_d the local detector runs on when at most `max_patches` may (all when they
/// fit), and for every V_d pixel the position in that list of the one whose result it takes.
struct LocalSampling {
  std::vector<int> samples;
  std::vector<int> source;
};
LocalSampling SampleEdgePixels(const std::vector<cv::Point>& pixels, int max_patches);

/// A trained model.
class EdgeClassifier {
 public:
  /// Loads a model folder. Throws std::runtime_error naming the folder or file when it is
  /// missing, was written by another version, or a detector's folder holds another network
  /// ("... global holds "ape_rotation", not the cloth global edge detector").
  static EdgeClassifier Load(const std::filesystem::path& dir);
  /// A model from its parts (training).
  EdgeClassifier(EdgeModelConfig config, LocalEdgeNet local, GlobalEdgeNet global);

  /// Classifies the edges of `depth` (CV_16UC1 mm as a Kinect writes it, or CV_32FC1 m)
  /// filmed by `intrinsics` with the holding gripper at depth `z_ee_m`. Throws
  /// std::invalid_argument naming the problem: a depth image whose size differs from the
  /// intrinsics, 8-bit or colour input, NaN or zero-only depth, an empty band, no edges.
  ClassifiedEdges Classify(const cv::Mat& depth, const camera::Intrinsics& intrinsics,
                           double z_ee_m, const EdgeClassifyOptions& options) const;
  /// Classifies a prepared frame (PrepareEdgeFrame with this model's input config).
  ClassifiedEdges Classify(EdgeFrame frame, const EdgeClassifyOptions& options) const;

  const EdgeModelConfig& config() const { return config_; }
  LocalEdgeNet local() const { return local_; }
  GlobalEdgeNet global() const { return global_; }

 private:
  EdgeModelConfig config_;
  LocalEdgeNet local_{nullptr};
  GlobalEdgeNet global_{nullptr};
};

/// Writes edge_model.json into a model folder (atomically).
void WriteEdgeModelFile(const std::filesystem::path& dir, const EdgeModelConfig& config);

/// The overlay of a classified frame: the band's depth in grey (near bright), physical edges
/// green, fold edges red. CV_8UC3, the size of `depth_m` (the frame's depth, CV_32FC1 m).
cv::Mat DrawEdgeOverlay(const ClassifiedEdges& classified, const cv::Mat& depth_m);

/// The classified edge pixels as JSON: {"pixels": [[u, v], ...], "physical": [0/1, ...],
/// "probability": [...], "points_C": [[x, y, z] or null, ...] (m, camera frame: the pixel's
/// depth, else the median of the band's readings within 2 px), counts and timings}.
nlohmann::json EdgesToJson(const ClassifiedEdges& classified, const camera::Intrinsics& intrinsics,
                           const cv::Mat& depth_m);

/// The holding gripper's depth when it is not known (a real image): the nearest depth mode
/// that holds at least 2% of the readings (2 cm bins, 0.2-5 m), refined to the median of the
/// readings within 5 cm of it. A hung cloth is the nearest large surface facing the camera.
/// Throws std::invalid_argument when the image holds no such mode.
double EstimateClothDepth(const cv::Mat& depth_m);

}  // namespace graspose::cloth
