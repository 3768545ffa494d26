// What the simulator knows about the hanging cloth, for scoring the unfolding (thesis 4.2.2 and
// 4.2.6): the true type of each lateral corner, and whether the cloth is spread.
//
// True corner type at a lateral extreme point e of the cloth's exact silhouette (the render's
// cloth mask): the particle nearest to e's 3D point is the extreme particle; of the two corners
// next to the held one (in the grid), the one nearer to it in the grid is this side's corner a.
//  - real: the extreme particle is within `corner_radius_particles` of a (grid distance);
//  - otherwise project a into the camera. Visible (its depth within `visible_tolerance_m` of
//    the rendered depth there, or nothing rendered there): hem when the extreme particle lies
//    on the cloth's border (within one particle: e is on a side and a hangs further along it),
//    else forward visible. Occluded by its own flap (the particle in front of it is nearer to a
//    in the grid than the extreme particle is): forward hidden; occluded by the rest of the
//    cloth: folded backward (whether e is on a side or a fold).
//  Unknown when the holder holds no corner (the thesis's initial position was not reached).
//
// Spread (the measurable form of "its physical edges form the cloth's rectangle"): the
// two grippers hold two different corners that share a side (each held particle within
// `corner_radius_particles` of its corner), and the convex hull of the particles, projected on
// the camera's image plane, covers at least `min_area_ratio` of the cloth's area. An
// inextensible cloth held by two consecutive corners reaches that only when it hangs open
// (a cloth folded in half covers at most half); the hull ignores a curled tip.
#pragma once

#include <array>
#include <nlohmann/json_fwd.hpp>
#include <optional>

#include "graspose/cloth/corners/corner_types.h"
#include "graspose/cloth/world/cloth_world.h"

namespace graspose::cloth {

struct ClothStateConfig {
  /// A particle within this grid distance of a corner counts as the corner, in [0, 5].
  /// Default 1.5: the corner and its 8 neighbours (a pinch 3 cm from the tip still holds it).
  double corner_radius_particles = 1.5;
  /// A corner is visible when its depth is within this of the rendered depth (m), in
  /// (0, 0.1]. Default 0.015: 2.5 particle radii.
  double visible_tolerance_m = 0.015;
  /// Least projected hull area over the cloth's (rest) area for "spread", in (0, 1].
  /// Default 0.8 (hanging open from two corners measures 0.95, the two corners 8 cm apart
  /// 0.26: tests/cloth/unfold).
  double min_area_ratio = 0.8;

  /// Throws std::invalid_argument naming the field and value when one is out of range.
  void ValidateOrThrow() const;
};

/// The corner (ClothWorld::CornerIndices() position 0-3) that particle `index` counts as, if
/// any.
std::optional<int> NearCorner(const ClothWorld& world, int index, double radius_particles);

/// A lateral point's truth.
struct TrueCorner {
  Side side = Side::kLeft;
  cv::Point pixel;
  CornerType type = CornerType::kUnknown;
  /// The extreme particle and this side's corner (particle indices; -1 when unknown).
  int extreme_particle = -1;
  int corner_particle = -1;
};

/// Both lateral corners' truth for the world as `frame` shows it (frame = world.Render()).
/// Throws std::invalid_argument when the frame shows no cloth.
std::array<TrueCorner, 2> TrueLateralCorners(const ClothWorld& world, const ClothFrame& frame,
                                             const ClothStateConfig& config);

/// Whether the cloth is spread.
struct SpreadState {
  /// The corners (0-3) the grippers hold, if any.
  std::optional<int> holder_corner;
  std::optional<int> free_corner;
  /// Two different corners sharing a side.
  bool consecutive = false;
  /// The particles' hull on the image plane over the cloth's rest area.
  double area_ratio = 0.0;
  bool spread = false;
};
SpreadState EvaluateSpread(const ClothWorld& world, const ClothStateConfig& config);
nlohmann::json ToJson(const SpreadState& state);

}  // namespace graspose::cloth
