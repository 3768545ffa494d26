#include "graspose/cloth/train/edge_eval.h"

#include <chrono>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "graspose/cloth/train/edge_data.h"
#include "graspose/core/error.h"
#include "graspose/core/format.h"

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
    for (const EdgeSample& sample : samples) {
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

std::string EdgeEvalTable(const std::vector<EdgeDatasetEval>& evals) {
  std::ostringstream text;
  text << "| cloth | frames | local | global | global + local | global + local (colour labels) "
          "| labels agree | thesis local | thesis global + local |\n"
       << "|---|---|---|---|---|---|---|---|---|\n";
  for (const EdgeDatasetEval& e : evals) {
    const auto thesis = kThesisTable45.find(e.cloth);
    text << "| " << e.cloth << " | " << e.frames << " | " << core::Percent(e.local.exact) << " | "
         << core::Percent(e.global.exact) << " | " << core::Percent(e.fused.exact) << " | "
         << core::Percent(e.fused.colour) << " | " << core::Percent(e.label_agreement) << " | "
         << (thesis != kThesisTable45.end() ? core::Percent(thesis->second.first) : "-") << " | "
         << (thesis != kThesisTable45.end() ? core::Percent(thesis->second.second) : "-") << " |\n";
  }
  return text.str();
}

}  // namespace graspose::cloth
