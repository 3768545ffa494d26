// The subcommands of `graspose nbv`, registered by the files of this folder.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "command.h"

namespace graspose::app {

/// A subcommand of `graspose nbv` and what runs it.
struct NbvSubcommand {
  CLI::App* app = nullptr;
  std::function<CommandResult()> run;
};

/// The networks the agent commands read by default (nbv estimator's and nbv autoencoder's).
inline constexpr const char* kDefaultEstimator = "out/nbv/estimator/estimator";
inline constexpr const char* kDefaultEncoder = "out/nbv/autoencoder";

/// `nbv train`'s options: the run goes to OUT/occ_N (N the occluders).
struct NbvTrainOptions {
  std::string out = "out/nbv/train";
  std::string config;
  std::string estimator = kDefaultEstimator;
  std::string encoder = kDefaultEncoder;
  int occluders = -1;
  int64_t steps = 0;
  int horizon = 0;
  std::string init_from;
};

/// Trains one scenario's policy (command_nbv_agent.cpp).
CommandResult RunNbvTrain(const NbvTrainOptions& settings, const GlobalOptions& options);

/// `nbv eval`'s options.
struct NbvEvalOptions {
  std::string out = "out/nbv/eval";
  std::string train = "out/nbv/train";
  std::string estimator = kDefaultEstimator;
  std::string encoder = kDefaultEncoder;
  std::string config;
  std::vector<int> occluders = {0, 1, 2};
  std::vector<std::string> policies = {"random", "top_down", "orbit", "learned"};
  int episodes = 200;
  std::vector<int> fig_epochs = {1, 2, 3, 5, 10, 15, 20, 25};
  int fig_episodes = 100;
  int64_t seed = 1;
  int workers = 0;
  int chunk = 25;
};

/// Table 5.1 and Fig. 5.7 (command_nbv_agent.cpp).
CommandResult RunNbvEval(const NbvEvalOptions& settings, const GlobalOptions& options);

/// The sections of a JSON config file with named sections (`{"env": {...}, "training":
/// {...}}`); an empty object for an empty path. Throws std::invalid_argument naming the file and
/// the key for a section not in `sections`.
nlohmann::json ReadConfigSections(const std::string& path,
                                  const std::vector<std::string>& sections);

/// `nbv train`, `nbv eval` and `nbv episode` (command_nbv_agent.cpp).
void RegisterNbvAgentCommands(CLI::App& nbv, GlobalOptions& options,
                              std::vector<NbvSubcommand>* subcommands);

/// `nbv demo` (command_nbv_demo.cpp).
void RegisterNbvDemoCommand(CLI::App& nbv, GlobalOptions& options,
                            std::vector<NbvSubcommand>* subcommands);

}  // namespace graspose::app
