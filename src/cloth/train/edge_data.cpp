#include "graspose/cloth/train/edge_data.h"

#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>

#include "graspose/core/error.h"
#include "graspose/core/log.h"
#include "graspose/core/process.h"
#include "graspose/core/thread_pool.h"
#include "graspose/io/image_io.h"

namespace graspose::cloth {

namespace {

cv::Mat ReadLabels(const std::filesystem::path& path) {
  const cv::Mat labels = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  GRASPOSE_CHECK_RUNTIME(!labels.empty(), "cannot read label image " << core::Quote(path.string()));
  GRASPOSE_CHECK_RUNTIME(labels.type() == CV_8UC1,
                         "label image " << core::Quote(path.string()) << " is not 8-bit grey");
  return labels;
}

std::vector<uint8_t> LabelsAt(const cv::Mat& labels, const std::vector<cv::Point>& pixels) {
  std::vector<uint8_t> out(pixels.size());
  for (size_t i = 0; i < pixels.size(); ++i) {
    const uint8_t v = labels.at<uint8_t>(pixels[i]);
    out[i] = v == kLabelFold || v == kLabelPhysical ? v : kLabelBackground;
  }
  return out;
}

}  // namespace

std::vector<EdgeSample> LoadEdgeSamples(const ClothDatasetIndex& index,
                                        const std::vector<ClothDatasetFrame>& frames,
                                        int dataset_number, const EdgeModelConfig& model,
                                        int threads, const core::ProgressOptions& progress) {
  std::vector<std::optional<EdgeSample>> loaded(frames.size());
  core::ProgressBar bar("reading " + index.cloth, static_cast<int64_t>(frames.size()), progress);
  std::mutex bar_mutex;
  const double focal = 0.5 * (index.intrinsics.fx + index.intrinsics.fy);
  core::ThreadPool pool(std::max(0, (threads > 0 ? threads : core::HardwareThreads()) - 1));
  pool.ParallelFor(frames.size(), [&](size_t i) {
    const ClothDatasetFrame& f = frames[i];
    const cv::Mat depth = io::ReadDepthImage(f.depth);
    DepthEdges edges;
    try {
      edges = ExtractDepthEdges(depth, f.z_ee_m, model.edges);
    } catch (const std::invalid_argument& error) {
      GRASPOSE_LOG(kWarning) << "frame " << core::Quote(f.depth.string())
                             << " skipped: " << error.what();
      return;
    }
    EdgeSample sample;
    sample.dataset = dataset_number;
    sample.frame_id = f.id;
    sample.round = f.round;
    sample.colour = LabelsAt(ReadLabels(f.labels), edges.pixels);
    sample.exact = LabelsAt(ReadLabels(f.exact), edges.pixels);
    sample.frame = PrepareEdgeFrame(depth, std::move(edges), focal, f.z_ee_m,
                                    model.edges.band_half_width_m, model.input);
    loaded[i] = std::move(sample);
    const std::lock_guard<std::mutex> lock(bar_mutex);
    bar.Advance(1);
  });
  bar.Finish();
  std::vector<EdgeSample> out;
  for (auto& sample : loaded) {
    if (sample) out.push_back(std::move(*sample));
  }
  return out;
}

torch::Tensor GlobalTargets(const EdgeSample& sample, const std::vector<uint8_t>& labels,
                            const EdgeInputConfig& input) {
  const cv::Size size = sample.frame.edges.band.size();
  cv::Mat physical = cv::Mat::zeros(size, CV_8UC1), fold = cv::Mat::zeros(size, CV_8UC1);
  for (size_t i = 0; i < labels.size(); ++i) {
    if (labels[i] == kLabelPhysical) physical.at<uint8_t>(sample.frame.edges.pixels[i]) = 1;
    if (labels[i] == kLabelFold) fold.at<uint8_t>(sample.frame.edges.pixels[i]) = 1;
  }
  const cv::Mat physical_w = GlobalWindow(sample.frame, physical, input);
  const cv::Mat fold_w = GlobalWindow(sample.frame, fold, input);
  torch::Tensor out = torch::zeros({3, input.global_height_px, input.global_width_px});
  auto a = out.accessor<float, 3>();
  for (int r = 0; r < input.global_height_px; ++r) {
    for (int c = 0; c < input.global_width_px; ++c) {
      const bool p = physical_w.at<uint8_t>(r, c) != 0;
      const bool f = fold_w.at<uint8_t>(r, c) != 0;
      a[0][r][c] = p ? 1.0f : 0.0f;
      a[1][r][c] = f ? 1.0f : 0.0f;
      a[2][r][c] = p || f ? 0.0f : 1.0f;
    }
  }
  return out;
}

void EdgeAccuracy::Add(const std::vector<uint8_t>& physical, const std::vector<uint8_t>& labels) {
  for (size_t i = 0; i < labels.size(); ++i) {
    if (labels[i] == kLabelBackground) continue;
    ++scored;
    if ((labels[i] == kLabelPhysical) == (physical[i] != 0)) ++correct;
  }
}

}  // namespace graspose::cloth
