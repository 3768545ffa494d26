// libtorch process set-up: thread pools, the compute device and seeding.
//
// Runtime facts (ARCHITECTURE.md): libtorch defaults to one intra-op thread on our machines,
// so the thread count comes from core::ProcessInfo (the CLI's --threads); the malloc settings
// that make training 5-10x faster are applied by core::SetUpProcess, not here. Code takes the
// device from TorchRuntime and never assumes the CPU, so CUDA works where libtorch has it.
#pragma once

#include <c10/core/Device.h>

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "graspose/core/process.h"

namespace graspose::learn {

/// What SetUpTorch does. Every field has a working default.
struct TorchConfig {
  /// Intra-op threads (at::set_num_threads), in [0, 1024]; 0 means ProcessInfo::threads.
  int threads = 0;
  /// Inter-op threads (at::set_num_interop_threads), in [0, 1024]; 0 leaves libtorch's
  /// default. libtorch accepts this once per process, before any inter-op work: a later,
  /// different value is ignored with a warning and TorchRuntime reports the one in effect.
  int interop_threads = 0;
  /// "cpu", "cuda" (device 0), "cuda:N", or "auto" (CUDA device 0 when available, else CPU).
  std::string device = "auto";
  /// Seed of torch's global generators (CPU and every CUDA device), for weight
  /// initialisation and dropout. Default 0; the CLI sets it from --seed.
  uint64_t seed = 0;
  /// Ask for deterministic kernels (at::Context::setDeterministicAlgorithms, cuDNN
  /// deterministic, no cuDNN benchmarking). Slower on CUDA; CPU kernels are deterministic for a
  /// fixed thread count anyway. Default false.
  bool deterministic = false;

  /// Throws std::invalid_argument naming the field if a value is out of range or `device` is
  /// not one of the forms above (availability is checked by SetUpTorch).
  void ValidateOrThrow() const;
};

/// Names every field of a TorchConfig for the config archives (io/config_archive.h).
template <typename Archive>
void Serialize(Archive& archive, TorchConfig& config);
/// Every field of `config`.
nlohmann::json ToJson(const TorchConfig& config);
/// Reads a TorchConfig (absent fields keep their defaults; unknown keys are rejected; seed is
/// an integer in [0, 2^63)). Throws std::invalid_argument naming `source` and the field.
TorchConfig TorchConfigFromJson(const nlohmann::json& json, const std::string& source);

/// What SetUpTorch decided.
struct TorchRuntime {
  /// The device every tensor and module should live on (torch::Device).
  c10::Device device = c10::Device(c10::DeviceType::CPU);
  /// Intra-op threads in effect.
  int threads = 1;
  /// Inter-op threads in effect (libtorch's default when not set).
  int interop_threads = 1;
  /// Whether libtorch sees a CUDA device (torch::cuda::is_available()).
  bool cuda_available = false;
  /// The seed given to torch's generators.
  uint64_t seed = 0;
  /// One line for logs: "cpu, 2 threads (1 inter-op), seed 7".
  std::string Describe() const;
};

/// Resolves a device string as TorchConfig::device describes. Throws std::invalid_argument for
/// an unknown form ("gpu"), and std::runtime_error when CUDA is asked for but absent
/// ("device "cuda" requested, but libtorch sees no CUDA device (this build has no CUDA support
/// or no GPU is visible); use --device cpu") or the index is beyond the device count.
c10::Device ResolveDevice(const std::string& device);

/// Seeds torch's CPU generator and, when CUDA is available, every CUDA generator.
void SeedTorch(uint64_t seed);

/// Applies `config` with 0 threads meaning `process.threads`; logs TorchRuntime::Describe()
/// at info level. Safe to call more than once. Throws as ValidateOrThrow() and ResolveDevice().
TorchRuntime SetUpTorch(const TorchConfig& config, const core::ProcessInfo& process);
/// Same, with 0 threads meaning core::HardwareThreads().
TorchRuntime SetUpTorch(const TorchConfig& config);

}  // namespace graspose::learn
