#include "graspose/nbv/estimator/view_autoencoder.h"

#include <torch/nn/module.h>
#include <torch/nn/modules/activation.h>
#include <torch/nn/modules/container/sequential.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/modules/linear.h>
#include <torch/optim/adam.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/core/random.h"
#include "graspose/io/config_archive.h"
#include "graspose/io/filmstrip.h"
#include "graspose/io/image_io.h"
#include "graspose/io/run_folder.h"
#include "graspose/learn/checkpoint.h"
#include "graspose/learn/image_tensor.h"
#include "graspose/learn/metrics_log.h"
#include "graspose/learn/training_loop.h"
#include "graspose/nbv/estimator/cube_views.h"
#include "view_training_internal.h"

namespace graspose::nbv {
namespace {

namespace fs = std::filesystem;

// The normalisation of learn::ImagesToTensor: one grey level is 1 / (255 * 0.25) in it.
constexpr double kGreyLevel = 1.0 / (255.0 * 0.25);
// A pixel counts fully as an object's when it lies this far from the mean image (normalised:
// 0.5 is 32 grey levels, mean over the channels).
constexpr double kObjectDeviation = 0.5;

// How much each pixel is an object's, [B, 1, H, W] in [0, 1]: min(1, |x - mean| / 0.5).
torch::Tensor ObjectShare(const torch::Tensor& images, const torch::Tensor& mean) {
  const torch::Tensor deviation = (images - mean).abs().mean(1, /*keepdim=*/true);
  return (deviation / kObjectDeviation).clamp_max(1.0);
}

// The loss's per-pixel weights: 1 + object_weight * ObjectShare.
torch::Tensor PixelWeights(const torch::Tensor& share, double object_weight) {
  return 1.0 + object_weight * share;
}

// The weighted mean squared error of a batch.
torch::Tensor WeightedError(const torch::Tensor& output, const torch::Tensor& images,
                            const torch::Tensor& weights) {
  return ((output - images).pow(2) * weights).sum() / (weights.sum() * images.size(1));
}

class AutoencoderImpl : public torch::nn::Module {
 public:
  explicit AutoencoderImpl(const ViewAutoencoderConfig& config) : base_(config.base_channels) {
    const int b = config.base_channels;
    encoder = register_module(
        "encoder",
        torch::nn::Sequential(
            torch::nn::Conv2d(torch::nn::Conv2dOptions(3, b, 4).stride(2).padding(1)),
            torch::nn::ReLU(),
            torch::nn::Conv2d(torch::nn::Conv2dOptions(b, 2 * b, 4).stride(2).padding(1)),
            torch::nn::ReLU(),
            torch::nn::Conv2d(torch::nn::Conv2dOptions(2 * b, 4 * b, 4).stride(2).padding(1)),
            torch::nn::ReLU(),
            torch::nn::Conv2d(torch::nn::Conv2dOptions(4 * b, 8 * b, 4).stride(2).padding(1)),
            torch::nn::ReLU()));
    to_latent = register_module("to_latent", torch::nn::Linear(8 * b * 16, config.latent));
    from_latent = register_module("from_latent", torch::nn::Linear(config.latent, 8 * b * 16));
    decoder = register_module(
        "decoder", torch::nn::Sequential(
                       torch::nn::ReLU(),
                       torch::nn::ConvTranspose2d(
                           torch::nn::ConvTranspose2dOptions(8 * b, 4 * b, 4).stride(2).padding(1)),
                       torch::nn::ReLU(),
                       torch::nn::ConvTranspose2d(
                           torch::nn::ConvTranspose2dOptions(4 * b, 2 * b, 4).stride(2).padding(1)),
                       torch::nn::ReLU(),
                       torch::nn::ConvTranspose2d(
                           torch::nn::ConvTranspose2dOptions(2 * b, b, 4).stride(2).padding(1)),
                       torch::nn::ReLU(),
                       torch::nn::ConvTranspose2d(
                           torch::nn::ConvTranspose2dOptions(b, 3, 4).stride(2).padding(1))));
  }
  torch::Tensor Encode(const torch::Tensor& images) {
    return to_latent->forward(encoder->forward(images).flatten(1));
  }
  torch::Tensor Decode(const torch::Tensor& latent) {
    return decoder->forward(from_latent->forward(latent).view({-1, 8 * base_, 4, 4}));
  }
  torch::Tensor forward(const torch::Tensor& images) { return Decode(Encode(images)); }

  torch::nn::Sequential encoder{nullptr}, decoder{nullptr};
  torch::nn::Linear to_latent{nullptr}, from_latent{nullptr};

 private:
  int base_;
};
TORCH_MODULE(Autoencoder);

// Normalised [B, 3, H, W] RGB back to BGR CV_8UC3 images.
std::vector<cv::Mat> ToImages(const torch::Tensor& normalised) {
  const torch::Tensor bytes =
      ((normalised * 0.25 + 0.5) * 255.0).clamp(0, 255).round().to(torch::kUInt8);
  const torch::Tensor hwc = bytes.flip({1}).permute({0, 2, 3, 1}).contiguous();
  std::vector<cv::Mat> images;
  for (int64_t i = 0; i < hwc.size(0); ++i) {
    cv::Mat image(static_cast<int>(hwc.size(1)), static_cast<int>(hwc.size(2)), CV_8UC3);
    std::memcpy(image.data, hwc[i].data_ptr<uint8_t>(), image.total() * 3);
    images.push_back(image);
  }
  return images;
}

class AutoencoderTask : public learn::TrainingTask {
 public:
  AutoencoderTask(const ViewAutoencoderConfig& config, const std::vector<CubeView>& train,
                  const std::vector<CubeView>& val, Autoencoder net, torch::Tensor mean,
                  fs::path out_dir, int64_t steps_per_epoch)
      : config_(config),
        train_(train),
        val_(val),
        net_(std::move(net)),
        mean_(std::move(mean)),
        out_dir_(std::move(out_dir)),
        steps_per_epoch_(steps_per_epoch) {}

  learn::TrainingStepLosses Step(int64_t step) override {
    const auto start = std::chrono::steady_clock::now();
    const torch::Tensor images =
        internal::ViewImages(train_, internal::BatchIndices(config_.training, step, train_.size()));
    learn::TrainingStepLosses out;
    out.data_time_s = core::SecondsSince(start);
    out.loss = WeightedError(net_->forward(images), images,
                             PixelWeights(ObjectShare(images, mean_), config_.object_weight));
    out.values = {{"loss", out.loss.item<double>()}};
    return out;
  }

  std::map<std::string, double> Validate(int64_t /*step*/) override {
    torch::NoGradGuard no_grad;
    net_->eval();
    double weighted = 0.0, plain = 0.0, object = 0.0, object_pixels = 0.0;
    for (size_t first = 0; first < val_.size(); first += 256) {
      const std::vector<int64_t> indices =
          internal::AllIndices(first, std::min(val_.size(), first + 256));
      const torch::Tensor images = internal::ViewImages(val_, indices);
      const torch::Tensor output = net_->forward(images);
      const torch::Tensor share = ObjectShare(images, mean_);
      const torch::Tensor weights = PixelWeights(share, config_.object_weight);
      const double count = static_cast<double>(indices.size());
      weighted += WeightedError(output, images, weights).item<double>() * count;
      const torch::Tensor squared = (output - images).pow(2).mean(1, /*keepdim=*/true);
      plain += squared.mean().item<double>() * count;
      // The objects' pixels: at least half of the full deviation from the mean image.
      const torch::Tensor objects = (share >= 0.5).to(torch::kFloat);
      object += (squared * objects).sum().item<double>();
      object_pixels += objects.sum().item<double>();
    }
    net_->train();
    const double views = static_cast<double>(val_.size());
    const double mse = plain / views;
    return {{"val_loss", weighted / views},
            {"val_rmse_grey", std::sqrt(mse) / kGreyLevel},
            {"val_rmse_object_grey",
             object_pixels > 0.0 ? std::sqrt(object / object_pixels) / kGreyLevel : 0.0}};
  }

  void OnImprovement(int64_t step, const std::map<std::string, double>& metrics) override {
    learn::CheckpointManifest manifest = Manifest();
    manifest.step = step;
    manifest.epoch = EpochOf(step);
    manifest.metrics = {{"val_rmse_grey", metrics.at("val_rmse_grey")},
                        {"val_rmse_object_grey", metrics.at("val_rmse_object_grey")}};
    learn::SaveCheckpoint(out_dir_ / "model", *net_, nullptr, manifest);
  }

  learn::CheckpointManifest Manifest() const override {
    return internal::ViewModelManifest(kViewAutoencoderModel, ToJson(config_), config_.training,
                                       train_.size(), val_.size());
  }

  int64_t EpochOf(int64_t step) const override { return step / steps_per_epoch_; }

 private:
  ViewAutoencoderConfig config_;
  const std::vector<CubeView>& train_;
  const std::vector<CubeView>& val_;
  Autoencoder net_;
  torch::Tensor mean_;
  fs::path out_dir_;
  int64_t steps_per_epoch_;
};

}  // namespace

void ViewAutoencoderConfig::ValidateOrThrow() const {
  GRASPOSE_CHECK_ARG(latent >= 2 && latent <= 1024,
                     "autoencoder latent must be in [2, 1024], got " << latent);
  GRASPOSE_CHECK_ARG(base_channels >= 4 && base_channels <= 256,
                     "autoencoder base_channels must be in [4, 256], got " << base_channels);
  GRASPOSE_CHECK_ARG(image_px == 64, "autoencoder image_px must be 64, got " << image_px);
  GRASPOSE_CHECK_ARG(std::isfinite(object_weight) && object_weight >= 0.0 && object_weight <= 100.0,
                     "autoencoder object_weight must be in [0, 100], got " << object_weight);
  training.ValidateOrThrow("autoencoder");
}

template <typename Archive>
void Serialize(Archive& a, ViewAutoencoderConfig& c) {
  a.Field("latent", c.latent);
  a.Field("base_channels", c.base_channels);
  a.Field("image_px", c.image_px);
  a.Field("object_weight", c.object_weight);
  a.Object("training", c.training);
}
GRASPOSE_INSTANTIATE_SERIALIZE(ViewAutoencoderConfig);

nlohmann::json ToJson(const ViewAutoencoderConfig& config) { return io::WriteConfig(config); }

ViewAutoencoderConfig ViewAutoencoderConfigFromJson(const nlohmann::json& json,
                                                    const std::string& source) {
  return io::ReadConfig<ViewAutoencoderConfig>(json, source);
}

nlohmann::json ToJson(const ViewAutoencoderSummary& summary) {
  return {{"steps", summary.steps},
          {"stop_reason", summary.stop_reason},
          {"seconds", summary.seconds},
          {"train_views", summary.train_views},
          {"val_views", summary.val_views},
          {"best_val_rmse_grey", summary.best_val_rmse},
          {"best_val_rmse_object_grey", summary.best_val_rmse_object},
          {"mean_image_rmse_grey", summary.mean_image_rmse}};
}

ViewAutoencoderSummary TrainViewAutoencoder(const ViewAutoencoderConfig& config,
                                            const fs::path& views_dir, const fs::path& out_dir,
                                            const core::ProgressOptions& progress) {
  config.ValidateOrThrow();
  const internal::ViewSplit split =
      internal::LoadViewSplit(views_dir, config.image_px, config.training);
  const std::vector<CubeView>& views = split.train;
  const std::vector<CubeView>& val = split.val;
  io::RunFolderOptions folder;
  folder.config_file = "autoencoder_config.json";
  folder.what = "an autoencoder training";
  io::OpenRunFolder(out_dir, {{"autoencoder", ToJson(config)}, {"views", views_dir.string()}},
                    folder);

  ViewAutoencoderSummary summary;
  summary.train_views = static_cast<int>(views.size());
  summary.val_views = static_cast<int>(val.size());
  torch::Tensor mean = torch::zeros({3, config.image_px, config.image_px});
  {
    // The baseline: every held-out view predicted as the training views' mean image.
    torch::NoGradGuard no_grad;
    for (size_t first = 0; first < views.size(); first += 512) {
      mean += internal::ViewImages(views,
                                   internal::AllIndices(first, std::min(views.size(), first + 512)))
                  .sum(0);
    }
    mean /= static_cast<double>(views.size());
    summary.mean_image_rmse =
        std::sqrt((internal::ViewImages(val, internal::AllIndices(0, val.size())) - mean)
                      .pow(2)
                      .mean()
                      .item<double>()) /
        kGreyLevel;
  }
  const int64_t steps_per_epoch = split.steps_per_epoch;
  torch::manual_seed(config.training.seed);
  Autoencoder net(config);
  torch::optim::Adam optimizer(
      net->parameters(), torch::optim::AdamOptions(config.training.schedule.base_learning_rate));
  const learn::TrainingLoopConfig loop_config =
      internal::EpochLoopConfig(config.training, steps_per_epoch, "training the view autoencoder");
  learn::TrainingLoop loop(loop_config, *net, optimizer, out_dir / "checkpoint",
                           out_dir / "metrics.jsonl");
  if (learn::CheckpointExists(out_dir / "checkpoint")) loop.Resume();
  AutoencoderTask task(config, views, val, net, mean.unsqueeze(0), out_dir, steps_per_epoch);
  const learn::TrainingLoopResult run = loop.Run(task, progress);
  summary.steps = run.steps;
  summary.stop_reason = run.stop_reason;
  summary.seconds = run.train_time_s;
  // The best model's figures (the loop keeps the lowest weighted val_loss).
  double best_loss = std::numeric_limits<double>::infinity();
  for (const learn::MetricsEntry& entry : loop.log_entries()) {
    if (entry.values.count("val_loss") && entry.values.at("val_loss") < best_loss) {
      best_loss = entry.values.at("val_loss");
      summary.best_val_rmse = entry.values.at("val_rmse_grey");
      summary.best_val_rmse_object = entry.values.count("val_rmse_object_grey")
                                         ? entry.values.at("val_rmse_object_grey")
                                         : 0.0;
    }
  }

  // Eight held-out views above their reconstructions by the best model.
  const std::unique_ptr<ViewEncoder> best = ViewEncoder::Load(out_dir);
  std::vector<cv::Mat> originals;
  for (size_t i = 0; i < std::min<size_t>(8, val.size()); ++i) originals.push_back(val[i].image);
  std::vector<cv::Mat> tiles = originals;
  for (cv::Mat& image : best->Reconstruct(originals)) tiles.push_back(image);
  io::WriteImage(
      out_dir / "reconstructions.png",
      io::TileFilmstrip(tiles, static_cast<int>(originals.size()), 128,
                        "held-out views (top) and their reconstructions, RMSE " +
                            core::Fixed(summary.best_val_rmse, 1) + " grey levels (" +
                            core::Fixed(summary.best_val_rmse_object, 1) + " on the objects)"));
  learn::TrainingCurveOptions curve;
  curve.title = "nbv view autoencoder: object-weighted reconstruction MSE (normalised)";
  curve.log_scale = true;
  try {
    learn::WriteTrainingCurvePng(loop.log_entries(), out_dir / "curve.png", {"loss", "val_loss"},
                                 curve);
  } catch (const std::invalid_argument&) {
  }
  return summary;
}

struct ViewEncoder::State {
  Autoencoder net{nullptr};
  ViewAutoencoderConfig config;
};

ViewEncoder::ViewEncoder(std::unique_ptr<State> state) : state_(std::move(state)) {}
ViewEncoder::~ViewEncoder() = default;

std::unique_ptr<ViewEncoder> ViewEncoder::Load(const fs::path& folder) {
  const auto [dir, manifest] =
      internal::FindViewModel(folder, kViewAutoencoderModel, "view autoencoder");
  auto state = std::make_unique<State>();
  state->config = ViewAutoencoderConfigFromJson(manifest.config, dir.string() + ", manifest");
  state->net = Autoencoder(state->config);
  learn::LoadCheckpoint(dir, *state->net, nullptr);
  state->net->eval();
  return std::unique_ptr<ViewEncoder>(new ViewEncoder(std::move(state)));
}

int ViewEncoder::latent() const { return state_->config.latent; }

namespace {

torch::Tensor Inputs(const std::vector<cv::Mat>& images_bgr, int image_px) {
  std::vector<cv::Mat> inputs;
  for (const cv::Mat& image : images_bgr) {
    GRASPOSE_CHECK_ARG(image.type() == CV_8UC3, "ViewEncoder: images must be CV_8UC3");
    cv::Mat resized;
    cv::resize(image, resized, cv::Size(image_px, image_px), 0, 0, cv::INTER_AREA);
    inputs.push_back(resized);
  }
  return learn::ImagesToTensor(inputs, torch::kCPU);
}

}  // namespace

std::vector<std::vector<float>> ViewEncoder::Encode(const std::vector<cv::Mat>& images_bgr) {
  torch::NoGradGuard no_grad;
  const torch::Tensor latent =
      state_->net->Encode(Inputs(images_bgr, state_->config.image_px)).contiguous();
  std::vector<std::vector<float>> out;
  const float* data = latent.data_ptr<float>();
  for (int64_t i = 0; i < latent.size(0); ++i) {
    out.emplace_back(data + i * latent.size(1), data + (i + 1) * latent.size(1));
  }
  return out;
}

std::vector<cv::Mat> ViewEncoder::Reconstruct(const std::vector<cv::Mat>& images_bgr) {
  torch::NoGradGuard no_grad;
  return ToImages(state_->net->forward(Inputs(images_bgr, state_->config.image_px)));
}

}  // namespace graspose::nbv
