// The object description: what a user tells graspose about a new rigid object.
//
// The thesis needs only the object's dimensions W x L x H (3.3.1): the 3D box follows from them,
// the 2D box from projecting it. Grasp points with approach directions and a mesh are optional
// extras: grasps come out of `predict` in the camera (or robot) frame; a mesh, when the user
// happens to have one, gives tighter masks and ADD metrics. Nothing else is ever required.
//
// Object frame O: origin at the contact point between the object and the board centre, x along
// the width W, y along the length L, z up along the height H (docs/notation.md). The object's
// box is therefore [-W/2, W/2] x [-L/2, L/2] x [0, H]. Models of BOP datasets have their origin
// elsewhere (LINEMOD's at the model's centre): "box_min_m" then gives the box's lower corner,
// and ObjectFromBopModel writes it from models_info.json.
//
// Object file (JSON; unknown fields are rejected):
//   {
//     "name": "drill",                    // required; letters, digits, '-' and '_'
//     "obj_id": 1,                        // BOP object id, in [1, 999999] (default 1)
//     "dimensions_m": [0.06, 0.18, 0.20], // required: W, L, H in metres, each > 0
//     "box_min_m": [-0.03, -0.09, -0.1],  // optional: the box's lower corner in O (m);
//                                         // default [-W/2, -L/2, 0]
//     "symmetric": false,                 // true: evaluate with ADD-S (default false)
//     "mesh": "drill.ply",                // optional PLY, relative to this file's folder
//     "mesh_scale_to_m": 0.001,           // mesh units to metres (default 1)
//     "grasps": [                         // optional
//       {"name": "handle", "position_m": [0, -0.05, 0.08], "approach": [1, 0, 0],
//        "pregrasp_distance_m": 0.1}
//     ]
//   }
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>
#include <vector>

#include "graspose/geometry/box.h"
#include "graspose/geometry/rigid_transform.h"
#include "graspose/io/bop_dataset.h"

namespace graspose::rigid {

/// A grasp defined in the object frame (thesis 4.1.2.3: grasp from the desired direction).
struct GraspSpec {
  /// Name shown in results ("handle"); letters, digits, '-' and '_'.
  std::string name;
  /// Grasp point in the object frame O (m).
  Eigen::Vector3d p_OG = Eigen::Vector3d::Zero();
  /// Direction the gripper moves along to reach the point, in O (unit vector after reading;
  /// the file may give any non-zero length).
  Eigen::Vector3d approach_O = -Eigen::Vector3d::UnitZ();
  /// The pre-grasp pose sits this far back along the approach (m), in [0, 1].
  double pregrasp_distance_m = 0.10;
};

/// A rigid object as described by its object file.
struct ObjectConfig {
  /// Object name; letters, digits, '-' and '_' (it names files and MuJoCo bodies).
  std::string name;
  /// BOP object id, in [1, 999999].
  int obj_id = 1;
  /// Width (x), length (y) and height (z) of the object's box (m), each finite and > 0.
  Eigen::Vector3d dimensions_m = Eigen::Vector3d::Zero();
  /// The box's lower corner in O (m), finite, |entry| <= 10; nullopt: [-W/2, -L/2, 0], the
  /// bottom-centre origin of graspose's capture.
  std::optional<Eigen::Vector3d> box_min_m;
  /// Evaluate with ADD-S rather than ADD.
  bool symmetric = false;
  /// Optional mesh (PLY); resolved against the object file's folder when read from a file.
  std::optional<std::filesystem::path> mesh;
  /// Scale from mesh units to metres (0.001 for millimetres), finite and > 0.
  double mesh_scale_to_m = 1.0;
  /// Optional grasps.
  std::vector<GraspSpec> grasps;

  /// Throws std::invalid_argument naming the field and value if anything is out of range.
  void ValidateOrThrow() const;
  /// The object's box in O: [-W/2, W/2] x [-L/2, L/2] x [0, H], or from box_min_m to
  /// box_min_m + (W, L, H).
  geometry::Box3 Box() const;
  /// The box diameter (its space diagonal, m): the ADD threshold base without a mesh.
  double BoxDiameter() const { return Box().Diameter(); }
};

/// The pose of a grasp in the camera frame, from an object pose X_CO.
struct GraspPose {
  /// The grasp's name.
  std::string name;
  /// Grasp point in the camera frame (m).
  Eigen::Vector3d p_CG = Eigen::Vector3d::Zero();
  /// Approach direction in the camera frame (unit).
  Eigen::Vector3d approach_C = Eigen::Vector3d::UnitZ();
  /// Pre-grasp point: p_CG - pregrasp_distance * approach_C (m).
  Eigen::Vector3d p_CPregrasp = Eigen::Vector3d::Zero();
};

/// The grasps of `object` at object pose X_CO, expressed in the frame X_CO is given in (camera,
/// or robot when called with X_RO = X_RC * X_CO).
std::vector<GraspPose> GraspPosesInFrame(const ObjectConfig& object,
                                         const geometry::RigidTransform& X_FO);

/// Every field of `object` (mesh as given, not resolved).
nlohmann::json ToJson(const ObjectConfig& object);
/// Reads an ObjectConfig; `source` names the origin in messages. Relative mesh paths stay
/// relative. Throws std::invalid_argument naming the source and field (missing name or
/// dimensions, wrong types, unknown fields, invalid values).
ObjectConfig ObjectConfigFromJson(const nlohmann::json& json, const std::string& source);
/// Reads an object file; a relative mesh path is resolved against the file's folder and must
/// exist. Throws std::runtime_error if the file cannot be read and std::invalid_argument (with
/// the file name) for bad content.
ObjectConfig ReadObjectFile(const std::filesystem::path& path);
/// Writes an object file atomically.
void WriteObjectFile(const std::filesystem::path& path, const ObjectConfig& object);

/// The object file of a BOP dataset's model: `name`, the model's id, its box (dimensions and
/// lower corner) from models_info.json, symmetric when the model lists a symmetry, and `mesh`
/// (BOP models are in mm: mesh_scale_to_m 0.001) when given. Throws std::invalid_argument
/// when the model's box has a zero side or the result fails ValidateOrThrow (e.g. obj_id 0).
ObjectConfig ObjectFromBopModel(const io::BopObjectInfo& model, const std::string& name,
                                const std::optional<std::filesystem::path>& mesh);

}  // namespace graspose::rigid
