#include "graspose/cloth/train/edge_train.h"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "graspose/cloth/train/edge_data.h"
#include "graspose/core/enum_names.h"
#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/core/log.h"
#include "graspose/core/random.h"
#include "graspose/io/config_archive.h"
#include "graspose/io/json_config.h"
#include "graspose/io/run_folder.h"
#include "graspose/learn/checkpoint.h"
#include "graspose/learn/metrics_log.h"
#include "graspose/learn/torch_setup.h"
#include "graspose/learn/training_loop.h"

namespace graspose::cloth {

namespace fs = std::filesystem;
using core::Fixed;
using core::Percent;
using nlohmann::json;

namespace {

constexpr core::EnumName<EdgeLabelSource> kLabelSources[] = {{EdgeLabelSource::kColour, "colour"},
                                                             {EdgeLabelSource::kExact, "exact"}};
constexpr core::EnumName<MultiLabelWeighting> kWeightings[] = {
    {MultiLabelWeighting::kThesis, "thesis"}, {MultiLabelWeighting::kEdgePixels, "edge_pixels"}};
constexpr const char* kConfigFile = "edge_train_config.json";
constexpr const char* kSummaryFile = "edge_train_summary.json";
constexpr uint64_t kLocalStream = 0x6c6f63616c;
constexpr uint64_t kGlobalStream = 0x676c6f62;
constexpr uint64_t kValStream = 0x76616c;
constexpr int64_t kLogEvery = 10;
constexpr int kValWindowsPerPass = 8;

const std::vector<uint8_t>& LabelsOf(const EdgeSample& sample, EdgeLabelSource source) {
  return source == EdgeLabelSource::kExact ? sample.exact : sample.colour;
}

// A labelled edge pixel: (sample, pixel index).
using PixelRef = std::pair<int, int>;

// Patches and 0/1 targets of `pixels`, mirrored where `mirror` says.
std::pair<torch::Tensor, torch::Tensor> PatchBatch(const std::vector<EdgeSample>& samples,
                                                   const std::vector<PixelRef>& pixels,
                                                   const std::vector<bool>& mirror,
                                                   EdgeLabelSource source,
                                                   const EdgeInputConfig& input) {
  const int64_t n = static_cast<int64_t>(pixels.size());
  torch::Tensor patches = torch::empty({n, 1, input.patch_px, input.patch_px});
  torch::Tensor targets = torch::empty({n});
  for (int64_t k = 0; k < n; ++k) {
    const auto [s, i] = pixels[static_cast<size_t>(k)];
    const EdgeSample& sample = samples[static_cast<size_t>(s)];
    patches[k].copy_(ExtractPatches(sample.frame, {i}, input, mirror[static_cast<size_t>(k)])[0]);
    targets[k] = LabelsOf(sample, source)[static_cast<size_t>(i)] == kLabelPhysical ? 1.0f : 0.0f;
  }
  return {patches, targets};
}

// The parts both detectors' tasks share: data, config, output, summary.
struct TrainContext {
  const EdgeTrainConfig& config;
  const std::vector<EdgeSample>& train;
  const std::vector<EdgeSample>& val;
  std::string fingerprint;
  fs::path model_dir;
};

// What both detectors' tasks share: the validation's metrics and log line, and saving the
// best model under model/<name> with its manifest.
class DetectorTask : public learn::TrainingTask {
 public:
  DetectorTask(const TrainContext& context, torch::nn::Module& module, std::string name,
               const char* model, DetectorTrainResult& result)
      : context_(context),
        module_(module),
        name_(std::move(name)),
        model_(model),
        result_(result) {}

  void OnImprovement(int64_t step, const std::map<std::string, double>& metrics) override {
    learn::CheckpointManifest manifest = Manifest();
    manifest.step = step;
    manifest.epoch = EpochOf(step);
    for (const auto& [key, value] : metrics) manifest.metrics[key] = value;
    learn::SaveCheckpoint(context_.model_dir / name_, module_, nullptr, manifest);
  }

  learn::CheckpointManifest Manifest() const override {
    learn::CheckpointManifest manifest;
    manifest.model = model_;
    manifest.config = io::WriteConfig(context_.config.model);
    manifest.seed = static_cast<uint64_t>(context_.config.seed);
    manifest.dataset_fingerprint = context_.fingerprint;
    return manifest;
  }

 protected:
  // The metrics of a validation (mean loss, accuracy against the trained-on and the exact
  // labels), logged as one line.
  std::map<std::string, double> Metrics(int64_t step, double loss, const EdgeAccuracy& trained_on,
                                        const EdgeAccuracy& exact) {
    result_.last_accuracy = trained_on.Rate();
    GRASPOSE_LOG(kInfo) << "cloth train: " << name_ << " detector, step " << step << ": val loss "
                        << Fixed(loss, 4) << ", accuracy " << Percent(trained_on.Rate())
                        << " (exact labels " << Percent(exact.Rate()) << ")";
    return {{"val_loss", loss},
            {"val_accuracy", trained_on.Rate()},
            {"val_accuracy_exact", exact.Rate()}};
  }

  const TrainContext& context_;

 private:
  torch::nn::Module& module_;
  std::string name_;
  const char* model_;
  DetectorTrainResult& result_;
};

class LocalTask : public DetectorTask {
 public:
  LocalTask(const TrainContext& context, LocalEdgeNet net, DetectorTrainResult& result)
      : DetectorTask(context, *net, "local", kLocalEdgeModelName, result), net_(std::move(net)) {
    const EdgeLabelSource source = context.config.labels;
    for (size_t s = 0; s < context.train.size(); ++s) {
      const std::vector<uint8_t>& labels = LabelsOf(context.train[s], source);
      for (size_t i = 0; i < labels.size(); ++i) {
        if (labels[i] != kLabelBackground) {
          pixels_.emplace_back(static_cast<int>(s), static_cast<int>(i));
        }
      }
    }
    GRASPOSE_CHECK_ARG(!pixels_.empty(), "the training frames have no labelled edge pixels");
    // A fixed validation set: the same patches at every validation.
    std::vector<PixelRef> all;
    for (size_t s = 0; s < context.val.size(); ++s) {
      for (size_t i = 0; i < context.val[s].colour.size(); ++i) {
        if (LabelsOf(context.val[s], source)[i] != kLabelBackground) {
          all.emplace_back(static_cast<int>(s), static_cast<int>(i));
        }
      }
    }
    core::Rng rng = core::Rng(static_cast<uint64_t>(context.config.seed)).Fork(kValStream);
    std::shuffle(all.begin(), all.end(), rng.engine());
    all.resize(std::min(all.size(), static_cast<size_t>(context.config.val_patches)));
    val_pixels_ = std::move(all);
  }

  int64_t train_pixels() const { return static_cast<int64_t>(pixels_.size()); }

  learn::TrainingStepLosses Step(int64_t step) override {
    const auto start = std::chrono::steady_clock::now();
    core::Rng rng = core::Rng(static_cast<uint64_t>(context_.config.seed))
                        .Fork(kLocalStream)
                        .Fork(static_cast<uint64_t>(step));
    const int batch = context_.config.local.batch_size;
    std::vector<PixelRef> chosen(static_cast<size_t>(batch));
    std::vector<bool> mirror(static_cast<size_t>(batch));
    for (int k = 0; k < batch; ++k) {
      chosen[static_cast<size_t>(k)] =
          pixels_[static_cast<size_t>(rng.UniformInt(0, static_cast<int64_t>(pixels_.size()) - 1))];
      mirror[static_cast<size_t>(k)] = context_.config.mirror && rng.Bernoulli(0.5);
    }
    const auto [patches, targets] = PatchBatch(context_.train, chosen, mirror,
                                               context_.config.labels, context_.config.model.input);
    learn::TrainingStepLosses out;
    out.data_time_s = core::SecondsSince(start);
    const torch::Tensor logits = net_->forward(patches);
    out.loss = LocalEdgeLoss(logits, targets);
    const double accuracy =
        ((LocalPhysicalProbability(logits) >= 0.5).to(torch::kFloat32) == targets)
            .to(torch::kFloat32)
            .mean()
            .item<double>();
    out.values = {{"loss", out.loss.item<double>()}, {"accuracy", accuracy}};
    return out;
  }

  std::map<std::string, double> Validate(int64_t step) override {
    torch::NoGradGuard no_grad;
    net_->eval();
    double loss = 0.0;
    EdgeAccuracy trained_on, exact;
    constexpr size_t kChunk = 512;
    for (size_t first = 0; first < val_pixels_.size(); first += kChunk) {
      const size_t last = std::min(val_pixels_.size(), first + kChunk);
      const std::vector<PixelRef> chunk(val_pixels_.begin() + static_cast<long>(first),
                                        val_pixels_.begin() + static_cast<long>(last));
      const auto [patches, targets] =
          PatchBatch(context_.val, chunk, std::vector<bool>(chunk.size(), false),
                     context_.config.labels, context_.config.model.input);
      const torch::Tensor logits = net_->forward(patches);
      loss += LocalEdgeLoss(logits, targets).item<double>() * static_cast<double>(chunk.size());
      const torch::Tensor p = LocalPhysicalProbability(logits);
      for (size_t k = 0; k < chunk.size(); ++k) {
        const EdgeSample& sample = context_.val[static_cast<size_t>(chunk[k].first)];
        const size_t i = static_cast<size_t>(chunk[k].second);
        const std::vector<uint8_t> decision = {p[static_cast<int64_t>(k)].item<float>() >= 0.5f};
        trained_on.Add(decision, {LabelsOf(sample, context_.config.labels)[i]});
        exact.Add(decision, {sample.exact[i]});
      }
    }
    net_->train();
    return Metrics(step, loss / static_cast<double>(std::max<size_t>(1, val_pixels_.size())),
                   trained_on, exact);
  }

  int64_t EpochOf(int64_t step) const override {
    return step * context_.config.local.batch_size / static_cast<int64_t>(pixels_.size());
  }

  std::string Status(const std::map<std::string, double>& values) const override {
    return "loss " + Fixed(values.at("loss"), 3) + ", acc " + Percent(values.at("accuracy"));
  }

 private:
  LocalEdgeNet net_;
  std::vector<PixelRef> pixels_;
  std::vector<PixelRef> val_pixels_;
};

class GlobalTask : public DetectorTask {
 public:
  GlobalTask(const TrainContext& context, GlobalEdgeNet net, DetectorTrainResult& result)
      : DetectorTask(context, *net, "global", kGlobalEdgeModelName, result), net_(std::move(net)) {
    for (const EdgeSample& sample : context.train) {
      train_targets_.push_back(GlobalTargets(sample, LabelsOf(sample, context.config.labels),
                                             context.config.model.input));
    }
    for (const EdgeSample& sample : context.val) {
      val_targets_.push_back(GlobalTargets(sample, LabelsOf(sample, context.config.labels),
                                           context.config.model.input));
    }
  }

  learn::TrainingStepLosses Step(int64_t step) override {
    const auto start = std::chrono::steady_clock::now();
    core::Rng rng = core::Rng(static_cast<uint64_t>(context_.config.seed))
                        .Fork(kGlobalStream)
                        .Fork(static_cast<uint64_t>(step));
    std::vector<torch::Tensor> inputs, targets;
    for (int k = 0; k < context_.config.global.batch_size; ++k) {
      const size_t s =
          static_cast<size_t>(rng.UniformInt(0, static_cast<int64_t>(context_.train.size()) - 1));
      torch::Tensor input = context_.train[s].frame.global_input;
      torch::Tensor target = train_targets_[s];
      if (context_.config.mirror && rng.Bernoulli(0.5)) {
        input = input.flip({2});
        target = target.flip({2});
      }
      inputs.push_back(input);
      targets.push_back(target);
    }
    const torch::Tensor input = torch::stack(inputs);
    const torch::Tensor target = torch::stack(targets);
    learn::TrainingStepLosses out;
    out.data_time_s = core::SecondsSince(start);
    const GlobalEdgeOutputs outputs = net_->forward(input, true);
    const MultiLabelWeighting weighting = context_.config.global_weighting;
    out.loss = DeeplySupervisedLoss(outputs, target, context_.config.lambda, weighting);
    out.values = {{"loss", out.loss.item<double>()},
                  {"loss_out", MultiLabelLoss(outputs.out, target, weighting).item<double>()}};
    return out;
  }

  std::map<std::string, double> Validate(int64_t step) override {
    torch::NoGradGuard no_grad;
    net_->eval();
    double loss = 0.0;
    EdgeAccuracy trained_on, exact;
    for (size_t first = 0; first < context_.val.size(); first += kValWindowsPerPass) {
      const size_t last = std::min(context_.val.size(), first + kValWindowsPerPass);
      std::vector<torch::Tensor> inputs, targets;
      for (size_t s = first; s < last; ++s) {
        inputs.push_back(context_.val[s].frame.global_input);
        targets.push_back(val_targets_[s]);
      }
      const GlobalEdgeOutputs outputs = net_->forward(torch::stack(inputs), true);
      loss += DeeplySupervisedLoss(outputs, torch::stack(targets), context_.config.lambda,
                                   context_.config.global_weighting)
                  .item<double>() *
              static_cast<double>(last - first);
      const torch::Tensor probability = GlobalPhysicalProbability(outputs.out).contiguous();
      for (size_t s = first; s < last; ++s) {
        const EdgeSample& sample = context_.val[s];
        const torch::Tensor image = probability[static_cast<int64_t>(s - first)];
        const auto map = image.accessor<float, 2>();
        std::vector<uint8_t> decision(sample.frame.global_pixels.size());
        for (size_t i = 0; i < decision.size(); ++i) {
          const cv::Point2f q = sample.frame.global_pixels[i];
          const int64_t x = std::clamp<int64_t>(std::lround(q.x), 0, map.size(1) - 1);
          const int64_t y = std::clamp<int64_t>(std::lround(q.y), 0, map.size(0) - 1);
          decision[i] = map[y][x] >= 0.5f ? 1 : 0;
        }
        trained_on.Add(decision, LabelsOf(sample, context_.config.labels));
        exact.Add(decision, sample.exact);
      }
    }
    net_->train();
    return Metrics(step, loss / static_cast<double>(std::max<size_t>(1, context_.val.size())),
                   trained_on, exact);
  }

  int64_t EpochOf(int64_t step) const override {
    return step * context_.config.global.batch_size / static_cast<int64_t>(context_.train.size());
  }

 private:
  GlobalEdgeNet net_;
  std::vector<torch::Tensor> train_targets_;
  std::vector<torch::Tensor> val_targets_;
};

// Runs one detector's loop in `out_dir`/<name>_*; fills `result`.
void RunDetector(const std::string& name, torch::nn::Module& module, learn::TrainingTask& task,
                 const DetectorTrainConfig& detector, const EdgeTrainConfig& config,
                 const fs::path& out_dir, const std::string& fingerprint,
                 const core::ProgressOptions& progress, DetectorTrainResult& result,
                 bool* interrupted) {
  torch::optim::Adam optimizer(module.parameters(),
                               torch::optim::AdamOptions(detector.schedule.base_learning_rate)
                                   .weight_decay(config.weight_decay));
  learn::TrainingLoopConfig loop_config;
  loop_config.steps = detector.steps;
  loop_config.eval_every = detector.eval_every;
  loop_config.checkpoint_every = detector.checkpoint_every;
  loop_config.log_every = std::min(kLogEvery, detector.steps);
  loop_config.schedule = detector.schedule;
  loop_config.schedule.total_steps = std::max(detector.steps, detector.schedule.warmup_steps + 1);
  loop_config.early_stopping.patience = 1000000;
  loop_config.label = "training the " + name + " detector";
  learn::TrainingLoop loop(loop_config, module, optimizer, out_dir / (name + "_checkpoint"),
                           out_dir / (name + "_metrics.jsonl"));
  if (learn::CheckpointExists(out_dir / (name + "_checkpoint"))) {
    const learn::CheckpointManifest manifest = loop.Resume();
    GRASPOSE_CHECK_ARG(manifest.dataset_fingerprint == fingerprint,
                       core::Quote(out_dir.string())
                           << " was trained on other data (fingerprint "
                           << manifest.dataset_fingerprint << ", these datasets give "
                           << fingerprint << "); choose a new output folder");
  }
  const learn::TrainingLoopResult run = loop.Run(task, progress);
  result.steps = run.steps;
  result.steps_this_run = run.steps - run.first_step;
  result.stop_reason = run.stop_reason;
  result.seconds = run.train_time_s;
  *interrupted = run.stop_reason == "interrupted";
  const fs::path best = out_dir / "model" / name;
  if (learn::CheckpointExists(best)) {
    const learn::CheckpointManifest manifest = learn::ReadCheckpointManifest(best);
    result.best_step = manifest.step;
    result.best_loss = manifest.metrics.value("val_loss", 0.0);
    result.best_accuracy = manifest.metrics.value("val_accuracy", 0.0);
    result.best_accuracy_exact = manifest.metrics.value("val_accuracy_exact", 0.0);
  }
  learn::TrainingCurveOptions curve;
  curve.title = "cloth " + name + " edge detector";
  curve.log_scale = true;
  const std::vector<learn::MetricsEntry>& entries = loop.log_entries();
  try {
    learn::WriteTrainingCurvePng(entries, out_dir / (name + "_curve.png"), {"loss", "val_loss"},
                                 curve);
    curve.log_scale = false;
    curve.title += ": validation accuracy";
    learn::WriteTrainingCurvePng(entries, out_dir / (name + "_accuracy.png"),
                                 {"val_accuracy", "val_accuracy_exact"}, curve);
  } catch (const std::invalid_argument& error) {
    GRASPOSE_LOG(kWarning) << "cloth train: no " << name << " curve: " << error.what();
  }
}

std::string Fingerprint(const std::vector<ClothDatasetIndex>& indices) {
  std::ostringstream text;
  for (const ClothDatasetIndex& index : indices) {
    text << index.cloth << ":" << index.frames.size() << ":" << index.rounds << ";";
    for (const ClothDatasetFrame& f : index.frames) text << f.id << "," << f.round << ";";
  }
  std::ostringstream hex;
  hex << std::hex << std::hash<std::string>{}(text.str());
  return hex.str();
}

}  // namespace

const char* EdgeLabelSourceName(EdgeLabelSource source) {
  return core::EnumNameOf(kLabelSources, source, "EdgeLabelSource");
}

void DetectorTrainConfig::ValidateOrThrow(const std::string& name) const {
  GRASPOSE_CHECK_ARG(steps >= 1 && steps <= 10000000,
                     "EdgeTrainConfig: " << name << ".steps (" << steps << ") must be in [1, 1e7]");
  GRASPOSE_CHECK_ARG(
      batch_size >= 1 && batch_size <= 8192,
      "EdgeTrainConfig: " << name << ".batch_size (" << batch_size << ") must be in [1, 8192]");
  GRASPOSE_CHECK_ARG(
      eval_every >= 1 && checkpoint_every >= 1,
      "EdgeTrainConfig: " << name << ".eval_every and checkpoint_every must be >= 1");
  schedule.ValidateOrThrow();
}

template <typename Archive>
void Serialize(Archive& a, DetectorTrainConfig& c) {
  a.Field("steps", c.steps);
  a.Field("batch_size", c.batch_size);
  a.Object("schedule", c.schedule);
  a.Field("eval_every", c.eval_every);
  a.Field("checkpoint_every", c.checkpoint_every);
}

void EdgeTrainConfig::ValidateOrThrow() const {
  model.ValidateOrThrow();
  local.ValidateOrThrow("local");
  global.ValidateOrThrow("global");
  GRASPOSE_CHECK_ARG(lambda >= 0.0 && lambda <= 1.0,
                     "EdgeTrainConfig: lambda (" << lambda << ") must be in [0, 1]");
  GRASPOSE_CHECK_ARG(beta >= 0.0 && beta <= 1.0,
                     "EdgeTrainConfig: beta (" << beta << ") must be in [0, 1]");
  GRASPOSE_CHECK_ARG(val_fraction > 0.0 && val_fraction <= 0.5,
                     "EdgeTrainConfig: val_fraction (" << val_fraction << ") must be in (0, 0.5]");
  GRASPOSE_CHECK_ARG(max_frames >= 0,
                     "EdgeTrainConfig: max_frames (" << max_frames << ") must be >= 0");
  GRASPOSE_CHECK_ARG(
      val_patches >= 64 && val_patches <= 100000,
      "EdgeTrainConfig: val_patches (" << val_patches << ") must be in [64, 100000]");
  GRASPOSE_CHECK_ARG(weight_decay >= 0.0 && weight_decay < 1.0,
                     "EdgeTrainConfig: weight_decay (" << weight_decay << ") must be in [0, 1)");
  GRASPOSE_CHECK_ARG(seed >= 0, "EdgeTrainConfig: seed (" << seed << ") must be >= 0");
  GRASPOSE_CHECK_ARG(threads >= 0 && threads <= 1024,
                     "EdgeTrainConfig: threads (" << threads << ") must be in [0, 1024]");
}

template <typename Archive>
void Serialize(Archive& a, EdgeTrainConfig& c) {
  a.Object("model", c.model);
  a.Object("local", c.local);
  a.Object("global", c.global);
  a.Field("lambda", c.lambda);
  a.Enum("global_weighting", c.global_weighting, kWeightings, "loss weighting");
  a.Field("beta", c.beta);
  a.Enum("labels", c.labels, kLabelSources, "label source");
  a.Field("val_fraction", c.val_fraction);
  a.Field("max_frames", c.max_frames);
  a.Field("val_patches", c.val_patches);
  a.Field("mirror", c.mirror);
  a.Field("weight_decay", c.weight_decay);
  a.Field("seed", c.seed);
  a.Field("threads", c.threads);
}
GRASPOSE_INSTANTIATE_SERIALIZE(EdgeTrainConfig);

json ToJson(const EdgeTrainSummary& s) {
  const auto detector = [](const DetectorTrainResult& r) {
    return json{{"steps", r.steps},
                {"steps_this_run", r.steps_this_run},
                {"stop_reason", r.stop_reason},
                {"best_step", r.best_step},
                {"best_val_loss", r.best_loss},
                {"best_val_accuracy", r.best_accuracy},
                {"best_val_accuracy_exact", r.best_accuracy_exact},
                {"last_val_accuracy", r.last_accuracy},
                {"train_time_s", r.seconds}};
  };
  return {{"out_dir", s.out_dir.string()},
          {"train_frames", s.train_frames},
          {"val_frames", s.val_frames},
          {"train_edge_pixels", s.train_edge_pixels},
          {"resumed", s.resumed},
          {"local", detector(s.local)},
          {"global", detector(s.global)},
          {"fused_val_accuracy", s.fused_accuracy},
          {"fused_val_accuracy_exact", s.fused_accuracy_exact},
          {"interrupted", s.interrupted},
          {"elapsed_s", s.elapsed_s}};
}

EdgeTrainSummary TrainEdgeDetectors(const std::vector<fs::path>& datasets,
                                    const EdgeTrainConfig& config, const fs::path& out_dir,
                                    const core::ProgressOptions& progress) {
  const auto start = std::chrono::steady_clock::now();
  config.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(!datasets.empty(), "no cloth dataset to train on");

  // Data: the last rounds of each dataset are held out.
  std::vector<ClothDatasetIndex> indices;
  for (const fs::path& dir : datasets) indices.push_back(ReadClothDataset(dir));
  for (const ClothDatasetIndex& index : indices) {
    GRASPOSE_CHECK_ARG(index.rounds >= 2, "cloth dataset " << core::Quote(index.dir.string())
                                                           << " has " << index.rounds
                                                           << " round; at least 2 are needed "
                                                              "to hold one out for validation");
  }
  const std::string fingerprint = Fingerprint(indices);
  io::RunFolderOptions run;
  run.config_file = kConfigFile;
  run.what = "an edge training run";
  run.volatile_fields = {"threads"};
  run.resolve = [](const json& stored, const std::string& source) {
    return io::WriteConfig(io::ReadConfig<EdgeTrainConfig>(stored, source));
  };
  EdgeTrainSummary summary;
  summary.out_dir = out_dir;
  summary.resumed = io::OpenRunFolder(out_dir, io::WriteConfig(config), run);

  learn::TorchConfig torch_config;
  torch_config.device = "cpu";
  torch_config.seed = static_cast<uint64_t>(config.seed);
  torch_config.threads = config.threads;
  const learn::TorchRuntime runtime = learn::SetUpTorch(torch_config);

  std::vector<EdgeSample> train, val;
  for (size_t d = 0; d < indices.size(); ++d) {
    const ClothDatasetIndex& index = indices[d];
    const int val_rounds =
        std::max(1, static_cast<int>(std::lround(config.val_fraction * index.rounds)));
    std::vector<ClothDatasetFrame> train_frames, val_frames;
    for (const ClothDatasetFrame& f : index.frames) {
      (f.round >= index.rounds - val_rounds ? val_frames : train_frames).push_back(f);
    }
    if (config.max_frames > 0 &&
        static_cast<int>(train.size() + train_frames.size()) > config.max_frames) {
      // Spread the kept frames over the rounds (every k-th), as a smaller filming would.
      const size_t keep =
          static_cast<size_t>(std::max(0, config.max_frames - static_cast<int>(train.size())));
      std::vector<ClothDatasetFrame> kept;
      for (size_t k = 0; k < keep; ++k)
        kept.push_back(train_frames[k * train_frames.size() / keep]);
      train_frames = std::move(kept);
    }
    for (EdgeSample& s : LoadEdgeSamples(index, train_frames, static_cast<int>(d), config.model,
                                         config.threads, progress)) {
      train.push_back(std::move(s));
    }
    for (EdgeSample& s : LoadEdgeSamples(index, val_frames, static_cast<int>(d), config.model,
                                         config.threads, progress)) {
      val.push_back(std::move(s));
    }
  }
  GRASPOSE_CHECK_ARG(!train.empty() && !val.empty(), "no usable training or validation frames ("
                                                         << train.size() << " and " << val.size()
                                                         << ")");
  summary.train_frames = static_cast<int>(train.size());
  summary.val_frames = static_cast<int>(val.size());
  for (const EdgeSample& s : train)
    summary.train_edge_pixels += static_cast<int64_t>(s.colour.size());
  GRASPOSE_LOG(kInfo) << "cloth train: " << train.size() << " training frames ("
                      << summary.train_edge_pixels << " edge pixels), " << val.size()
                      << " validation frames; " << runtime.Describe();

  const fs::path model_dir = out_dir / "model";
  fs::create_directories(model_dir);
  WriteEdgeModelFile(model_dir, config.model);
  const TrainContext context{config, train, val, fingerprint, model_dir};

  LocalEdgeNet local;
  LocalTask local_task(context, local, summary.local);
  RunDetector("local", *local, local_task, config.local, config, out_dir, fingerprint, progress,
              summary.local, &summary.interrupted);
  if (!summary.interrupted) {
    // Seeded here, so its first weights do not depend on what ran before (a resumed run).
    learn::SeedTorch(static_cast<uint64_t>(config.seed) ^ kGlobalStream);
    GlobalEdgeNet global(config.model.global_net);
    GlobalTask global_task(context, global, summary.global);
    RunDetector("global", *global, global_task, config.global, config, out_dir, fingerprint,
                progress, summary.global, &summary.interrupted);
  }
  if (!summary.interrupted) {
    // The model as it will be used: both detectors at their best, fused.
    const EdgeClassifier model = EdgeClassifier::Load(model_dir);
    EdgeClassifyOptions options;
    options.beta = config.beta;
    EdgeAccuracy trained_on, exact;
    for (const EdgeSample& sample : val) {
      const ClassifiedEdges out = model.Classify(sample.frame, options);
      trained_on.Add(out.physical, LabelsOf(sample, config.labels));
      exact.Add(out.physical, sample.exact);
    }
    summary.fused_accuracy = trained_on.Rate();
    summary.fused_accuracy_exact = exact.Rate();
    GRASPOSE_LOG(kInfo) << "cloth train: fused (beta " << config.beta << ") validation accuracy "
                        << Percent(trained_on.Rate()) << " (exact labels " << Percent(exact.Rate())
                        << ")";
  }
  summary.elapsed_s = core::SecondsSince(start);
  io::WriteJsonFile(out_dir / kSummaryFile, ToJson(summary));
  return summary;
}

}  // namespace graspose::cloth
