// graspose: learn the 6-DoF pose of new objects with cheap hardware and almost no labelling.
//
// Exit codes: 0 success, 1 user error (bad argument, file, config; one-line message), 2 internal
// error (a bug: please report it).
#include <cstdio>
#include <iostream>
#include <memory>
#include <vector>

#include "command.h"
#include "graspose/core/error.h"
#include "graspose/core/log.h"
#include "graspose/core/process.h"

namespace {

constexpr int kExitUserError = 1;
constexpr int kExitInternalError = 2;

int Run(int argc, char** argv) {
  using namespace graspose;
  CLI::App app{
      "graspose: teach a robot the 6-DoF pose of new objects with one RGB camera, a printed\n"
      "marker board and almost no human labelling.\n",
      "graspose"};
  app.require_subcommand(1);
  app.footer("Run 'graspose <command> --help' for a command's options and an example.");
  app.set_version_flag("--version", core::Version());

  app::GlobalOptions options;
  std::vector<app::Command> commands = {
      app::RegisterVersionCommand(app, options),    app::RegisterRenderDemoCommand(app, options),
      app::RegisterCameraCommand(app, options),     app::RegisterBoardCommand(app, options),
      app::RegisterCalibrateCommand(app, options),  app::RegisterSimCaptureCommand(app, options),
      app::RegisterCaptureCommand(app, options),    app::RegisterAugmentCommand(app, options),
      app::RegisterEvalLabelsCommand(app, options), app::RegisterBopInfoCommand(app, options),
      app::RegisterTrainCommand(app, options),      app::RegisterPredictCommand(app, options),
      app::RegisterEvalCommand(app, options),       app::RegisterDemoCommand(app, options),
      app::RegisterClothCommand(app, options),      app::RegisterRlCommand(app, options),
      app::RegisterNbvCommand(app, options),
  };

  // CLI11 would answer an unknown command word with "A subcommand is required"; name it instead.
  if (argc > 1 && argv[1][0] != '-') {
    std::string names;
    bool known = false;
    for (const app::Command& command : commands) {
      known = known || command.app->get_name() == argv[1];
      names += (names.empty() ? "" : ", ") + command.app->get_name();
    }
    if (!known) {
      std::fprintf(stderr, "graspose: error: unknown command \"%s\" (commands: %s)\n", argv[1],
                   names.c_str());
      return kExitUserError;
    }
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& error) {
    const int code = app.exit(error);
    return code == 0 ? 0 : kExitUserError;
  }

  if (!options.log_level.empty()) core::SetLogLevel(core::ParseLogLevel(options.log_level));
  if (options.quiet && core::GetLogLevel() < core::LogLevel::kWarning) {
    core::SetLogLevel(core::LogLevel::kWarning);
  }
  core::ProcessConfig process;
  process.threads = options.threads;
  core::SetUpProcess(process);

  for (const app::Command& command : commands) {
    if (!command.app->parsed()) continue;
    const app::CommandResult result = command.run();
    if (options.json) {
      std::cout << result.data.dump(2) << std::endl;
    } else if (!result.text.empty()) {
      std::cout << result.text;
      if (result.text.back() != '\n') std::cout << '\n';
    }
    return 0;
  }
  return kExitUserError;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return Run(argc, argv);
  } catch (const graspose::core::InternalError& error) {
    std::fprintf(stderr, "graspose: internal error: %s\n", error.what());
    return kExitInternalError;
  } catch (const std::invalid_argument& error) {
    std::fprintf(stderr, "graspose: error: %s\n", error.what());
    return kExitUserError;
  } catch (const std::runtime_error& error) {
    std::fprintf(stderr, "graspose: error: %s\n", error.what());
    return kExitUserError;
  } catch (const std::exception& error) {
    std::fprintf(stderr, "graspose: internal error: %s\n", error.what());
    return kExitInternalError;
  }
}
