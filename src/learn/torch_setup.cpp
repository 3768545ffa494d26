#include "graspose/learn/torch_setup.h"

#include <ATen/Context.h>
#include <ATen/Parallel.h>
#include <c10/util/Exception.h>
#include <torch/cuda.h>

#include <algorithm>
#include <cctype>
#include <mutex>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "graspose/core/error.h"
#include "graspose/core/log.h"
#include "graspose/io/config_archive.h"
#include "graspose/io/json_config.h"

namespace graspose::learn {
namespace {

constexpr int kMaxThreads = 1024;

// "cuda:N" -> N, or -1 if `text` is not of that form.
int ParseCudaIndex(const std::string& text) {
  const std::string prefix = "cuda:";
  if (text.size() <= prefix.size() || text.compare(0, prefix.size(), prefix) != 0) return -1;
  const std::string digits = text.substr(prefix.size());
  if (digits.size() > 4) return -1;
  for (const char c : digits) {
    if (!std::isdigit(static_cast<unsigned char>(c))) return -1;
  }
  return std::stoi(digits);
}

bool IsDeviceForm(const std::string& text) {
  return text == "cpu" || text == "cuda" || text == "auto" || ParseCudaIndex(text) >= 0;
}

// libtorch accepts one set_num_interop_threads per process; remember what we asked for.
std::mutex& InteropMutex() {
  static std::mutex mutex;
  return mutex;
}
int g_interop_threads_set = 0;

void ApplyInteropThreads(int requested) {
  std::lock_guard<std::mutex> lock(InteropMutex());
  if (g_interop_threads_set == requested) return;
  if (g_interop_threads_set != 0) {
    GRASPOSE_LOG(kWarning) << "inter-op threads already set to " << g_interop_threads_set
                           << " in this process; ignoring the request for " << requested;
    return;
  }
  try {
    at::set_num_interop_threads(requested);
    g_interop_threads_set = requested;
  } catch (const c10::Error& error) {
    GRASPOSE_LOG(kWarning) << "could not set " << requested
                           << " inter-op threads (libtorch: " << error.what_without_backtrace()
                           << "); keeping " << at::get_num_interop_threads();
  }
}

}  // namespace

void TorchConfig::ValidateOrThrow() const {
  GRASPOSE_CHECK_ARG(threads >= 0 && threads <= kMaxThreads,
                     "TorchConfig: threads (" << threads << ") must be in [0, 1024]; 0 means "
                                              << "the process' thread count");
  GRASPOSE_CHECK_ARG(interop_threads >= 0 && interop_threads <= kMaxThreads,
                     "TorchConfig: interop_threads (" << interop_threads
                                                      << ") must be in [0, 1024]; 0 keeps "
                                                      << "libtorch's default");
  GRASPOSE_CHECK_ARG(IsDeviceForm(device), "TorchConfig: device "
                                               << core::Quote(device)
                                               << " must be \"cpu\", \"cuda\", \"cuda:N\" or "
                                               << "\"auto\"");
  GRASPOSE_CHECK_ARG(seed < (uint64_t{1} << 63),
                     "TorchConfig: seed (" << seed << ") must be below 2^63");
}

template <typename Archive>
void Serialize(Archive& a, TorchConfig& c) {
  a.Field("threads", c.threads);
  a.Field("interop_threads", c.interop_threads);
  a.Field("device", c.device);
  a.Field("seed", c.seed);
  a.Field("deterministic", c.deterministic);
}
GRASPOSE_INSTANTIATE_SERIALIZE(TorchConfig);

nlohmann::json ToJson(const TorchConfig& config) { return io::WriteConfig(config); }

TorchConfig TorchConfigFromJson(const nlohmann::json& json, const std::string& source) {
  return io::ReadConfig<TorchConfig>(json, source);
}

std::string TorchRuntime::Describe() const {
  std::ostringstream out;
  out << device.str() << ", " << threads << (threads == 1 ? " thread" : " threads") << " ("
      << interop_threads << " inter-op), seed " << seed;
  if (!cuda_available) out << ", no CUDA";
  return out.str();
}

c10::Device ResolveDevice(const std::string& device) {
  GRASPOSE_CHECK_ARG(IsDeviceForm(device), "device " << core::Quote(device)
                                                     << " must be \"cpu\", \"cuda\", \"cuda:N\" "
                                                     << "or \"auto\"");
  if (device == "cpu") return c10::Device(c10::DeviceType::CPU);
  const bool available = torch::cuda::is_available();
  if (device == "auto") {
    return available ? c10::Device(c10::DeviceType::CUDA, 0) : c10::Device(c10::DeviceType::CPU);
  }
  GRASPOSE_CHECK_RUNTIME(available, "device " << core::Quote(device)
                                              << " requested, but libtorch sees no CUDA device "
                                              << "(this build has no CUDA support or no GPU is "
                                              << "visible); use device \"cpu\" or \"auto\"");
  const int index = device == "cuda" ? 0 : ParseCudaIndex(device);
  const int count = static_cast<int>(torch::cuda::device_count());
  GRASPOSE_CHECK_RUNTIME(index < count, "device " << core::Quote(device) << " requested, but only "
                                                  << count << " CUDA device(s) are visible");
  return c10::Device(c10::DeviceType::CUDA, static_cast<c10::DeviceIndex>(index));
}

void SeedTorch(uint64_t seed) {
  // at::manual_seed seeds the CPU generator and those of every CUDA device that exists.
  at::manual_seed(seed);
}

TorchRuntime SetUpTorch(const TorchConfig& config, const core::ProcessInfo& process) {
  config.ValidateOrThrow();
  TorchRuntime runtime;
  runtime.device = ResolveDevice(config.device);
  runtime.cuda_available = torch::cuda::is_available();
  const int threads = config.threads > 0 ? config.threads : std::max(1, process.threads);
  at::set_num_threads(threads);
  if (config.interop_threads > 0) ApplyInteropThreads(config.interop_threads);
  runtime.threads = at::get_num_threads();
  runtime.interop_threads = at::get_num_interop_threads();
  at::globalContext().setDeterministicAlgorithms(config.deterministic, /*warn_only=*/false);
  at::globalContext().setDeterministicCuDNN(config.deterministic);
  if (config.deterministic) at::globalContext().setBenchmarkCuDNN(false);
  SeedTorch(config.seed);
  runtime.seed = config.seed;
  GRASPOSE_LOG(kInfo) << "torch: " << runtime.Describe();
  return runtime;
}

TorchRuntime SetUpTorch(const TorchConfig& config) {
  core::ProcessInfo process;
  process.threads = core::HardwareThreads();
  process.hardware_threads = process.threads;
  return SetUpTorch(config, process);
}

}  // namespace graspose::learn
