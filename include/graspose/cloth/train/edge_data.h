// Labelled edge frames from cloth datasets, shared by training and evaluation: each frame's
// depth through the model's edges and inputs (edge_input.h), with the colour and exact label of
// every V_d pixel.
#pragma once

#include <torch/types.h>

#include <cstdint>
#include <vector>

#include "graspose/cloth/dataset/cloth_dataset.h"
#include "graspose/cloth/detect/edge_classifier.h"
#include "graspose/cloth/detect/edge_input.h"
#include "graspose/core/progress.h"

namespace graspose::cloth {

/// A frame with labels per V_d pixel: kLabelFold, kLabelPhysical, or kLabelBackground where the
/// dataset's label image has no edge there (a model whose edge settings differ from the
/// dataset's; such pixels are neither trained on nor scored).
struct EdgeSample {
  EdgeFrame frame;
  std::vector<uint8_t> colour;
  std::vector<uint8_t> exact;
  /// The dataset and frame it came from.
  int dataset = 0;
  int frame_id = 0;
  int round = 0;
};

/// Reads and prepares `frames` of `index` (in that order) with `threads` threads (0 = one per
/// core). Frames whose depth has no edges for the model's settings are dropped with a warning.
/// Throws std::runtime_error naming a file that cannot be read.
std::vector<EdgeSample> LoadEdgeSamples(const ClothDatasetIndex& index,
                                        const std::vector<ClothDatasetFrame>& frames,
                                        int dataset_number, const EdgeModelConfig& model,
                                        int threads, const core::ProgressOptions& progress);

/// The global detector's targets of a sample from the labels `labels` (colour or exact):
/// [3, H, W] float32 0/1 (physical, fold, background), in the sample's window.
torch::Tensor GlobalTargets(const EdgeSample& sample, const std::vector<uint8_t>& labels,
                            const EdgeInputConfig& input);

/// Pixel accuracy of decisions (1 physical) against labels (kLabelFold / kLabelPhysical;
/// unlabelled pixels skipped): correct and scored counts.
struct EdgeAccuracy {
  int64_t correct = 0;
  int64_t scored = 0;
  void Add(const std::vector<uint8_t>& physical, const std::vector<uint8_t>& labels);
  double Rate() const { return scored > 0 ? static_cast<double>(correct) / scored : 0.0; }
};

}  // namespace graspose::cloth
