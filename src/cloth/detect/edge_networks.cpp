#include "graspose/cloth/detect/edge_networks.h"

#include <torch/nn/functional/upsampling.h>
#include <torch/torch.h>

#include <string>

#include "graspose/core/error.h"
#include "graspose/io/config_archive.h"

namespace graspose::cloth {

namespace {

namespace nn = torch::nn;

std::string ShapeOf(const torch::Tensor& t) {
  std::string out = "[";
  for (int64_t d = 0; d < t.dim(); ++d) out += (d ? ", " : "") + std::to_string(t.size(d));
  return out + "]";
}

constexpr int64_t kLocalPatch = 50;

}  // namespace

LocalEdgeNetImpl::LocalEdgeNetImpl() {
  conv1_ = register_module("conv1", nn::Conv2d(nn::Conv2dOptions(1, 32, 3)));
  bn1_ = register_module("bn1", nn::BatchNorm2d(32));
  conv2_ = register_module("conv2", nn::Conv2d(nn::Conv2dOptions(32, 64, 3)));
  bn2_ = register_module("bn2", nn::BatchNorm2d(64));
  conv3_ = register_module("conv3", nn::Conv2d(nn::Conv2dOptions(64, 128, 3)));
  bn3_ = register_module("bn3", nn::BatchNorm2d(128));
  fc1_ = register_module("fc1", nn::Linear(2048, 500));
  fc2_ = register_module("fc2", nn::Linear(500, 2));
}

torch::Tensor LocalEdgeNetImpl::forward(const torch::Tensor& patches) {
  GRASPOSE_CHECK_ARG(
      patches.dim() == 4 && patches.size(1) == 1 && patches.size(2) == kLocalPatch &&
          patches.size(3) == kLocalPatch,
      "the local edge detector takes [N, 1, 50, 50] patches, got " << ShapeOf(patches));
  torch::Tensor x = torch::relu(torch::max_pool2d(bn1_(conv1_(patches)), 2));
  x = torch::relu(torch::max_pool2d(bn2_(conv2_(x)), 2));
  x = torch::relu(torch::max_pool2d(bn3_(conv3_(x)), 2));
  x = x.flatten(1);
  return fc2_(fc1_(x));
}

void GlobalEdgeNetConfig::ValidateOrThrow() const {
  GRASPOSE_CHECK_ARG(
      input_channels >= 1 && input_channels <= 16,
      "GlobalEdgeNetConfig: input_channels (" << input_channels << ") must be in [1, 16]");
  GRASPOSE_CHECK_ARG(
      base_channels >= 4 && base_channels <= 256,
      "GlobalEdgeNetConfig: base_channels (" << base_channels << ") must be in [4, 256]");
}

template <typename Archive>
void Serialize(Archive& a, GlobalEdgeNetConfig& c) {
  a.Field("input_channels", c.input_channels);
  a.Field("base_channels", c.base_channels);
}
GRASPOSE_INSTANTIATE_SERIALIZE(GlobalEdgeNetConfig);

GlobalEdgeNetImpl::GlobalEdgeNetImpl(const GlobalEdgeNetConfig& config) : config_(config) {
  config.ValidateOrThrow();
  const int64_t c = config.base_channels;
  stem_ = register_module(
      "stem", nn::Conv2d(nn::Conv2dOptions(config.input_channels, c, 3).padding(1).bias(false)));
  stem_bn_ = register_module("stem_bn", nn::BatchNorm2d(c));
  // Encoder: full, 1/2, 1/4, 1/8, 1/16.
  const std::vector<int64_t> enc = {c, 2 * c, 4 * c, 8 * c, 8 * c};
  int64_t in = c;
  for (size_t i = 0; i < enc.size(); ++i) {
    encoder_.push_back(register_module("enc" + std::to_string(i),
                                       learn::BasicBlock(in, enc[i], i == 0 ? 1 : 2, false)));
    in = enc[i];
  }
  // Decoder: back up to 1/8, 1/4, 1/2, full, each merged with the encoder's features there.
  const std::vector<int64_t> dec = {4 * c, 2 * c, c, c};
  for (size_t i = 0; i < dec.size(); ++i) {
    const int64_t skip = enc[enc.size() - 2 - i];
    up_.push_back(register_module(
        "up" + std::to_string(i),
        nn::ConvTranspose2d(nn::ConvTranspose2dOptions(in, in, 2).stride(2).bias(false))));
    decoder_.push_back(
        register_module("dec" + std::to_string(i), learn::BasicBlock(in + skip, dec[i], 1, false)));
    in = dec[i];
  }
  for (int i = 0; i < kGlobalSupervisedLayers; ++i) {
    const int64_t channels = i < 5 ? enc[static_cast<size_t>(i)] : dec[static_cast<size_t>(i - 5)];
    heads_.push_back(register_module("side" + std::to_string(i),
                                     nn::Conv2d(nn::Conv2dOptions(channels, kGlobalClasses, 1))));
  }
  output_ = register_module("out", nn::Conv2d(nn::Conv2dOptions(c, kGlobalClasses, 1)));
}

GlobalEdgeOutputs GlobalEdgeNetImpl::forward(const torch::Tensor& window, bool with_sides) {
  GRASPOSE_CHECK_ARG(window.dim() == 4 && window.size(1) == config_.input_channels &&
                         window.size(2) % 16 == 0 && window.size(3) % 16 == 0 &&
                         window.size(2) > 0 && window.size(3) > 0,
                     "the global edge detector takes [B, " << config_.input_channels
                                                           << ", H, W] with H and W multiples of "
                                                              "16, got "
                                                           << ShapeOf(window));
  const std::vector<int64_t> size = {window.size(2), window.size(3)};
  namespace F = torch::nn::functional;
  const auto upsample =
      F::InterpolateFuncOptions().size(size).mode(torch::kBilinear).align_corners(false);
  GlobalEdgeOutputs outputs;
  std::vector<torch::Tensor> features;
  torch::Tensor x = torch::relu(stem_bn_(stem_(window)));
  for (auto& block : encoder_) {
    x = block(x);
    features.push_back(x);
  }
  const size_t encoded = features.size();
  for (size_t i = 0; i < decoder_.size(); ++i) {
    x = up_[i](x);
    x = decoder_[i](torch::cat({x, features[encoded - 2 - i]}, 1));
    features.push_back(x);
  }
  if (with_sides) {
    for (size_t i = 0; i < heads_.size(); ++i) {
      torch::Tensor side = heads_[i](features[i]);
      if (side.size(2) != size[0]) side = F::interpolate(side, upsample);
      outputs.sides.push_back(side);
    }
  }
  outputs.out = output_(x);
  return outputs;
}

torch::Tensor LocalEdgeLoss(const torch::Tensor& logits, const torch::Tensor& targets) {
  GRASPOSE_CHECK_ARG(logits.dim() == 2 && logits.size(1) == 2 && targets.dim() == 1 &&
                         targets.size(0) == logits.size(0),
                     "LocalEdgeLoss: logits " << ShapeOf(logits) << " and targets "
                                              << ShapeOf(targets) << " do not fit [N, 2], [N]");
  const torch::Tensor log_p = torch::log_softmax(logits, 1);
  const torch::Tensor y = targets.to(log_p.dtype());
  return -(y * log_p.select(1, kLocalPhysical) + (1.0 - y) * log_p.select(1, kLocalFold)).mean();
}

torch::Tensor LocalPhysicalProbability(const torch::Tensor& logits) {
  return torch::softmax(logits, 1).select(1, kLocalPhysical);
}

torch::Tensor MultiLabelLoss(const torch::Tensor& logits, const torch::Tensor& targets,
                             MultiLabelWeighting weighting) {
  GRASPOSE_CHECK_ARG(logits.dim() == 4 && logits.sizes() == targets.sizes(),
                     "MultiLabelLoss: logits " << ShapeOf(logits) << " and targets "
                                               << ShapeOf(targets) << " differ");
  const torch::Tensor y = targets.to(logits.dtype());
  // eps per image and class: the fraction of pixels outside the class.
  const torch::Tensor eps = 1.0 - y.mean({2, 3}, true);
  torch::Tensor negative_weight = (1.0 - eps).expand_as(y);
  if (weighting == MultiLabelWeighting::kEdgePixels) {
    GRASPOSE_CHECK_ARG(
        y.size(1) == kGlobalClasses,
        "MultiLabelLoss: the edge-pixel weighting needs the 3 classes, got " << ShapeOf(y));
    // An edge pixel (of either class) is as rare as a positive: on the edge classes it weighs
    // eps_k as a negative too.
    const torch::Tensor edge = 1.0 - y.narrow(1, kGlobalBackground, 1);
    torch::Tensor on_edge = torch::zeros_like(y);
    on_edge.narrow(1, 0, kGlobalBackground).copy_(edge.expand({-1, kGlobalBackground, -1, -1}));
    negative_weight = negative_weight + on_edge * (2.0 * eps - 1.0);
  }
  const torch::Tensor log_s = torch::log_sigmoid(logits);
  const torch::Tensor log_not_s = torch::log_sigmoid(-logits);
  const torch::Tensor per_pixel = -eps * y * log_s - negative_weight * (1.0 - y) * log_not_s;
  // Sum over classes, mean over pixels and images.
  return per_pixel.sum(1).mean();
}

torch::Tensor DeeplySupervisedLoss(const GlobalEdgeOutputs& outputs, const torch::Tensor& targets,
                                   double lambda, MultiLabelWeighting weighting) {
  GRASPOSE_CHECK_ARG(outputs.sides.size() == static_cast<size_t>(kGlobalSupervisedLayers),
                     "DeeplySupervisedLoss: " << outputs.sides.size() << " supervision heads, "
                                              << kGlobalSupervisedLayers << " expected");
  torch::Tensor supervision = torch::zeros({}, outputs.out.options());
  for (const torch::Tensor& side : outputs.sides) {
    supervision = supervision + MultiLabelLoss(side, targets, weighting);
  }
  return MultiLabelLoss(outputs.out, targets, weighting) + lambda * supervision;
}

torch::Tensor GlobalPhysicalProbability(const torch::Tensor& logits) {
  const torch::Tensor s = torch::sigmoid(logits);
  const torch::Tensor physical = s.select(1, kGlobalPhysical);
  return physical / (physical + s.select(1, kGlobalFold) + 1e-6);
}

}  // namespace graspose::cloth
