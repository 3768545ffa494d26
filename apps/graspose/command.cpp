#include "command.h"

#include <charconv>
#include <optional>
#include <system_error>

#include "graspose/core/process.h"
#include "graspose/learn/torch_setup.h"

namespace graspose::app {

namespace {

// The whole number of `text`, or nullopt for anything else ("1.5", "x", "", overflow).
std::optional<int64_t> ParseInteger(const std::string& text) {
  int64_t value = 0;
  const char* end = text.data() + text.size();
  const auto [rest, error] = std::from_chars(text.data(), end, value);
  if (error != std::errc() || rest != end || text.empty()) return std::nullopt;
  return value;
}

}  // namespace

CLI::Validator IntRange(int64_t min, int64_t max) {
  const std::string range = "[" + std::to_string(min) + ", " + std::to_string(max) + "]";
  return CLI::Validator(
      [min, max, range](std::string& text) -> std::string {
        const std::optional<int64_t> value = ParseInteger(text);
        if (!value.has_value()) return text + " is not a whole number";
        if (*value < min || *value > max) return text + " is not in " + range;
        return "";
      },
      "INT in " + range);
}

CLI::Validator AtLeast(int64_t min) {
  return CLI::Validator(
      [min](std::string& text) -> std::string {
        const std::optional<int64_t> value = ParseInteger(text);
        if (!value.has_value()) return text + " is not a whole number";
        if (*value < min) return text + " is below " + std::to_string(min);
        return "";
      },
      "INT >= " + std::to_string(min));
}

void AddGlobalFlags(CLI::App& command, GlobalOptions& options) {
  command.add_flag("--json", options.json,
                   "Print the result as one JSON document on stdout; logs go to stderr");
  command.add_flag("--quiet", options.quiet, "No progress bars; only warnings and errors");
  command.add_option("--threads", options.threads, "Worker threads (0: one per core)")
      ->check(IntRange(0, 1024));
  command.add_option("--log-level", options.log_level,
                     "debug, info, warning, error or silent (default info)");
}

void DescribeThreads(CLI::App& command, const std::string& description) {
  command.get_option("--threads")->description(description);
}

void ApplyInferenceThreads(const GlobalOptions& options) {
  if (options.threads <= 0) return;
  learn::TorchConfig config;
  config.threads = options.threads;
  learn::SetUpTorch(config);
}

Command RegisterVersionCommand(CLI::App& parent, GlobalOptions& options) {
  Command command;
  command.app = parent.add_subcommand("version", "Print the graspose version");
  command.app->footer("Example:\n  graspose version --json");
  AddGlobalFlags(*command.app, options);
  command.run = [] {
    CommandResult result;
    result.data["version"] = core::Version();
    result.data["hardware_threads"] = core::HardwareThreads();
    result.text = std::string("graspose ") + core::Version();
    return result;
  };
  return command;
}

}  // namespace graspose::app
