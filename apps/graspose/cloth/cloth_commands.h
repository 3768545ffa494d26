// The subcommands of `graspose cloth`, registered by the files of this folder.
#pragma once

#include <CLI/CLI.hpp>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "command.h"
#include "graspose/cloth/world/cloth_world.h"

namespace graspose::app {

/// A subcommand of `graspose cloth` and what runs it.
struct ClothSubcommand {
  CLI::App* app = nullptr;
  std::function<CommandResult()> run;
};

/// libtorch threads for the edge classifier: --threads, or one per core for 0 (it batches its
/// patches and gains from both cores, docs/BENCHMARKS.md "Cloth edges").
void SetUpClothThreads(const GlobalOptions& options);

/// An edge model folder: `path` itself, or its model/ when `path` is a `cloth train` run folder.
std::filesystem::path ClothModelFolder(const std::string& path);

/// The cloth a --cloth option names: a built-in name (training, A, B, C, D) or a ClothSpec JSON
/// file (*.json); `fallback` (a --config file's cloth) when the option is empty.
cloth::ClothSpec ClothFromOption(const std::string& option, const cloth::ClothSpec& fallback);

/// `cloth train`, `cloth edges` and `cloth eval` (command_cloth_edges.cpp).
void RegisterClothEdgeCommands(CLI::App& cloth, GlobalOptions& options,
                               std::vector<ClothSubcommand>* subcommands);

/// `cloth unfold` (command_cloth_unfold.cpp).
void RegisterClothUnfoldCommands(CLI::App& cloth, GlobalOptions& options,
                                 std::vector<ClothSubcommand>* subcommands);

/// `cloth demo` (command_cloth_demo.cpp).
void RegisterClothDemoCommands(CLI::App& cloth, GlobalOptions& options,
                               std::vector<ClothSubcommand>* subcommands);

}  // namespace graspose::app
