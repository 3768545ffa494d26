#include "graspose/learn/distributed.h"

#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <torch/torch.h>
#include <unistd.h>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include <chrono>
#include <cmath>
#include <optional>
#include <sstream>

#include "graspose/core/error.h"
#include "graspose/core/log.h"

namespace graspose::learn {
namespace {

constexpr int kMaxWorldSize = 1024;
constexpr double kMaxTimeoutS = 86400.0;

struct HostPort {
  std::string host;
  int port = 0;
};

// "host:port" -> parts, or nullopt when it is not of that form.
std::optional<HostPort> ParseHostPort(const std::string& text) {
  const size_t colon = text.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == text.size()) return std::nullopt;
  HostPort result;
  result.host = text.substr(0, colon);
  const std::string port = text.substr(colon + 1);
  if (port.size() > 5 || port.find_first_not_of("0123456789") != std::string::npos) {
    return std::nullopt;
  }
  result.port = std::stoi(port);
  if (result.port < 1 || result.port > 65535) return std::nullopt;
  return result;
}

// The first line of an exception's message; c10 errors without their backtrace.
std::string ShortMessage(const std::exception& error) {
  std::string text = error.what();
  if (const auto* c10_error = dynamic_cast<const c10::Error*>(&error)) {
    text = c10_error->what_without_backtrace();
  }
  const size_t newline = text.find('\n');
  return newline == std::string::npos ? text : text.substr(0, newline);
}

// The local IPv4 address of the route to `host` (a connected UDP socket sends nothing).
std::string LocalAddressTowards(const HostPort& master) {
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* found = nullptr;
  const int status =
      getaddrinfo(master.host.c_str(), std::to_string(master.port).c_str(), &hints, &found);
  GRASPOSE_CHECK_RUNTIME(status == 0 && found != nullptr,
                         "distributed training: cannot resolve the master host "
                             << core::Quote(master.host) << ": " << gai_strerror(status));
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  std::string address;
  if (fd >= 0) {
    if (connect(fd, found->ai_addr, found->ai_addrlen) == 0) {
      sockaddr_in local{};
      socklen_t length = sizeof(local);
      char text[INET_ADDRSTRLEN] = {0};
      if (getsockname(fd, reinterpret_cast<sockaddr*>(&local), &length) == 0 &&
          inet_ntop(AF_INET, &local.sin_addr, text, sizeof(text)) != nullptr) {
        address = text;
      }
    }
    close(fd);
  }
  freeaddrinfo(found);
  GRASPOSE_CHECK_RUNTIME(!address.empty(), "distributed training: no route to the master host "
                                               << core::Quote(master.host));
  return address;
}

std::vector<uint8_t> Bytes(const std::string& text) {
  return std::vector<uint8_t>(text.begin(), text.end());
}

std::string Text(const std::vector<uint8_t>& bytes) {
  return std::string(bytes.begin(), bytes.end());
}

}  // namespace

void DistributedConfig::ValidateOrThrow() const {
  GRASPOSE_CHECK_ARG(world_size >= 1 && world_size <= kMaxWorldSize,
                     "world_size (" << world_size << ") must be in [1, " << kMaxWorldSize << "]");
  GRASPOSE_CHECK_ARG(rank >= 0 && rank < world_size, "rank (" << rank << ") must be in [0, "
                                                              << world_size << ") for world_size "
                                                              << world_size);
  GRASPOSE_CHECK_ARG(ParseHostPort(master).has_value(),
                     "master (" << core::Quote(master)
                                << ") must be HOST:PORT with PORT in [1, 65535], e.g. "
                                   "192.168.1.10:29500");
  GRASPOSE_CHECK_ARG(std::isfinite(timeout_s) && timeout_s > 0 && timeout_s <= kMaxTimeoutS,
                     "timeout_s (" << timeout_s << ") must be in (0, " << kMaxTimeoutS << "] s");
}

struct DistributedGroup::State {
  DistributedConfig config;
  c10::intrusive_ptr<c10d::Store> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> group;
  int64_t checks = 0;
  int64_t shares = 0;

  // Runs a collective, turning any failure into one clear runtime_error.
  template <typename Function>
  void Run(const std::string& what, Function&& function) {
    try {
      function();
    } catch (const std::exception& error) {
      throw std::runtime_error(Describe(what, error));
    }
  }

  std::string Describe(const std::string& what, const std::exception& error) const {
    std::ostringstream text;
    text << "distributed training (rank " << config.rank << " of " << config.world_size
         << "): " << what << " failed: " << ShortMessage(error)
         << "; another rank may have stopped or not answered within " << config.timeout_s
         << " s (see its output); rerun every rank with the same command to resume";
    return text.str();
  }

  void Wait(const c10::intrusive_ptr<c10d::Work>& work) {
    work->wait(std::chrono::milliseconds(static_cast<int64_t>(config.timeout_s * 1000.0)));
  }

  void AllReduceSum(torch::Tensor& tensor) {
    std::vector<torch::Tensor> tensors = {tensor};
    Wait(group->allreduce(tensors));
  }

  // Replaces each of `tensors` by its mean over the ranks, in one all-reduce of them all
  // flattened into one tensor; `what` names the operation in errors.
  void AverageInPlace(std::vector<torch::Tensor>& tensors, const std::string& what) {
    if (tensors.empty()) return;
    std::vector<torch::Tensor> flat_parts;
    flat_parts.reserve(tensors.size());
    for (const torch::Tensor& tensor : tensors) flat_parts.push_back(tensor.reshape({-1}));
    torch::Tensor flat = torch::cat(flat_parts);
    Run(what, [&] { AllReduceSum(flat); });
    flat.div_(static_cast<double>(config.world_size));
    int64_t offset = 0;
    for (torch::Tensor& tensor : tensors) {
      const int64_t n = tensor.numel();
      tensor.copy_(flat.narrow(0, offset, n).view_as(tensor));
      offset += n;
    }
  }
};

DistributedGroup::DistributedGroup(const DistributedConfig& config)
    : state_(std::make_unique<State>()) {
  config.ValidateOrThrow();
  state_->config = config;
  const HostPort master = *ParseHostPort(config.master);
  const auto timeout = std::chrono::milliseconds(static_cast<int64_t>(config.timeout_s * 1000.0));
  std::ostringstream joining;
  joining << "joining the group at " << config.master << " (world size " << config.world_size
          << ", waiting at most " << config.timeout_s << " s for every rank)";
  state_->Run(joining.str(), [&] {
    c10d::TCPStoreOptions options;
    options.port = static_cast<uint16_t>(master.port);
    options.isServer = config.rank == 0;
    options.numWorkers = static_cast<size_t>(config.world_size);
    options.waitWorkers = true;
    options.timeout = timeout;
    state_->store = c10::make_intrusive<c10d::TCPStore>(master.host, options);
    auto group_options = c10d::ProcessGroupGloo::Options::create(timeout);
    group_options->devices.push_back(
        c10d::ProcessGroupGloo::createDeviceForHostname(LocalAddressTowards(master)));
    group_options->threads = 1;
    state_->group = c10::make_intrusive<c10d::ProcessGroupGloo>(state_->store, config.rank,
                                                                config.world_size, group_options);
  });
  GRASPOSE_LOG(kInfo) << "distributed: rank " << config.rank << " of " << config.world_size
                      << " joined the group at " << config.master;
}

DistributedGroup::~DistributedGroup() = default;

int DistributedGroup::rank() const { return state_->config.rank; }
int DistributedGroup::world_size() const { return state_->config.world_size; }
const DistributedConfig& DistributedGroup::config() const { return state_->config; }

void DistributedGroup::CheckSame(const std::string& what, const std::string& value) {
  const std::string prefix = "check/" + std::to_string(state_->checks++) + "/";
  std::vector<std::string> values(static_cast<size_t>(world_size()));
  state_->Run("comparing the ranks' " + what, [&] {
    state_->store->set(prefix + std::to_string(rank()), Bytes(value));
    for (int r = 0; r < world_size(); ++r) {
      values[static_cast<size_t>(r)] = Text(state_->store->get(prefix + std::to_string(r)));
    }
  });
  for (int r = 1; r < world_size(); ++r) {
    GRASPOSE_CHECK_RUNTIME(values[static_cast<size_t>(r)] == values[0],
                           "distributed training: rank " << r << "'s " << what << " ("
                                                         << values[static_cast<size_t>(r)]
                                                         << ") differs from rank 0's (" << values[0]
                                                         << "); run every rank with the same "
                                                            "command, config and data");
  }
}

void DistributedGroup::BroadcastModule(torch::nn::Module& module) {
  torch::NoGradGuard no_grad;
  state_->Run("sending rank 0's weights", [&] {
    std::vector<torch::Tensor> tensors;
    for (const torch::Tensor& parameter : module.parameters()) tensors.push_back(parameter);
    for (const torch::Tensor& buffer : module.buffers()) tensors.push_back(buffer);
    for (torch::Tensor& tensor : tensors) {
      std::vector<torch::Tensor> one = {tensor};
      state_->Wait(state_->group->broadcast(one));
    }
  });
}

void DistributedGroup::AverageGradients(torch::nn::Module& module) {
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> parameters = module.parameters();
  std::vector<torch::Tensor> grads;
  grads.reserve(parameters.size());
  for (torch::Tensor& parameter : parameters) {
    if (!parameter.requires_grad()) continue;
    if (!parameter.grad().defined()) parameter.mutable_grad() = torch::zeros_like(parameter);
    grads.push_back(parameter.grad());
  }
  state_->AverageInPlace(grads, "averaging the gradients");
}

void DistributedGroup::AverageBuffers(torch::nn::Module& module) {
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> buffers;
  for (const torch::Tensor& buffer : module.buffers()) {
    if (buffer.is_floating_point()) buffers.push_back(buffer);
  }
  state_->AverageInPlace(buffers, "averaging the batch-norm statistics");
}

void DistributedGroup::AverageValues(std::vector<double>* values) {
  if (values->empty()) return;
  torch::Tensor tensor =
      torch::from_blob(values->data(), {static_cast<int64_t>(values->size())}, torch::kFloat64)
          .clone();
  state_->Run("averaging the step's losses", [&] { state_->AllReduceSum(tensor); });
  tensor.div_(static_cast<double>(world_size()));
  const double* data = tensor.data_ptr<double>();
  for (size_t i = 0; i < values->size(); ++i) (*values)[i] = data[i];
}

std::string DistributedGroup::ShareFromRankZero(const std::string& text) {
  const std::string key = "share/" + std::to_string(state_->shares++);
  std::string result = text;
  state_->Run("sharing rank 0's validation", [&] {
    if (rank() == 0) {
      state_->store->set(key, Bytes(text));
    } else {
      result = Text(state_->store->get(key));
    }
  });
  return result;
}

void DistributedGroup::Barrier() {
  torch::Tensor one = torch::ones({1}, torch::kFloat64);
  state_->Run("waiting for every rank to finish", [&] { state_->AllReduceSum(one); });
}

}  // namespace graspose::learn
