// The MuJoCo side of a World (private to the sim module).
#pragma once

#include <mujoco/mujoco.h>

#include <cstdint>
#include <string>
#include <vector>

#include "mujoco_glue_internal.h"

namespace graspose::sim::internal {

/// Owns the compiled model and its data, and counts the warnings raised for them.
struct WorldState : public WarningSink {
  WorldState() = default;
  WorldState(const WorldState&) = delete;
  WorldState& operator=(const WorldState&) = delete;
  ~WorldState() override;

  void OnMujocoWarning(const std::string& message) override;
  /// Adds a message to recent_warnings (bounded) and logs it.
  void RecordWarning(const std::string& message);
  /// Sum of mjData's per-kind warning counters.
  int64_t RuntimeWarningTotal() const;

  mjModel* model = nullptr;
  mjData* data = nullptr;
  std::string source_name;
  uint64_t unique_id = 0;
  int64_t warning_count = 0;
  /// Messages delivered through the handler during the current call (see World::Step).
  int64_t messages_in_call = 0;
  std::vector<std::string> recent_warnings;
  /// World::SetJointSprings's springs, resolved to (qpos address, dof address, coefficient).
  struct Term {
    int qpos = 0, dof = 0;
    double coef = 0.0;
  };
  struct Spring {
    std::vector<Term> terms;
    double stiffness = 0.0, damping = 0.0;
  };
  std::vector<Spring> springs;
};

/// Most messages kept in WorldState::recent_warnings.
inline constexpr size_t kMaxRecentWarnings = 32;

}  // namespace graspose::sim::internal
