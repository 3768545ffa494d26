#include "graspose/rl/pendulum.h"

#include <algorithm>
#include <cmath>

#include "graspose/core/error.h"
#include "graspose/core/math.h"
#include "graspose/core/random.h"
#include "graspose/io/config_archive.h"

namespace graspose::rl {
namespace {

// Gymnasium's angle_normalize: into [-pi, pi).
double NormalizeAngle(double angle) {
  return std::fmod(std::fmod(angle + core::kPi, 2.0 * core::kPi) + 2.0 * core::kPi,
                   2.0 * core::kPi) -
         core::kPi;
}

}  // namespace

void PendulumConfig::ValidateOrThrow() const {
  GRASPOSE_CHECK_ARG(dt > 0.0 && dt <= 1.0, "pendulum dt must be in (0, 1] s, got " << dt);
  GRASPOSE_CHECK_ARG(gravity >= 0.0 && gravity <= 100.0,
                     "pendulum gravity must be in [0, 100] m/s^2, got " << gravity);
  GRASPOSE_CHECK_ARG(mass > 0.0 && mass <= 100.0,
                     "pendulum mass must be in (0, 100] kg, got " << mass);
  GRASPOSE_CHECK_ARG(length > 0.0 && length <= 100.0,
                     "pendulum length must be in (0, 100] m, got " << length);
  GRASPOSE_CHECK_ARG(max_speed > 0.0 && std::isfinite(max_speed),
                     "pendulum max_speed must be > 0 rad/s, got " << max_speed);
  GRASPOSE_CHECK_ARG(max_torque > 0.0 && std::isfinite(max_torque),
                     "pendulum max_torque must be > 0 N m, got " << max_torque);
  GRASPOSE_CHECK_ARG(horizon >= 1, "pendulum horizon must be >= 1 step, got " << horizon);
}

template <typename Archive>
void Serialize(Archive& a, PendulumConfig& c) {
  a.Field("dt", c.dt);
  a.Field("gravity", c.gravity);
  a.Field("mass", c.mass);
  a.Field("length", c.length);
  a.Field("max_speed", c.max_speed);
  a.Field("max_torque", c.max_torque);
  a.Field("horizon", c.horizon);
}
GRASPOSE_INSTANTIATE_SERIALIZE(PendulumConfig);

nlohmann::json ToJson(const PendulumConfig& config) { return io::WriteConfig(config); }

PendulumConfig PendulumConfigFromJson(const nlohmann::json& json, const std::string& source) {
  return io::ReadConfig<PendulumConfig>(json, source);
}

PendulumEnv::PendulumEnv(const PendulumConfig& config) : config_(config) {
  config_.ValidateOrThrow();
}

BoxSpec PendulumEnv::observation_spec() const {
  const float speed = static_cast<float>(config_.max_speed);
  return {{-1.0f, -1.0f, -speed}, {1.0f, 1.0f, speed}};
}

BoxSpec PendulumEnv::action_spec() const {
  const float torque = static_cast<float>(config_.max_torque);
  return {{-torque}, {torque}};
}

std::vector<float> PendulumEnv::Reset(uint64_t seed) {
  core::Rng rng(seed);
  theta_ = rng.Uniform(-core::kPi, core::kPi);
  theta_dot_ = rng.Uniform(-1.0, 1.0);
  steps_ = 0;
  return Observation();
}

StepResult PendulumEnv::Step(const std::vector<float>& action) {
  const double u = ClipAction(action_spec(), action, "pendulum")[0];
  const double g = config_.gravity;
  const double m = config_.mass;
  const double l = config_.length;
  const double dt = config_.dt;
  StepResult result;
  const double angle = NormalizeAngle(theta_);
  result.reward = -(angle * angle + 0.1 * theta_dot_ * theta_dot_ + 0.001 * u * u);
  theta_dot_ += (3.0 * g / (2.0 * l) * std::sin(theta_) + 3.0 / (m * l * l) * u) * dt;
  theta_dot_ = std::clamp(theta_dot_, -config_.max_speed, config_.max_speed);
  theta_ += theta_dot_ * dt;
  ++steps_;
  result.observation = Observation();
  result.truncated = steps_ >= config_.horizon;
  return result;
}

void PendulumEnv::SetState(double theta, double theta_dot) {
  theta_ = theta;
  theta_dot_ = theta_dot;
}

std::vector<float> PendulumEnv::Observation() const {
  return {static_cast<float>(std::cos(theta_)), static_cast<float>(std::sin(theta_)),
          static_cast<float>(theta_dot_)};
}

}  // namespace graspose::rl
