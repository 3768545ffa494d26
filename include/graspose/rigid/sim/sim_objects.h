// The objects of the simulated capture session (sim_capture.h): the thesis's built-in kinds
// (drill, pliers, tool) as MuJoCo primitives in the object frame O (object.h: z up, origin at
// the centre of the bottom face), any object file as its mesh or its box, and their BOP model
// info. Also the heights of the table, the foam board and the turntable that place them.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "graspose/geometry/box.h"
#include "graspose/geometry/rigid_transform.h"
#include "graspose/io/bop_dataset.h"
#include "graspose/io/ply.h"
#include "graspose/rigid/object/object.h"

namespace graspose::rigid {

/// Height of the simulated table's top surface above the floor (m).
inline constexpr double kSimTableTopZ_m = 0.75;
/// Thickness of the foam board the printed board is glued on (m); the printed surface (board
/// z = 0) lies this far above the table top (or the turntable's plate).
inline constexpr double kSimBoardThickness_m = 0.003;
/// Height of the turntable's plate above the table top (m), turntable mode only.
inline constexpr double kSimTurntableHeight_m = 0.02;

/// Shape of a SimGeom (MuJoCo primitive geom types).
enum class SimGeomShape {
  kBox,       ///< MJCF "box".
  kCylinder,  ///< MJCF "cylinder", axis along the geom's z.
  kCapsule,   ///< MJCF "capsule", axis along the geom's z.
  kSphere,    ///< MJCF "sphere".
};

/// The MJCF type name of a shape ("box", "cylinder", "capsule", "sphere").
std::string SimGeomShapeName(SimGeomShape shape);

/// One primitive of a simulated object, expressed in the object frame O.
struct SimGeom {
  /// Primitive type.
  SimGeomShape shape = SimGeomShape::kBox;
  /// MJCF size (m): box half extents (x, y, z); cylinder and capsule (radius, half length of
  /// the axis, unused); sphere (radius, unused, unused). Used entries finite and > 0.
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();
  /// Pose of the geom frame G in O (a cylinder's or capsule's axis is G's z).
  geometry::RigidTransform X_OG;
  /// Colour (r, g, b, a), each in [0, 1].
  Eigen::Vector4d rgba = Eigen::Vector4d(0.5, 0.5, 0.5, 1.0);
};

/// A rigid object ready for the simulator: its description plus how to draw it, all in O.
/// Exactly one of `geoms` (non-empty) and `mesh` is used.
struct SimObject {
  /// The object description (name, obj_id, dimensions, grasps; mesh path for mesh objects).
  ObjectConfig config;
  /// Primitives (built-in objects and plain boxes), in O.
  std::vector<SimGeom> geoms;
  /// Mesh objects: the mesh with vertices in O (m, mesh_scale_to_m applied) and triangles.
  std::optional<io::Mesh> mesh;
  /// Colour of the mesh (r, g, b, a), each in [0, 1] (MuJoCo 2.2 has no vertex colours).
  Eigen::Vector4d mesh_rgba = Eigen::Vector4d(0.7, 0.7, 0.72, 1.0);
};

/// The built-in objects, after the thesis's own (Table 4.2): "drill", "pliers", "tool".
const std::vector<std::string>& BuiltinObjectNames();

/// A built-in object, all geoms in O (z up, origin at the centre of the bottom face):
///  - "drill" (obj_id 1): an L-shaped cordless drill standing on its battery, 0.06 x 0.18 x
///    0.20 m (W x L x H): battery pack, vertical black handle with a trigger, and an orange
///    motor body along +y ending in the chuck and bit (the L lies in the y-z plane).
///  - "pliers" (obj_id 2): closed pliers lying flat, 0.06 x 0.20 x 0.02 m: two blue capsule
///    handles spreading towards -y, a steel pivot and the closed jaws towards +y.
///  - "tool" (obj_id 3): the "yellow tool", a 0.03 m diameter cylindrical handle standing
///    upright with a black collar and a steel shaft on top, 0.038 x 0.03 x 0.20 m. A black
///    trigger (+x side) and a grey grip strip (-x side) protrude 4 mm and break the rotational
///    symmetry about z (so `symmetric` is false, yet the yaw is hard to see, as in the thesis).
/// dimensions_m is the tight box of the geoms. Each has two grasps. Throws
/// std::invalid_argument naming `name` and listing the built-in names for an unknown name.
SimObject BuiltinSimObject(const std::string& name);
/// BuiltinSimObject(name).config.
ObjectConfig BuiltinObject(const std::string& name);

/// The simulated object for an ObjectConfig: the built-in one if `config` is one of them
/// (same name, obj_id and dimensions, no mesh, as written by RunSimCapture's object.json);
/// else its mesh when it has one (read with io::ReadPlyMesh and mesh_scale_to_m, vertices
/// taken to be in O: origin at the bottom centre, z up); else a box of its dimensions.
/// Throws std::invalid_argument for an invalid config, a mesh without triangles, or a mesh
/// reaching more than 1 mm below the board (z < -0.001 m: not expressed in O); std::runtime_error
/// as io::ReadPlyMesh for an unreadable mesh. Logs a warning when the mesh's bounds differ from
/// dimensions_m by more than 1 mm.
SimObject SimObjectFromConfig(const ObjectConfig& config);

/// A built-in name (BuiltinObjectNames()) or the path of an object file (rigid::ReadObjectFile,
/// then SimObjectFromConfig()). Throws std::invalid_argument naming the text and listing the
/// built-in names if it is neither, and as ReadObjectFile() / SimObjectFromConfig().
SimObject LoadSimObject(const std::string& name_or_file);

/// The tight axis-aligned box of the object's geometry in O (m): of its geoms, or of its mesh
/// vertices. Throws std::invalid_argument for an object with neither.
geometry::Box3 SimObjectBounds(const SimObject& object);

/// The BOP models_info entry of the object (obj_id, diameter, min and size; no symmetries):
/// the diameter is the largest distance between two points of the geometry (exact for meshes
/// of up to 10000 vertices; above that, over the extreme vertices along 2000 directions, which
/// underestimates it by at most 0.2%; primitives are sampled finely enough for 1e-4 relative
/// accuracy). Throws as SimObjectBounds().
io::BopObjectInfo SimObjectModelInfo(const SimObject& object);

}  // namespace graspose::rigid
