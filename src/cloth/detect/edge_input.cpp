#include "graspose/cloth/detect/edge_input.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "graspose/core/error.h"
#include "graspose/io/config_archive.h"

namespace graspose::cloth {

namespace {

// A resampling of the whole image by `scale` (rounded to whole pixels, so the exact factors
// per axis are kept), of which a window at `origin` is cut with zero padding.
struct Resampling {
  double sx = 1.0;
  double sy = 1.0;
  cv::Size resized;
};

Resampling MakeResampling(cv::Size image, double scale) {
  Resampling r;
  r.resized = cv::Size(std::max(1, static_cast<int>(std::lround(image.width * scale))),
                       std::max(1, static_cast<int>(std::lround(image.height * scale))));
  r.sx = static_cast<double>(r.resized.width) / image.width;
  r.sy = static_cast<double>(r.resized.height) / image.height;
  return r;
}

cv::Point2f Map(const cv::Point& p, const Resampling& r, cv::Point origin) {
  return {static_cast<float>((p.x + 0.5) * r.sx - 0.5 - origin.x),
          static_cast<float>((p.y + 0.5) * r.sy - 0.5 - origin.y)};
}

// The window [origin, origin + size) of `image` resampled by `r` (area when shrinking,
// `upscale_interpolation` when growing); pixels beyond the image are 0.
cv::Mat ResampleWindow(const cv::Mat& image, const Resampling& r, cv::Point origin, cv::Size size,
                       int upscale_interpolation) {
  cv::Mat resized;
  if (r.resized == image.size()) {
    resized = image;
  } else {
    const bool shrink = r.sx < 1.0 && r.sy < 1.0;
    cv::resize(image, resized, r.resized, 0, 0, shrink ? cv::INTER_AREA : upscale_interpolation);
  }
  cv::Mat window = cv::Mat::zeros(size, image.type());
  const cv::Rect wanted(origin, size);
  const cv::Rect inside = wanted & cv::Rect(cv::Point(0, 0), resized.size());
  if (!inside.empty()) resized(inside).copyTo(window(inside - origin));
  return window;
}

// The depth a patch is made relative to: the centre's, else the median of band pixels near it.
float CentreDepth(const cv::Mat& depth, cv::Point c, float fallback) {
  return static_cast<float>(DepthAt(depth, c, 2).value_or(fallback));
}

}  // namespace

cv::Rect LargestPart(const cv::Mat& band) {
  cv::Mat labels, stats, centroids;
  const int count = cv::connectedComponentsWithStats(band, labels, stats, centroids, 8, CV_32S);
  int best = 0;
  for (int i = 1; i < count; ++i) {
    if (best == 0 || stats.at<int>(i, cv::CC_STAT_AREA) > stats.at<int>(best, cv::CC_STAT_AREA)) {
      best = i;
    }
  }
  if (best == 0) return {};
  return {stats.at<int>(best, cv::CC_STAT_LEFT), stats.at<int>(best, cv::CC_STAT_TOP),
          stats.at<int>(best, cv::CC_STAT_WIDTH), stats.at<int>(best, cv::CC_STAT_HEIGHT)};
}

void EdgeInputConfig::ValidateOrThrow() const {
  GRASPOSE_CHECK_ARG(
      local_px_per_m >= 50.0 && local_px_per_m <= 2000.0,
      "EdgeInputConfig: local_px_per_m (" << local_px_per_m << ") must be in [50, 2000]");
  GRASPOSE_CHECK_ARG(
      patch_px >= 10 && patch_px <= 200 && patch_px % 2 == 0,
      "EdgeInputConfig: patch_px (" << patch_px << ") must be even and in [10, 200]");
  GRASPOSE_CHECK_ARG(
      patch_depth_range_m > 0.0 && patch_depth_range_m <= 1.0,
      "EdgeInputConfig: patch_depth_range_m (" << patch_depth_range_m << ") must be in (0, 1]");
  GRASPOSE_CHECK_ARG(
      global_px_per_m >= 20.0 && global_px_per_m <= 2000.0,
      "EdgeInputConfig: global_px_per_m (" << global_px_per_m << ") must be in [20, 2000]");
  for (const auto& [name, value] :
       {std::pair{"global_width_px", global_width_px}, {"global_height_px", global_height_px}}) {
    GRASPOSE_CHECK_ARG(
        value >= 32 && value <= 1024 && value % 16 == 0,
        "EdgeInputConfig: " << name << " (" << value << ") must be a multiple of 16 in [32, 1024]");
  }
}

template <typename Archive>
void Serialize(Archive& a, EdgeInputConfig& c) {
  a.Field("local_px_per_m", c.local_px_per_m);
  a.Field("patch_px", c.patch_px);
  a.Field("patch_depth_range_m", c.patch_depth_range_m);
  a.Field("global_px_per_m", c.global_px_per_m);
  a.Field("global_width_px", c.global_width_px);
  a.Field("global_height_px", c.global_height_px);
}
GRASPOSE_INSTANTIATE_SERIALIZE(EdgeInputConfig);

EdgeFrame PrepareEdgeFrame(const cv::Mat& depth_m, DepthEdges edges, double focal_px, double z_ee_m,
                           double band_half_width_m, const EdgeInputConfig& config) {
  config.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(std::isfinite(focal_px) && focal_px > 0.0,
                     "the focal length (" << focal_px << " px) must be finite and > 0");
  GRASPOSE_CHECK_ARG(std::isfinite(z_ee_m) && z_ee_m > 0.0,
                     "the gripper's depth (" << z_ee_m << " m) must be finite and > 0");
  GRASPOSE_CHECK_ARG(std::isfinite(band_half_width_m) && band_half_width_m > 0.0,
                     "the band half-width (" << band_half_width_m << " m) must be finite and > 0");
  GRASPOSE_CHECK_ARG(depth_m.type() == CV_32FC1, "PrepareEdgeFrame: depth must be CV_32FC1 metres");
  GRASPOSE_CHECK_ARG(edges.band.size() == depth_m.size() && edges.edges.size() == depth_m.size(),
                     "PrepareEdgeFrame: the edges are " << edges.band.cols << " x "
                                                        << edges.band.rows << " but the depth is "
                                                        << depth_m.cols << " x " << depth_m.rows);
  EdgeFrame frame;
  frame.z_ee_m = z_ee_m;
  frame.band_half_width_m = band_half_width_m;
  cv::Mat band_depth = cv::Mat::zeros(depth_m.size(), CV_32FC1);
  depth_m.copyTo(band_depth, edges.band);
  cv::Rect box = cv::boundingRect(edges.band);
  for (const cv::Point& p : edges.pixels) box |= cv::Rect(p, cv::Size(1, 1));
  GRASPOSE_CHECK_ARG(!box.empty(), "PrepareEdgeFrame: the band is empty");

  // Local image: the band's bounding box at local scale, nearest neighbour (depth stays exact
  // at silhouettes), padded by half a patch.
  frame.local_scale = config.local_px_per_m * z_ee_m / focal_px;
  const cv::Mat roi = band_depth(box);
  const Resampling local = MakeResampling(roi.size(), frame.local_scale);
  cv::Mat resized;
  if (local.resized == roi.size()) {
    resized = roi.clone();
  } else {
    cv::resize(roi, resized, local.resized, 0, 0, cv::INTER_NEAREST);
  }
  const int pad = config.patch_px / 2;
  cv::copyMakeBorder(resized, frame.local_depth, pad, pad, pad, pad, cv::BORDER_CONSTANT, 0.0);
  frame.local_pixels.reserve(edges.pixels.size());
  for (const cv::Point& p : edges.pixels) {
    const cv::Point2f q = Map(p - box.tl(), local, cv::Point(-pad, -pad));
    frame.local_pixels.emplace_back(static_cast<int>(std::lround(q.x)),
                                    static_cast<int>(std::lround(q.y)));
  }

  // Global window around the cloth: the band's largest part (the free gripper, or anything
  // else within the band, must not pull the window off the cloth).
  frame.global_scale = config.global_px_per_m * z_ee_m / focal_px;
  const Resampling global = MakeResampling(depth_m.size(), frame.global_scale);
  const cv::Size window(config.global_width_px, config.global_height_px);
  const cv::Rect cloth = LargestPart(edges.band);
  const double centre_x = (cloth.x + 0.5 * cloth.width) * global.sx;
  const double centre_y = (cloth.y + 0.5 * cloth.height) * global.sy;
  frame.global_origin = cv::Point(static_cast<int>(std::lround(centre_x - 0.5 * window.width)),
                                  static_cast<int>(std::lround(centre_y - 0.5 * window.height)));
  cv::Mat band_f, edges_f;
  edges.band.convertTo(band_f, CV_32FC1, 1.0 / 255.0);
  edges.edges.convertTo(edges_f, CV_32FC1, 1.0 / 255.0);
  const cv::Mat depth_w =
      ResampleWindow(band_depth, global, frame.global_origin, window, cv::INTER_LINEAR);
  const cv::Mat band_w =
      ResampleWindow(band_f, global, frame.global_origin, window, cv::INTER_LINEAR);
  const cv::Mat edges_w =
      ResampleWindow(edges_f, global, frame.global_origin, window, cv::INTER_LINEAR);
  frame.global_input = torch::zeros({kGlobalInputChannels, window.height, window.width});
  auto in = frame.global_input.accessor<float, 3>();
  for (int r = 0; r < window.height; ++r) {
    for (int c = 0; c < window.width; ++c) {
      const float weight = band_w.at<float>(r, c);
      if (weight > 0.5f) {
        const double d = depth_w.at<float>(r, c) / weight;
        in[0][r][c] = static_cast<float>((d - z_ee_m) / band_half_width_m);
        in[1][r][c] = 1.0f;
      }
      if (edges_w.at<float>(r, c) > 0.0f) in[2][r][c] = 1.0f;
    }
  }
  frame.global_pixels.reserve(edges.pixels.size());
  for (const cv::Point& p : edges.pixels) {
    frame.global_pixels.push_back(Map(p, global, frame.global_origin));
  }
  frame.edges = std::move(edges);
  return frame;
}

torch::Tensor ExtractPatches(const EdgeFrame& frame, const std::vector<int>& indices,
                             const EdgeInputConfig& config, bool mirror) {
  const int size = config.patch_px;
  const int half = size / 2;
  torch::Tensor out = torch::empty({static_cast<int64_t>(indices.size()), 1, size, size});
  float* data = out.data_ptr<float>();
  const cv::Mat& depth = frame.local_depth;
  const float range = static_cast<float>(config.patch_depth_range_m);
  for (size_t n = 0; n < indices.size(); ++n) {
    const int index = indices[n];
    GRASPOSE_CHECK_ARG(
        index >= 0 && index < static_cast<int>(frame.local_pixels.size()),
        "ExtractPatches: edge pixel " << index << " of " << frame.local_pixels.size());
    const cv::Point c = frame.local_pixels[static_cast<size_t>(index)];
    const float centre = CentreDepth(depth, c, static_cast<float>(frame.z_ee_m));
    float* patch = data + n * static_cast<size_t>(size * size);
    for (int v = 0; v < size; ++v) {
      const int y = c.y - half + v;
      const bool row_inside = y >= 0 && y < depth.rows;
      const float* row = row_inside ? depth.ptr<float>(y) : nullptr;
      for (int u = 0; u < size; ++u) {
        const int x = c.x - half + u;
        float value = 1.0f;
        if (row_inside && x >= 0 && x < depth.cols && row[x] > 0.0f) {
          value = std::clamp((row[x] - centre) / range, -1.0f, 1.0f);
        }
        patch[v * size + (mirror ? size - 1 - u : u)] = value;
      }
    }
  }
  return out;
}

cv::Mat GlobalWindow(const EdgeFrame& frame, const cv::Mat& mask, const EdgeInputConfig& config) {
  GRASPOSE_CHECK_ARG(mask.type() == CV_8UC1 && mask.size() == frame.edges.band.size(),
                     "GlobalWindow: the mask must be CV_8UC1 of the frame's size");
  cv::Mat mask_f;
  mask.convertTo(mask_f, CV_32FC1, 1.0);
  const Resampling global = MakeResampling(mask.size(), frame.global_scale);
  const cv::Mat window =
      ResampleWindow(mask_f, global, frame.global_origin,
                     cv::Size(config.global_width_px, config.global_height_px), cv::INTER_LINEAR);
  cv::Mat out;
  cv::compare(window, 0.0, out, cv::CMP_GT);
  return out / 255;
}

}  // namespace graspose::cloth
