#include "command.h"

#include "graspose/core/process.h"
#include "graspose/learn/torch_setup.h"

namespace graspose::app {

void AddGlobalFlags(CLI::App& command, GlobalOptions& options) {
  command.add_flag("--json", options.json,
                   "Print the result as one JSON document on stdout; logs go to stderr");
  command.add_flag("--quiet", options.quiet, "No progress bars; only warnings and errors");
  command.add_option("--threads", options.threads, "Worker threads (0: one per core)")
      ->check(CLI::Range(0, 1024));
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
