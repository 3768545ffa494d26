#include "graspose/sim/mjcf_text.h"

#include <iomanip>
#include <sstream>

namespace graspose::sim {

std::string MjcfNumbers(std::initializer_list<double> values) {
  std::ostringstream text;
  text << std::setprecision(17);
  bool first = true;
  for (double value : values) {
    text << (first ? "" : " ") << value;
    first = false;
  }
  return text.str();
}

std::string MjcfPoseAttributes(const geometry::RigidTransform& X_PB) {
  const Eigen::Vector3d& p = X_PB.translation();
  const Eigen::Vector4d q = X_PB.ToQuaternionWxyz();
  return "pos=\"" + MjcfNumbers({p.x(), p.y(), p.z()}) + "\" quat=\"" +
         MjcfNumbers({q[0], q[1], q[2], q[3]}) + "\"";
}

}  // namespace graspose::sim
