// The two edge detectors of thesis 4.2.4 and their losses.
//
// Local detector (Fig. 4.10), exactly as the thesis: a 50 x 50 depth patch -> three stages of
// 3x3 convolution (32, 64, 128 kernels, stride 1, unpadded) each followed by batch norm,
// 2x2 max pool and ReLU (50 -> 48 -> 24 -> 22 -> 11 -> 9 -> 4) -> flatten (128 x 4 x 4 =
// 2,048) -> FC 500 -> FC 2. 1,118,622 parameters. Output: two logits (0 fold, 1 physical);
// y(p) = softmax(logits)[1] is the probability that p lies on a physical edge.
//
// Global detector (Fig. 4.11): a fully convolutional encoder-decoder of ResNet basic blocks
// (each block ends in batch norm and ReLU). Encoder: a 3x3 stem and blocks at 1, 1/2, 1/4,
// 1/8 and 1/16 of the window (channels c, 2c, 4c, 8c, 8c); decoder: four 2x2 transposed
// convolutions back to full size, each merged with the encoder's features of that size (the
// skip connections, concatenated) and followed by a block (4c, 2c, c, c). Each of those 9
// blocks has a supervision head (1x1 convolution to K = 3 logits, bilinearly upsampled to the
// window): deep supervision on n = 9 layers. The output layer is a 1x1 convolution of the last
// block. Classes (multi-label, one sigmoid each): 0 physical edge, 1 fold edge, 2 background.
//
// Losses:
//   eq. 4.2  BCE = mean_p -Y(p) log y(p) - (1 - Y(p)) log(1 - y(p)), with log y and
//            log(1 - y) taken as log-softmax of the two logits (exact and stable);
//   eq. 4.3  ML = sum_k mean_p -eps_k Y_k(p) log s_k(p) - (1 - eps_k)(1 - Y_k(p)) log(1 - s_k(p)),
//            s = sigmoid(logits); eps_k is the fraction of the image's pixels outside class k
//            (for an edge class, the non-edge pixels, as the thesis says; the background class
//            gets the same rule, so each class's rare side weighs more). The sum over pixels is
//            taken as a mean, so the loss does not grow with the window size. The weighting
//            "edge pixels" (graspose's default) gives the negatives of an edge class that lie on
//            an edge of the other class the positives' weight eps_k: with the thesis's weights
//            a fold pixel is one of the physical class's many non-edge negatives (weight
//            1 - eps, about 0.01), so the loss hardly asks the network to tell physical from
//            fold, which is all the fusion reads (docs/BENCHMARKS.md, "Cloth edges");
//   eq. 4.5  L = ML(Y_out) + lambda * sum_{i=1..9} ML(Y_side_i).
// Fusion (eq. 4.6): Y = beta * y_local + (1 - beta) * y_global, with y_global =
// s_physical / (s_physical + s_fold), the global detector's physical-vs-fold probability.
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/modules/batchnorm.h>
#include <torch/nn/modules/container/modulelist.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/pimpl.h>

#include <cstdint>
#include <vector>

#include "graspose/learn/resnet.h"

namespace graspose::cloth {

/// Logit indices of the local detector.
inline constexpr int64_t kLocalFold = 0;
inline constexpr int64_t kLocalPhysical = 1;
/// Channels of the global detector's outputs.
inline constexpr int64_t kGlobalPhysical = 0;
inline constexpr int64_t kGlobalFold = 1;
inline constexpr int64_t kGlobalBackground = 2;
inline constexpr int64_t kGlobalClasses = 3;
/// Supervised layers of the global detector (thesis: n = 9).
inline constexpr int kGlobalSupervisedLayers = 9;

/// The local detector of Fig. 4.10 (50 x 50 patches; other sizes are refused).
class LocalEdgeNetImpl : public torch::nn::Module {
 public:
  LocalEdgeNetImpl();
  /// patches [N, 1, 50, 50] -> logits [N, 2]. Throws std::invalid_argument naming the shape.
  torch::Tensor forward(const torch::Tensor& patches);

 private:
  torch::nn::Conv2d conv1_{nullptr}, conv2_{nullptr}, conv3_{nullptr};
  torch::nn::BatchNorm2d bn1_{nullptr}, bn2_{nullptr}, bn3_{nullptr};
  torch::nn::Linear fc1_{nullptr}, fc2_{nullptr};
};
TORCH_MODULE(LocalEdgeNet);

/// The global detector's size.
struct GlobalEdgeNetConfig {
  /// Input channels (EdgeInputConfig's window: 3), in [1, 16].
  int input_channels = 3;
  /// Channels c of the first stage, in [4, 256]. Default 16 (979,822 parameters).
  int base_channels = 16;

  /// Throws std::invalid_argument naming the field and value when one is out of range.
  void ValidateOrThrow() const;
};

/// Names every field for the config archives (io/config_archive.h).
template <typename Archive>
void Serialize(Archive& archive, GlobalEdgeNetConfig& config);

/// The global detector's logits.
struct GlobalEdgeOutputs {
  /// The output layer: [B, 3, H, W].
  torch::Tensor out;
  /// The 9 supervision heads, each [B, 3, H, W] (upsampled), encoder first; empty unless
  /// asked for.
  std::vector<torch::Tensor> sides;
};

/// The global detector of Fig. 4.11.
class GlobalEdgeNetImpl : public torch::nn::Module {
 public:
  /// Throws std::invalid_argument if `config` is invalid.
  explicit GlobalEdgeNetImpl(const GlobalEdgeNetConfig& config);
  /// window [B, input_channels, H, W] (H, W multiples of 16) -> logits; `with_sides` also
  /// returns the supervision heads (training). Throws std::invalid_argument naming the shape.
  GlobalEdgeOutputs forward(const torch::Tensor& window, bool with_sides = false);

  const GlobalEdgeNetConfig& config() const { return config_; }

 private:
  GlobalEdgeNetConfig config_;
  torch::nn::Conv2d stem_{nullptr};
  torch::nn::BatchNorm2d stem_bn_{nullptr};
  std::vector<learn::BasicBlock> encoder_;
  std::vector<torch::nn::ConvTranspose2d> up_;
  std::vector<learn::BasicBlock> decoder_;
  std::vector<torch::nn::Conv2d> heads_;
  torch::nn::Conv2d output_{nullptr};
};
TORCH_MODULE(GlobalEdgeNet);

/// Eq. 4.2 on local logits [N, 2] and targets [N] (1 physical, 0 fold; float).
torch::Tensor LocalEdgeLoss(const torch::Tensor& logits, const torch::Tensor& targets);
/// y(p) = P(physical) from local logits [N, 2]: [N].
torch::Tensor LocalPhysicalProbability(const torch::Tensor& logits);
/// How eq. 4.3 weighs the pixels (see the file comment).
enum class MultiLabelWeighting { kThesis, kEdgePixels };

/// Eq. 4.3 on logits [B, 3, H, W] and 0/1 targets of the same shape (float; channels physical,
/// fold, background), eps per image and class.
torch::Tensor MultiLabelLoss(const torch::Tensor& logits, const torch::Tensor& targets,
                             MultiLabelWeighting weighting = MultiLabelWeighting::kThesis);
/// Eq. 4.5: ML(out) + lambda * sum of ML(side). `outputs.sides` must hold the 9 heads.
torch::Tensor DeeplySupervisedLoss(const GlobalEdgeOutputs& outputs, const torch::Tensor& targets,
                                   double lambda,
                                   MultiLabelWeighting weighting = MultiLabelWeighting::kThesis);
/// y_global = s_physical / (s_physical + s_fold) from global logits [B, 3, H, W]: [B, H, W].
torch::Tensor GlobalPhysicalProbability(const torch::Tensor& logits);

}  // namespace graspose::cloth
