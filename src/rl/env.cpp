#include "graspose/rl/env.h"

#include <algorithm>
#include <cmath>

#include "graspose/core/error.h"

namespace graspose::rl {

void BoxSpec::ValidateOrThrow(const std::string& what, bool finite) const {
  GRASPOSE_CHECK_ARG(!low.empty(), what << " has no dimensions");
  GRASPOSE_CHECK_ARG(low.size() == high.size(), what << " has " << low.size() << " lower and "
                                                     << high.size() << " upper bounds");
  for (size_t i = 0; i < low.size(); ++i) {
    GRASPOSE_CHECK_ARG(low[i] <= high[i], what << " dimension " << i << ": low (" << low[i]
                                               << ") must be <= high (" << high[i] << ")");
    if (finite) {
      GRASPOSE_CHECK_ARG(std::isfinite(low[i]) && std::isfinite(high[i]) && low[i] < high[i],
                         what << " dimension " << i
                              << ": the bounds must be finite and apart, got [" << low[i] << ", "
                              << high[i] << "]");
    }
  }
}

std::vector<float> ClipAction(const BoxSpec& spec, const std::vector<float>& action,
                              const std::string& what) {
  GRASPOSE_CHECK_ARG(
      static_cast<int>(action.size()) == spec.size(),
      what << ": the action has " << action.size() << " values, expected " << spec.size());
  std::vector<float> clipped(action.size());
  for (size_t i = 0; i < action.size(); ++i) {
    GRASPOSE_CHECK_ARG(std::isfinite(action[i]),
                       what << ": action value " << i << " is not finite (" << action[i] << ")");
    clipped[i] = std::clamp(action[i], spec.low[i], spec.high[i]);
  }
  return clipped;
}

std::vector<float> ScaleAction(const BoxSpec& spec, const std::vector<float>& unit) {
  GRASPOSE_CHECK_ARG(static_cast<int>(unit.size()) == spec.size(),
                     "ScaleAction: " << unit.size() << " values for a box of " << spec.size());
  std::vector<float> scaled(unit.size());
  for (size_t i = 0; i < unit.size(); ++i) {
    const float u = std::clamp(unit[i], -1.0f, 1.0f);
    scaled[i] = spec.low[i] + 0.5f * (u + 1.0f) * (spec.high[i] - spec.low[i]);
  }
  return scaled;
}

}  // namespace graspose::rl
