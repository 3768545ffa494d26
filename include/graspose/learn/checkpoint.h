// Model folders: one generic, atomic save/load of any torch module and its optimizer.
//
// A model folder (ARCHITECTURE.md, "Models and checkpoints") holds exactly
//   model.pt       the module's parameters and buffers as written by torch::save(module)
//                  (torch's nested archive, readable by torch::load in C++),
//   optimizer.pt   the optimizer's state (torch::save(optimizer)), when one was given,
//   manifest.json  CheckpointManifest: format and graspose version, the network's config,
//                  seed, step, dataset fingerprint, metrics and creation time.
// A learner with several optimizers (SAC: actor, critics, temperature) saves each as
// optimizer_<name>.pt, and a learner with more state than tensors (a replay buffer, a random
// generator) adds named files; the manifest lists both ("optimizers", "files"), and they are
// written and replaced atomically with the rest.
//
// Saving is atomic at the folder level. SaveCheckpoint(dir, ...) runs
//   1. write every file into "<dir>.tmp-<pid>" (removed first if a crashed run left it) and
//      fsync each file and the folder;
//   2. if <dir> exists: remove "<dir>.prev", rename <dir> to "<dir>.prev";
//   3. rename "<dir>.tmp-<pid>" to <dir>; fsync the parent folder;
//   4. remove "<dir>.prev".
// At every instant either <dir> or <dir>.prev is a complete model folder; after a crash
// between steps 2 and 3 LoadCheckpoint() names <dir>.prev in its error, and the next
// SaveCheckpoint() replaces it. An existing <dir> that holds anything other than the files
// above (the three, named optimizers, the extra files its manifest lists) is never replaced
// (it is not a model folder and renaming it away would lose data).
//
// This header is free of torch includes (the module and optimizer are forward-declared), so
// code that only reads manifests does not compile against libtorch.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace torch {
namespace nn {
class Module;
}  // namespace nn
namespace optim {
class Optimizer;
}  // namespace optim
}  // namespace torch

namespace graspose::learn {

/// Version of the model-folder layout this build reads and writes. Bump it when a change
/// makes old folders unreadable (a renamed parameter, a different manifest schema).
inline constexpr int kCheckpointFormatVersion = 1;

/// manifest.json of a model folder.
struct CheckpointManifest {
  /// Format of the folder; SaveCheckpoint writes kCheckpointFormatVersion.
  int format_version = kCheckpointFormatVersion;
  /// graspose version that wrote the folder ("0.1.0"); set by SaveCheckpoint.
  std::string graspose_version;
  /// What network this is, for humans and for callers to check ("ape_rotation"). Free text.
  std::string model;
  /// The network's config (e.g. ToJson(ResNetConfig)), to rebuild the module before loading.
  nlohmann::json config = nlohmann::json::object();
  /// Seed of the training run, in [0, 2^63).
  uint64_t seed = 0;
  /// Optimizer steps taken when the checkpoint was written, >= 0.
  int64_t step = 0;
  /// Epochs completed when the checkpoint was written, >= 0.
  int64_t epoch = 0;
  /// Identifies the training data (e.g. a hash of the dataset's file list); "" if unknown.
  std::string dataset_fingerprint;
  /// Metrics at this checkpoint ({"val_rotation_deg": 4.2, ...}); finite numbers only.
  nlohmann::json metrics = nlohmann::json::object();
  /// The training loop's state, so that a resumed run continues exactly (training_loop.h):
  /// {"early_stopping": EarlyStopping::State(), "train_time_s": seconds}; {} for a model that
  /// is not resumed from (a best-model folder) or was written by another loop.
  nlohmann::json training = nlohmann::json::object();
  /// UTC creation time, ISO 8601 ("2024-05-01T12:00:00Z"); set by SaveCheckpoint.
  std::string created_utc;
  /// Whether optimizer.pt is present; set by SaveCheckpoint.
  bool has_optimizer = false;
  /// Names of the named optimizers (optimizer_<name>.pt); set by SaveCheckpoint. Written to
  /// the manifest only when not empty.
  std::vector<std::string> optimizers;
  /// Names of the extra files; set by SaveCheckpoint. Written only when not empty.
  std::vector<std::string> files;
};

/// Every field of `manifest`.
nlohmann::json ToJson(const CheckpointManifest& manifest);
/// Reads a manifest; `source` names the file. Throws std::runtime_error
/// "model folder X was written by graspose format 2; this is format 1" for another
/// format_version (checked first, as other fields may differ), std::invalid_argument naming
/// the field for a missing or malformed one.
CheckpointManifest CheckpointManifestFromJson(const nlohmann::json& json,
                                              const std::filesystem::path& folder);

/// Writes `module` (and `optimizer` unless null) to the model folder `dir` atomically, as the
/// file comment describes, with `manifest` plus the fields SaveCheckpoint sets. Returns the
/// manifest as written. Throws std::invalid_argument if a parameter or buffer of `module` is
/// NaN or infinite (naming it: such a model must not replace the last good one), a metric is
/// not finite, or `dir` exists and is not a model folder; std::runtime_error naming the file
/// and the OS or libtorch error if a write fails (`dir` is then untouched).
CheckpointManifest SaveCheckpoint(const std::filesystem::path& dir, const torch::nn::Module& module,
                                  const torch::optim::Optimizer* optimizer,
                                  const CheckpointManifest& manifest);

/// Loads the model folder `dir` into `module` (built beforehand from the manifest's config) and,
/// unless null, `optimizer` (built over module's parameters). Tensors are loaded onto the
/// device of the module's parameters (CPU if it has none) and copied into the module's own
/// tensors, so their device and dtype stay. Returns the manifest.
///
/// Every parameter and buffer is checked before any is copied, so a failure leaves `module`
/// unchanged (the optimizer is restored last; if that fails the module already holds the
/// weights). Throws std::runtime_error naming the folder or file for: a missing folder (and
/// "<dir>.prev" when an interrupted save left it), a missing file, a manifest of another
/// format version, an unreadable archive, a parameter missing from the file or from the module,
/// a parameter whose shape differs ("model.pt: parameter "fc.weight" has shape [9, 512] in
/// the file but [1, 512] in the module"), or optimizer state that does not fit `optimizer`;
/// std::invalid_argument naming the field for a malformed manifest.
CheckpointManifest LoadCheckpoint(const std::filesystem::path& dir, torch::nn::Module& module,
                                  torch::optim::Optimizer* optimizer);

/// A model folder's named optimizers, by name ([a-z0-9_]+): optimizer_<name>.pt each.
using NamedOptimizers = std::map<std::string, const torch::optim::Optimizer*>;
/// The same, to restore into.
using MutableNamedOptimizers = std::map<std::string, torch::optim::Optimizer*>;
/// Extra files of a model folder: name ([a-z0-9_.]+, not one of the folder's own files) ->
/// contents.
using ExtraFiles = std::map<std::string, std::string>;

/// SaveCheckpoint with several named optimizers (none null) and extra files instead of one
/// optimizer. Throws as SaveCheckpoint, and std::invalid_argument naming a bad name.
CheckpointManifest SaveCheckpoint(const std::filesystem::path& dir, const torch::nn::Module& module,
                                  const NamedOptimizers& optimizers, const ExtraFiles& files,
                                  const CheckpointManifest& manifest);

/// LoadCheckpoint of a folder saved with named optimizers: restores each of `optimizers`
/// (every one must be in the folder) and returns the manifest; the extra files are read with
/// ReadCheckpointFile. Throws as LoadCheckpoint, and std::runtime_error naming an optimizer
/// the folder lacks.
CheckpointManifest LoadCheckpoint(const std::filesystem::path& dir, torch::nn::Module& module,
                                  const MutableNamedOptimizers& optimizers);

/// The contents of the extra file `name` of the model folder `dir`. Throws std::runtime_error
/// naming the folder when the manifest does not list it or it cannot be read.
std::string ReadCheckpointFile(const std::filesystem::path& dir, const std::string& name);

/// Reads only manifest.json of the model folder `dir` (to build the module from its config
/// before LoadCheckpoint). Throws std::runtime_error as LoadCheckpoint for a missing folder or
/// manifest or another format version.
CheckpointManifest ReadCheckpointManifest(const std::filesystem::path& dir);

/// True if `dir` holds a manifest.json (a complete model folder, as saves are atomic).
bool CheckpointExists(const std::filesystem::path& dir);

}  // namespace graspose::learn
