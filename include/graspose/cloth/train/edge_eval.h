// Scoring an edge model on cloth datasets (`graspose cloth eval`, thesis Table 4.5): the share
// of V_d pixels classified right, by the local detector alone (beta = 1), the global detector
// alone (beta = 0) and both fused (the model's beta), against the colour labels (what a user
// has) and the simulator's exact labels (the truth), per dataset. It also says where the
// errors come from: label noise (colour vs exact labels), and edges against another layer of
// cloth versus edges against the background (thesis Fig. 4.16).
#pragma once

#include <filesystem>
#include <nlohmann/json_fwd.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "graspose/cloth/detect/edge_classifier.h"
#include "graspose/core/progress.h"

namespace graspose::cloth {

/// Scores of one classifier variant on one dataset.
struct EdgeScores {
  double colour = 0.0;  ///< accuracy against the colour labels
  double exact = 0.0;   ///< against the exact labels
  /// Against the exact labels, on edges with background beside them (silhouettes) and on
  /// edges with cloth on both sides (another layer close behind or in front: Fig. 4.16).
  double exact_silhouette = 0.0;
  double exact_layered = 0.0;
};

/// One dataset's result.
struct EdgeDatasetEval {
  std::string dataset;  ///< folder
  std::string cloth;
  int frames = 0;
  int64_t edge_pixels = 0;
  /// Share of V_d pixels whose colour label agrees with the exact one (the label noise).
  double label_agreement = 0.0;
  /// Share of V_d pixels on silhouettes (the rest are layered).
  double silhouette_share = 0.0;
  EdgeScores local, global, fused;
  /// The fused classifier with every edge pixel through the local detector (no sampling): the
  /// accuracy the speed-up costs. Absent (negative) unless asked for.
  double fused_unsampled_exact = -1.0;
  /// Mean seconds per frame, band filter to classified edges.
  double seconds_per_frame = 0.0;
  /// A few frames side by side (EdgeEvalOptions::examples), each cropped to the cloth: the
  /// classified edges over the depth (physical green, fold red), then the same edges marked
  /// right (white) or wrong (magenta) against the exact labels. CV_8UC3; empty if none.
  cv::Mat examples;
};

struct EdgeEvalOptions {
  EdgeClassifyOptions classify;
  /// Also run the unsampled local detector (slow: every edge pixel).
  bool unsampled = false;
  /// Frames per dataset scored, 0 = all (spread evenly).
  int max_frames = 0;
  /// Frames per dataset drawn into EdgeDatasetEval::examples (spread evenly), >= 0.
  int examples = 4;
  int threads = 0;
};

/// Scores `model` on each dataset. Throws as ReadClothDataset and LoadEdgeSamples.
std::vector<EdgeDatasetEval> EvaluateEdgeModel(const EdgeClassifier& model,
                                               const std::vector<std::filesystem::path>& datasets,
                                               const EdgeEvalOptions& options,
                                               const core::ProgressOptions& progress);

nlohmann::json ToJson(const EdgeDatasetEval& eval);

/// The datasets' example strips stacked, each row labelled with its cloth. Empty if none.
cv::Mat EdgeExamplesImage(const std::vector<EdgeDatasetEval>& evals);

/// Table 4.5 beside the thesis's numbers, as Markdown: cloth, local, global + local (exact and
/// colour labels), the thesis's local and global + local where the cloth is one of A-D.
std::string EdgeEvalTable(const std::vector<EdgeDatasetEval>& evals);

}  // namespace graspose::cloth
