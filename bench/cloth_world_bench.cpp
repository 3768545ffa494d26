// The cloth world's cost (docs/BENCHMARKS.md, "Cloth world"): one simulated second of a held
// cloth (real-time factor = 1 s / time per iteration), one Kinect-size render, the sensor model
// and the band + Canny edges of one frame.
//
//   build/bench/cloth_world_bench --benchmark_min_time=2
#include <benchmark/benchmark.h>

#include "graspose/cloth/dataset/cloth_dataset.h"
#include "graspose/cloth/edges/depth_edges.h"
#include "graspose/cloth/world/cloth_world.h"
#include "graspose/cloth/world/depth_sensor.h"

namespace graspose::cloth {
namespace {

ClothWorld HangingCloth(const std::string& name) {
  ClothWorldConfig config;
  config.cloth = BuiltinCloth(name);
  ClothWorld world(config);
  world.Grasp(Gripper::kHolder, 0);
  world.Settle(1.0);
  return world;
}

void BM_SimulateOneSecond(benchmark::State& state, const std::string& name) {
  ClothWorld world = HangingCloth(name);
  for (auto _ : state) world.Settle(1.0);
  state.counters["particles"] = world.particle_count();
}
BENCHMARK_CAPTURE(BM_SimulateOneSecond, training, std::string("training"))
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_SimulateOneSecond, C, std::string("C"))->Unit(benchmark::kMillisecond);

void BM_RenderKinectFrame(benchmark::State& state) {
  ClothWorld world = HangingCloth("training");
  for (auto _ : state) benchmark::DoNotOptimize(world.Render());
}
BENCHMARK(BM_RenderKinectFrame)->Unit(benchmark::kMillisecond);

void BM_SensorAndEdges(benchmark::State& state) {
  ClothWorld world = HangingCloth("training");
  const ClothFrame frame = world.Render();
  const double z_ee = (world.X_WC().inverse() * world.X_WG(Gripper::kHolder)).translation().z();
  uint64_t seed = 0;
  for (auto _ : state) {
    const cv::Mat depth = SimulateDepthSensor(frame.depth_m, DepthSensorConfig{}, ++seed);
    benchmark::DoNotOptimize(ExtractDepthEdges(depth, z_ee, DepthEdgeConfig{}));
  }
}
BENCHMARK(BM_SensorAndEdges)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace graspose::cloth

BENCHMARK_MAIN();
