#include "graspose/nbv/policy/baselines.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "graspose/core/error.h"
#include "graspose/core/math.h"
#include "graspose/geometry/rotation.h"
#include "graspose/io/config_archive.h"
#include "graspose/nbv/reward/reward.h"

namespace graspose::nbv {

Eigen::Vector3d ObjectsCentre(const NbvScenario& scenario) {
  const double cube_volume = std::pow(scenario.cube_size_m, 3);
  Eigen::Vector3d sum = cube_volume * scenario.X_WO.translation();
  double total = cube_volume;
  for (const PlacedBox& box : scenario.occluders) {
    const double volume = 8.0 * box.half_extents.prod();
    sum += volume * box.X_WB.translation();
    total += volume;
  }
  return sum / total;
}

void RandomViewRanges::ValidateOrThrow() const {
  GRASPOSE_CHECK_ARG(min_distance_m > 0.0 && min_distance_m <= max_distance_m,
                     "random view distances must satisfy 0 < min <= max, got "
                         << min_distance_m << " and " << max_distance_m);
  GRASPOSE_CHECK_ARG(min_elevation_deg > 0.0 && min_elevation_deg <= max_elevation_deg &&
                         max_elevation_deg <= 90.0,
                     "random view elevations must satisfy 0 < min <= max <= 90 deg, got "
                         << min_elevation_deg << " and " << max_elevation_deg);
}

template <typename Archive>
void Serialize(Archive& a, RandomViewRanges& c) {
  a.Field("min_distance_m", c.min_distance_m);
  a.Field("max_distance_m", c.max_distance_m);
  a.Field("min_elevation_deg", c.min_elevation_deg);
  a.Field("max_elevation_deg", c.max_elevation_deg);
}
GRASPOSE_INSTANTIATE_SERIALIZE(RandomViewRanges);

namespace {

Eigen::Vector3d Spherical(double distance, double elevation_rad, double azimuth_rad) {
  return distance * Eigen::Vector3d(std::cos(elevation_rad) * std::cos(azimuth_rad),
                                    std::cos(elevation_rad) * std::sin(azimuth_rad),
                                    std::sin(elevation_rad));
}

}  // namespace

geometry::RigidTransform TopDownView(const NbvScenario& scenario, double height_m) {
  GRASPOSE_CHECK_ARG(height_m > 0.0, "TopDownView: height_m must be > 0, got " << height_m);
  const Eigen::Vector3d centre = ObjectsCentre(scenario);
  return ViewPose(centre + Eigen::Vector3d(0, 0, height_m), centre);
}

geometry::RigidTransform RandomView(const NbvScenario& scenario, core::Rng& rng,
                                    const RandomViewRanges& ranges) {
  ranges.ValidateOrThrow();
  const Eigen::Vector3d centre = ObjectsCentre(scenario);
  const double distance = rng.Uniform(ranges.min_distance_m, ranges.max_distance_m);
  const double elevation =
      core::Radians(rng.Uniform(ranges.min_elevation_deg, ranges.max_elevation_deg));
  const double azimuth = rng.Uniform(0.0, 2.0 * core::kPi);
  return ViewPose(centre + Spherical(distance, elevation, azimuth), centre);
}

std::vector<geometry::RigidTransform> OrbitViews(const NbvScenario& scenario, int count,
                                                 double distance_m, double elevation_deg) {
  GRASPOSE_CHECK_ARG(count >= 1 && distance_m > 0.0 && elevation_deg > 0.0 && elevation_deg <= 90.0,
                     "OrbitViews: count (" << count << ") must be >= 1, distance_m (" << distance_m
                                           << ") > 0 and elevation_deg (" << elevation_deg
                                           << ") in (0, 90]");
  const Eigen::Vector3d centre = ObjectsCentre(scenario);
  std::vector<geometry::RigidTransform> views;
  for (int k = 0; k < count; ++k) {
    const double azimuth = -0.5 * core::kPi + 2.0 * core::kPi * k / count;
    views.push_back(
        ViewPose(centre + Spherical(distance_m, core::Radians(elevation_deg), azimuth), centre));
  }
  return views;
}

Eigen::Matrix3d LastEstimatesMean(const std::vector<Eigen::Matrix3d>& estimates_R_WO, int last) {
  GRASPOSE_CHECK_ARG(!estimates_R_WO.empty(), "LastEstimatesMean: there is no estimate");
  GRASPOSE_CHECK_ARG(last >= 1, "LastEstimatesMean: last must be >= 1, got " << last);
  const size_t count = std::min(estimates_R_WO.size(), static_cast<size_t>(last));
  const std::vector<Eigen::Matrix3d> kept(estimates_R_WO.end() - static_cast<std::ptrdiff_t>(count),
                                          estimates_R_WO.end());
  // Turn each about the cube's x (the red face's normal) to its representative nearest an
  // anchor; every kept estimate is tried as the anchor and the tightest set is averaged, so
  // that one outlier cannot pull the others onto the wrong representatives.
  std::vector<Eigen::Matrix3d> aligned;
  double best_spread = std::numeric_limits<double>::infinity();
  for (const Eigen::Matrix3d& anchor : kept) {
    std::vector<Eigen::Matrix3d> candidate;
    double spread = 0.0;
    for (const Eigen::Matrix3d& R : kept) {
      Eigen::Matrix3d best = R;
      double best_angle = geometry::GeodesicAngle(anchor, R);
      for (int k = 1; k < 4; ++k) {
        const double angle = geometry::GeodesicAngle(anchor, R * CubeTurn(k));
        if (angle < best_angle) {
          best_angle = angle;
          best = R * CubeTurn(k);
        }
      }
      candidate.push_back(best);
      spread += best_angle * best_angle;
    }
    if (spread < best_spread) {
      best_spread = spread;
      aligned = candidate;
    }
  }
  return geometry::AverageRotations(aligned);
}

double LastEstimatesError(const std::vector<Eigen::Matrix3d>& estimates_R_WO,
                          const Eigen::Matrix3d& truth_R_WO, int last) {
  return CubeRotationError(LastEstimatesMean(estimates_R_WO, last), truth_R_WO);
}

}  // namespace graspose::nbv
