#include "graspose/cloth/world/depth_sensor.h"

#include <algorithm>
#include <cmath>

#include "graspose/core/error.h"
#include "graspose/core/random.h"

namespace graspose::cloth {

void DepthSensorConfig::ValidateOrThrow() const {
  GRASPOSE_CHECK_ARG(
      noise_base_m >= 0.0 && noise_base_m <= 0.05,
      "DepthSensorConfig: noise_base_m (" << noise_base_m << ") must be in [0, 0.05]");
  GRASPOSE_CHECK_ARG(noise_quadratic_per_m >= 0.0 && noise_quadratic_per_m <= 0.05,
                     "DepthSensorConfig: noise_quadratic_per_m (" << noise_quadratic_per_m
                                                                  << ") must be in [0, 0.05]");
  GRASPOSE_CHECK_ARG(min_range_m >= 0.0 && max_range_m > min_range_m && max_range_m <= 60.0,
                     "DepthSensorConfig: the range [" << min_range_m << ", " << max_range_m
                                                      << "] m must have 0 <= min < max <= 60");
  GRASPOSE_CHECK_ARG(edge_jump_m > 0.0,
                     "DepthSensorConfig: edge_jump_m (" << edge_jump_m << ") must be > 0");
  GRASPOSE_CHECK_ARG(edge_missing_probability >= 0.0 && edge_flying_probability >= 0.0 &&
                         edge_missing_probability + edge_flying_probability <= 1.0,
                     "DepthSensorConfig: edge_missing_probability ("
                         << edge_missing_probability << ") and edge_flying_probability ("
                         << edge_flying_probability << ") must be >= 0 with a sum <= 1");
}

cv::Mat SimulateDepthSensor(const cv::Mat& depth_m, const DepthSensorConfig& config,
                            uint64_t seed) {
  config.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(depth_m.type() == CV_32FC1 && !depth_m.empty(),
                     "SimulateDepthSensor: depth must be a non-empty CV_32FC1 image (m)");
  core::Rng rng(seed);
  const int rows = depth_m.rows, cols = depth_m.cols;
  cv::Mat out(rows, cols, CV_16UC1, cv::Scalar(0));
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const float z = depth_m.at<float>(r, c);
      // Every pixel draws the same numbers, so a change elsewhere does not shift them.
      const double u = rng.Uniform(0.0, 1.0);
      const double mix = rng.Uniform(0.0, 1.0);
      const double gauss = rng.Normal(0.0, 1.0);
      if (!(z > 0.0f)) continue;
      // The farthest 4-neighbour across a silhouette, if any.
      double far = z;
      bool silhouette = false;
      const int dr[4] = {-1, 1, 0, 0}, dc[4] = {0, 0, -1, 1};
      for (int k = 0; k < 4; ++k) {
        const int rr = r + dr[k], cc = c + dc[k];
        if (rr < 0 || rr >= rows || cc < 0 || cc >= cols) continue;
        const float zn = depth_m.at<float>(rr, cc);
        if (!(zn > 0.0f) || std::abs(zn - z) > config.edge_jump_m) {
          silhouette = true;
          if (zn > far) far = zn;
        }
      }
      double reading = z;
      if (silhouette) {
        if (u < config.edge_missing_probability) continue;
        if (u < config.edge_missing_probability + config.edge_flying_probability && far > z) {
          reading = z + mix * (far - z);
        }
      }
      const double sigma =
          config.noise_base_m + config.noise_quadratic_per_m * (reading - 0.4) * (reading - 0.4);
      reading += sigma * gauss;
      if (reading < config.min_range_m || reading > config.max_range_m) continue;
      out.at<uint16_t>(r, c) = static_cast<uint16_t>(std::lround(reading * 1000.0));
    }
  }
  return out;
}

}  // namespace graspose::cloth
