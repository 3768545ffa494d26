// Images to network inputs: the one conversion from OpenCV images to torch tensors, shared by
// every pipeline's training data and estimators.
#pragma once

#include <torch/types.h>

#include <opencv2/core.hpp>
#include <vector>

namespace graspose::learn {

/// BGR CV_8UC3 images (all of one size) -> [B, 3, H, W] RGB float32 on `device`, normalised as
/// (v / 255 - 0.5) / 0.25 (so black is -2 and white +2). Throws std::invalid_argument naming
/// the index of an image of another type or size, or for an empty list.
torch::Tensor ImagesToTensor(const std::vector<cv::Mat>& images_bgr, const c10::Device& device);

}  // namespace graspose::learn
