// A Kinect-One-like depth sensor on top of the renderer's exact depth: axial noise that grows
// with distance, a working range, and the missing and flying pixels at silhouettes that a
// time-of-flight camera gives where foreground and background share a pixel. Output is what a
// real Kinect gives and what `graspose cloth edges` reads from a real one: 16-bit depth in
// millimetres, 0 where there is no reading.
//
// Noise: sigma(z) = noise_base_m + noise_quadratic_per_m * (z - 0.4 m)^2 (Nguyen, Izadi and
// Lovell 2012 measured 1.5-3 mm at 1 m for Kinect sensors). Silhouettes: a pixel whose depth
// differs from a 4-neighbour's by more than edge_jump_m (or has an empty neighbour) is dropped
// with edge_missing_probability, or else takes a depth between the two with
// edge_flying_probability.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>

namespace graspose::cloth {

struct DepthSensorConfig {
  /// Axial noise at 0.4 m (m), in [0, 0.05], and its growth (m per m^2), in [0, 0.05].
  double noise_base_m = 0.0012;
  double noise_quadratic_per_m = 0.0019;
  /// Working range (m): depths outside [min_range_m, max_range_m] read 0.
  double min_range_m = 0.5;
  double max_range_m = 4.5;
  /// Depth step that makes a silhouette (m), > 0.
  double edge_jump_m = 0.03;
  /// Chances that a silhouette pixel is missing, or flying (each in [0, 1], sum <= 1).
  double edge_missing_probability = 0.35;
  double edge_flying_probability = 0.15;

  /// Throws std::invalid_argument naming the field and value when one is out of range.
  void ValidateOrThrow() const;
};

/// The sensor's reading of the exact depth `depth_m` (CV_32FC1, m, 0 = nothing): CV_16UC1 in
/// millimetres. Deterministic for `seed`. Throws std::invalid_argument for another image type.
cv::Mat SimulateDepthSensor(const cv::Mat& depth_m, const DepthSensorConfig& config, uint64_t seed);

}  // namespace graspose::cloth
