// The next-best-view policy's action time (docs/BENCHMARKS.md, "Next best view"): from the
// wrist camera's 128 x 128 image to the action, as the robot would run it: the state's encoder,
// the pose estimator (its reading is in the state), and the actor. The networks have the
// default sizes (ResNet-18 at width 16, the 32-value autoencoder, SAC's 256 x 256 actor); their
// weights do not change the time, so they are trained one epoch on a few views at start-up.
//
//   build/bench/nbv_policy_bench --benchmark_min_time=2
#include <ATen/Parallel.h>
#include <benchmark/benchmark.h>

#include <filesystem>
#include <memory>

#include "graspose/core/random.h"
#include "graspose/nbv/agent/nbv_env.h"
#include "graspose/nbv/estimator/cube_views.h"
#include "graspose/rl/sac.h"

namespace graspose::nbv {
namespace {

namespace fs = std::filesystem;

struct Networks {
  std::unique_ptr<CubePoseEstimator> estimator;
  std::unique_ptr<ViewEncoder> encoder;
  cv::Mat image;
  int observation_dim = 0;
};

const Networks& TheNetworks() {
  static const Networks networks = [] {
    const fs::path dir = fs::temp_directory_path() / "graspose_nbv_policy_bench";
    fs::remove_all(dir);
    core::ProgressOptions quiet;
    quiet.quiet = true;
    CubeViewsConfig views;
    views.views = 16;
    GenerateCubeViews(views, dir / "views", quiet);
    CubeEstimatorConfig estimator;
    estimator.training.epochs = 1;
    estimator.training.batch_size = 4;
    estimator.training.val_fraction = 0.25;
    TrainCubeEstimator(estimator, dir / "views", dir / "estimator", quiet);
    ViewAutoencoderConfig autoencoder;
    autoencoder.training.epochs = 1;
    autoencoder.training.batch_size = 4;
    autoencoder.training.val_fraction = 0.25;
    TrainViewAutoencoder(autoencoder, dir / "views", dir / "ae", quiet);
    Networks out;
    out.estimator = CubePoseEstimator::Load(dir / "estimator");
    out.encoder = ViewEncoder::Load(dir / "ae");
    ArmWorld world(ArmWorldConfig{});
    world.Reset(3);
    out.image = world.RenderWrist().rgb;
    out.observation_dim = out.encoder->latent() + 12 + 6 + 1;
    return out;
  }();
  return networks;
}

void BM_Encoder(benchmark::State& state) {
  at::set_num_threads(static_cast<int>(state.range(0)));
  const Networks& n = TheNetworks();
  for (auto _ : state) benchmark::DoNotOptimize(n.encoder->Encode({n.image}));
}
BENCHMARK(BM_Encoder)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

void BM_Estimator(benchmark::State& state) {
  at::set_num_threads(static_cast<int>(state.range(0)));
  const Networks& n = TheNetworks();
  for (auto _ : state) benchmark::DoNotOptimize(n.estimator->EstimateRotations({n.image}));
}
BENCHMARK(BM_Estimator)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

void BM_Actor(benchmark::State& state) {
  at::set_num_threads(static_cast<int>(state.range(0)));
  const Networks& n = TheNetworks();
  const rl::SacAgent agent(rl::SacConfig{}, n.observation_dim, 6, 1);
  const std::vector<float> observation(static_cast<size_t>(n.observation_dim), 0.1f);
  core::Rng rng(1);
  for (auto _ : state) benchmark::DoNotOptimize(agent.Act(observation, true, rng));
}
BENCHMARK(BM_Actor)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

// The whole action: image -> latent and estimate -> observation -> actor.
void BM_PolicyAction(benchmark::State& state) {
  at::set_num_threads(static_cast<int>(state.range(0)));
  const Networks& n = TheNetworks();
  const rl::SacAgent agent(rl::SacConfig{}, n.observation_dim, 6, 1);
  core::Rng rng(1);
  for (auto _ : state) {
    std::vector<float> observation = n.encoder->Encode({n.image}).front();
    const Eigen::Matrix3d R = n.estimator->EstimateRotations({n.image}).front();
    observation.resize(static_cast<size_t>(n.observation_dim) - 6 - 1, 0.0f);  // the joints
    for (int c = 0; c < 2; ++c) {
      for (int r = 0; r < 3; ++r) observation.push_back(static_cast<float>(R(r, c)));
    }
    observation.push_back(0.5f);
    benchmark::DoNotOptimize(agent.Act(observation, true, rng));
  }
}
BENCHMARK(BM_PolicyAction)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace graspose::nbv

BENCHMARK_MAIN();
