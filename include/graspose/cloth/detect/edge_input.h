// What the two edge detectors see (thesis 4.2.4): a depth frame, its band and its edges V_d,
// resampled to a fixed metric scale so that a model trained at one distance reads a cloth
// filmed at another.
//
// Distance normalisation. A cloth at depth Z seen with focal length f spans f / Z pixels per
// metre. Both inputs are resampled to a fixed number of pixels per metre at the holding
// gripper's depth Z_EE: the local detector's image by s = local_px_per_m * Z_EE / f (1 for the
// Kinect One at 1 m), the global detector's window by g = global_px_per_m * Z_EE / f. Depth
// values are made relative: a patch's to its centre pixel's depth, the window's to Z_EE.
//
//   Local patch h(p) (thesis Fig. 4.10): patch_px x patch_px pixels of the local image centred
//     on p's image there; value clamp((d - d_p) / patch_depth_range_m, -1, 1) for a pixel of the
//     band at depth d, +1 (far) for pixels outside the band or without a reading. d_p is p's
//     depth (the median of the band pixels within 2 px when p has none, else Z_EE).
//   Global window: global_width_px x global_height_px pixels (multiples of 16) centred on the
//     bounding box of the band's largest connected part (the cloth; the free gripper or
//     anything else within the band does not move it), three channels: (d - Z_EE) / gamma on the
//     band (0 off it), the band mask and the edge mask V_d (each 0 or 1; area-resampled: a window
//     pixel is band when at least half of it is, and edge when any of it is).
//
// Pixels: image pixel (x, y) maps to ((x + 0.5) * scale - 0.5 - origin_x, ...) in a resampled
// image (OpenCV's resize convention), rounded for the local image and kept fractional for the
// global window.
#pragma once

#include <torch/types.h>

#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "graspose/cloth/edges/depth_edges.h"

namespace graspose::cloth {

/// The detectors' input geometry. Stored with a model: changing it needs retraining.
struct EdgeInputConfig {
  /// Pixels per metre of the local detector's image at the gripper's depth, in [50, 2000].
  /// Default 365: the Kinect One (fx 365 px) at 1 m, the thesis setup.
  double local_px_per_m = 365.0;
  /// Side of a local patch (px), even, in [10, 200]. Thesis: 50 (13.7 cm at 365 px/m).
  int patch_px = 50;
  /// Depth relative to the patch centre that maps to +-1 (m), in (0, 1]. Default 0.10.
  double patch_depth_range_m = 0.10;
  /// Pixels per metre of the global detector's window, in [20, 2000]. Default 182.5 (half the
  /// local scale: the window sees the whole cloth at a quarter of the pixels).
  double global_px_per_m = 182.5;
  /// The window (px), multiples of 16 in [32, 1024]. Default 160 x 160 (0.88 m at 182.5 px/m:
  /// the largest built-in cloth hung by a corner fits).
  int global_width_px = 160;
  int global_height_px = 160;

  /// Throws std::invalid_argument naming the field and value when one is out of range.
  void ValidateOrThrow() const;
};

/// Names every field for the config archives (io/config_archive.h).
template <typename Archive>
void Serialize(Archive& archive, EdgeInputConfig& config);

/// Channels of the global window.
inline constexpr int64_t kGlobalInputChannels = 3;

/// One frame, ready for both detectors.
struct EdgeFrame {
  /// The frame's edges V_d (image pixels) and band.
  DepthEdges edges;
  /// The holding gripper's depth Z_EE (m) and the band half-width gamma (m).
  double z_ee_m = 0.0;
  double band_half_width_m = 0.0;
  /// The local image: CV_32FC1 depth (m) of the band's pixels (0 elsewhere) at local scale,
  /// padded by patch_px / 2 on every side, and each V_d pixel's position in it.
  cv::Mat local_depth;
  std::vector<cv::Point> local_pixels;
  double local_scale = 1.0;
  /// The global window: [3, H, W] float32, and each V_d pixel's position in it (fractional).
  torch::Tensor global_input;
  std::vector<cv::Point2f> global_pixels;
  double global_scale = 1.0;
  /// The window's origin in the image resampled by global_scale (px); with global_scale it
  /// maps labels of the same image into the window (GlobalWindow()).
  cv::Point global_origin;
};

/// Builds both inputs from a metric depth image (CV_32FC1, m; 0 = no reading), its edges,
/// the mean focal length (px) and Z_EE. Throws std::invalid_argument if the config is invalid,
/// `focal_px` or `z_ee_m` is not finite and > 0, or the depth and edges differ in size.
EdgeFrame PrepareEdgeFrame(const cv::Mat& depth_m, DepthEdges edges, double focal_px, double z_ee_m,
                           double band_half_width_m, const EdgeInputConfig& config);

/// The patches h(p) of the V_d pixels `indices` (into frame.edges.pixels): [N, 1, P, P]
/// float32. `mirror` flips each patch left-right (a training augmentation).
torch::Tensor ExtractPatches(const EdgeFrame& frame, const std::vector<int>& indices,
                             const EdgeInputConfig& config, bool mirror = false);

/// The bounding box of the largest 8-connected part of a mask (the cloth in the band); empty
/// when the mask is.
cv::Rect LargestPart(const cv::Mat& band);

/// A mask of the image (CV_8UC1, non-zero = set) resampled into the frame's global window as
/// 0/1 (area resampling; set when any source pixel under it is): CV_8UC1, window size.
cv::Mat GlobalWindow(const EdgeFrame& frame, const cv::Mat& mask, const EdgeInputConfig& config);

}  // namespace graspose::cloth
