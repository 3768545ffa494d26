// The coverage map of a capture (coverage.png): where around the object the labelled views
// are, in azimuth x elevation cells of the camera position seen from the object frame O
// (object.h: z up, so elevation 0 is the board plane). It tells the user where to film more.
#pragma once

#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <utility>
#include <vector>

#include "graspose/geometry/rigid_transform.h"

namespace graspose::rigid {

/// Where the labelled views are, around the object.
struct CaptureCoverage {
  /// Number of azimuth and elevation bins (CaptureConfig::coverage_*_bins).
  int azimuth_bins = 0;
  int elevation_bins = 0;
  /// Labelled views per cell, row-major [elevation_bins][azimuth_bins]: counts[e *
  /// azimuth_bins + a]. Azimuth bin a covers [a, a + 1) * 360 / azimuth_bins deg, elevation
  /// bin e covers [e, e + 1) * 90 / elevation_bins deg (90 deg falls in the last bin).
  std::vector<int64_t> counts;

  /// The count of one cell. Throws std::invalid_argument for a bin out of range.
  int64_t Count(int elevation_bin, int azimuth_bin) const;
  /// Cells with at least one view.
  int CellsFilled() const;
  /// Total views.
  int64_t Total() const;
};

/// The viewing direction of the camera seen from the object: the camera position p_OC in O.
struct ViewAngles {
  /// atan2(p_OC.y, p_OC.x), in [0, 2 pi) (rad): the direction around the object's z axis.
  double azimuth_rad = 0;
  /// atan2(p_OC.z, |p_OC.xy|), in [-pi/2, pi/2] (rad): the height above the board plane.
  double elevation_rad = 0;
  /// |p_OC| (m).
  double distance_m = 0;
};
/// The view angles of the camera for an object pose X_CO.
ViewAngles ViewAnglesOf(const geometry::RigidTransform& X_CO);
/// The (elevation, azimuth) cell of a view; elevations below 0 fall in bin 0, at 90 deg in the
/// last. Throws std::invalid_argument if a bin count is below 1.
std::pair<int, int> CoverageCell(const ViewAngles& view, int elevation_bins, int azimuth_bins);

/// The coverage chart written as coverage.png: a CV_8UC3 grid, azimuth along x (0-360 deg),
/// elevation along y (0 deg at the bottom, 90 at the top), each cell coloured by its number of
/// views (white: none; light to dark for more) and labelled with the count, with labelled
/// axes, a title stating the cells filled and a colour legend. Throws std::invalid_argument if
/// the counts do not match the bin numbers.
cv::Mat DrawCoverageImage(const CaptureCoverage& coverage);

}  // namespace graspose::rigid
