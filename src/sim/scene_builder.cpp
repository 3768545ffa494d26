#include "graspose/sim/scene_builder.h"

#include <array>
#include <sstream>

#include "graspose/core/error.h"
#include "graspose/sim/mjcf_text.h"

namespace graspose::sim {

namespace {

// MJCF's section order, as MuJoCo's own files write it.
constexpr std::array<const char*, 6> kSectionOrder = {"compiler", "statistic", "visual",
                                                      "default",  "asset",     "worldbody"};

int SectionRank(const std::string& tag) {
  for (size_t i = 0; i < kSectionOrder.size(); ++i) {
    if (tag == kSectionOrder[i]) return static_cast<int>(i);
  }
  return static_cast<int>(kSectionOrder.size());  // other sections after the world
}

std::string Numbers(const std::vector<double>& values) {
  std::string text;
  for (size_t i = 0; i < values.size(); ++i) {
    text += (i == 0 ? "" : " ") + MjcfNumbers({values[i]});
  }
  return text;
}

}  // namespace

MjcfElement::MjcfElement(std::string tag) : tag_(std::move(tag)) {
  GRASPOSE_CHECK_ARG(!tag_.empty(), "MjcfElement: empty tag");
}

MjcfElement& MjcfElement::Set(const std::string& name, const std::string& value) {
  GRASPOSE_CHECK_ARG(value.find('"') == std::string::npos,
                     "MjcfElement: attribute " << name << " of <" << tag_ << "> holds a quote");
  for (auto& [key, text] : attributes_) {
    if (key == name) {
      text = value;
      return *this;
    }
  }
  attributes_.emplace_back(name, value);
  return *this;
}

MjcfElement& MjcfElement::Set(const std::string& name, const char* value) {
  return Set(name, std::string(value));
}

MjcfElement& MjcfElement::Set(const std::string& name, std::initializer_list<double> values) {
  return Set(name, MjcfNumbers(values));
}

MjcfElement& MjcfElement::Set(const std::string& name, const std::vector<double>& values) {
  return Set(name, Numbers(values));
}

MjcfElement& MjcfElement::Set(const std::string& name, const Eigen::Vector3d& value) {
  return Set(name, MjcfNumbers({value.x(), value.y(), value.z()}));
}

MjcfElement& MjcfElement::Set(const std::string& name, const Eigen::Vector4d& value) {
  return Set(name, MjcfNumbers({value[0], value[1], value[2], value[3]}));
}

MjcfElement& MjcfElement::Set(const std::string& name, int value) {
  return Set(name, std::to_string(value));
}

MjcfElement& MjcfElement::Set(const std::string& name, double value) {
  return Set(name, MjcfNumbers({value}));
}

MjcfElement& MjcfElement::SetBool(const std::string& name, bool value) {
  return Set(name, value ? "true" : "false");
}

MjcfElement& MjcfElement::SetPose(const geometry::RigidTransform& X_PB) {
  const Eigen::Vector4d q = X_PB.ToQuaternionWxyz();
  Set("pos", X_PB.translation());
  return Set("quat", q);
}

MjcfElement& MjcfElement::Add(const std::string& tag) {
  children_.push_back(std::make_unique<MjcfElement>(tag));
  return *children_.back();
}

std::string MjcfElement::ToXml(int indent) const {
  std::ostringstream xml;
  const std::string pad(static_cast<size_t>(indent), ' ');
  xml << pad << "<" << tag_;
  for (const auto& [name, value] : attributes_) xml << " " << name << "=\"" << value << "\"";
  if (children_.empty()) {
    xml << "/>\n";
    return xml.str();
  }
  xml << ">\n";
  for (const auto& child : children_) xml << child->ToXml(indent + 2);
  xml << pad << "</" << tag_ << ">\n";
  return xml.str();
}

SceneBuilder::SceneBuilder(const std::string& model_name) : model_name_(model_name) {
  GRASPOSE_CHECK_ARG(model_name.find('"') == std::string::npos,
                     "SceneBuilder: model name holds a quote");
}

MjcfElement& SceneBuilder::Section(const std::string& tag) {
  for (const auto& section : sections_) {
    if (section->tag() == tag) return *section;
  }
  // Keep MJCF's order: insert before the first section that comes later.
  const int rank = SectionRank(tag);
  auto at = sections_.begin();
  while (at != sections_.end() && SectionRank((*at)->tag()) <= rank) ++at;
  return **sections_.insert(at, std::make_unique<MjcfElement>(tag));
}

std::string SceneBuilder::ToXml() const {
  std::string xml = "<mujoco model=\"" + model_name_ + "\">\n";
  for (const auto& section : sections_) xml += section->ToXml(2);
  return xml + "</mujoco>\n";
}

}  // namespace graspose::sim
