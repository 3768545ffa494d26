// Pendulum: a C++ port of Gymnasium's Pendulum-v1, the check that the SAC learner works
// (Stable-Baselines3's SAC reaches -157 +- 89 in 20,000 steps; rl-baselines3-zoo benchmark).
//
// A rod of mass m and length l swings about a frictionless pivot; theta = 0 is upright, and
// the action is the torque u in [-max_torque, max_torque] N m. Each step (semi-implicit
// Euler, dt):
//   theta_dot' = clip(theta_dot + (3 g / (2 l) sin(theta) + 3 / (m l^2) u) dt, +-max_speed)
//   theta'     = theta + theta_dot' dt
// and the reward is -(normalize(theta)^2 + 0.1 theta_dot^2 + 0.001 u^2) of the state before
// the step (normalize to [-pi, pi)), so a step's reward lies in [-16.27, 0]. The observation is
// [cos theta, sin theta, theta_dot]. Reset draws theta in [-pi, pi) and theta_dot in [-1, 1]
// rad/s. Episodes are truncated after `horizon` steps (200) and never terminate.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "graspose/rl/env.h"

namespace graspose::rl {

/// Gymnasium's Pendulum-v1 constants (defaults).
struct PendulumConfig {
  /// Time step, s, in (0, 1]. Default 0.05.
  double dt = 0.05;
  /// Gravity, m/s^2, in [0, 100]. Default 10.
  double gravity = 10.0;
  /// Mass, kg, and length, m, each in (0, 100]. Default 1.
  double mass = 1.0;
  double length = 1.0;
  /// Speed limit, rad/s, > 0. Default 8.
  double max_speed = 8.0;
  /// Torque limit, N m, > 0. Default 2.
  double max_torque = 2.0;
  /// Steps per episode, >= 1. Default 200.
  int horizon = 200;

  /// Throws std::invalid_argument naming the field and its value when one is out of range.
  void ValidateOrThrow() const;
};

template <typename Archive>
void Serialize(Archive& archive, PendulumConfig& config);
nlohmann::json ToJson(const PendulumConfig& config);
PendulumConfig PendulumConfigFromJson(const nlohmann::json& json, const std::string& source);

/// The environment.
class PendulumEnv : public Env {
 public:
  /// Throws std::invalid_argument if `config` is invalid.
  explicit PendulumEnv(const PendulumConfig& config = {});

  std::string name() const override { return "pendulum"; }
  BoxSpec observation_spec() const override;
  BoxSpec action_spec() const override;
  std::vector<float> Reset(uint64_t seed) override;
  StepResult Step(const std::vector<float>& action) override;

  /// The state, for tests and plots: angle (rad, 0 upright) and angular velocity (rad/s).
  double theta() const { return theta_; }
  double theta_dot() const { return theta_dot_; }
  /// Sets the state (tests).
  void SetState(double theta, double theta_dot);

 private:
  std::vector<float> Observation() const;

  PendulumConfig config_;
  double theta_ = 0.0;
  double theta_dot_ = 0.0;
  int steps_ = 0;
};

}  // namespace graspose::rl
