// Training-step and inference cost of the APE pose networks (cpu preset sizes) in graspose, for
// the side-by-side with PyTorch's Python front end (bench/ape_torch_compare.py, the same
// networks in plain torch.nn on the same libtorch 1.13). Run both through bench/ape_compare.sh:
//
//   cmake -S . -B build-bench -DCMAKE_BUILD_TYPE=Release -DGRASPOSE_BUILD_BENCH=ON
//   cmake --build build-bench -j2 --target ape_compare_bench
//   bench/ape_compare.sh            # or: build-bench/bench/ape_compare_bench --threads 2
//
// Prints one JSON object per network: {"impl", "name", "params", "threads", "train_step_ms",
// "infer_ms", ...}, times being medians over the timed iterations (wall clock, ms). A training
// step is zero_grad - forward - MSE loss against a fixed random target (summed over the stacks
// of a stacked hourglass) - backward - Adam step at batch 32; inference is eval mode under
// NoGradGuard at batch 1. --dump-params prints "name shape" per parameter instead, so the
// script can check that both sides build the same architecture.
#include <torch/nn/module.h>
#include <torch/optim/adam.h>
#include <torch/types.h>
#include <torch/utils.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <exception>
#include <functional>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "graspose/core/error.h"
#include "graspose/core/process.h"
#include "graspose/learn/hourglass.h"
#include "graspose/learn/network_config.h"
#include "graspose/learn/resnet.h"
#include "graspose/learn/torch_setup.h"
#include "graspose/rigid/ape/ape_config.h"

namespace {

using namespace graspose;

/// Command-line options (all have working defaults).
struct Options {
  /// Intra-op threads, >= 1.
  int threads = 2;
  /// Untimed iterations before timing, >= 0.
  int warmup = 3;
  /// Timed training steps, >= 1.
  int train_iters = 10;
  /// Timed inference passes, >= 1.
  int infer_iters = 30;
  /// Training batch size, >= 1.
  int batch = 32;
  /// Only this network ("detector", "position", "depth", "rotation"); empty means all.
  std::string network;
  /// Print parameter names and shapes instead of timing.
  bool dump_params = false;
};

/// One network under test: the module, its per-sample input shape and a forward that returns
/// every output the loss covers.
struct NetworkCase {
  std::string name;
  std::shared_ptr<torch::nn::Module> module;
  std::vector<int64_t> sample_shape;  // [C, H, W]
  std::function<std::vector<torch::Tensor>(const torch::Tensor&)> forward;
};

std::vector<NetworkCase> MakeCases() {
  std::vector<NetworkCase> cases;
  const auto add_hourglass = [&cases](const std::string& name, const learn::HourglassConfig& config,
                                      std::vector<int64_t> sample_shape) {
    learn::StackedHourglass network(config);
    cases.push_back({name, network.ptr(), std::move(sample_shape),
                     [network](const torch::Tensor& x) mutable { return network(x); }});
  };
  const auto add_resnet = [&cases](const std::string& name, const learn::ResNetConfig& config,
                                   std::vector<int64_t> sample_shape) {
    learn::ResNet network(config);
    cases.push_back(
        {name, network.ptr(), std::move(sample_shape), [network](const torch::Tensor& x) mutable {
           return std::vector<torch::Tensor>{network(x)};
         }});
  };
  // The APE pose network's four parts at the cpu preset's sizes (taken from the preset, so
  // that the benchmark follows it; ape_torch_compare.py writes them out and ape_compare.sh
  // checks that both sides build the same parameters).
  const rigid::ApeNetworkConfig preset = rigid::ApeNetworkPreset("cpu");
  const int64_t crop = preset.crop_size_px;
  add_hourglass(
      "detector", preset.detector,
      {preset.detector.input_channels, preset.detector_height_px, preset.detector_width_px});
  add_hourglass("position", preset.position, {preset.position.input_channels, crop, crop});
  add_resnet("depth", preset.depth, {preset.depth.input_channels, crop, crop});
  add_resnet("rotation", preset.rotation, {preset.rotation.input_channels, crop, crop});
  return cases;
}

double Median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  const size_t n = values.size();
  return n % 2 == 1 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

double Milliseconds(std::chrono::steady_clock::duration duration) {
  return std::chrono::duration<double, std::milli>(duration).count();
}

std::vector<int64_t> BatchShape(int64_t batch, const std::vector<int64_t>& sample_shape) {
  std::vector<int64_t> shape{batch};
  shape.insert(shape.end(), sample_shape.begin(), sample_shape.end());
  return shape;
}

nlohmann::json Measure(NetworkCase& network, const Options& options) {
  torch::nn::Module& module = *network.module;
  module.train();
  const torch::Tensor images = torch::randn(BatchShape(options.batch, network.sample_shape));
  std::vector<torch::Tensor> targets;
  {
    // Targets of the outputs' shapes; computed without touching the batch-norm statistics.
    torch::NoGradGuard no_grad;
    module.eval();
    for (const torch::Tensor& output : network.forward(images)) {
      targets.push_back(torch::randn(output.sizes()));
    }
    module.train();
  }
  torch::optim::Adam optimizer(module.parameters(), torch::optim::AdamOptions(1e-3));
  std::vector<double> train_ms;
  for (int i = 0; i < options.warmup + options.train_iters; ++i) {
    const auto start = std::chrono::steady_clock::now();
    optimizer.zero_grad();
    const std::vector<torch::Tensor> outputs = network.forward(images);
    torch::Tensor loss = torch::mse_loss(outputs[0], targets[0]);
    for (size_t k = 1; k < outputs.size(); ++k)
      loss = loss + torch::mse_loss(outputs[k], targets[k]);
    loss.backward();
    optimizer.step();
    if (i >= options.warmup)
      train_ms.push_back(Milliseconds(std::chrono::steady_clock::now() - start));
  }

  module.eval();
  const torch::Tensor image = torch::randn(BatchShape(1, network.sample_shape));
  std::vector<double> infer_ms;
  {
    torch::NoGradGuard no_grad;
    for (int i = 0; i < options.warmup + options.infer_iters; ++i) {
      const auto start = std::chrono::steady_clock::now();
      const std::vector<torch::Tensor> outputs = network.forward(image);
      if (i >= options.warmup)
        infer_ms.push_back(Milliseconds(std::chrono::steady_clock::now() - start));
    }
  }
  module.train();
  return {{"impl", "graspose"},
          {"name", network.name},
          {"params", learn::CountParameters(module)},
          {"threads", at::get_num_threads()},
          {"batch", options.batch},
          {"train_step_ms", Median(train_ms)},
          {"train_step_ms_min", *std::min_element(train_ms.begin(), train_ms.end())},
          {"infer_ms", Median(infer_ms)},
          {"infer_ms_min", *std::min_element(infer_ms.begin(), infer_ms.end())}};
}

void DumpParameters(const NetworkCase& network) {
  for (const auto& item : network.module->named_parameters(/*recurse=*/true)) {
    std::cout << network.name << " " << item.key() << " [";
    const torch::IntArrayRef sizes = item.value().sizes();
    for (size_t i = 0; i < sizes.size(); ++i) std::cout << (i > 0 ? ", " : "") << sizes[i];
    std::cout << "]\n";
  }
}

int ParsePositive(const std::string& flag, const std::string& text, int minimum) {
  size_t used = 0;
  int value = 0;
  try {
    value = std::stoi(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  GRASPOSE_CHECK_ARG(used == text.size() && value >= minimum,
                     flag << " (" << core::Quote(text) << ") must be an integer >= " << minimum);
  return value;
}

Options ParseOptions(int argc, char** argv) {
  Options options;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (flag == "--dump-params") {
      options.dump_params = true;
      continue;
    }
    GRASPOSE_CHECK_ARG(i + 1 < argc, flag << " needs a value (or is unknown); flags: --threads N "
                                          << "--warmup N --train-iters N --infer-iters N --batch N "
                                          << "--network NAME --dump-params");
    const std::string value = argv[++i];
    if (flag == "--threads") {
      options.threads = ParsePositive(flag, value, 1);
    } else if (flag == "--warmup") {
      options.warmup = ParsePositive(flag, value, 0);
    } else if (flag == "--train-iters") {
      options.train_iters = ParsePositive(flag, value, 1);
    } else if (flag == "--infer-iters") {
      options.infer_iters = ParsePositive(flag, value, 1);
    } else if (flag == "--batch") {
      options.batch = ParsePositive(flag, value, 1);
    } else if (flag == "--network") {
      options.network = value;
    } else {
      GRASPOSE_THROW_ARG("unknown flag " << core::Quote(flag));
    }
  }
  return options;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const Options options = ParseOptions(argc, argv);
    core::ProcessConfig process_config;
    process_config.threads = options.threads;
    const core::ProcessInfo process = core::SetUpProcess(process_config);
    learn::TorchConfig torch_config;
    torch_config.device = "cpu";
    // SetUpTorch calls at::set_num_threads(process.threads) and seeds torch's generator.
    learn::SetUpTorch(torch_config, process);
    std::vector<NetworkCase> cases = MakeCases();
    bool found = options.network.empty();
    for (NetworkCase& network : cases) {
      if (!options.network.empty() && network.name != options.network) continue;
      found = true;
      if (options.dump_params) {
        DumpParameters(network);
      } else {
        std::cout << Measure(network, options).dump() << std::endl;
      }
    }
    GRASPOSE_CHECK_ARG(found, "--network " << core::Quote(options.network)
                                           << " must be detector, position, depth or rotation");
  } catch (const std::exception& error) {
    std::cerr << "ape_compare_bench: " << error.what() << "\n";
    return 1;
  }
  return 0;
}
