#include "graspose/nbv/estimator/cube_estimator.h"

#include <ATen/ATen.h>
#include <torch/nn/module.h>
#include <torch/optim/adam.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/core/math.h"
#include "graspose/core/random.h"
#include "graspose/io/config_archive.h"
#include "graspose/io/json_config.h"
#include "graspose/io/run_folder.h"
#include "graspose/learn/checkpoint.h"
#include "graspose/learn/image_tensor.h"
#include "graspose/learn/metrics_log.h"
#include "graspose/learn/resnet.h"
#include "graspose/learn/rotation_layers.h"
#include "graspose/learn/training_loop.h"
#include "graspose/nbv/estimator/cube_views.h"
#include "graspose/nbv/reward/reward.h"
#include "view_training_internal.h"

namespace graspose::nbv {
namespace {

namespace fs = std::filesystem;

// The cube's 4 turns about its local x (CubeTurn), [4, 3, 3].
torch::Tensor Turns() {
  std::vector<float> values;
  for (int k = 0; k < 4; ++k) {
    const Eigen::Matrix3d turn = CubeTurn(k);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) values.push_back(static_cast<float>(turn(r, c)));
    }
  }
  return torch::tensor(values).view({4, 3, 3});
}

// The geodesic angle of each prediction to the nearest of the truth's 4 turns, [B].
torch::Tensor SymmetricAngles(const torch::Tensor& R_pred, const torch::Tensor& R_true) {
  static const torch::Tensor turns = Turns();
  std::vector<torch::Tensor> angles;
  for (int k = 0; k < 4; ++k) {
    angles.push_back(learn::GeodesicAngles(R_pred, R_true.matmul(turns[k])));
  }
  return std::get<0>(torch::stack(angles).min(0));
}

class CubeRotationNetImpl : public torch::nn::Module {
 public:
  explicit CubeRotationNetImpl(const learn::ResNetConfig& config)
      : backbone(register_module("backbone", learn::ResNet(config))) {}
  torch::Tensor forward(const torch::Tensor& images) {
    return learn::SvdOrthogonalize(backbone->forward(images).view({-1, 3, 3}));
  }
  learn::ResNet backbone;
};
TORCH_MODULE(CubeRotationNet);

torch::Tensor Rotations(const std::vector<CubeView>& views, const std::vector<int64_t>& indices) {
  std::vector<float> values;
  values.reserve(indices.size() * 9);
  for (const int64_t i : indices) {
    const Eigen::Matrix3d& R = views[static_cast<size_t>(i)].R_CO;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) values.push_back(static_cast<float>(R(r, c)));
    }
  }
  return torch::tensor(values).view({static_cast<int64_t>(indices.size()), 3, 3});
}

class CubeTask : public learn::TrainingTask {
 public:
  CubeTask(const CubeEstimatorConfig& config, std::vector<CubeView> train,
           std::vector<CubeView> val, CubeRotationNet net, fs::path out_dir,
           int64_t steps_per_epoch)
      : config_(config),
        steps_per_epoch_(steps_per_epoch),
        train_(std::move(train)),
        val_(std::move(val)),
        net_(std::move(net)),
        out_dir_(std::move(out_dir)) {}

  learn::TrainingStepLosses Step(int64_t step) override {
    const auto start = std::chrono::steady_clock::now();
    const std::vector<int64_t> indices =
        internal::BatchIndices(config_.training, step, train_.size());
    const torch::Tensor images = internal::ViewImages(train_, indices);
    const torch::Tensor truth = Rotations(train_, indices);
    learn::TrainingStepLosses out;
    out.data_time_s = core::SecondsSince(start);
    out.loss = SymmetricAngles(net_->forward(images), truth).mean();
    out.values = {{"loss", out.loss.item<double>()}};
    return out;
  }

  std::map<std::string, double> Validate(int64_t step) override {
    torch::NoGradGuard no_grad;
    net_->eval();
    double sum = 0.0, red_sum = 0.0;
    int red = 0;
    for (size_t first = 0; first < val_.size(); first += 256) {
      const std::vector<int64_t> indices =
          internal::AllIndices(first, std::min(val_.size(), first + 256));
      const torch::Tensor angles = SymmetricAngles(
          net_->forward(internal::ViewImages(val_, indices)), Rotations(val_, indices));
      for (size_t k = 0; k < indices.size(); ++k) {
        const double angle = angles[static_cast<int64_t>(k)].item<double>();
        sum += angle;
        if (val_[static_cast<size_t>(indices[k])].red_fraction > 0.1) {
          red_sum += angle;
          ++red;
        }
      }
    }
    net_->train();
    const double mean = sum / static_cast<double>(val_.size());
    CubeEstimatorEpoch epoch;
    epoch.step = step;
    epoch.epoch = EpochOf(step);
    epoch.val_error_deg = core::Degrees(mean);
    epoch.val_error_red_visible_deg = red > 0 ? core::Degrees(red_sum / red) : 0.0;
    // Every epoch's model, for thesis Fig. 5.7.
    learn::CheckpointManifest manifest = Manifest();
    manifest.step = step;
    manifest.epoch = epoch.epoch;
    manifest.metrics = {{"val_error_deg", epoch.val_error_deg}};
    learn::SaveCheckpoint(out_dir_ / "epochs" / ("epoch_" + std::to_string(epoch.epoch)), *net_,
                          nullptr, manifest);
    return {{"val_loss", mean},
            {"val_error_deg", epoch.val_error_deg},
            {"val_error_red_visible_deg", epoch.val_error_red_visible_deg}};
  }

  void OnImprovement(int64_t step, const std::map<std::string, double>& metrics) override {
    learn::CheckpointManifest manifest = Manifest();
    manifest.step = step;
    manifest.epoch = EpochOf(step);
    manifest.metrics = {{"val_error_deg", metrics.at("val_error_deg")}};
    learn::SaveCheckpoint(out_dir_ / "model", *net_, nullptr, manifest);
  }

  learn::CheckpointManifest Manifest() const override {
    return internal::ViewModelManifest(kCubeEstimatorModel, ToJson(config_), config_.training,
                                       train_.size(), val_.size());
  }

  /// Epochs completed after `step` steps.
  int64_t EpochOf(int64_t step) const override { return step / steps_per_epoch_; }

 private:
  CubeEstimatorConfig config_;
  int64_t steps_per_epoch_;
  std::vector<CubeView> train_;
  std::vector<CubeView> val_;
  CubeRotationNet net_;
  fs::path out_dir_;
};

}  // namespace

void CubeEstimatorConfig::ValidateOrThrow() const {
  net.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(net.num_outputs == 9 && net.input_channels == 3,
                     "estimator net must have 9 outputs and 3 input channels, got "
                         << net.num_outputs << " and " << net.input_channels);
  GRASPOSE_CHECK_ARG(image_px >= 16 && image_px <= 256,
                     "estimator image_px must be in [16, 256], got " << image_px);
  training.ValidateOrThrow("estimator");
}

template <typename Archive>
void Serialize(Archive& a, CubeEstimatorConfig& c) {
  a.Object("net", c.net);
  a.Field("image_px", c.image_px);
  a.Object("training", c.training);
}
GRASPOSE_INSTANTIATE_SERIALIZE(CubeEstimatorConfig);

nlohmann::json ToJson(const CubeEstimatorConfig& config) { return io::WriteConfig(config); }

CubeEstimatorConfig CubeEstimatorConfigFromJson(const nlohmann::json& json,
                                                const std::string& source) {
  return io::ReadConfig<CubeEstimatorConfig>(json, source);
}

nlohmann::json ToJson(const CubeEstimatorSummary& summary) {
  nlohmann::json epochs = nlohmann::json::array();
  for (const CubeEstimatorEpoch& epoch : summary.epochs) {
    epochs.push_back({{"epoch", epoch.epoch},
                      {"step", epoch.step},
                      {"val_error_deg", epoch.val_error_deg},
                      {"val_error_red_visible_deg", epoch.val_error_red_visible_deg}});
  }
  return {{"steps", summary.steps},
          {"stop_reason", summary.stop_reason},
          {"seconds", summary.seconds},
          {"train_views", summary.train_views},
          {"val_views", summary.val_views},
          {"best_val_error_deg", summary.best_val_error_deg},
          {"epochs", epochs}};
}

CubeEstimatorSummary TrainCubeEstimator(const CubeEstimatorConfig& config,
                                        const fs::path& views_dir, const fs::path& out_dir,
                                        const core::ProgressOptions& progress) {
  config.ValidateOrThrow();
  internal::ViewSplit split = internal::LoadViewSplit(views_dir, config.image_px, config.training);
  io::RunFolderOptions folder;
  folder.config_file = "estimator_config.json";
  folder.what = "a cube estimator training";
  io::OpenRunFolder(out_dir, {{"estimator", ToJson(config)}, {"views", views_dir.string()}},
                    folder);

  CubeEstimatorSummary summary;
  summary.train_views = static_cast<int>(split.train.size());
  summary.val_views = static_cast<int>(split.val.size());
  const int64_t steps_per_epoch = split.steps_per_epoch;
  torch::manual_seed(config.training.seed);
  CubeRotationNet net(config.net);
  torch::optim::Adam optimizer(
      net->parameters(), torch::optim::AdamOptions(config.training.schedule.base_learning_rate));
  const learn::TrainingLoopConfig loop_config =
      internal::EpochLoopConfig(config.training, steps_per_epoch, "training the cube estimator");
  learn::TrainingLoop loop(loop_config, *net, optimizer, out_dir / "checkpoint",
                           out_dir / "metrics.jsonl");
  if (learn::CheckpointExists(out_dir / "checkpoint")) loop.Resume();
  CubeTask task(config, std::move(split.train), std::move(split.val), net, out_dir,
                steps_per_epoch);
  const learn::TrainingLoopResult run = loop.Run(task, progress);
  summary.steps = run.steps;
  summary.stop_reason = run.stop_reason;
  summary.seconds = run.train_time_s;
  // Every epoch's validation, this run's and a resumed training's earlier ones, from the log.
  for (const learn::MetricsEntry& entry : loop.log_entries()) {
    if (entry.values.count("val_error_deg") == 0) continue;
    CubeEstimatorEpoch epoch;
    epoch.step = entry.step;
    epoch.epoch = entry.step / steps_per_epoch;  // as the epochs/ folders are named
    epoch.val_error_deg = entry.values.at("val_error_deg");
    epoch.val_error_red_visible_deg = entry.values.count("val_error_red_visible_deg")
                                          ? entry.values.at("val_error_red_visible_deg")
                                          : 0.0;
    summary.epochs.push_back(epoch);
  }
  summary.best_val_error_deg = summary.epochs.empty() ? 0.0 : summary.epochs.front().val_error_deg;
  for (const CubeEstimatorEpoch& epoch : summary.epochs) {
    summary.best_val_error_deg = std::min(summary.best_val_error_deg, epoch.val_error_deg);
  }
  learn::TrainingCurveOptions curve;
  curve.title = "nbv cube estimator: training loss (rad) and validation error (deg)";
  curve.log_scale = true;
  try {
    learn::WriteTrainingCurvePng(loop.log_entries(), out_dir / "curve.png",
                                 {"loss", "val_error_deg"}, curve);
  } catch (const std::invalid_argument&) {
  }
  return summary;
}

struct CubePoseEstimator::State {
  CubeRotationNet net{nullptr};
  int image_px = 64;
};

CubePoseEstimator::CubePoseEstimator(std::unique_ptr<State> state) : state_(std::move(state)) {}
CubePoseEstimator::~CubePoseEstimator() = default;

std::unique_ptr<CubePoseEstimator> CubePoseEstimator::Load(const fs::path& folder) {
  const auto [dir, manifest] =
      internal::FindViewModel(folder, kCubeEstimatorModel, "cube estimator");
  const CubeEstimatorConfig config =
      CubeEstimatorConfigFromJson(manifest.config, dir.string() + ", manifest config");
  auto state = std::make_unique<State>();
  state->net = CubeRotationNet(config.net);
  state->image_px = config.image_px;
  learn::LoadCheckpoint(dir, *state->net, nullptr);
  state->net->eval();
  return std::unique_ptr<CubePoseEstimator>(new CubePoseEstimator(std::move(state)));
}

std::vector<Eigen::Matrix3d> CubePoseEstimator::EstimateRotations(
    const std::vector<cv::Mat>& images_bgr) {
  std::vector<cv::Mat> inputs;
  for (const cv::Mat& image : images_bgr) {
    GRASPOSE_CHECK_ARG(image.type() == CV_8UC3, "CubePoseEstimator: images must be CV_8UC3");
    cv::Mat resized;
    cv::resize(image, resized, cv::Size(state_->image_px, state_->image_px), 0, 0, cv::INTER_AREA);
    inputs.push_back(resized);
  }
  torch::NoGradGuard no_grad;
  const torch::Tensor R = state_->net->forward(learn::ImagesToTensor(inputs, torch::kCPU))
                              .to(torch::kFloat64)
                              .contiguous();
  std::vector<Eigen::Matrix3d> rotations;
  const double* data = R.data_ptr<double>();
  for (size_t i = 0; i < inputs.size(); ++i) {
    Eigen::Matrix3d M;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) M(r, c) = data[i * 9 + static_cast<size_t>(r * 3 + c)];
    }
    rotations.push_back(M);
  }
  return rotations;
}

std::vector<io::PoseEstimate> CubePoseEstimator::Estimate(const cv::Mat& image_bgr,
                                                          const camera::PinholeCamera& camera) {
  GRASPOSE_CHECK_ARG(image_bgr.cols == camera.width_px() && image_bgr.rows == camera.height_px(),
                     "CubePoseEstimator: the image is " << image_bgr.cols << " x " << image_bgr.rows
                                                        << ", the camera's " << camera.width_px()
                                                        << " x " << camera.height_px());
  io::PoseEstimate estimate;
  estimate.obj_id = 1;
  estimate.X_CO = geometry::RigidTransform::FromProjectedRotation(
      EstimateRotations({image_bgr}).front(), Eigen::Vector3d::Zero());
  estimate.score = 1.0;
  return {estimate};
}

}  // namespace graspose::nbv
