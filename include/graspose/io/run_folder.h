// The output folder of a long command (augment, train, capture, sim-capture; cloth and
// next-best-view runs): it freezes the command's resolved config in a JSON file, and a rerun
// into the same folder resumes only with the same config.
//
//   <dir>/<config_file>   the resolved config as the command's ToJson writes it
//
// A rerun compares the config it is given with the frozen one, apart from the volatile fields
// (those that do not change the output: threads, flush intervals, frame limits), and refuses a
// difference with a message that names the first differing field by its dotted path:
//   output folder "runs/a" holds a training run made with other settings (schedule.steps: 300
//   then, now 600); resume with the same settings or choose another output folder
// A folder without the config file is used only when it is empty (or when `may_adopt` says
// its contents do not belong to another run).
#pragma once

#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace graspose::io {

/// The first place where two JSON documents differ, as "<dotted.path>: <a> then, now <b>"
/// (objects key by key in sorted order, arrays element by element; "(top level)" when the
/// documents themselves differ), or nullopt when they are equal. Keys present on one side only
/// read "<path>: set then, absent now" or "absent then, set now".
std::optional<std::string> FirstJsonDifference(const nlohmann::json& then,
                                               const nlohmann::json& now);

/// `config` without its top-level keys `volatile_fields`.
nlohmann::json WithoutFields(nlohmann::json config,
                             const std::vector<std::string>& volatile_fields);

/// How a command's run folder is recognised and compared.
struct RunFolderOptions {
  /// The file that freezes the config ("augment_config.json").
  std::string config_file;
  /// What the folder holds, for messages ("a training run", "an augmentation").
  std::string what;
  /// Top-level config keys that may change between a run and its resumption.
  std::vector<std::string> volatile_fields;
  /// The frozen file's config as it compares with today's: typically the command's
  /// ToJson(FromJson(stored)), so that fields added since it was written take their defaults.
  /// Default: the stored JSON unchanged. May throw std::invalid_argument naming `source`.
  std::function<nlohmann::json(const nlohmann::json& stored, const std::string& source)> resolve;
  /// Whether a folder that holds no config file but is not empty may still be used (for
  /// example when it holds no BOP scenes). Default: only an empty folder is used.
  std::function<bool(const std::filesystem::path& dir)> may_adopt;
};

/// Opens `dir` for a run of `config`: creates it if needed, checks a frozen config against
/// `config` (see the file comment), and writes `config` to `dir/config_file` (atomically).
/// Returns true when the folder held the same config (a resumption). Throws
/// std::invalid_argument naming the folder and the first differing field, or the folder that
/// holds something else.
bool OpenRunFolder(const std::filesystem::path& dir, const nlohmann::json& config,
                   const RunFolderOptions& options);

}  // namespace graspose::io
