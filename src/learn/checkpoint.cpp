#include "graspose/learn/checkpoint.h"

#include <fcntl.h>
#include <unistd.h>

#include <torch/nn/module.h>
#include <torch/optim/optimizer.h>
#include <torch/serialize/input-archive.h>
#include <torch/serialize/output-archive.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <ctime>
#include <fstream>
#include <optional>
#include <set>
#include <sstream>
#include <system_error>
#include <utility>
#include <vector>

#include "graspose/core/error.h"
#include "graspose/core/process.h"
#include "graspose/io/atomic_file.h"
#include "graspose/io/json_config.h"
#include "graspose/learn/trainer.h"

namespace graspose::learn {
namespace {

namespace fs = std::filesystem;

constexpr const char* kModelFile = "model.pt";
constexpr const char* kOptimizerFile = "optimizer.pt";
constexpr const char* kManifestFile = "manifest.json";

std::string QuotePath(const fs::path& path) { return core::Quote(path.string()); }

fs::path SiblingPath(const fs::path& dir, const std::string& suffix) {
  fs::path clean = dir.lexically_normal();
  if (clean.filename().empty()) clean = clean.parent_path();  // "a/b/" -> "a/b"
  return clean.parent_path() / (clean.filename().string() + suffix);
}

// fsync(2) a file or folder so that a rename after it publishes complete data.
void SyncPath(const fs::path& path, bool directory) {
  const int fd = ::open(path.c_str(), directory ? (O_RDONLY | O_DIRECTORY) : O_RDONLY);
  GRASPOSE_CHECK_RUNTIME(
      fd >= 0, "cannot open " << QuotePath(path) << " to sync it: " << std::strerror(errno));
  const int result = ::fsync(fd);
  const int sync_errno = errno;
  ::close(fd);
  GRASPOSE_CHECK_RUNTIME(result == 0,
                         "cannot sync " << QuotePath(path) << ": " << std::strerror(sync_errno));
}

void RenameOrThrow(const fs::path& from, const fs::path& to) {
  std::error_code error;
  fs::rename(from, to, error);
  GRASPOSE_CHECK_RUNTIME(!error, "cannot rename " << QuotePath(from) << " to " << QuotePath(to)
                                                  << ": " << error.message());
}

void RemoveAllOrThrow(const fs::path& path) {
  std::error_code error;
  fs::remove_all(path, error);
  GRASPOSE_CHECK_RUNTIME(!error, "cannot remove " << QuotePath(path) << ": " << error.message());
}

std::string UtcNow() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char text[32];
  std::strftime(text, sizeof(text), "%Y-%m-%dT%H:%M:%SZ", &utc);
  return text;
}

std::string Shape(const torch::Tensor& tensor) {
  std::ostringstream out;
  out << "[";
  for (int64_t i = 0; i < tensor.dim(); ++i) out << (i > 0 ? ", " : "") << tensor.size(i);
  out << "]";
  return out.str();
}

// Throws std::invalid_argument naming the first non-finite floating-point tensor.
void CheckTensorsFinite(const torch::OrderedDict<std::string, torch::Tensor>& tensors,
                        const char* kind) {
  for (const auto& item : tensors) {
    const torch::Tensor& tensor = item.value();
    if (!tensor.defined() || !tensor.is_floating_point()) continue;
    GRASPOSE_CHECK_ARG(torch::isfinite(tensor).all().item<bool>(),
                       "SaveCheckpoint: " << kind << " " << core::Quote(item.key())
                                          << " has NaN or infinite values; refusing to "
                                          << "overwrite a checkpoint with a broken model");
  }
}

std::string OptimizerFile(const std::string& name) { return "optimizer_" + name + ".pt"; }

// The extra files a folder's manifest lists (none when it has no readable manifest).
std::set<std::string> ListedFiles(const fs::path& dir) {
  std::set<std::string> names;
  try {
    const nlohmann::json manifest = io::ReadJsonFile(dir / kManifestFile, "model manifest");
    if (manifest.contains("files") && manifest["files"].is_array()) {
      for (const nlohmann::json& name : manifest["files"]) {
        if (name.is_string()) names.insert(name.get<std::string>());
      }
    }
  } catch (const std::exception&) {
  }
  return names;
}

// Throws unless `dir` is absent, empty, or holds only model-folder files.
void CheckReplaceable(const fs::path& dir) {
  std::error_code error;
  if (!fs::exists(dir, error)) return;
  GRASPOSE_CHECK_ARG(fs::is_directory(dir, error),
                     "SaveCheckpoint: " << QuotePath(dir) << " exists and is not a folder");
  std::set<std::string> known = ListedFiles(dir);
  known.insert({kModelFile, kOptimizerFile, kManifestFile});
  for (const fs::directory_entry& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    const bool named_optimizer = name.rfind("optimizer_", 0) == 0 && name.size() > 13 &&
                                 name.compare(name.size() - 3, 3, ".pt") == 0;
    GRASPOSE_CHECK_ARG((known.count(name) > 0 || named_optimizer) && entry.is_regular_file(),
                       "SaveCheckpoint: refusing to replace "
                           << QuotePath(dir) << ": it holds " << core::Quote(name)
                           << ", which is not part of a model folder (model.pt, optimizer.pt, "
                           << "optimizer_<name>.pt, manifest.json and the files it lists)");
  }
}

c10::Device ModuleDevice(const torch::nn::Module& module) {
  for (const torch::Tensor& tensor : module.parameters()) return tensor.device();
  for (const torch::Tensor& tensor : module.buffers()) return tensor.device();
  return c10::Device(c10::DeviceType::CPU);
}

torch::serialize::InputArchive ReadArchive(const fs::path& path, const c10::Device& device) {
  torch::serialize::InputArchive archive;
  try {
    archive.load_from(path.string(), device);
  } catch (const c10::Error& error) {
    GRASPOSE_THROW_RUNTIME("cannot read " << QuotePath(path) << ": "
                                          << error.what_without_backtrace());
  }
  return archive;
}

// One tensor to copy from the file into the module once every check has passed.
struct PendingCopy {
  torch::Tensor target;
  torch::Tensor source;
};

// Reads `key` of `archive` as a tensor, or nullopt if absent.
std::optional<torch::Tensor> TryReadTensor(torch::serialize::InputArchive& archive,
                                           const std::string& key) {
  c10::IValue value;
  if (!archive.try_read(key, value) || !value.isTensor()) return std::nullopt;
  return value.toTensor();
}

// Matches the module tree against the archive written by Module::save(): parameters and
// buffers by name at each level, serialisable children as nested archives.
void CollectCopies(const torch::nn::Module& module, torch::serialize::InputArchive& archive,
                   const std::string& prefix, const fs::path& file,
                   std::vector<PendingCopy>* copies) {
  std::set<std::string> expected;
  const auto match = [&](const torch::OrderedDict<std::string, torch::Tensor>& tensors,
                         const char* kind) {
    for (const auto& item : tensors) {
      const std::string name = prefix + item.key();
      expected.insert(item.key());
      const std::optional<torch::Tensor> stored = TryReadTensor(archive, item.key());
      GRASPOSE_CHECK_RUNTIME(stored.has_value(), QuotePath(file)
                                                     << ": " << kind << " " << core::Quote(name)
                                                     << " of the module is missing from the file "
                                                     << "(the file holds a different network)");
      GRASPOSE_CHECK_RUNTIME(stored->sizes() == item.value().sizes(),
                             QuotePath(file)
                                 << ": " << kind << " " << core::Quote(name) << " has shape "
                                 << Shape(*stored) << " in the file but " << Shape(item.value())
                                 << " in the module (was the file written with another config?)");
      copies->push_back({item.value(), *stored});
    }
  };
  match(module.named_parameters(/*recurse=*/false), "parameter");
  match(module.named_buffers(/*recurse=*/false), "buffer");
  for (const auto& child : module.named_children()) {
    if (!child.value()->is_serializable()) continue;
    expected.insert(child.key());
    torch::serialize::InputArchive child_archive;
    GRASPOSE_CHECK_RUNTIME(archive.try_read(child.key(), child_archive),
                           QuotePath(file) << ": submodule " << core::Quote(prefix + child.key())
                                           << " of the module is missing from the file (the "
                                           << "file holds a different network)");
    CollectCopies(*child.value(), child_archive, prefix + child.key() + ".", file, copies);
  }
  for (const std::string& key : archive.keys()) {
    GRASPOSE_CHECK_RUNTIME(expected.count(key) > 0,
                           QuotePath(file) << ": the file has " << core::Quote(prefix + key)
                                           << ", which the module lacks (the file holds a "
                                           << "different network)");
  }
}

fs::path CheckFolderAndManifest(const fs::path& dir) {
  std::error_code error;
  if (!fs::is_directory(dir, error)) {
    const fs::path previous = SiblingPath(dir, ".prev");
    if (fs::exists(previous / kManifestFile, error)) {
      GRASPOSE_THROW_RUNTIME(
          "model folder " << QuotePath(dir) << " does not exist, but " << QuotePath(previous)
                          << " holds the previous checkpoint of an "
                          << "interrupted save; rename it to " << QuotePath(dir) << " to use it");
    }
    GRASPOSE_THROW_RUNTIME("model folder " << QuotePath(dir) << " does not exist");
  }
  const fs::path manifest = dir / kManifestFile;
  GRASPOSE_CHECK_RUNTIME(fs::exists(manifest, error),
                         "model folder " << QuotePath(dir) << " has no " << kManifestFile
                                         << " (not a graspose model folder)");
  return manifest;
}

void RequireFile(const fs::path& dir, const char* name) {
  std::error_code error;
  GRASPOSE_CHECK_RUNTIME(fs::is_regular_file(dir / name, error),
                         "model folder " << QuotePath(dir) << " is missing " << name);
}

}  // namespace

nlohmann::json ToJson(const CheckpointManifest& manifest) {
  nlohmann::json json = {{"format_version", manifest.format_version},
                         {"graspose_version", manifest.graspose_version},
                         {"model", manifest.model},
                         {"config", manifest.config},
                         {"seed", manifest.seed},
                         {"step", manifest.step},
                         {"epoch", manifest.epoch},
                         {"dataset_fingerprint", manifest.dataset_fingerprint},
                         {"metrics", manifest.metrics},
                         {"training", manifest.training},
                         {"created_utc", manifest.created_utc},
                         {"has_optimizer", manifest.has_optimizer}};
  if (!manifest.optimizers.empty()) json["optimizers"] = manifest.optimizers;
  if (!manifest.files.empty()) json["files"] = manifest.files;
  return json;
}

CheckpointManifest CheckpointManifestFromJson(const nlohmann::json& json, const fs::path& folder) {
  const std::string source = "model folder " + QuotePath(folder) + ", " + kManifestFile;
  io::JsonFields fields(json, source);
  CheckpointManifest manifest;
  manifest.format_version = fields.Required<int>("format_version");
  GRASPOSE_CHECK_RUNTIME(manifest.format_version == kCheckpointFormatVersion,
                         "model folder " << QuotePath(folder) << " was written by graspose format "
                                         << manifest.format_version << "; this is format "
                                         << kCheckpointFormatVersion);
  manifest.graspose_version = fields.Required<std::string>("graspose_version");
  manifest.model = fields.ValueOr<std::string>("model", "");
  manifest.config = fields.ValueOr<nlohmann::json>("config", nlohmann::json::object());
  const int64_t seed = fields.Required<int64_t>("seed");
  if (seed < 0) fields.ThrowFieldError("seed", "must be >= 0, got " + std::to_string(seed));
  manifest.seed = static_cast<uint64_t>(seed);
  manifest.step = fields.Required<int64_t>("step");
  if (manifest.step < 0) {
    fields.ThrowFieldError("step", "must be >= 0, got " + std::to_string(manifest.step));
  }
  manifest.epoch = fields.ValueOr<int64_t>("epoch", 0);
  if (manifest.epoch < 0) {
    fields.ThrowFieldError("epoch", "must be >= 0, got " + std::to_string(manifest.epoch));
  }
  manifest.dataset_fingerprint = fields.ValueOr<std::string>("dataset_fingerprint", "");
  manifest.metrics = fields.ValueOr<nlohmann::json>("metrics", nlohmann::json::object());
  manifest.training = fields.ValueOr<nlohmann::json>("training", nlohmann::json::object());
  if (!manifest.training.is_object()) {
    fields.ThrowFieldError("training",
                           "expected an object, got " + io::JsonValueForMessage(manifest.training));
  }
  manifest.created_utc = fields.ValueOr<std::string>("created_utc", "");
  manifest.has_optimizer = fields.Required<bool>("has_optimizer");
  manifest.optimizers = fields.ValueOr<std::vector<std::string>>("optimizers", {});
  manifest.files = fields.ValueOr<std::vector<std::string>>("files", {});
  fields.RejectUnknownKeys();
  return manifest;
}

namespace {

bool IsPlainName(const std::string& name, bool allow_dot) {
  if (name.empty() || name.front() == '.') return false;
  for (const char c : name) {
    const bool ok =
        (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || (allow_dot && c == '.');
    if (!ok) return false;
  }
  return true;
}

// Writes the folder: `single` (optimizer.pt, may be null) or the named optimizers, and the
// extra files.
CheckpointManifest SaveFolder(const fs::path& dir, const torch::nn::Module& module,
                              const torch::optim::Optimizer* single,
                              const NamedOptimizers& optimizers, const ExtraFiles& files,
                              const CheckpointManifest& manifest) {
  for (const auto& [name, optimizer] : optimizers) {
    GRASPOSE_CHECK_ARG(IsPlainName(name, /*allow_dot=*/false) && optimizer != nullptr,
                       "SaveCheckpoint: optimizer name "
                           << core::Quote(name) << " must be [a-z0-9_]+ with an optimizer");
  }
  for (const auto& item : files) {
    const std::string& name = item.first;
    GRASPOSE_CHECK_ARG(
        IsPlainName(name, /*allow_dot=*/true) && name != kModelFile && name != kOptimizerFile &&
            name != kManifestFile && name.rfind("optimizer_", 0) != 0,
        "SaveCheckpoint: extra file name "
            << core::Quote(name) << " must be [a-z0-9_.]+ and not one of the folder's own files");
  }
  GRASPOSE_CHECK_ARG(!dir.empty(), "SaveCheckpoint: the model folder path is empty");
  GRASPOSE_CHECK_ARG(manifest.seed < (uint64_t{1} << 63),
                     "SaveCheckpoint: seed (" << manifest.seed << ") must be below 2^63");
  GRASPOSE_CHECK_ARG(manifest.step >= 0 && manifest.epoch >= 0,
                     "SaveCheckpoint: step (" << manifest.step << ") and epoch (" << manifest.epoch
                                              << ") must be >= 0");
  io::CheckJsonNumbersFinite(manifest.metrics, "SaveCheckpoint metrics");
  io::CheckJsonNumbersFinite(manifest.config, "SaveCheckpoint config");
  CheckTensorsFinite(module.named_parameters(), "parameter");
  CheckTensorsFinite(module.named_buffers(), "buffer");
  CheckReplaceable(dir);

  CheckpointManifest written = manifest;
  written.format_version = kCheckpointFormatVersion;
  written.graspose_version = core::Version();
  written.created_utc = UtcNow();
  written.has_optimizer = single != nullptr;
  written.optimizers.clear();
  for (const auto& item : optimizers) written.optimizers.push_back(item.first);
  written.files.clear();
  for (const auto& item : files) written.files.push_back(item.first);

  const fs::path temporary = SiblingPath(dir, ".tmp-" + std::to_string(::getpid()));
  const fs::path previous = SiblingPath(dir, ".prev");
  RemoveAllOrThrow(temporary);
  try {
    std::error_code error;
    fs::create_directories(temporary, error);
    GRASPOSE_CHECK_RUNTIME(!error,
                           "cannot create " << QuotePath(temporary) << ": " << error.message());
    const auto write_archive = [&](const char* name, const auto& object) {
      torch::serialize::OutputArchive archive;
      object.save(archive);
      const fs::path path = temporary / name;
      try {
        archive.save_to(path.string());
      } catch (const c10::Error& torch_error) {
        GRASPOSE_THROW_RUNTIME("cannot write " << QuotePath(path) << ": "
                                               << torch_error.what_without_backtrace());
      }
      SyncPath(path, /*directory=*/false);
    };
    write_archive(kModelFile, module);
    if (single != nullptr) write_archive(kOptimizerFile, *single);
    for (const auto& [name, optimizer] : optimizers) {
      write_archive(OptimizerFile(name).c_str(), *optimizer);
    }
    for (const auto& [name, contents] : files) {
      const fs::path path = temporary / name;
      {
        std::ofstream out(path, std::ios::binary);
        out.write(contents.data(), static_cast<std::streamsize>(contents.size()));
        out.flush();
        GRASPOSE_CHECK_RUNTIME(out.good(), "cannot write " << QuotePath(path));
      }
      SyncPath(path, /*directory=*/false);
    }
    io::WriteJsonFile(temporary / kManifestFile, ToJson(written));
    SyncPath(temporary, /*directory=*/true);
  } catch (...) {
    std::error_code ignored;
    fs::remove_all(temporary, ignored);
    throw;
  }
  std::error_code error;
  if (fs::exists(dir, error)) {
    RemoveAllOrThrow(previous);
    RenameOrThrow(dir, previous);
  }
  RenameOrThrow(temporary, dir);
  const fs::path parent = dir.lexically_normal().parent_path();
  SyncPath(parent.empty() ? fs::path(".") : parent, /*directory=*/true);
  RemoveAllOrThrow(previous);
  return written;
}

}  // namespace

CheckpointManifest SaveCheckpoint(const fs::path& dir, const torch::nn::Module& module,
                                  const torch::optim::Optimizer* optimizer,
                                  const CheckpointManifest& manifest) {
  return SaveFolder(dir, module, optimizer, {}, {}, manifest);
}

CheckpointManifest SaveCheckpoint(const fs::path& dir, const torch::nn::Module& module,
                                  const NamedOptimizers& optimizers, const ExtraFiles& files,
                                  const CheckpointManifest& manifest) {
  return SaveFolder(dir, module, nullptr, optimizers, files, manifest);
}

CheckpointManifest ReadCheckpointManifest(const fs::path& dir) {
  const fs::path manifest_path = CheckFolderAndManifest(dir);
  return CheckpointManifestFromJson(io::ReadJsonFile(manifest_path, "model manifest"), dir);
}

namespace {

// Restores the module, then each optimizer (file name -> optimizer), all files checked first.
void RestoreOptimizer(const fs::path& path, torch::optim::Optimizer& optimizer,
                      torch::serialize::InputArchive& archive) {
  try {
    optimizer.load(archive);
  } catch (const c10::Error& error) {
    GRASPOSE_THROW_RUNTIME("cannot restore the optimizer from "
                           << QuotePath(path) << " (saved for another model or "
                           << "optimizer type?): " << error.what_without_backtrace());
  }
}

CheckpointManifest LoadFolder(const fs::path& dir, torch::nn::Module& module,
                              const std::map<std::string, torch::optim::Optimizer*>& by_file) {
  const CheckpointManifest manifest = ReadCheckpointManifest(dir);
  RequireFile(dir, kModelFile);
  for (const auto& item : by_file) RequireFile(dir, item.first.c_str());
  // The extra files are read by the caller after this returns: check them before any copy.
  for (const std::string& name : manifest.files) RequireFile(dir, name.c_str());
  const c10::Device device = ModuleDevice(module);
  const fs::path model_path = dir / kModelFile;
  torch::serialize::InputArchive model_archive = ReadArchive(model_path, device);
  std::vector<PendingCopy> copies;
  try {
    CollectCopies(module, model_archive, "", model_path, &copies);
  } catch (const c10::Error& error) {
    GRASPOSE_THROW_RUNTIME("cannot read " << QuotePath(model_path) << ": "
                                          << error.what_without_backtrace());
  }
  std::map<std::string, torch::serialize::InputArchive> archives;
  for (const auto& item : by_file) archives[item.first] = ReadArchive(dir / item.first, device);
  {
    torch::NoGradGuard no_grad;
    for (PendingCopy& copy : copies) copy.target.copy_(copy.source);
  }
  for (const auto& [file, optimizer] : by_file) {
    RestoreOptimizer(dir / file, *optimizer, archives[file]);
  }
  return manifest;
}

}  // namespace

CheckpointManifest LoadCheckpoint(const fs::path& dir, torch::nn::Module& module,
                                  torch::optim::Optimizer* optimizer) {
  if (optimizer == nullptr) return LoadFolder(dir, module, {});
  const CheckpointManifest manifest = ReadCheckpointManifest(dir);
  GRASPOSE_CHECK_RUNTIME(manifest.has_optimizer,
                         "model folder " << QuotePath(dir) << " was saved without optimizer "
                                         << "state (no " << kOptimizerFile
                                         << "), so training cannot resume from it exactly");
  return LoadFolder(dir, module, {{kOptimizerFile, optimizer}});
}

CheckpointManifest LoadCheckpoint(const fs::path& dir, torch::nn::Module& module,
                                  const MutableNamedOptimizers& optimizers) {
  const CheckpointManifest manifest = ReadCheckpointManifest(dir);
  std::map<std::string, torch::optim::Optimizer*> by_file;
  for (const auto& [name, optimizer] : optimizers) {
    GRASPOSE_CHECK_ARG(optimizer != nullptr,
                       "LoadCheckpoint: optimizer " << core::Quote(name) << " is null");
    const bool listed = std::find(manifest.optimizers.begin(), manifest.optimizers.end(), name) !=
                        manifest.optimizers.end();
    GRASPOSE_CHECK_RUNTIME(listed, "model folder " << QuotePath(dir) << " has no optimizer "
                                                   << core::Quote(name)
                                                   << " (was it saved by another learner?)");
    by_file[OptimizerFile(name)] = optimizer;
  }
  return LoadFolder(dir, module, by_file);
}

std::string ReadCheckpointFile(const fs::path& dir, const std::string& name) {
  const CheckpointManifest manifest = ReadCheckpointManifest(dir);
  GRASPOSE_CHECK_RUNTIME(
      std::find(manifest.files.begin(), manifest.files.end(), name) != manifest.files.end(),
      "model folder " << QuotePath(dir) << " has no file " << core::Quote(name)
                      << " (was it saved by another learner?)");
  return io::ReadFileToString(dir / name);
}

bool CheckpointExists(const fs::path& dir) {
  std::error_code error;
  return fs::is_regular_file(dir / kManifestFile, error);
}

// Defined here rather than in trainer.cpp: this is the translation unit that already compiles
// torch's optimizer headers, and each torch unit costs ~10 s on two cores.
void SetLearningRate(torch::optim::Optimizer& optimizer, double learning_rate) {
  GRASPOSE_CHECK_ARG(
      std::isfinite(learning_rate) && learning_rate >= 0,
      "SetLearningRate: learning_rate (" << learning_rate << ") must be finite and >= 0");
  for (torch::optim::OptimizerParamGroup& group : optimizer.param_groups()) {
    group.options().set_lr(learning_rate);
  }
}

double GetLearningRate(const torch::optim::Optimizer& optimizer) {
  GRASPOSE_CHECK_ARG(!optimizer.param_groups().empty(),
                     "GetLearningRate: the optimizer has no parameter groups");
  return optimizer.param_groups().front().options().get_lr();
}

}  // namespace graspose::learn
