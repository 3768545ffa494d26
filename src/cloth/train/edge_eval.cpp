#include "graspose/cloth/train/edge_eval.h"

#include <algorithm>
#include <chrono>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "graspose/cloth/train/edge_data.h"
#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/io/image_io.h"

namespace graspose::cloth {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// Thesis Table 4.5: local, global + local.
const std::map<std::string, std::pair<double, double>> kThesisTable45 = {
    {"A", {0.81, 0.88}}, {"B", {0.78, 0.86}}, {"C", {0.83, 0.89}}, {"D", {0.74, 0.89}}};

// Whether edge pixel p has background (outside the band) within 2 px: a silhouette.
std::vector<uint8_t> Silhouettes(const EdgeFrame& frame) {
  const cv::Mat& band = frame.edges.band;
  std::vector<uint8_t> out(frame.edges.pixels.size(), 0);
  for (size_t i = 0; i < out.size(); ++i) {
    const cv::Point p = frame.edges.pixels[i];
    for (int dy = -2; dy <= 2 && !out[i]; ++dy) {
      for (int dx = -2; dx <= 2; ++dx) {
        const int x = p.x + dx, y = p.y + dy;
        if (x < 0 || y < 0 || x >= band.cols || y >= band.rows || !band.at<uint8_t>(y, x)) {
          out[i] = 1;
          break;
        }
      }
    }
  }
  return out;
}

// Accumulates one variant's scores.
struct ScoreSum {
  EdgeAccuracy colour, exact, silhouette, layered;
  void Add(const std::vector<uint8_t>& physical, const EdgeSample& sample,
           const std::vector<uint8_t>& silhouettes) {
    colour.Add(physical, sample.colour);
    exact.Add(physical, sample.exact);
    std::vector<uint8_t> on_silhouette = sample.exact, on_layer = sample.exact;
    for (size_t i = 0; i < silhouettes.size(); ++i) {
      (silhouettes[i] ? on_layer : on_silhouette)[i] = kLabelBackground;
    }
    silhouette.Add(physical, on_silhouette);
    layered.Add(physical, on_layer);
  }
  EdgeScores Scores() const {
    return {colour.Rate(), exact.Rate(), silhouette.Rate(), layered.Rate()};
  }
};

constexpr int kExampleHeight = 240;

// One example: the frame's overlay and its right/wrong map, cropped to the cloth, side by side.
cv::Mat ExamplePair(const ClassifiedEdges& result, const EdgeSample& sample,
                    const cv::Mat& depth_m) {
  const cv::Mat overlay = DrawEdgeOverlay(result, depth_m);
  cv::Mat judged = overlay.clone();
  const std::vector<cv::Point>& pixels = result.frame.edges.pixels;
  for (size_t i = 0; i < pixels.size(); ++i) {
    if (sample.exact[i] == kLabelBackground) continue;
    const bool right = (sample.exact[i] == kLabelPhysical) == (result.physical[i] != 0);
    judged.at<cv::Vec3b>(pixels[i]) = right ? cv::Vec3b(255, 255, 255) : cv::Vec3b(255, 0, 255);
  }
  cv::Rect box = LargestPart(result.frame.edges.band);
  const int margin = 8;
  box = cv::Rect(box.x - margin, box.y - margin, box.width + 2 * margin, box.height + 2 * margin) &
        cv::Rect(0, 0, overlay.cols, overlay.rows);
  cv::Mat pair;
  cv::hconcat(overlay(box), judged(box), pair);
  const double scale = static_cast<double>(kExampleHeight) / pair.rows;
  cv::Mat out;
  cv::resize(pair, out, cv::Size(std::max(1, static_cast<int>(pair.cols * scale)), kExampleHeight),
             0, 0, cv::INTER_NEAREST);
  return out;
}

json ScoresJson(const EdgeScores& s) {
  return {{"colour", s.colour},
          {"exact", s.exact},
          {"exact_silhouette", s.exact_silhouette},
          {"exact_layered", s.exact_layered}};
}

}  // namespace

std::vector<EdgeDatasetEval> EvaluateEdgeModel(const EdgeClassifier& model,
                                               const std::vector<fs::path>& datasets,
                                               const EdgeEvalOptions& options,
                                               const core::ProgressOptions& progress) {
  options.classify.ValidateOrThrow();
  std::vector<EdgeDatasetEval> out;
  for (const fs::path& dir : datasets) {
    const ClothDatasetIndex index = ReadClothDataset(dir);
    std::vector<ClothDatasetFrame> frames = index.frames;
    if (options.max_frames > 0 && static_cast<int>(frames.size()) > options.max_frames) {
      std::vector<ClothDatasetFrame> kept;
      for (int k = 0; k < options.max_frames; ++k) {
        kept.push_back(frames[static_cast<size_t>(k) * frames.size() /
                              static_cast<size_t>(options.max_frames)]);
      }
      frames = std::move(kept);
    }
    const std::vector<EdgeSample> samples =
        LoadEdgeSamples(index, frames, 0, model.config(), options.threads, progress);
    GRASPOSE_CHECK_ARG(!samples.empty(),
                       "cloth dataset " << core::Quote(dir.string()) << " has no frame with edges");
    EdgeDatasetEval eval;
    eval.dataset = dir.string();
    eval.cloth = index.cloth;
    eval.frames = static_cast<int>(samples.size());
    ScoreSum local, global, fused, unsampled;
    EdgeAccuracy agreement;
    int64_t silhouette_pixels = 0;
    double seconds = 0.0;
    core::ProgressBar bar("scoring " + index.cloth, static_cast<int64_t>(samples.size()), progress);
    std::vector<cv::Mat> examples;
    for (size_t n = 0; n < samples.size(); ++n) {
      const EdgeSample& sample = samples[n];
      const auto start = std::chrono::steady_clock::now();
      const ClassifiedEdges result = model.Classify(sample.frame, options.classify);
      seconds += core::SecondsSince(start);
      const std::vector<uint8_t> silhouettes = Silhouettes(sample.frame);
      for (uint8_t s : silhouettes) silhouette_pixels += s;
      eval.edge_pixels += static_cast<int64_t>(silhouettes.size());
      fused.Add(result.physical, sample, silhouettes);
      local.Add(FuseEdges(result, 1.0), sample, silhouettes);
      global.Add(FuseEdges(result, 0.0), sample, silhouettes);
      std::vector<uint8_t> colour_physical(sample.colour.size());
      for (size_t i = 0; i < colour_physical.size(); ++i) {
        colour_physical[i] = sample.colour[i] == kLabelPhysical ? 1 : 0;
      }
      agreement.Add(colour_physical, sample.exact);
      const size_t every =
          std::max<size_t>(1, samples.size() / static_cast<size_t>(std::max(1, options.examples)));
      if (options.examples > 0 && n % every == 0 &&
          static_cast<int>(examples.size()) < 2 * options.examples) {
        const auto& f = *std::find_if(frames.begin(), frames.end(), [&](const auto& frame) {
          return frame.id == sample.frame_id;
        });
        examples.push_back(ExamplePair(result, sample, io::ReadDepthImage(f.depth)));
        examples.push_back(cv::Mat(kExampleHeight, 6, CV_8UC3, cv::Scalar(40, 40, 40)));
      }
      if (options.unsampled) {
        EdgeClassifyOptions all = options.classify;
        all.max_local_patches = 100000;
        unsampled.Add(model.Classify(sample.frame, all).physical, sample, silhouettes);
      }
      bar.Advance(1);
    }
    bar.Finish();
    eval.label_agreement = agreement.Rate();
    eval.silhouette_share =
        eval.edge_pixels > 0 ? static_cast<double>(silhouette_pixels) / eval.edge_pixels : 0.0;
    eval.local = local.Scores();
    eval.global = global.Scores();
    eval.fused = fused.Scores();
    if (options.unsampled) eval.fused_unsampled_exact = unsampled.exact.Rate();
    eval.seconds_per_frame = seconds / static_cast<double>(samples.size());
    if (!examples.empty()) cv::hconcat(examples, eval.examples);
    out.push_back(eval);
  }
  return out;
}

json ToJson(const EdgeDatasetEval& e) {
  json out = {{"dataset", e.dataset},
              {"cloth", e.cloth},
              {"frames", e.frames},
              {"edge_pixels", e.edge_pixels},
              {"label_agreement", e.label_agreement},
              {"silhouette_share", e.silhouette_share},
              {"local", ScoresJson(e.local)},
              {"global", ScoresJson(e.global)},
              {"fused", ScoresJson(e.fused)},
              {"classify_seconds_per_frame", e.seconds_per_frame}};
  if (e.fused_unsampled_exact >= 0.0) out["fused_unsampled_exact"] = e.fused_unsampled_exact;
  const auto thesis = kThesisTable45.find(e.cloth);
  if (thesis != kThesisTable45.end()) {
    out["thesis"] = {{"local", thesis->second.first}, {"global_local", thesis->second.second}};
  }
  return out;
}

cv::Mat EdgeExamplesImage(const std::vector<EdgeDatasetEval>& evals) {
  int width = 0;
  for (const EdgeDatasetEval& e : evals) width = std::max(width, e.examples.cols);
  if (width == 0) return {};
  constexpr int kLabel = 28;
  std::vector<cv::Mat> rows;
  for (const EdgeDatasetEval& e : evals) {
    cv::Mat row(kLabel + kExampleHeight, width, CV_8UC3, cv::Scalar(40, 40, 40));
    cv::putText(row,
                "cloth " + e.cloth + ": global + local " + core::Percent(e.fused.exact) +
                    " right (white), wrong in magenta",
                {6, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
    if (!e.examples.empty()) {
      e.examples.copyTo(row(cv::Rect(0, kLabel, e.examples.cols, kExampleHeight)));
    }
    rows.push_back(row);
  }
  cv::Mat out;
  cv::vconcat(rows, out);
  return out;
}

std::string EdgeEvalTable(const std::vector<EdgeDatasetEval>& evals) {
  std::ostringstream text;
  text << "| cloth | frames | local | global | global + local | local, colour labels | global + "
          "local, colour labels | labels agree | thesis local | thesis global + local |\n"
       << "|---|---|---|---|---|---|---|---|---|---|\n";
  for (const EdgeDatasetEval& e : evals) {
    const auto thesis = kThesisTable45.find(e.cloth);
    const bool known = thesis != kThesisTable45.end();
    text << "| " << e.cloth << " | " << e.frames << " | " << core::Percent(e.local.exact) << " | "
         << core::Percent(e.global.exact) << " | " << core::Percent(e.fused.exact) << " | "
         << core::Percent(e.local.colour) << " | " << core::Percent(e.fused.colour) << " | "
         << core::Percent(e.label_agreement) << " | "
         << (known ? core::Percent(thesis->second.first) : "-") << " | "
         << (known ? core::Percent(thesis->second.second) : "-") << " |\n";
  }
  return text.str();
}

}  // namespace graspose::cloth
