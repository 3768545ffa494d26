#include "graspose/rigid/object/object.h"

#include <cctype>
#include <cmath>
#include <nlohmann/json.hpp>

#include "graspose/core/error.h"
#include "graspose/io/json_config.h"

namespace graspose::rigid {
namespace {

bool IsValidName(const std::string& name) {
  if (name.empty() || name.size() > 64) return false;
  for (char c : name) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_')) return false;
  }
  return true;
}

bool IsFinite(const Eigen::Vector3d& v) { return v.allFinite(); }

Eigen::Vector3d ToVector(const std::array<double, 3>& values) {
  return Eigen::Vector3d(values[0], values[1], values[2]);
}

std::array<double, 3> ToArray(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

}  // namespace

void ObjectConfig::ValidateOrThrow() const {
  GRASPOSE_CHECK_ARG(IsValidName(name), "object name " << core::Quote(name)
                                                       << " must be 1-64 letters, digits, "
                                                          "'-' or '_'");
  GRASPOSE_CHECK_ARG(obj_id >= 1 && obj_id <= 999999,
                     "obj_id (" << obj_id << ") must be in [1, 999999]");
  GRASPOSE_CHECK_ARG(IsFinite(dimensions_m) && dimensions_m.minCoeff() > 0,
                     "dimensions_m (" << dimensions_m.transpose()
                                      << ") must be three finite, positive lengths in metres");
  GRASPOSE_CHECK_ARG(dimensions_m.maxCoeff() <= 10.0,
                     "dimensions_m (" << dimensions_m.transpose()
                                      << ") is over 10 m: give the dimensions in metres");
  GRASPOSE_CHECK_ARG(
      !box_min_m || (IsFinite(*box_min_m) && box_min_m->cwiseAbs().maxCoeff() <= 10.0),
      "box_min_m (" << box_min_m->transpose() << ") must be three finite lengths within 10 m");
  GRASPOSE_CHECK_ARG(std::isfinite(mesh_scale_to_m) && mesh_scale_to_m > 0,
                     "mesh_scale_to_m (" << mesh_scale_to_m << ") must be finite and positive");
  for (size_t i = 0; i < grasps.size(); ++i) {
    const GraspSpec& grasp = grasps[i];
    GRASPOSE_CHECK_ARG(IsValidName(grasp.name), "grasps[" << i << "].name "
                                                          << core::Quote(grasp.name)
                                                          << " must be 1-64 letters, digits, "
                                                             "'-' or '_'");
    GRASPOSE_CHECK_ARG(IsFinite(grasp.p_OG), "grasps[" << i << "].position_m must be finite");
    GRASPOSE_CHECK_ARG(IsFinite(grasp.approach_O) && grasp.approach_O.norm() > 1e-9,
                       "grasps[" << i << "].approach (" << grasp.approach_O.transpose()
                                 << ") must be a finite, non-zero direction");
    GRASPOSE_CHECK_ARG(grasp.pregrasp_distance_m >= 0 && grasp.pregrasp_distance_m <= 1,
                       "grasps[" << i << "].pregrasp_distance_m (" << grasp.pregrasp_distance_m
                                 << ") must be in [0, 1] m");
  }
}

geometry::Box3 ObjectConfig::Box() const {
  if (box_min_m.has_value()) {
    geometry::Box3 box;
    box.min_O = *box_min_m;
    box.max_O = *box_min_m + dimensions_m;
    return box;
  }
  return geometry::Box3::FromDimensions(dimensions_m.x(), dimensions_m.y(), dimensions_m.z(),
                                        geometry::BoxOrigin::kBottomCentre);
}

std::vector<GraspPose> GraspPosesInFrame(const ObjectConfig& object,
                                         const geometry::RigidTransform& X_FO) {
  std::vector<GraspPose> poses;
  poses.reserve(object.grasps.size());
  for (const GraspSpec& grasp : object.grasps) {
    GraspPose pose;
    pose.name = grasp.name;
    pose.p_CG = X_FO * grasp.p_OG;
    pose.approach_C = X_FO.rotation() * grasp.approach_O.normalized();
    pose.p_CPregrasp = pose.p_CG - grasp.pregrasp_distance_m * pose.approach_C;
    poses.push_back(pose);
  }
  return poses;
}

nlohmann::json ToJson(const ObjectConfig& object) {
  nlohmann::json json = {{"name", object.name},
                         {"obj_id", object.obj_id},
                         {"dimensions_m", ToArray(object.dimensions_m)},
                         {"symmetric", object.symmetric},
                         {"mesh_scale_to_m", object.mesh_scale_to_m}};
  if (object.mesh) json["mesh"] = object.mesh->string();
  if (object.box_min_m) json["box_min_m"] = ToArray(*object.box_min_m);
  json["grasps"] = nlohmann::json::array();
  for (const GraspSpec& grasp : object.grasps) {
    json["grasps"].push_back({{"name", grasp.name},
                              {"position_m", ToArray(grasp.p_OG)},
                              {"approach", ToArray(grasp.approach_O)},
                              {"pregrasp_distance_m", grasp.pregrasp_distance_m}});
  }
  return json;
}

ObjectConfig ObjectConfigFromJson(const nlohmann::json& json, const std::string& source) {
  ObjectConfig object;
  io::JsonFields fields(json, source);
  object.name = fields.Required<std::string>("name");
  fields.ReadIfPresent("obj_id", &object.obj_id);
  object.dimensions_m = ToVector(fields.Required<std::array<double, 3>>("dimensions_m"));
  if (auto box_min = fields.Optional<std::array<double, 3>>("box_min_m")) {
    object.box_min_m = ToVector(*box_min);
  }
  fields.ReadIfPresent("symmetric", &object.symmetric);
  if (auto mesh = fields.Optional<std::string>("mesh")) object.mesh = *mesh;
  fields.ReadIfPresent("mesh_scale_to_m", &object.mesh_scale_to_m);
  for (const io::JsonFields& grasp_fields : fields.OptionalObjectArray("grasps")) {
    GraspSpec grasp;
    grasp.name = grasp_fields.Required<std::string>("name");
    grasp.p_OG = ToVector(grasp_fields.Required<std::array<double, 3>>("position_m"));
    grasp.approach_O = ToVector(grasp_fields.Required<std::array<double, 3>>("approach"));
    grasp_fields.ReadIfPresent("pregrasp_distance_m", &grasp.pregrasp_distance_m);
    grasp_fields.RejectUnknownKeys();
    object.grasps.push_back(grasp);
  }
  fields.RejectUnknownKeys();
  io::ValidateConfigFrom(object, source);
  for (GraspSpec& grasp : object.grasps) grasp.approach_O.normalize();
  return object;
}

ObjectConfig ReadObjectFile(const std::filesystem::path& path) {
  ObjectConfig object = ObjectConfigFromJson(io::ReadJsonFile(path, "object file"), path.string());
  if (object.mesh && object.mesh->is_relative()) object.mesh = path.parent_path() / *object.mesh;
  GRASPOSE_CHECK_ARG(!object.mesh || std::filesystem::is_regular_file(*object.mesh),
                     path.string()
                         << ": field \"mesh\": file " << *object.mesh << " does not exist");
  return object;
}

void WriteObjectFile(const std::filesystem::path& path, const ObjectConfig& object) {
  object.ValidateOrThrow();
  io::WriteJsonFile(path, ToJson(object));
}

ObjectConfig ObjectFromBopModel(const io::BopObjectInfo& model, const std::string& name,
                                const std::optional<std::filesystem::path>& mesh) {
  GRASPOSE_CHECK_ARG(model.size_m.minCoeff() > 0,
                     "BOP model " << model.obj_id << ": its box (size_x/y/z "
                                  << model.size_m.transpose()
                                  << " m) has a zero side; the object needs a 3D box");
  ObjectConfig object;
  object.name = name;
  object.obj_id = model.obj_id;
  object.dimensions_m = model.size_m;
  object.box_min_m = model.min_m;
  object.symmetric = model.IsSymmetric();
  if (mesh.has_value()) {
    object.mesh = *mesh;
    object.mesh_scale_to_m = 1e-3;  // BOP models are in millimetres.
  }
  object.ValidateOrThrow();
  return object;
}

}  // namespace graspose::rigid
