// graspose cloth unfold: the unfolding planner of thesis 4.2.5 in closed loop on the simulated
// cloth, with the method's perception or a baseline's; writes each episode's JSON, filmstrips
// and a summary (thesis Table 4.3's outcome cases).
#include <array>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "cloth/cloth_commands.h"
#include "graspose/cloth/dataset/cloth_dataset.h"
#include "graspose/cloth/unfold/unfold_episode.h"
#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/core/process.h"
#include "graspose/io/config_archive.h"
#include "graspose/io/frame_source.h"
#include "graspose/io/image_io.h"
#include "graspose/io/json_config.h"

namespace graspose::app {
namespace {

namespace fs = std::filesystem;

struct UnfoldOptions {
  std::string cloth = "training";
  std::string perception = "exact";
  std::string model = "out/cloth/edges";
  std::string config;
  int attempts = 1;
  int64_t seed = 1;
  int max_actions = 0;
  std::string out = "out/cloth/unfold";
  std::string video;
};

CommandResult RunUnfold(const UnfoldOptions& settings, const GlobalOptions& options) {
  SetUpClothThreads(options);
  cloth::UnfoldConfig config;
  if (!settings.config.empty()) {
    config = io::ReadConfig<cloth::UnfoldConfig>(io::ReadJsonFile(settings.config), settings.config,
                                                 config);
  }
  config.world.cloth = cloth::BuiltinCloth(settings.cloth);
  if (settings.max_actions != 0) config.max_actions = settings.max_actions;
  config.ValidateOrThrow();
  const cloth::UnfoldPerception perception = cloth::ParseUnfoldPerception(settings.perception);
  std::optional<cloth::EdgeClassifier> classifier;
  if (perception == cloth::UnfoldPerception::kClassifier)
    classifier.emplace(cloth::EdgeClassifier::Load(ClothModelFolder(settings.model)));
  config.keep_frames = true;  // the filmstrips need them
  const fs::path out(settings.out);
  fs::create_directories(out);
  io::WriteJsonFile(out / "unfold_config.json", io::WriteConfig(config));

  // Thesis Table 4.3's cases: corner classification right in every step (O) or not (X), and
  // the cloth spread (O) or not (X).
  std::array<std::array<int, 2>, 2> cases{};
  std::array<int, cloth::kUnfoldFailureCount> failures{};
  std::array<bool, cloth::kUnfoldFailureCount> filmed{};
  bool filmed_success = false;
  int successes = 0, typed = 0, typed_right = 0;
  double wall_s = 0.0;
  nlohmann::json episodes = nlohmann::json::array();
  for (int k = 0; k < settings.attempts; ++k) {
    const uint64_t seed = static_cast<uint64_t>(settings.seed + k);
    const fs::path json_file = out / ("episode_" + std::to_string(seed) + ".json");
    nlohmann::json record;
    if (fs::exists(json_file)) {
      record = io::ReadJsonFile(json_file);  // resumed: episodes are deterministic
    } else {
      const cloth::UnfoldEpisode episode =
          cloth::RunUnfoldEpisode(config, perception, classifier ? &*classifier : nullptr, seed);
      record = cloth::ToJson(episode);
      const int f = static_cast<int>(episode.failure);
      const bool film = settings.attempts <= 5 || (episode.success && !filmed_success) ||
                        (!episode.success && !filmed[static_cast<size_t>(f)]);
      if (film) {
        const fs::path png = out / ("episode_" + std::to_string(seed) + ".png");
        io::WriteImage(png, cloth::UnfoldFilmstrip(episode));
        record["filmstrip"] = png.string();
        if (episode.success)
          filmed_success = true;
        else
          filmed[static_cast<size_t>(f)] = true;
      }
      if (!settings.video.empty() && k == 0) {
        io::VideoFileWriter writer(settings.video, episode.frames.front().size(), 1.0);
        for (const cv::Mat& frame : episode.frames) writer.Write(frame);
        writer.Close();
      }
      io::WriteJsonFile(json_file, record);
    }
    const bool success = record.at("success").get<bool>();
    const bool right = record.at("classification_correct").get<bool>();
    successes += success;
    cases[right ? 0 : 1][success ? 0 : 1] += 1;
    typed += record.at("typed_steps").get<int>();
    typed_right += record.at("correctly_typed_steps").get<int>();
    const std::string failure = record.at("failure").get<std::string>();
    for (int f = 0; f < cloth::kUnfoldFailureCount; ++f) {
      if (failure == cloth::UnfoldFailureName(static_cast<cloth::UnfoldFailure>(f)))
        ++failures[static_cast<size_t>(f)];
    }
    wall_s += record.at("wall_s").get<double>();
    episodes.push_back({{"seed", seed}, {"success", success}, {"failure", failure}});
    if (!options.quiet)
      std::fprintf(stderr, "episode %d/%d (seed %llu): %s\n", k + 1, settings.attempts,
                   static_cast<unsigned long long>(seed), success ? "spread" : failure.c_str());
  }
  const int n = settings.attempts;
  nlohmann::json failure_counts = nlohmann::json::object();
  for (int f = 1; f < cloth::kUnfoldFailureCount; ++f)
    failure_counts[cloth::UnfoldFailureName(static_cast<cloth::UnfoldFailure>(f))] =
        failures[static_cast<size_t>(f)];
  CommandResult result;
  result.data = {
      {"cloth", settings.cloth},
      {"perception", settings.perception},
      {"attempts", n},
      {"successes", successes},
      {"cases",
       {{"O_O", cases[0][0]}, {"X_O", cases[1][0]}, {"O_X", cases[0][1]}, {"X_X", cases[1][1]}}},
      {"typed_steps", typed},
      {"correctly_typed_steps", typed_right},
      {"failures", failure_counts},
      {"mean_wall_s", n > 0 ? wall_s / n : 0.0},
      {"episodes", episodes},
      {"out", out.string()}};
  io::WriteJsonFile(out / "unfold_summary.json", result.data);
  std::ostringstream text;
  text << "cloth " << settings.cloth << ", perception " << settings.perception << ": spread in "
       << successes << " of " << n << " episodes (" << core::Percent(n ? double(successes) / n : 0)
       << ")\n"
       << "  corners typed right in " << typed_right << " of " << typed << " steps\n"
       << "  classification O / unfolding O: " << cases[0][0] << ",  X / O: " << cases[1][0]
       << ",  O / X: " << cases[0][1] << ",  X / X: " << cases[1][1] << "\n  failures:";
  for (int f = 1; f < cloth::kUnfoldFailureCount; ++f)
    if (failures[static_cast<size_t>(f)] > 0)
      text << " " << cloth::UnfoldFailureName(static_cast<cloth::UnfoldFailure>(f)) << " "
           << failures[static_cast<size_t>(f)];
  text << "\n  episodes, filmstrips and unfold_summary.json in " << out.string() << "\n";
  result.text = text.str();
  return result;
}

}  // namespace

void RegisterClothUnfoldCommands(CLI::App& cloth, GlobalOptions& options,
                                 std::vector<ClothSubcommand>* subcommands) {
  auto* settings = new UnfoldOptions();
  CLI::App* unfold = cloth.add_subcommand(
      "unfold",
      "Unfold the simulated hanging cloth in closed loop (thesis Fig. 4.12): type the lateral "
      "corners from the depth edges, then Grasp, Rotate, Shake, Follow-Edge and Unfold until "
      "two consecutive corners are held and the cloth spreads");
  unfold->footer(
      "Examples:\n"
      "  graspose cloth unfold --cloth training --perception exact --seed 3 --out /tmp/unfold\n"
      "  graspose cloth unfold --cloth A --perception classifier --model out/cloth/edges \\\n"
      "      --attempts 50 --out out/cloth/unfold/A_classifier --json\n"
      "Perception: classifier (the trained edge model), exact (the simulator's hem labels: the\n"
      "upper bound), extreme (no edge classes: grasp the lateral extreme point). Each episode\n"
      "writes episode_SEED.json; filmstrips (PNG) for every episode of a run of at most 5, else\n"
      "for the first success and the first of each failure kind. A rerun skips finished episodes.");
  unfold->add_option("--cloth", settings->cloth, "Built-in cloth: training, A, B, C, D")
      ->capture_default_str();
  unfold->add_option("--perception", settings->perception, "classifier, exact or extreme")
      ->check(CLI::IsMember({"classifier", "exact", "extreme"}))
      ->capture_default_str();
  unfold->add_option("--model", settings->model, "Edge model folder (for --perception classifier)")
      ->capture_default_str();
  unfold->add_option("--config", settings->config, "An UnfoldConfig JSON (unfold_config.json)")
      ->check(CLI::ExistingFile);
  unfold->add_option("--attempts", settings->attempts, "Episodes (seeds --seed, --seed + 1, ...)")
      ->check(IntRange(1, 100000))
      ->capture_default_str();
  unfold->add_option("--seed", settings->seed, "First episode's seed (>= 0)")
      ->check(AtLeast(0))
      ->capture_default_str();
  unfold->add_option("--max-actions", settings->max_actions, "Action budget of an episode")
      ->check(IntRange(1, 200));
  unfold->add_option("--out", settings->out, "Output folder")->capture_default_str();
  unfold->add_option("--video", settings->video, "Also write the first episode as a video (.avi)");
  AddGlobalFlags(*unfold, options);
  DescribeThreads(*unfold, "libtorch threads for the classifier (0: one per core)");
  subcommands->push_back({unfold, [settings, &options] { return RunUnfold(*settings, options); }});
}

}  // namespace graspose::app
