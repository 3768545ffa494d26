// Speed and accuracy of edge classification against the local detector's patch budget
// (docs/BENCHMARKS.md, "Cloth edges"): for each --max-local-patches value, the mean time of one
// frame from its 16-bit depth image to classified edges (band filter, Canny, inputs, both
// detectors, fusion) and the fused accuracy against the exact labels, over frames of a dataset.
//
//   cloth_edges_bench MODEL_DIR DATASET_DIR [FRAMES] [THREADS]
// Prints a Markdown table. The first frame is classified once before timing (libtorch's first
// pass allocates and initialises).
#include <torch/torch.h>

#include <chrono>
#include <iostream>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include "graspose/cloth/dataset/cloth_dataset.h"
#include "graspose/cloth/detect/edge_classifier.h"
#include "graspose/cloth/train/edge_data.h"
#include "graspose/core/format.h"
#include "graspose/core/process.h"
#include "graspose/io/image_io.h"

int main(int argc, char** argv) {
  using namespace graspose;
  if (argc < 3) {
    std::cerr << "usage: cloth_edges_bench MODEL_DIR DATASET_DIR [FRAMES] [THREADS]\n";
    return 2;
  }
  const int frames = argc > 3 ? std::stoi(argv[3]) : 40;
  const int threads = argc > 4 ? std::stoi(argv[4]) : 2;
  core::ProcessConfig process;
  process.threads = threads;
  core::SetUpProcess(process);  // the malloc settings every command runs with
  at::set_num_threads(threads);
  const cloth::EdgeClassifier model = cloth::EdgeClassifier::Load(argv[1]);
  const cloth::ClothDatasetIndex index = cloth::ReadClothDataset(argv[2]);
  std::vector<cloth::ClothDatasetFrame> chosen;
  for (int k = 0; k < frames && k < static_cast<int>(index.frames.size()); ++k) {
    chosen.push_back(
        index.frames[static_cast<size_t>(k) * index.frames.size() / static_cast<size_t>(frames)]);
  }
  std::vector<cv::Mat> depths;
  for (const auto& f : chosen) depths.push_back(cv::imread(f.depth.string(), cv::IMREAD_UNCHANGED));
  core::ProgressOptions quiet;
  quiet.quiet = true;
  const std::vector<cloth::EdgeSample> samples =
      cloth::LoadEdgeSamples(index, chosen, 0, model.config(), threads, quiet);
  std::cout << "| max local patches | ms per frame | edges + inputs | local | global | "
               "patches | fused accuracy (exact labels) |\n|---|---|---|---|---|---|---|\n";
  for (const int budget : {64, 128, 256, 384, 768, 100000}) {
    cloth::EdgeClassifyOptions options;
    options.max_local_patches = budget;
    model.Classify(depths[0], index.intrinsics, chosen[0].z_ee_m, options);  // warm-up
    double total = 0, prep = 0, local = 0, global = 0, patches = 0;
    cloth::EdgeAccuracy accuracy;
    for (size_t i = 0; i < samples.size(); ++i) {
      const auto start = std::chrono::steady_clock::now();
      const cloth::ClassifiedEdges out =
          model.Classify(depths[i], index.intrinsics, chosen[i].z_ee_m, options);
      total += core::SecondsSince(start);
      prep += out.edges_s + out.input_s;
      local += out.local_s;
      global += out.global_s;
      patches += out.local_patches;
      accuracy.Add(out.physical, samples[i].exact);
    }
    const double n = static_cast<double>(samples.size());
    std::cout << "| " << (budget >= 100000 ? std::string("all") : std::to_string(budget)) << " | "
              << core::Fixed(1e3 * total / n, 1) << " | " << core::Fixed(1e3 * prep / n, 1) << " | "
              << core::Fixed(1e3 * local / n, 1) << " | " << core::Fixed(1e3 * global / n, 1)
              << " | " << core::Fixed(patches / n, 0) << " | " << core::Percent(accuracy.Rate())
              << " |\n";
  }
  return 0;
}
