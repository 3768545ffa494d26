// The CLI's command framework: every subcommand registers itself on the CLI11 app and returns
// a CommandResult that main() prints as text, or as one JSON document with --json.
//
// Only apps/ parses argv and catches exceptions (ARCHITECTURE.md).
#pragma once

#include <CLI/CLI.hpp>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace graspose::app {

/// Options shared by every subcommand.
struct GlobalOptions {
  /// Print the result as one JSON document on stdout (logs stay on stderr).
  bool json = false;
  /// No progress bars and only warnings and errors in the log.
  bool quiet = false;
  /// Worker threads; 0 means the command's default (its --help says which).
  int threads = 0;
  /// Log level name (debug, info, warning, error, silent); empty keeps the default.
  std::string log_level;
};

/// What a command returns: machine-readable data and the human summary.
struct CommandResult {
  /// Printed with --json.
  nlohmann::json data = nlohmann::json::object();
  /// Printed otherwise (may be empty).
  std::string text;
};

/// A registered subcommand: its CLI11 node and the function that runs it.
struct Command {
  CLI::App* app = nullptr;
  std::function<CommandResult()> run;
};

/// An option check that accepts whole numbers in [min, max] and otherwise says
/// "-5 is not in [1, 1000000]" (CLI11's own ranges print the limits of double in full).
CLI::Validator IntRange(int64_t min, int64_t max);
/// An option check that accepts whole numbers >= min: "-5 is below 0".
CLI::Validator AtLeast(int64_t min);

/// Adds the --json/--quiet/--threads/--log-level flags to a subcommand.
void AddGlobalFlags(CLI::App& command, GlobalOptions& options);

/// Says what --threads sets for a command whose threads are not one per core.
void DescribeThreads(CLI::App& command, const std::string& description);

/// The --threads description of the commands that train the pose network (train, demo).
inline constexpr const char* kTrainingThreadsHelp =
    "libtorch threads for training (0: the cores the data loader's workers leave, at least 1)";
/// The --threads description of the commands that run a trained network (predict, eval).
inline constexpr const char* kInferenceThreadsHelp = "libtorch threads (0: libtorch's default)";

/// Applies --threads to libtorch's thread pool for inference (predict, eval); 0 leaves it.
void ApplyInferenceThreads(const GlobalOptions& options);

/// Each Register* adds one subcommand to `parent` and returns it. The lambdas capture option
/// storage owned by the command itself (heap-allocated, lives as long as the process).
Command RegisterVersionCommand(CLI::App& parent, GlobalOptions& options);
Command RegisterRenderDemoCommand(CLI::App& parent, GlobalOptions& options);
Command RegisterCameraCommand(CLI::App& parent, GlobalOptions& options);
Command RegisterBopInfoCommand(CLI::App& parent, GlobalOptions& options);
Command RegisterBoardCommand(CLI::App& parent, GlobalOptions& options);
Command RegisterCalibrateCommand(CLI::App& parent, GlobalOptions& options);
Command RegisterSimCaptureCommand(CLI::App& parent, GlobalOptions& options);
Command RegisterCaptureCommand(CLI::App& parent, GlobalOptions& options);
Command RegisterAugmentCommand(CLI::App& parent, GlobalOptions& options);
Command RegisterEvalLabelsCommand(CLI::App& parent, GlobalOptions& options);
Command RegisterTrainCommand(CLI::App& parent, GlobalOptions& options);
Command RegisterPredictCommand(CLI::App& parent, GlobalOptions& options);
Command RegisterEvalCommand(CLI::App& parent, GlobalOptions& options);
/// The cloth pipeline: `graspose cloth <generate | train | edges | eval>`.
Command RegisterClothCommand(CLI::App& parent, GlobalOptions& options);
Command RegisterDemoCommand(CLI::App& parent, GlobalOptions& options);
/// Reinforcement learning: `graspose rl pendulum` (rl/command_rl.cpp).
Command RegisterRlCommand(CLI::App& parent, GlobalOptions& options);
/// Next best view: `graspose nbv world` (nbv/command_nbv.cpp).
Command RegisterNbvCommand(CLI::App& parent, GlobalOptions& options);

/// The labelled split of a capture output folder (its train/), or `folder` itself.
std::filesystem::path TrainingSplitOf(const std::filesystem::path& folder);
/// The ground-truth split of a sim-capture output folder (its ground_truth/), or `folder`.
std::filesystem::path GroundTruthSplitOf(const std::filesystem::path& folder);

}  // namespace graspose::app
