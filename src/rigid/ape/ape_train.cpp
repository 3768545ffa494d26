#include "graspose/rigid/ape/ape_train.h"

#include <torch/nn/functional/loss.h>
#include <torch/optim/adam.h>
#include <torch/types.h>
#include <torch/utils.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <sstream>

#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/core/log.h"
#include "graspose/core/math.h"
#include "graspose/core/process.h"
#include "graspose/io/json_config.h"
#include "graspose/io/run_folder.h"
#include "graspose/learn/checkpoint.h"
#include "graspose/learn/data_loader.h"
#include "graspose/learn/distributed.h"
#include "graspose/learn/heatmap.h"
#include "graspose/learn/metrics_log.h"
#include "graspose/learn/rotation_layers.h"
#include "graspose/learn/torch_setup.h"
#include "graspose/learn/trainer.h"
#include "graspose/learn/training_loop.h"
#include "graspose/rigid/ape/ape_data.h"
#include "graspose/rigid/ape/ape_network.h"

namespace graspose::rigid {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

using core::kPi;
// Training losses are averaged and logged every this many steps.
constexpr int64_t kLogEvery = 20;
// Validation samples draw from this stream of the seed, apart from the training samples.
constexpr uint64_t kValidationStream = 0x76616c;

using core::Fixed;

// The fields that may change between a run and its resumption.
// Background sources for training and validation: a folder's images are split 4:1, the
// procedural generators serve both (validation draws come from another stream).
std::pair<BackgroundSource, BackgroundSource> SplitBackgrounds(const ApeDataConfig& data) {
  const std::string& folder = data.backgrounds_dir;
  if (folder.empty()) return {BackgroundSource::Procedural(), BackgroundSource::Procedural()};
  const BackgroundSource all = BackgroundSource::FromFolder(folder);
  std::vector<fs::path> train, val;
  for (size_t i = 0; i < all.image_files().size(); ++i) {
    (i % 5 == 4 ? val : train).push_back(all.image_files()[i]);
  }
  GRASPOSE_CHECK_ARG(!val.empty() && !train.empty(),
                     "background folder " << core::Quote(folder) << " has "
                                          << all.image_files().size()
                                          << " images; training needs at least 5 (every "
                                             "5th is kept for validation)");
  const double share = data.procedural_background_probability;
  return {BackgroundSource::FromFiles(folder, train).WithProceduralShare(share),
          BackgroundSource::FromFiles(folder, val).WithProceduralShare(share)};
}

learn::CheckpointManifest MakeManifest(const ApeTrainConfig& config, const ObjectConfig& object,
                                       double diameter_m, const std::string& fingerprint,
                                       int64_t step, int64_t epoch) {
  learn::CheckpointManifest manifest;
  manifest.model = "ape";
  manifest.config = {
      {"network", ToJson(config.network)}, {"object", ToJson(object)}, {"diameter_m", diameter_m}};
  manifest.seed = static_cast<uint64_t>(config.seed);
  manifest.step = step;
  manifest.epoch = epoch;
  manifest.dataset_fingerprint = fingerprint;
  return manifest;
}

json ValidationMetrics(const ApeValidation& v) {
  return {{"val_loss", v.loss},
          {"val_detector_iou", v.detector_iou},
          {"val_box_iou", v.box_iou},
          {"val_position_error_cm", v.position_error_cm},
          {"val_rotation_error_deg", v.rotation_error_deg},
          {"val_5cm5deg", v.rate_5cm5deg}};
}

// The validation set, made once: its samples are the same at every evaluation.
struct ValidationSet {
  std::vector<ApeBatch> batches;
  std::vector<std::vector<int64_t>> indices;  // Record index of every sample, per batch.
  std::vector<std::vector<CropWindow>> windows;
};

ValidationSet MakeValidationSet(const ApeSampler& sampler, const ApeNetworkConfig& network,
                                int batch_size, uint64_t seed) {
  ValidationSet set;
  for (int64_t begin = 0; begin < sampler.size(); begin += batch_size) {
    std::vector<ApeSample> samples;
    std::vector<int64_t> indices;
    std::vector<CropWindow> windows;
    for (int64_t i = begin; i < std::min<int64_t>(sampler.size(), begin + batch_size); ++i) {
      core::Rng rng = learn::SampleRng(seed ^ kValidationStream, 0, i);
      samples.push_back(sampler.Make(i, rng));
      indices.push_back(i);
      windows.push_back(samples.back().window);
    }
    set.batches.push_back(CollateApeSamples(samples, network));
    set.indices.push_back(std::move(indices));
    set.windows.push_back(std::move(windows));
  }
  return set;
}

ApeValidation Validate(ApeNetworkImpl& network, const ValidationSet& set, const ApeSampler& sampler,
                       const ApeTrainConfig& config, double diameter_m, const c10::Device& device,
                       int64_t step) {
  torch::NoGradGuard no_grad;
  network.eval();
  ApeValidation result;
  result.step = step;
  int64_t count = 0;
  int64_t within = 0;
  const ApeNetworkConfig& net = config.network;
  for (size_t b = 0; b < set.batches.size(); ++b) {
    const ApeBatch batch = set.batches[b].To(device);
    const ApeLosses losses = ComputeApeLosses(network, batch, config.loss);
    const int64_t n = batch.size();
    result.loss += losses.total.item<double>() * static_cast<double>(n);
    // Detector boxes (detector-input pixels).
    const std::vector<DetectorBox> boxes = DecodeDetectorBoxes(losses.detector_output, net);
    const torch::Tensor centres = set.batches[b].detector_centres;
    const torch::Tensor sizes = set.batches[b].detector_sizes;
    // Position and rotation.
    const torch::Tensor position_peaks = learn::SubpixelPeak(losses.position_heatmaps.cpu());
    const torch::Tensor depths = losses.predicted_depths.cpu();
    const torch::Tensor refined = losses.predicted_boxes.defined()
                                      ? losses.predicted_boxes.cpu().to(torch::kFloat64)
                                      : torch::Tensor();
    const torch::Tensor true_boxes = set.batches[b].boxes.to(torch::kFloat64);
    const torch::Tensor angles =
        learn::GeodesicAngles(losses.predicted_rotations, batch.rotations).cpu();
    for (int64_t i = 0; i < n; ++i) {
      const Eigen::Vector2d centre = HeatmapToInputPixels(
          Eigen::Vector2d(centres[i][0].item<double>(), centres[i][1].item<double>()));
      const double tw = sizes[i][0].item<double>() * net.detector_width_px;
      const double th = sizes[i][1].item<double>() * net.detector_height_px;
      const geometry::Box2 truth{centre.x() - tw / 2, centre.y() - th / 2, centre.x() + tw / 2,
                                 centre.y() + th / 2};
      const geometry::Box2& predicted = boxes[static_cast<size_t>(i)].box;
      result.detector_iou += predicted.IoU(truth);
      if (refined.defined()) {
        auto read = [&](const torch::Tensor& boxes) {
          return DecodeCropBox(
              Eigen::Vector4d(boxes[i][0].item<double>(), boxes[i][1].item<double>(),
                              boxes[i][2].item<double>(), boxes[i][3].item<double>()),
              net.crop_size_px);
        };
        result.box_iou += read(refined).IoU(read(true_boxes));
      }

      const int64_t index = set.indices[b][static_cast<size_t>(i)];
      const ApeImageRecord& record = sampler.records()[static_cast<size_t>(index)];
      const CropWindow& window = set.windows[b][static_cast<size_t>(i)];
      const camera::PinholeCamera camera(record.intrinsics);
      const Eigen::Vector2d in_crop = HeatmapToInputPixels(Eigen::Vector2d(
          position_peaks[i][0].item<double>(), position_peaks[i][1].item<double>()));
      const double tz = std::max(1e-3, DepthFromNormalised(depths[i].item<double>(), window,
                                                           record.intrinsics, diameter_m));
      const Eigen::Vector3d t =
          camera.PositionFromCentreAndDepth(window.CropToImage(in_crop, net.crop_size_px), tz);
      // The anchor's position (the origin's needs the estimated rotation, which the SVD
      // layer's angles below do not give back).
      const double position_error = (t - sampler.AnchorInCamera(index)).norm();
      const double angle_deg = angles[i].item<double>() * 180.0 / kPi;
      result.position_error_cm += 100.0 * position_error;
      result.rotation_error_deg += angle_deg;
      if (position_error <= 0.05 && angle_deg <= 5.0) ++within;
      ++count;
    }
  }
  const double total = static_cast<double>(std::max<int64_t>(1, count));
  result.loss /= total;
  result.detector_iou /= total;
  result.box_iou /= total;
  result.position_error_cm /= total;
  result.rotation_error_deg /= total;
  result.rate_5cm5deg = static_cast<double>(within) / total;
  network.train();
  return result;
}

ApeValidation ValidationFromMetrics(const json& metrics, int64_t step) {
  ApeValidation v;
  v.step = step;
  v.loss = metrics.value("val_loss", 0.0);
  v.detector_iou = metrics.value("val_detector_iou", 0.0);
  v.box_iou = metrics.value("val_box_iou", 0.0);
  v.position_error_cm = metrics.value("val_position_error_cm", 0.0);
  v.rotation_error_deg = metrics.value("val_rotation_error_deg", 0.0);
  v.rate_5cm5deg = metrics.value("val_5cm5deg", 0.0);
  return v;
}

// Opens the run folder; true when it holds a checkpoint of the same config to resume from.
bool PrepareOutput(const fs::path& out_dir, const ApeTrainConfig& config) {
  io::RunFolderOptions options;
  options.config_file = kApeTrainConfigFile;
  options.what = "a training run";
  options.volatile_fields = {"loader_workers", "device", "threads"};
  options.resolve = [](const json& stored, const std::string& source) {
    return ToJson(ApeTrainConfigFromJson(stored, source));
  };
  return io::OpenRunFolder(out_dir, ToJson(config), options) &&
         learn::CheckpointExists(out_dir / kApeCheckpointDir);
}

// APE as a task of the training loop: batches from the loader, the four networks' losses,
// the validation set, and the best model saved for use.
class ApeTrainingTask : public learn::TrainingTask {
 public:
  ApeTrainingTask(ApeNetwork network, const ApeTrainConfig& config, const ObjectConfig& object,
                  double diameter_m, std::string fingerprint, const c10::Device& device,
                  learn::DataLoader<ApeSample, ApeBatch>& loader, const ValidationSet& validation,
                  const ApeSampler& val_sampler, fs::path model_dir, ApeTrainSummary& summary)
      : network_(std::move(network)),
        config_(config),
        object_(object),
        diameter_m_(diameter_m),
        fingerprint_(std::move(fingerprint)),
        device_(device),
        loader_(loader),
        validation_(validation),
        val_sampler_(val_sampler),
        model_dir_(std::move(model_dir)),
        summary_(summary) {}

  learn::TrainingStepLosses Step(int64_t step) override { return MicroStep(step, 0, 1); }

  learn::TrainingStepLosses MicroStep(int64_t step, int micro_batch, int micro_batches) override {
    learn::TrainingStepLosses out;
    if (micro_batch == 0) {
      const int64_t batches_per_epoch = loader_.batches_per_epoch();
      const int64_t epoch = step / batches_per_epoch;
      if (epoch != loader_epoch_) {
        loader_.StartEpoch(epoch, step % batches_per_epoch);
        loader_epoch_ = epoch;
      }
      const auto wait_start = std::chrono::steady_clock::now();
      batch_ = loader_.Next();
      out.data_time_s = core::SecondsSince(wait_start);
      GRASPOSE_CHECK_INTERNAL(batch_.has_value(),
                              "the data loader ended epoch " << epoch << " early");
    }
    GRASPOSE_CHECK_INTERNAL(batch_.has_value(), "micro-batch " << micro_batch << " of step " << step
                                                               << " has no batch");
    const int64_t part = batch_->size() / micro_batches;
    const ApeBatch batch =
        micro_batches == 1 ? *batch_ : batch_->Slice(micro_batch * part, (micro_batch + 1) * part);
    ApeLosses losses;
    try {
      losses = ComputeApeLosses(*network_, batch.To(device_), config_.loss);
    } catch (const std::invalid_argument& error) {
      // The SVD layer rejects a non-finite network output: the weights have diverged.
      if (std::string(error.what()).find("finite") == std::string::npos) throw;
      out.values = {{"rotation", std::numeric_limits<double>::quiet_NaN()}};
      return out;
    }
    out.loss = losses.total;
    out.values = {{"loss", losses.total.item<double>()},
                  {"loss_detector", losses.detector.item<double>()},
                  {"loss_position", losses.position.item<double>()},
                  {"loss_depth", losses.depth.item<double>()},
                  {"loss_box", losses.box.item<double>()},
                  {"loss_rotation", losses.rotation.item<double>()}};
    return out;
  }

  std::map<std::string, double> Validate(int64_t step) override {
    const ApeValidation v =
        rigid::Validate(*network_, validation_, val_sampler_, config_, diameter_m_, device_, step);
    summary_.last = v;
    GRASPOSE_LOG(kInfo) << "train: step " << step << ": val loss " << Fixed(v.loss, 4)
                        << ", box IoU " << Fixed(v.detector_iou, 3) << " (refined "
                        << Fixed(v.box_iou, 3) << "), position " << Fixed(v.position_error_cm, 2)
                        << " cm, rotation " << Fixed(v.rotation_error_deg, 2) << " deg, 5cm/5deg "
                        << Fixed(100.0 * v.rate_5cm5deg, 1) << "%";
    std::map<std::string, double> metrics;
    const json values = ValidationMetrics(v);
    for (const auto& item : values.items()) {
      metrics[item.key()] = item.value().get<double>();
    }
    return metrics;
  }

  void OnImprovement(int64_t step, const std::map<std::string, double>& metrics) override {
    learn::CheckpointManifest manifest = Manifest();
    manifest.step = step;
    manifest.epoch = EpochOf(step);
    for (const auto& [name, value] : metrics) manifest.metrics[name] = value;
    learn::SaveCheckpoint(model_dir_, *network_, nullptr, manifest);
    summary_.best = summary_.last;
  }

  learn::CheckpointManifest Manifest() const override {
    return MakeManifest(config_, object_, diameter_m_, fingerprint_, 0, 0);
  }

  int64_t EpochOf(int64_t step) const override { return step / loader_.batches_per_epoch(); }

  void AddDerivedValues(std::map<std::string, double>* means) const override {
    (*means)["loss_rotation_deg"] = (*means)["loss_rotation"] * 180.0 / kPi;
  }

  std::string Status(const std::map<std::string, double>& values) const override {
    return "loss " + Fixed(values.at("loss"), 3) + ", rot " +
           Fixed(values.at("loss_rotation") * 180.0 / kPi, 1) + " deg";
  }

 private:
  ApeNetwork network_;
  const ApeTrainConfig& config_;
  const ObjectConfig& object_;
  double diameter_m_;
  std::string fingerprint_;
  c10::Device device_;
  learn::DataLoader<ApeSample, ApeBatch>& loader_;
  const ValidationSet& validation_;
  const ApeSampler& val_sampler_;
  fs::path model_dir_;
  ApeTrainSummary& summary_;
  int64_t loader_epoch_ = -1;
  std::optional<ApeBatch> batch_;  // This step's batch, cut into micro-batches.
};

}  // namespace

json ToJson(const ApeValidation& v) {
  json out = ValidationMetrics(v);
  out["step"] = v.step;
  return out;
}

json ToJson(const ApeTrainSummary& summary) {
  return {{"out_dir", summary.out_dir.string()},
          {"train_images", summary.train_images},
          {"val_images", summary.val_images},
          {"steps", summary.steps},
          {"steps_this_run", summary.steps_this_run},
          {"resumed", summary.resumed},
          {"stop_reason", summary.stop_reason},
          {"best", ToJson(summary.best)},
          {"last", ToJson(summary.last)},
          {"elapsed_s", summary.elapsed_s},
          {"steps_per_s", summary.steps_per_s}};
}

int DefaultTrainingThreads(int hardware_threads, int loader_workers) {
  // On 2 cores two OpenMP threads and the loader's workers take turns on the cores, and an
  // OpenMP thread spins while its partner waits (41% of the CPU samples in a profile); one
  // thread runs the networks without waiting, while the workers prepare the next batches.
  return std::max(1, hardware_threads - std::max(0, loader_workers));
}

ApeTrainSummary TrainApe(const std::vector<fs::path>& train_splits, const ObjectConfig& object,
                         const ApeTrainConfig& config, const fs::path& out_dir,
                         const core::ProgressOptions& progress,
                         const learn::DistributedConfig& distributed) {
  const auto start = std::chrono::steady_clock::now();
  config.ValidateOrThrow();
  object.ValidateOrThrow();

  // Data.
  std::vector<ApeImageRecord> records =
      ListApeImages(train_splits, object.obj_id, object.Box(), config.data.blend.mask_source);
  std::string folders;
  for (const fs::path& split : train_splits) {
    folders += (folders.empty() ? "" : ", ") + core::Quote(split.string());
  }
  GRASPOSE_CHECK_ARG(!records.empty(), "no labelled images of object "
                                           << core::Quote(object.name) << " (obj_id "
                                           << object.obj_id << ") in " << folders
                                           << ": the dataset is empty or labels another object");
  std::vector<ApeImageRecord> train_records, val_records;
  SplitTrainVal(records, config.data.val_fraction, &train_records, &val_records);
  GRASPOSE_CHECK_ARG(!train_records.empty(), "no training images left after holding out "
                                                 << val_records.size() << " for validation");
  GRASPOSE_CHECK_ARG(
      !val_records.empty() || config.data.val_fraction == 0.0,
      "too few labelled images (" << records.size() << ") to hold out views for validation");
  if (val_records.empty()) val_records.push_back(train_records.back());
  const std::string fingerprint = FingerprintRecords(records);
  const double diameter_m = object.BoxDiameter();
  // Data-parallel training: a step's batch is world_size x batch_size samples, of which this
  // rank makes its part; the ranks check that they train the same way on the same data.
  distributed.ValidateOrThrow();
  const int world_size = distributed.world_size;
  const int64_t global_batch = static_cast<int64_t>(config.batch_size) * world_size;
  GRASPOSE_CHECK_ARG(world_size == 1 || static_cast<int64_t>(train_records.size()) >= global_batch,
                     "data-parallel training over " << world_size << " ranks at batch_size "
                                                    << config.batch_size << " needs at least "
                                                    << global_batch << " training images, got "
                                                    << train_records.size());
  std::unique_ptr<learn::DistributedGroup> group;
  if (distributed.enabled()) {
    group = std::make_unique<learn::DistributedGroup>(distributed);
    json shared_config = ToJson(config);
    for (const char* field : {"loader_workers", "device", "threads"}) shared_config.erase(field);
    core::Fnv1a config_hash;
    config_hash.Mix(shared_config.dump());
    group->CheckSame("training config", config_hash.Hex());
    group->CheckSame("data fingerprint", fingerprint);
  }
  const auto [train_backgrounds, val_backgrounds] = SplitBackgrounds(config.data);

  // Output folder, torch, network, optimizer.
  const bool resume = PrepareOutput(out_dir, config);
  WriteObjectFile(out_dir / "object.json", object);
  learn::TorchConfig torch_config;
  torch_config.device = config.device;
  torch_config.seed = static_cast<uint64_t>(config.seed);
  torch_config.threads =
      config.threads > 0 ? config.threads
                         : DefaultTrainingThreads(core::HardwareThreads(), config.loader_workers);
  const learn::TorchRuntime runtime = learn::SetUpTorch(torch_config);
  ApeNetwork network(config.network);
  network->to(runtime.device);
  torch::optim::Adam optimizer(network->parameters(),
                               torch::optim::AdamOptions(config.schedule.base_learning_rate)
                                   .weight_decay(config.weight_decay));
  learn::TrainingLoopConfig loop_config;
  loop_config.steps = config.steps;
  loop_config.eval_every = config.eval_every;
  loop_config.checkpoint_every = config.checkpoint_every;
  loop_config.log_every = kLogEvery;
  loop_config.schedule = config.schedule;
  loop_config.early_stopping = config.early_stopping;
  loop_config.early_stopping_metric = "val_loss";
  loop_config.micro_batches = config.micro_batches;
  const fs::path checkpoint_dir = out_dir / kApeCheckpointDir;
  const fs::path model_dir = out_dir / kApeModelDir;
  learn::TrainingLoop loop(loop_config, *network, optimizer, checkpoint_dir,
                           out_dir / kApeMetricsFile);

  ApeTrainSummary summary;
  summary.out_dir = out_dir;
  summary.train_images = static_cast<int64_t>(train_records.size());
  summary.val_images = static_cast<int64_t>(val_records.size());
  if (resume) {
    const learn::CheckpointManifest manifest = loop.Resume();
    GRASPOSE_CHECK_ARG(manifest.dataset_fingerprint == fingerprint,
                       core::Quote(out_dir.string())
                           << " was trained on other data (fingerprint "
                           << manifest.dataset_fingerprint << ", these images give " << fingerprint
                           << "); choose a new output folder");
    if (learn::CheckpointExists(model_dir)) {
      const learn::CheckpointManifest best = learn::ReadCheckpointManifest(model_dir);
      summary.best = ValidationFromMetrics(best.metrics, best.step);
    }
    summary.resumed = true;
    GRASPOSE_LOG(kInfo) << "train: resuming " << core::Quote(out_dir.string()) << " at step "
                        << loop.step() << " of " << config.steps;
  }

  const Eigen::Vector3d anchor_O = PoseAnchorInObject(config.network.anchor, object.Box());
  ApeSampler train_sampler(train_records, config.network, config.data, train_backgrounds,
                           diameter_m, true, anchor_O);
  ApeSampler val_sampler(val_records, config.network, config.data, val_backgrounds, diameter_m,
                         false, anchor_O);
  train_sampler.Preload(progress);
  val_sampler.Preload(progress);
  const ValidationSet validation = MakeValidationSet(val_sampler, config.network, config.batch_size,
                                                     static_cast<uint64_t>(config.seed));
  GRASPOSE_LOG(kInfo) << "train: " << train_records.size() << " training and " << val_records.size()
                      << " validation images of " << core::Quote(object.name) << "; "
                      << train_backgrounds.Describe() << "; " << runtime.Describe();

  learn::DataLoaderConfig loader_config;
  loader_config.batch_size = global_batch;
  loader_config.num_workers = config.loader_workers;
  loader_config.prefetch_batches = 4;
  loader_config.shuffle = true;
  loader_config.drop_last = static_cast<int64_t>(train_records.size()) >= global_batch;
  const ApeNetworkConfig network_config = config.network;
  learn::DataLoader<ApeSample, ApeBatch> loader(
      train_sampler.size(), static_cast<uint64_t>(config.seed), loader_config,
      [&train_sampler](int64_t index, core::Rng& rng) { return train_sampler.Make(index, rng); },
      [network_config](std::vector<ApeSample> samples) {
        return CollateApeSamples(samples, network_config);
      },
      learn::DataShard{world_size, distributed.rank});
  ApeTrainingTask task(network, config, object, diameter_m, fingerprint, runtime.device, loader,
                       validation, val_sampler, model_dir, summary);
  loop.SetDistributed(group.get());
  const learn::TrainingLoopResult result = loop.Run(task, progress);
  if (result.stop_reason == "early_stopping") {
    GRASPOSE_LOG(kInfo) << "train: stopping early at step " << result.steps << ": the validation "
                        << "loss has not improved for " << config.early_stopping.patience
                        << " evaluations (best at step " << loop.early_stopping().best_step()
                        << ")";
  }
  summary.stop_reason = result.stop_reason;

  summary.steps = result.steps;
  summary.steps_this_run = result.steps - result.first_step;
  summary.elapsed_s = core::SecondsSince(start);
  summary.steps_per_s = result.run_s > 0.0 ? summary.steps_this_run / result.run_s : 0.0;
  const std::vector<learn::MetricsEntry>& entries = loop.log_entries();
  try {
    learn::TrainingCurveOptions curve;
    curve.log_scale = true;
    curve.title = "APE training: " + object.name;
    learn::WriteTrainingCurvePng(entries, out_dir / kApeCurveFile,
                                 {"loss", "val_loss", "loss_rotation", "loss_depth"}, curve);
  } catch (const std::invalid_argument& error) {
    GRASPOSE_LOG(kWarning) << "train: no training curve: " << error.what();
  }
  io::WriteJsonFile(out_dir / kApeSummaryFile, ToJson(summary));
  return summary;
}

}  // namespace graspose::rigid
