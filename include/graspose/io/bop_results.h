// The BOP challenge results CSV: pose estimates as bop_toolkit scores them, one line per
// estimate (scene_id,im_id,obj_id,score,R,t,time; R row-major, t in mm, time in s).
// Any pipeline's estimator writes it (`graspose predict`), and `graspose eval` reads it.
#pragma once

#include <filesystem>
#include <vector>

#include "graspose/geometry/rigid_transform.h"

namespace graspose::io {

/// One pose estimate of one object in one image, as a BOP results CSV line holds it.
struct PosePrediction {
  /// Scene and image of the estimate, in [0, 999999].
  int scene_id = 0;
  int im_id = 0;
  /// Object id, in [0, 999999].
  int obj_id = 0;
  /// Confidence (higher is better), finite.
  double score = 1.0;
  /// The estimated pose of the object in the camera (m).
  geometry::RigidTransform X_CO;
  /// Time the estimate took (s), >= 0, or -1 when unknown (BOP's convention). bop_toolkit
  /// requires the same time for every estimate of one image.
  double time_s = -1.0;
};

/// Writes the BOP challenge results CSV atomically: the header
/// "scene_id,im_id,obj_id,score,R,t,time" then one line per prediction with R as 9
/// space-separated numbers (row-major), t as 3 space-separated numbers in mm, time in s; numbers
/// in the shortest text that reads back to the same double. Throws std::invalid_argument for an
/// id out of range or a non-finite value (naming the line), std::runtime_error if the write
/// fails.
void WriteBopResultsCsv(const std::filesystem::path& path,
                        const std::vector<PosePrediction>& predictions);

/// Reads a BOP results CSV (the header line is required; fields may be quoted or not; blank
/// lines are skipped; rotations are projected onto SO(3), counted in one warning beyond
/// rounding and rejected as BopRotationProblem says, as BOP scene files are). Throws
/// std::runtime_error if the file cannot be read, std::invalid_argument naming the file, line
/// number and field for bad content.
std::vector<PosePrediction> ReadBopResultsCsv(const std::filesystem::path& path);

}  // namespace graspose::io
