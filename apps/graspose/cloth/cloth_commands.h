// The subcommands of `graspose cloth`, registered by the files of this folder.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <vector>

#include "command.h"

namespace graspose::app {

/// A subcommand of `graspose cloth` and what runs it.
struct ClothSubcommand {
  CLI::App* app = nullptr;
  std::function<CommandResult()> run;
};

/// `cloth train`, `cloth edges` and `cloth eval` (command_cloth_edges.cpp).
void RegisterClothEdgeCommands(CLI::App& cloth, GlobalOptions& options,
                               std::vector<ClothSubcommand>* subcommands);

}  // namespace graspose::app
