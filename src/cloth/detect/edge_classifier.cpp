#include "graspose/cloth/detect/edge_classifier.h"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/io/camera_file.h"
#include "graspose/io/config_archive.h"
#include "graspose/io/json_config.h"
#include "graspose/learn/checkpoint.h"

namespace graspose::cloth {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr const char* kEdgeModelFormat = "graspose_cloth_edge_model_v1";

// Bilinear sample of a [H, W] map at a fractional pixel (clamped to the map).
float Bilinear(const torch::TensorAccessor<float, 2>& map, cv::Point2f p) {
  const int64_t h = map.size(0);
  const int64_t w = map.size(1);
  const float x = std::clamp(p.x, 0.0f, static_cast<float>(w - 1));
  const float y = std::clamp(p.y, 0.0f, static_cast<float>(h - 1));
  const int64_t x0 = static_cast<int64_t>(std::floor(x));
  const int64_t y0 = static_cast<int64_t>(std::floor(y));
  const int64_t x1 = std::min(x0 + 1, w - 1);
  const int64_t y1 = std::min(y0 + 1, h - 1);
  const float fx = x - static_cast<float>(x0);
  const float fy = y - static_cast<float>(y0);
  return (1 - fy) * ((1 - fx) * map[y0][x0] + fx * map[y0][x1]) +
         fy * ((1 - fx) * map[y1][x0] + fx * map[y1][x1]);
}

// Loads one detector's folder after checking that it holds that detector.
void LoadDetector(const fs::path& dir, const char* model, const char* what,
                  torch::nn::Module& module) {
  const learn::CheckpointManifest manifest = learn::ReadCheckpointManifest(dir);
  GRASPOSE_CHECK_RUNTIME(manifest.model == model,
                         "model folder " << core::Quote(dir.string()) << " holds "
                                         << core::Quote(manifest.model) << ", not the " << what);
  learn::LoadCheckpoint(dir, module, nullptr);
}

}  // namespace

void EdgeModelConfig::ValidateOrThrow() const {
  edges.ValidateOrThrow();
  input.ValidateOrThrow();
  global_net.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(input.patch_px == 50, "EdgeModelConfig: input.patch_px ("
                                               << input.patch_px
                                               << ") must be 50, the local detector's");
  GRASPOSE_CHECK_ARG(global_net.input_channels == kGlobalInputChannels,
                     "EdgeModelConfig: global_net.input_channels ("
                         << global_net.input_channels << ") must be " << kGlobalInputChannels);
}

template <typename Archive>
void Serialize(Archive& a, EdgeModelConfig& c) {
  a.Object("edges", c.edges);
  a.Object("input", c.input);
  a.Object("global_net", c.global_net);
}
GRASPOSE_INSTANTIATE_SERIALIZE(EdgeModelConfig);

void EdgeClassifyOptions::ValidateOrThrow() const {
  GRASPOSE_CHECK_ARG(beta >= 0.0 && beta <= 1.0, "beta (" << beta << ") must be in [0, 1]");
  GRASPOSE_CHECK_ARG(max_local_patches >= 1 && max_local_patches <= 100000,
                     "max_local_patches (" << max_local_patches << ") must be in [1, 100000]");
  GRASPOSE_CHECK_ARG(batch_size >= 1 && batch_size <= 8192,
                     "batch_size (" << batch_size << ") must be in [1, 8192]");
}

int ClassifiedEdges::PhysicalCount() const {
  return static_cast<int>(std::count(physical.begin(), physical.end(), uint8_t{1}));
}

std::vector<uint8_t> FuseEdges(const ClassifiedEdges& classified, double beta) {
  std::vector<uint8_t> out(classified.local.size());
  for (size_t i = 0; i < out.size(); ++i) {
    out[i] = beta * classified.local[i] + (1.0 - beta) * classified.global[i] >= 0.5 ? 1 : 0;
  }
  return out;
}

LocalSampling SampleEdgePixels(const std::vector<cv::Point>& pixels, int max_patches) {
  GRASPOSE_CHECK_ARG(max_patches >= 1, "SampleEdgePixels: max_patches must be >= 1");
  LocalSampling sampling;
  const int n = static_cast<int>(pixels.size());
  if (n <= max_patches) {
    for (int i = 0; i < n; ++i) sampling.samples.push_back(i);
    sampling.source = sampling.samples;
    return sampling;
  }
  // The smallest square cell whose occupied cells fit; each cell's first pixel is its sample.
  for (int cell = 2;; ++cell) {
    std::map<std::pair<int, int>, int> cells;
    for (int i = 0; i < n; ++i) {
      cells.emplace(std::make_pair(pixels[static_cast<size_t>(i)].y / cell,
                                   pixels[static_cast<size_t>(i)].x / cell),
                    static_cast<int>(cells.size()));
      if (static_cast<int>(cells.size()) > max_patches) break;
    }
    if (static_cast<int>(cells.size()) > max_patches) continue;
    sampling.samples.assign(cells.size(), -1);
    sampling.source.resize(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) {
      const int slot = cells.at(
          {pixels[static_cast<size_t>(i)].y / cell, pixels[static_cast<size_t>(i)].x / cell});
      if (sampling.samples[static_cast<size_t>(slot)] < 0) {
        sampling.samples[static_cast<size_t>(slot)] = i;
      }
      sampling.source[static_cast<size_t>(i)] = slot;
    }
    return sampling;
  }
}

EdgeClassifier EdgeClassifier::Load(const fs::path& dir) {
  const fs::path file = dir / kEdgeModelFile;
  GRASPOSE_CHECK_RUNTIME(fs::is_regular_file(file),
                         "edge model " << core::Quote(dir.string()) << ": " << kEdgeModelFile
                                       << " is missing (train one with graspose cloth train)");
  const json stored = io::ReadJsonFile(file, "edge model");
  GRASPOSE_CHECK_RUNTIME(
      stored.is_object() && stored.value("format", "") == kEdgeModelFormat,
      "edge model " << core::Quote(file.string()) << " is not a " << kEdgeModelFormat << " file");
  json fields = stored;
  fields.erase("format");
  EdgeModelConfig config;
  try {
    config = io::ReadConfig<EdgeModelConfig>(fields, file.string());
  } catch (const std::invalid_argument& error) {
    GRASPOSE_THROW_RUNTIME(error.what());
  }
  LocalEdgeNet local;
  GlobalEdgeNet global(config.global_net);
  LoadDetector(dir / "local", kLocalEdgeModelName, "cloth local edge detector", *local);
  LoadDetector(dir / "global", kGlobalEdgeModelName, "cloth global edge detector", *global);
  return EdgeClassifier(config, local, global);
}

EdgeClassifier::EdgeClassifier(EdgeModelConfig config, LocalEdgeNet local, GlobalEdgeNet global)
    : config_(std::move(config)), local_(std::move(local)), global_(std::move(global)) {
  config_.ValidateOrThrow();
}

ClassifiedEdges EdgeClassifier::Classify(const cv::Mat& depth, const camera::Intrinsics& intrinsics,
                                         double z_ee_m, const EdgeClassifyOptions& options) const {
  GRASPOSE_CHECK_ARG(!depth.empty(), "the depth image is empty");
  io::CheckImageSize(intrinsics, depth.cols, depth.rows, "the depth image");
  const auto start = std::chrono::steady_clock::now();
  DepthEdges edges = ExtractDepthEdges(depth, z_ee_m, config_.edges);
  const double edges_s = core::SecondsSince(start);
  const auto input_start = std::chrono::steady_clock::now();
  EdgeFrame frame = PrepareEdgeFrame(DepthInMetres(depth), std::move(edges),
                                     0.5 * (intrinsics.fx + intrinsics.fy), z_ee_m,
                                     config_.edges.band_half_width_m, config_.input);
  const double input_s = core::SecondsSince(input_start);
  ClassifiedEdges out = Classify(std::move(frame), options);
  out.edges_s = edges_s;
  out.input_s = input_s;
  return out;
}

ClassifiedEdges EdgeClassifier::Classify(EdgeFrame frame,
                                         const EdgeClassifyOptions& options) const {
  options.ValidateOrThrow();
  torch::NoGradGuard no_grad;
  // The holders are shared: the networks themselves are not const.
  LocalEdgeNetImpl& local = *local_.ptr();
  GlobalEdgeNetImpl& global = *global_.ptr();
  const bool local_was_training = local.is_training();
  const bool global_was_training = global.is_training();
  local.eval();
  global.eval();
  ClassifiedEdges out;
  const size_t n = frame.edges.pixels.size();
  GRASPOSE_CHECK_ARG(n > 0, "no edges to classify");

  // Local detector on the sampled pixels.
  const auto local_start = std::chrono::steady_clock::now();
  const LocalSampling sampling = SampleEdgePixels(frame.edges.pixels, options.max_local_patches);
  std::vector<float> sampled(sampling.samples.size());
  for (size_t first = 0; first < sampling.samples.size();
       first += static_cast<size_t>(options.batch_size)) {
    const size_t last =
        std::min(sampling.samples.size(), first + static_cast<size_t>(options.batch_size));
    const std::vector<int> chunk(sampling.samples.begin() + static_cast<long>(first),
                                 sampling.samples.begin() + static_cast<long>(last));
    const torch::Tensor p =
        LocalPhysicalProbability(local.forward(ExtractPatches(frame, chunk, config_.input)))
            .contiguous();
    std::copy(p.data_ptr<float>(), p.data_ptr<float>() + p.numel(),
              sampled.begin() + static_cast<long>(first));
  }
  out.local.resize(n);
  for (size_t i = 0; i < n; ++i) out.local[i] = sampled[static_cast<size_t>(sampling.source[i])];
  out.local_patches = static_cast<int>(sampling.samples.size());
  out.local_s = core::SecondsSince(local_start);

  // Global detector on the window.
  const auto global_start = std::chrono::steady_clock::now();
  const torch::Tensor probability =
      GlobalPhysicalProbability(global.forward(frame.global_input.unsqueeze(0)).out)[0]
          .contiguous();
  const auto map = probability.accessor<float, 2>();
  out.global.resize(n);
  for (size_t i = 0; i < n; ++i) out.global[i] = Bilinear(map, frame.global_pixels[i]);
  out.global_s = core::SecondsSince(global_start);

  out.fused.resize(n);
  for (size_t i = 0; i < n; ++i) {
    out.fused[i] =
        static_cast<float>(options.beta * out.local[i] + (1.0 - options.beta) * out.global[i]);
  }
  out.physical = FuseEdges(out, options.beta);
  out.frame = std::move(frame);
  if (local_was_training) local.train();
  if (global_was_training) global.train();
  return out;
}

void WriteEdgeModelFile(const fs::path& dir, const EdgeModelConfig& config) {
  json out = {{"format", kEdgeModelFormat}};
  out.update(io::WriteConfig(config));
  io::WriteJsonFile(dir / kEdgeModelFile, out);
}

cv::Mat DrawEdgeOverlay(const ClassifiedEdges& classified, const cv::Mat& depth_m) {
  const EdgeFrame& frame = classified.frame;
  const cv::Mat& band = frame.edges.band;
  GRASPOSE_CHECK_ARG(depth_m.type() == CV_32FC1 && depth_m.size() == band.size(),
                     "DrawEdgeOverlay: the depth must be CV_32FC1 of the frame's size");
  cv::Mat overlay(band.size(), CV_8UC3, cv::Scalar(0, 0, 0));
  const double near = frame.z_ee_m - frame.band_half_width_m;
  for (int r = 0; r < band.rows; ++r) {
    for (int c = 0; c < band.cols; ++c) {
      const float d = depth_m.at<float>(r, c);
      if (!band.at<uint8_t>(r, c) || !(d > 0.0f)) continue;
      const double t = std::clamp((d - near) / (2.0 * frame.band_half_width_m), 0.0, 1.0);
      const auto grey = static_cast<uint8_t>(std::lround(230.0 - 180.0 * t));
      overlay.at<cv::Vec3b>(r, c) = cv::Vec3b(grey, grey, grey);
    }
  }
  for (size_t i = 0; i < frame.edges.pixels.size(); ++i) {
    overlay.at<cv::Vec3b>(frame.edges.pixels[i]) =
        classified.physical[i] ? cv::Vec3b(0, 255, 0) : cv::Vec3b(0, 0, 255);
  }
  return overlay;
}

json EdgesToJson(const ClassifiedEdges& classified, const camera::Intrinsics& intrinsics,
                 const cv::Mat& depth_m) {
  const camera::PinholeCamera camera(intrinsics);
  const EdgeFrame& frame = classified.frame;
  json pixels = json::array(), physical = json::array(), probability = json::array(),
       points = json::array();
  const cv::Rect image(0, 0, depth_m.cols, depth_m.rows);
  for (size_t i = 0; i < frame.edges.pixels.size(); ++i) {
    const cv::Point p = frame.edges.pixels[i];
    pixels.push_back({p.x, p.y});
    physical.push_back(static_cast<int>(classified.physical[i]));
    probability.push_back(std::round(classified.fused[i] * 1000.0) / 1000.0);
    const std::optional<double> z = DepthAt(depth_m, p, 2, frame.edges.band);
    if (!z) {
      points.push_back(nullptr);
      continue;
    }
    const Eigen::Vector3d X = camera.BackProject(Eigen::Vector2d(p.x, p.y), *z);
    points.push_back({std::round(X.x() * 1e4) / 1e4, std::round(X.y() * 1e4) / 1e4,
                      std::round(X.z() * 1e4) / 1e4});
  }
  return {{"edge_pixels", frame.edges.pixels.size()},
          {"physical_pixels", classified.PhysicalCount()},
          {"local_patches", classified.local_patches},
          {"z_ee_m", frame.z_ee_m},
          {"seconds",
           {{"edges", classified.edges_s},
            {"inputs", classified.input_s},
            {"local", classified.local_s},
            {"global", classified.global_s}}},
          {"pixels", pixels},
          {"physical", physical},
          {"probability", probability},
          {"points_C", points}};
}

double EstimateClothDepth(const cv::Mat& depth_m) {
  GRASPOSE_CHECK_ARG(depth_m.type() == CV_32FC1, "EstimateClothDepth: depth must be CV_32FC1 m");
  constexpr double kMin = 0.2, kMax = 5.0, kBin = 0.02;
  const int bins = static_cast<int>((kMax - kMin) / kBin);
  std::vector<int> histogram(static_cast<size_t>(bins), 0);
  int valid = 0;
  for (int r = 0; r < depth_m.rows; ++r) {
    for (int c = 0; c < depth_m.cols; ++c) {
      const float v = depth_m.at<float>(r, c);
      if (!(v > kMin && v < kMax)) continue;
      ++histogram[static_cast<size_t>(std::min(bins - 1, static_cast<int>((v - kMin) / kBin)))];
      ++valid;
    }
  }
  GRASPOSE_CHECK_ARG(
      valid > 0, "the depth image holds no reading between " << kMin << " and " << kMax << " m");
  for (int b = 0; b < bins; ++b) {
    // Three bins together, so a surface split across two bins still counts.
    int count = 0;
    for (int k = std::max(0, b - 1); k <= std::min(bins - 1, b + 1); ++k) {
      count += histogram[static_cast<size_t>(k)];
    }
    if (count < 0.02 * valid) continue;
    const double mode = kMin + (b + 0.5) * kBin;
    std::vector<float> near;
    for (int r = 0; r < depth_m.rows; ++r) {
      for (int c = 0; c < depth_m.cols; ++c) {
        const float v = depth_m.at<float>(r, c);
        if (v > 0.0f && std::abs(v - mode) <= 0.05) near.push_back(v);
      }
    }
    std::nth_element(near.begin(), near.begin() + static_cast<long>(near.size() / 2), near.end());
    return near[near.size() / 2];
  }
  GRASPOSE_THROW_ARG("the depth image has no surface covering 2% of its readings (no cloth?)");
}

}  // namespace graspose::cloth
