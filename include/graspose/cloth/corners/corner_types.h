// Lateral corner types of a hanging cloth (thesis 4.2.2, Figs. 4.5-4.7), from its classified
// depth edges alone: runs on the simulator's frames and on real depth images alike.
//
// With one corner held, the cloth hangs as a rough triangle; its leftmost and rightmost points
// tell how the two corners next to the held one lie. At each lateral extreme point e of the
// cloth's silhouette we count the edges that leave it (the connected parts of V_d in an annulus
// around e) and read their classes:
//  - two edges, both physical, meeting at an angle of at most `max_corner_angle_deg`
//                                                  -> a real corner (Fig. 4.6a, right);
//  - two physical edges in a near-straight line    -> the hem: e lies on a side of the cloth
//    and the corner hangs further along it (a limp cloth's corners droop below its widest
//    point; not among the thesis's types). The hem is traced downwards from e;
//  - two edges, one or both non-physical (a fold) -> folded backward: the corner is behind;
//  - a third, physical edge inside the silhouette  -> folded forward: the flap's hem lies on
//    the front. The corner is visible when that hem, traced away from e, turns by more than
//    `corner_turn_deg` while still physical (the turn is the corner), hidden otherwise;
//  - anything else (one edge, no edges)            -> unknown (the planner shakes the cloth).
// Pixels: (x = column, y = row) of the depth image.
#pragma once

#include <array>
#include <nlohmann/json_fwd.hpp>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

namespace graspose::cloth {

/// Which lateral extreme: the smallest image column (left) or the largest (right).
enum class Side { kLeft, kRight };
const char* SideName(Side side);

/// Thesis Figs. 4.5-4.6.
enum class CornerType { kReal, kFoldedBackward, kForwardVisible, kForwardHidden, kHem, kUnknown };
inline constexpr int kCornerTypeCount = 6;
/// "real", "backward", "forward_visible", "forward_hidden", "hem", "unknown".
const char* CornerTypeName(CornerType type);

/// How the edges at a lateral point are read.
struct CornerTypingConfig {
  /// The annulus around e whose edge pixels are the edges leaving it (px), 0 <= inner < outer
  /// <= 100. Default 5-16 px: 1.4-4.4 cm at 1 m with the Kinect One.
  int inner_radius_px = 5;
  int outer_radius_px = 16;
  /// Smallest edge (connected pixels in the annulus), in [1, 1000].
  int min_edge_px = 3;
  /// An edge pixel lies on the silhouette when it is within this of the background (px), in
  /// [0.5, 10].
  double outline_px = 2.5;
  /// An edge is physical when at least this fraction of its pixels are, in [0, 1].
  double physical_fraction = 0.5;
  /// Widest angle between the two physical edges of a real corner (deg), in [30, 180]; wider
  /// is the hem. Default 150: a square cloth's corner seen obliquely is 90-130 deg.
  double max_corner_angle_deg = 150.0;
  /// Longest trace along a forward fold's hem (px), in [10, 2000], and the turn that makes a
  /// visible corner on it (deg), in [10, 170], measured over `turn_span_px` each side, in
  /// [2, 50].
  int trace_px = 150;
  double corner_turn_deg = 55.0;
  int turn_span_px = 6;

  /// Throws std::invalid_argument naming the field and value when one is out of range.
  void ValidateOrThrow() const;
};

/// One edge leaving a lateral point.
struct CornerEdge {
  int pixels = 0;
  /// Fraction of its pixels classified physical.
  double physical_fraction = 0.0;
  bool physical = false;
  /// On the silhouette (most of its pixels are), or inside it (a layered edge).
  bool on_outline = false;
  /// Unit direction from e to the edge's pixels (image, x right, y down).
  cv::Point2d direction;
};

/// A typed lateral point.
struct LateralCorner {
  Side side = Side::kLeft;
  /// The extreme point e of the silhouette (px).
  cv::Point pixel;
  CornerType type = CornerType::kUnknown;
  std::vector<CornerEdge> edges;
  /// Forward folds and the hem: the hem traced from e (the Follow-Edge trajectory, thesis
  /// Fig. 4.14, A to B), and for a visible corner the corner's pixel (the grasp point).
  std::vector<cv::Point> hem_path;
  std::optional<cv::Point> corner_pixel;
  /// The point to grasp for this type: e for a real corner, the visible corner, else e.
  cv::Point GraspPixel() const;
};

/// The lateral points of the largest connected part of `band` (CV_8UC1, non-zero = cloth).
/// Throws std::invalid_argument for an empty band.
std::array<cv::Point, 2> LateralExtremes(const cv::Mat& band);

/// Types both lateral corners. `band`: CV_8UC1, non-zero on the cloth; `labels`: CV_8UC1 of the
/// same size, 0 off V_d, 1 on fold edges, 2 on physical edges (the dataset's label images, or
/// a classifier's decisions drawn by EdgeLabelImage). Throws std::invalid_argument for a bad
/// config, other image types or sizes, or an empty band.
std::array<LateralCorner, 2> TypeLateralCorners(const cv::Mat& band, const cv::Mat& labels,
                                                const CornerTypingConfig& config);

/// The label image of V_d pixels `pixels` with decisions `physical` (1 = physical): CV_8UC1 of
/// `size`, 0 elsewhere, 1 fold, 2 physical. Throws std::invalid_argument when the counts differ.
cv::Mat EdgeLabelImage(const cv::Size& size, const std::vector<cv::Point>& pixels,
                       const std::vector<uint8_t>& physical);

/// {"side", "pixel": [x, y], "type", "edges": [{"pixels", "physical_fraction", "physical",
/// "on_outline"}], "grasp_pixel", "corner_pixel" (or null), "hem_path_px" (length)}.
nlohmann::json ToJson(const LateralCorner& corner);

/// Draws both points on a BGR overlay: a ring coloured by type, the hem path, and the type's
/// name beside it.
void DrawLateralCorners(cv::Mat& overlay_bgr, const std::array<LateralCorner, 2>& corners);

}  // namespace graspose::cloth
