// Background augmentation throughput (issue "Rigid objects I", item 4: >= 20 images/s at
// 640 x 480 on 2 cores): one Poisson blend, the photometric jitter, one procedural background,
// and whole AugmentDataset runs (read, blend, jitter, encode, write, checkpoint) over a
// synthetic capture split of 640 x 480 images with a ~150 x 150 px object.
//
//   cmake -S . -B build-bench -DGRASPOSE_BUILD_BENCH=ON
//   cmake --build build-bench -j2 --target augment_bench && build-bench/bench/augment_bench
//
// Measured on our 2-core machine (load ~2 from other jobs), images/s of AugmentDataset with
// 4 variants per frame: 1 thread png 27.5 (normal) / 25.8 (mixed); 2 threads png 44.4 (normal)
// / 45.4 (mixed) / 46.8 (random); 2 threads jpg 64.9 (random). BlendObject alone: 10.7 ms
// (normal), 10.3 ms (mixed); a procedural background 6.8 ms; the jitter with blur 4.3 ms.
#include <benchmark/benchmark.h>

#include <unistd.h>
#include <Eigen/Core>
#include <filesystem>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "graspose/core/log.h"
#include "graspose/core/random.h"
#include "graspose/io/bop_dataset.h"
#include "graspose/io/image_io.h"
#include "graspose/rigid/augment/augment.h"
#include "graspose/rigid/augment/backgrounds.h"

namespace {

using namespace graspose;
namespace fs = std::filesystem;

const cv::Size kImageSize(640, 480);
// An object of ~150 x 150 px (an ellipse in a 160 x 140 box), as a 20 cm object 1 m away.
const cv::Rect kObjectBox(240, 170, 160, 140);
constexpr int kInputImages = 6;

// A capture frame: a wooden table with a textured object on it, and the object's mask.
void CaptureFrame(uint64_t seed, cv::Mat* image, cv::Mat* mask) {
  core::Rng rng(seed);
  *image =
      rigid::RenderProceduralBackground(rigid::ProceduralBackgroundKind::kWood, kImageSize, rng);
  const cv::Mat texture = rigid::RenderProceduralBackground(
      rigid::ProceduralBackgroundKind::kShapeClutter, kObjectBox.size(), rng);
  *mask = cv::Mat::zeros(kImageSize, CV_8UC1);
  cv::ellipse(*mask, cv::Point(320, 240), cv::Size(78, 68), 20.0, 0.0, 360.0, cv::Scalar(255),
              cv::FILLED);
  texture.copyTo((*image)(kObjectBox), (*mask)(kObjectBox));
}

void BM_BlendObject(benchmark::State& state) {
  const rigid::BlendMode mode =
      state.range(0) == 0 ? rigid::BlendMode::kNormal : rigid::BlendMode::kMixed;
  cv::Mat image, mask;
  CaptureFrame(1, &image, &mask);
  cv::Mat region;
  cv::dilate(mask, region, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(17, 17)));
  core::Rng rng(2);
  const cv::Mat background = rigid::BackgroundSource::Procedural().Next(kImageSize, rng);
  for (auto _ : state) {
    cv::Mat out = rigid::BlendObject(image, region, background, mode);
    benchmark::DoNotOptimize(out.data);
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(rigid::BlendModeName(mode));
}
BENCHMARK(BM_BlendObject)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_ProceduralBackground(benchmark::State& state) {
  const rigid::BackgroundSource source = rigid::BackgroundSource::Procedural();
  uint64_t seed = 0;
  for (auto _ : state) {
    core::Rng rng(seed++);
    cv::Mat out = source.Next(kImageSize, rng);
    benchmark::DoNotOptimize(out.data);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_ProceduralBackground)->Unit(benchmark::kMillisecond);

void BM_PhotometricJitter(benchmark::State& state) {
  cv::Mat image, mask;
  CaptureFrame(3, &image, &mask);
  rigid::AugmentConfig config;
  config.blur_probability = 1.0;  // the most expensive case: every step
  core::Rng rng(4);
  for (auto _ : state) {
    cv::Mat out = rigid::ApplyPhotometricJitter(image, rigid::SamplePhotometricJitter(config, rng));
    benchmark::DoNotOptimize(out.data);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PhotometricJitter)->Unit(benchmark::kMillisecond);

// A capture split of kInputImages frames in scene 1, under the system temp folder.
fs::path WriteCaptureSplit() {
  const fs::path root =
      fs::temp_directory_path() / ("graspose_augment_bench_" + std::to_string(getpid()));
  fs::remove_all(root);
  io::BopSceneWriter writer = io::BopSceneWriter::Create(io::BopSceneDir(root / "train", 1));
  for (int image_id = 0; image_id < kInputImages; ++image_id) {
    cv::Mat image, mask;
    CaptureFrame(static_cast<uint64_t>(10 + image_id), &image, &mask);
    io::WriteImage(writer.RgbPath(image_id), image);
    io::WriteMask(writer.MaskPath(image_id, 0), mask);
    io::BopImageEntry entry;
    entry.camera.K << 600.0, 0.0, 320.0, 0.0, 600.0, 240.0, 0.0, 0.0, 1.0;
    entry.gt.push_back(
        {1, geometry::RigidTransform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 1))});
    writer.AddImage(image_id, entry);
  }
  writer.Flush();
  return root;
}

// Args: blend mode (0 normal, 1 mixed, 2 random), threads, format (0 png, 1 jpg).
void BM_AugmentDataset(benchmark::State& state) {
  core::SetLogLevel(core::LogLevel::kWarning);
  const fs::path root = WriteCaptureSplit();
  rigid::AugmentConfig config;
  config.variants_per_frame = 4;
  config.blend_mode = state.range(0) == 0   ? rigid::BlendModeChoice::kNormal
                      : state.range(0) == 1 ? rigid::BlendModeChoice::kMixed
                                            : rigid::BlendModeChoice::kRandom;
  config.threads = static_cast<int>(state.range(1));
  config.image_format = state.range(2) == 0 ? "png" : "jpg";
  core::ProgressOptions quiet;
  quiet.quiet = true;
  int64_t written = 0;
  for (auto _ : state) {
    state.PauseTiming();
    fs::remove_all(root / "aug");
    state.ResumeTiming();
    written += rigid::AugmentDataset(root / "train", root / "aug", config, quiet).images_written;
  }
  state.SetItemsProcessed(written);
  state.SetLabel(std::string(rigid::BlendModeChoiceName(config.blend_mode)) + ", " +
                 std::to_string(config.threads) + " threads, " + config.image_format);
  fs::remove_all(root);
}
BENCHMARK(BM_AugmentDataset)
    ->Args({0, 1, 0})
    ->Args({1, 1, 0})
    ->Args({0, 2, 0})
    ->Args({1, 2, 0})
    ->Args({2, 2, 0})
    ->Args({2, 2, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
