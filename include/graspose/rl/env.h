// The environment interface the reinforcement learners of graspose train on (Gymnasium's
// contract, in C++): Reset(seed) starts an episode, Step(action) advances it. Pendulum
// (pendulum.h) validates the learner; the next-best-view arm world (nbv) is the task.
//
// Observations and actions are flat float vectors. An action lies in the box of
// action_spec(); a learner that acts in [-1, 1] maps to the box with ScaleAction. An episode
// ends when Step reports `terminated` (a terminal state: no bootstrapping past it) or
// `truncated` (the horizon: the value of the next state still counts). An environment is
// deterministic given the seed of Reset and the actions.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace graspose::rl {

/// A box of vectors: `low[i] <= x[i] <= high[i]`.
struct BoxSpec {
  /// Bounds per dimension, same size, low[i] <= high[i] (infinite for unbounded).
  std::vector<float> low;
  std::vector<float> high;
  /// The number of dimensions.
  int size() const { return static_cast<int>(low.size()); }
  /// Throws std::invalid_argument naming `what` and the dimension when the bounds disagree,
  /// the box is empty, or (`finite`) a bound is infinite or an interval has zero width.
  void ValidateOrThrow(const std::string& what, bool finite) const;
};

/// What one step returns.
struct StepResult {
  std::vector<float> observation;
  double reward = 0.0;
  /// A terminal state was reached (the episode's return ends here).
  bool terminated = false;
  /// The horizon was reached (the episode is cut, the state is not terminal).
  bool truncated = false;
};

/// An episodic environment.
class Env {
 public:
  virtual ~Env() = default;
  /// A short name for checkpoints and messages ("pendulum").
  virtual std::string name() const = 0;
  virtual BoxSpec observation_spec() const = 0;
  /// Finite bounds.
  virtual BoxSpec action_spec() const = 0;
  /// Starts an episode whose randomness comes from `seed` alone; returns the observation.
  virtual std::vector<float> Reset(uint64_t seed) = 0;
  /// Applies `action` (clipped to the action box; throws std::invalid_argument for a wrong
  /// size or a non-finite value) and returns the result.
  virtual StepResult Step(const std::vector<float>& action) = 0;
};

/// Maps `unit` in [-1, 1]^n (clipped) to the box `spec` linearly.
std::vector<float> ScaleAction(const BoxSpec& spec, const std::vector<float>& unit);
/// Clips `action` to `spec`. Throws std::invalid_argument naming `what` for a wrong size or a
/// non-finite value.
std::vector<float> ClipAction(const BoxSpec& spec, const std::vector<float>& action,
                              const std::string& what);

}  // namespace graspose::rl
