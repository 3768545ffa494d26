#include "graspose/cloth/unfold/unfold_run.h"

#include <array>
#include <cstdio>
#include <mutex>
#include <sstream>

#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/core/thread_pool.h"
#include "graspose/io/config_archive.h"
#include "graspose/io/frame_source.h"
#include "graspose/io/image_io.h"
#include "graspose/io/json_config.h"

namespace graspose::cloth {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr std::array<const char*, 6> kCauses = {"initial", "classifier", "typing",
                                                "reach",   "grasp",      "unfold"};

bool Typed(const UnfoldStep& step) {
  return step.truth[0] != CornerType::kUnknown || step.truth[1] != CornerType::kUnknown;
}

}  // namespace

const char* UnfoldCauseName(const UnfoldEpisode& episode) {
  if (episode.success) return "none";
  if (episode.failure == UnfoldFailure::kInitialNotCorner) return kCauses[0];
  if (episode.perception == UnfoldPerception::kClassifier) {
    for (const UnfoldStep& step : episode.steps) {
      if (!Typed(step)) continue;
      for (int s = 0; s < 2; ++s) {
        if (step.perceived[s] != step.exact[s]) return kCauses[1];
      }
    }
  }
  if (episode.perception != UnfoldPerception::kLateralExtreme) {
    for (const UnfoldStep& step : episode.steps) {
      if (Typed(step) && (step.exact[0] != step.truth[0] || step.exact[1] != step.truth[1]))
        return kCauses[2];
    }
  }
  if (episode.events.unreachable > 0) return kCauses[3];
  if (episode.events.missed_grasps + episode.events.missed_hems + episode.events.slid_to_held > 0)
    return kCauses[4];
  return kCauses[5];
}

std::vector<std::string> UnfoldCauseNames() { return {kCauses.begin(), kCauses.end()}; }

void UnfoldRunOptions::ValidateOrThrow() const {
  GRASPOSE_CHECK_ARG(attempts >= 1 && attempts <= 100000,
                     "UnfoldRunOptions: attempts (" << attempts << ") must be in [1, 100000]");
  GRASPOSE_CHECK_ARG(workers >= 1 && workers <= 64,
                     "UnfoldRunOptions: workers (" << workers << ") must be in [1, 64]");
}

json RunUnfoldEpisodes(const UnfoldConfig& config_in, UnfoldPerception perception,
                       const EdgeClassifier* classifier, const fs::path& out,
                       const UnfoldRunOptions& options) {
  options.ValidateOrThrow();
  config_in.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(perception != UnfoldPerception::kClassifier || classifier != nullptr,
                     "RunUnfoldEpisodes: the classifier perception needs an edge model");
  UnfoldConfig config = config_in;
  config.keep_frames = true;  // the filmstrips need them
  fs::create_directories(out);
  io::WriteJsonFile(out / "unfold_config.json", io::WriteConfig(config));

  const int n = options.attempts;
  std::vector<json> records(static_cast<size_t>(n));
  std::mutex mutex;  // guards the filming choice and the progress lines
  bool filmed_success = false;
  std::array<bool, kUnfoldFailureCount> filmed{};
  int finished = 0;
  const auto run = [&](size_t k) {
    const uint64_t seed = options.first_seed + k;
    const fs::path json_file = out / ("episode_" + std::to_string(seed) + ".json");
    json record;
    if (fs::exists(json_file)) {
      record = io::ReadJsonFile(json_file);  // resumed: episodes are deterministic
    } else {
      const UnfoldEpisode episode = RunUnfoldEpisode(config, perception, classifier, seed);
      record = ToJson(episode);
      record["cause"] = UnfoldCauseName(episode);
      const size_t f = static_cast<size_t>(episode.failure);
      bool film = n <= 5;
      {
        std::lock_guard<std::mutex> lock(mutex);
        if (!film && episode.success && !filmed_success) film = filmed_success = true;
        if (!film && !episode.success && !filmed[f]) film = filmed[f] = true;
      }
      if (film && !episode.frames.empty()) {
        const fs::path png = out / ("episode_" + std::to_string(seed) + ".png");
        io::WriteImage(png, UnfoldFilmstrip(episode));
        record["filmstrip"] = png.string();
      }
      if (!options.video.empty() && k == 0 && !episode.frames.empty()) {
        io::VideoFileWriter writer(options.video, episode.frames.front().size(), 1.0);
        for (const cv::Mat& frame : episode.frames) writer.Write(frame);
        writer.Close();
      }
      io::WriteJsonFile(json_file, record);
    }
    std::lock_guard<std::mutex> lock(mutex);
    ++finished;
    if (options.progress) {
      std::fprintf(stderr, "episode %d/%d (seed %llu): %s\n", finished, n,
                   static_cast<unsigned long long>(seed),
                   record.at("success").get<bool>()
                       ? "spread"
                       : record.at("failure").get<std::string>().c_str());
    }
    records[k] = std::move(record);
  };
  core::ThreadPool pool(options.workers - 1);
  pool.ParallelFor(static_cast<size_t>(n), run);

  // Thesis Table 4.3's cases: corner classification right in every step (O) or not (X), and
  // the cloth spread (O) or not (X).
  std::array<std::array<int, 2>, 2> cases{};
  json failures = json::object(), causes = json::object();
  for (int f = 1; f < kUnfoldFailureCount; ++f)
    failures[UnfoldFailureName(static_cast<UnfoldFailure>(f))] = 0;
  for (const char* cause : kCauses) causes[cause] = 0;
  int successes = 0, classified = 0, classified_right = 0, typed = 0, typed_right = 0;
  double wall_s = 0.0;
  json episodes = json::array();
  for (const json& record : records) {
    const bool success = record.at("success").get<bool>();
    const bool right = record.at("classification_correct").get<bool>();
    successes += success;
    cases[right ? 0 : 1][success ? 0 : 1] += 1;
    classified += record.value("classified_steps", 0);
    classified_right += record.value("correctly_classified_steps", 0);
    typed += record.at("typed_steps").get<int>();
    typed_right += record.at("correctly_typed_steps").get<int>();
    const std::string failure = record.at("failure").get<std::string>();
    const std::string cause = record.value("cause", success ? "none" : "unfold");
    if (!success) {
      failures[failure] = failures.value(failure, 0) + 1;
      causes[cause] = causes.value(cause, 0) + 1;
    }
    wall_s += record.at("wall_s").get<double>();
    episodes.push_back({{"seed", record.at("seed")},
                        {"success", success},
                        {"failure", failure},
                        {"cause", cause}});
  }
  json summary = {
      {"cloth", config.world.cloth.name},
      {"perception", UnfoldPerceptionName(perception)},
      {"attempts", n},
      {"successes", successes},
      {"cases",
       {{"O_O", cases[0][0]}, {"X_O", cases[1][0]}, {"O_X", cases[0][1]}, {"X_X", cases[1][1]}}},
      {"classified_steps", classified},
      {"correctly_classified_steps", classified_right},
      {"typed_steps", typed},
      {"correctly_typed_steps", typed_right},
      {"failures", failures},
      {"causes", causes},
      {"mean_wall_s", wall_s / n},
      {"episodes", episodes},
      {"out", out.string()}};
  io::WriteJsonFile(out / "unfold_summary.json", summary);
  return summary;
}

std::string UnfoldSummaryText(const json& summary) {
  const int n = summary.at("attempts").get<int>();
  const int successes = summary.at("successes").get<int>();
  const json& cases = summary.at("cases");
  std::ostringstream text;
  text << "cloth " << summary.at("cloth").get<std::string>() << ", perception "
       << summary.at("perception").get<std::string>() << ": spread in " << successes << " of " << n
       << " episodes (" << core::Percent(n ? double(successes) / n : 0) << "%)\n"
       << "  corners classified as on the exact labels in "
       << summary.at("correctly_classified_steps").get<int>() << " of "
       << summary.at("classified_steps").get<int>() << " steps; typed as the simulator's truth in "
       << summary.at("correctly_typed_steps").get<int>() << " of "
       << summary.at("typed_steps").get<int>() << "\n"
       << "  classification O / unfolding O: " << cases.at("O_O").get<int>()
       << ",  X / O: " << cases.at("X_O").get<int>() << ",  O / X: " << cases.at("O_X").get<int>()
       << ",  X / X: " << cases.at("X_X").get<int>() << "\n  failures:";
  for (const auto& [name, count] : summary.at("failures").items())
    if (count.get<int>() > 0) text << " " << name << " " << count.get<int>();
  text << "\n  causes:";
  for (const auto& [name, count] : summary.at("causes").items())
    if (count.get<int>() > 0) text << " " << name << " " << count.get<int>();
  text << "\n  episodes, filmstrips and unfold_summary.json in "
       << summary.at("out").get<std::string>() << "\n";
  return text.str();
}

}  // namespace graspose::cloth
