// Building MuJoCo worlds in code instead of MJCF strings: an element tree whose attributes keep
// their insertion order and whose numbers are written with round-trip digits (mjcf_text.h), so
// that a world built twice from the same values is the same text, byte for byte.
//
//   SceneBuilder scene("graspose_cloth");
//   scene.asset().Add("material").Set("name", "cloth").Set("rgba", {0.8, 0.2, 0.2, 1});
//   MjcfElement& body = scene.worldbody().Add("body").Set("name", "gripper").SetPose(X_WG);
//   body.Add("geom").Set("type", "sphere").Set("size", {0.02});
//   const std::string xml = scene.ToXml();   // for sim::World::FromXmlString
//
// The studio around every world (lights with a colour temperature, sky, floor, table) is in
// studio.h, built on this.
#pragma once

#include <Eigen/Core>
#include <initializer_list>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "graspose/geometry/rigid_transform.h"

namespace graspose::sim {

/// One MJCF element: a tag, attributes in the order they were set, and child elements.
class MjcfElement {
 public:
  explicit MjcfElement(std::string tag);

  /// Sets attribute `name` (a second Set of the same name replaces the value in place).
  MjcfElement& Set(const std::string& name, const std::string& value);
  MjcfElement& Set(const std::string& name, const char* value);
  /// Numbers separated by spaces, with round-trip digits ("0.5 1 -2").
  MjcfElement& Set(const std::string& name, std::initializer_list<double> values);
  MjcfElement& Set(const std::string& name, const std::vector<double>& values);
  MjcfElement& Set(const std::string& name, const Eigen::Vector3d& value);
  MjcfElement& Set(const std::string& name, const Eigen::Vector4d& value);
  MjcfElement& Set(const std::string& name, int value);
  MjcfElement& Set(const std::string& name, double value);
  /// "true" or "false".
  MjcfElement& SetBool(const std::string& name, bool value);
  /// pos="x y z" quat="w x y z" of X_PB, the element's pose in its parent.
  MjcfElement& SetPose(const geometry::RigidTransform& X_PB);

  /// Appends a child element and returns it (references stay valid as children are added).
  MjcfElement& Add(const std::string& tag);

  /// The element as XML, indented by `indent` spaces, children two spaces deeper; an element
  /// without children is written self-closing. Ends with a newline.
  std::string ToXml(int indent = 0) const;

  const std::string& tag() const { return tag_; }

 private:
  std::string tag_;
  std::vector<std::pair<std::string, std::string>> attributes_;
  std::vector<std::unique_ptr<MjcfElement>> children_;
};

/// A MuJoCo model: <mujoco model="..."> with its sections, created in MJCF's usual order when
/// first asked for (compiler, statistic, visual, default, asset, worldbody); sections never
/// asked for are not written.
class SceneBuilder {
 public:
  explicit SceneBuilder(const std::string& model_name);

  MjcfElement& compiler() { return Section("compiler"); }
  MjcfElement& statistic() { return Section("statistic"); }
  MjcfElement& visual() { return Section("visual"); }
  MjcfElement& defaults() { return Section("default"); }
  MjcfElement& asset() { return Section("asset"); }
  MjcfElement& worldbody() { return Section("worldbody"); }
  /// Another top-level section (equality, actuator, contact, ...), created on first use.
  MjcfElement& Section(const std::string& tag);

  /// The whole model as MJCF text.
  std::string ToXml() const;

 private:
  std::string model_name_;
  std::vector<std::unique_ptr<MjcfElement>> sections_;
};

}  // namespace graspose::sim
