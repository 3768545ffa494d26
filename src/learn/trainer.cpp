#include "graspose/learn/trainer.h"

#include <cmath>
#include <sstream>

#include "graspose/core/enum_names.h"
#include "graspose/core/error.h"
#include "graspose/core/math.h"
#include "graspose/io/config_archive.h"
#include "graspose/io/json_config.h"

namespace graspose::learn {
namespace {

constexpr core::EnumName<ScheduleKind> kScheduleKindNames[] = {
    {ScheduleKind::kConstant, "constant"},
    {ScheduleKind::kStep, "step"},
    {ScheduleKind::kCosine, "cosine"}};

using core::kPi;

std::string DescribeNonFinite(double value) {
  if (std::isnan(value)) return "NaN";
  return value > 0 ? "+inf" : "-inf";
}

[[noreturn]] void ThrowNonFinite(const std::string& what, double value, int64_t step,
                                 const std::filesystem::path& last_good_checkpoint) {
  std::ostringstream message;
  message << what << " became " << DescribeNonFinite(value) << " at step " << step << "; ";
  if (last_good_checkpoint.empty()) {
    message << "no checkpoint has been written yet";
  } else {
    message << "the last good checkpoint is kept in " << core::Quote(last_good_checkpoint.string());
  }
  throw NonFiniteLossError(message.str());
}

}  // namespace

const char* ScheduleKindName(ScheduleKind kind) {
  return core::EnumNameOf(kScheduleKindNames, kind, "ScheduleKind");
}

ScheduleKind ParseScheduleKind(const std::string& text) {
  return core::ParseEnumName(kScheduleKindNames, text, "learning-rate schedule");
}

void LearningRateScheduleConfig::ValidateOrThrow() const {
  GRASPOSE_CHECK_ARG(std::isfinite(base_learning_rate) && base_learning_rate > 0,
                     "LearningRateScheduleConfig: base_learning_rate (" << base_learning_rate
                                                                        << ") must be finite "
                                                                        << "and > 0");
  GRASPOSE_CHECK_ARG(warmup_steps >= 0, "LearningRateScheduleConfig: warmup_steps ("
                                            << warmup_steps << ") must be >= 0");
  GRASPOSE_CHECK_ARG(step_size >= 1,
                     "LearningRateScheduleConfig: step_size (" << step_size << ") must be >= 1");
  GRASPOSE_CHECK_ARG(std::isfinite(gamma) && gamma > 0 && gamma <= 1,
                     "LearningRateScheduleConfig: gamma (" << gamma << ") must be in (0, 1]");
  GRASPOSE_CHECK_ARG(kind != ScheduleKind::kCosine || total_steps > warmup_steps,
                     "LearningRateScheduleConfig: total_steps ("
                         << total_steps << ") must be > warmup_steps (" << warmup_steps
                         << ") for a cosine schedule");
  GRASPOSE_CHECK_ARG(std::isfinite(min_learning_rate) && min_learning_rate >= 0 &&
                         min_learning_rate <= base_learning_rate,
                     "LearningRateScheduleConfig: min_learning_rate ("
                         << min_learning_rate << ") must be in [0, base_learning_rate ("
                         << base_learning_rate << ")]");
}

template <typename Archive>
void Serialize(Archive& a, LearningRateScheduleConfig& c) {
  a.Enum("kind", c.kind, kScheduleKindNames, "learning-rate schedule");
  a.Field("base_learning_rate", c.base_learning_rate);
  a.Field("warmup_steps", c.warmup_steps);
  a.Field("step_size", c.step_size);
  a.Field("gamma", c.gamma);
  a.Field("total_steps", c.total_steps);
  a.Field("min_learning_rate", c.min_learning_rate);
}
GRASPOSE_INSTANTIATE_SERIALIZE(LearningRateScheduleConfig);

nlohmann::json ToJson(const LearningRateScheduleConfig& config) { return io::WriteConfig(config); }

LearningRateScheduleConfig LearningRateScheduleConfigFromJson(const nlohmann::json& json,
                                                              const std::string& source) {
  return io::ReadConfig<LearningRateScheduleConfig>(json, source);
}

LearningRateSchedule::LearningRateSchedule(const LearningRateScheduleConfig& config)
    : config_(config) {
  config_.ValidateOrThrow();
}

double LearningRateSchedule::At(int64_t step) const {
  GRASPOSE_CHECK_ARG(step >= 0, "LearningRateSchedule: step (" << step << ") must be >= 0");
  const double base = config_.base_learning_rate;
  if (step < config_.warmup_steps) {
    return base * static_cast<double>(step + 1) / static_cast<double>(config_.warmup_steps);
  }
  const int64_t t = step - config_.warmup_steps;
  switch (config_.kind) {
    case ScheduleKind::kConstant:
      return base;
    case ScheduleKind::kStep:
      return base * std::pow(config_.gamma, static_cast<double>(t / config_.step_size));
    case ScheduleKind::kCosine: {
      const double length = static_cast<double>(config_.total_steps - config_.warmup_steps);
      const double progress = std::min(1.0, static_cast<double>(t) / length);
      return config_.min_learning_rate +
             (base - config_.min_learning_rate) * 0.5 * (1.0 + std::cos(kPi * progress));
    }
  }
  return base;
}

void EarlyStoppingConfig::ValidateOrThrow() const {
  GRASPOSE_CHECK_ARG(patience >= 1,
                     "EarlyStoppingConfig: patience (" << patience << ") must be >= 1");
  GRASPOSE_CHECK_ARG(
      std::isfinite(min_delta) && min_delta >= 0,
      "EarlyStoppingConfig: min_delta (" << min_delta << ") must be finite and >= 0");
}

template <typename Archive>
void Serialize(Archive& a, EarlyStoppingConfig& c) {
  a.Field("patience", c.patience);
  a.Field("min_delta", c.min_delta);
  a.Field("maximize", c.maximize);
}
GRASPOSE_INSTANTIATE_SERIALIZE(EarlyStoppingConfig);

nlohmann::json ToJson(const EarlyStoppingConfig& config) { return io::WriteConfig(config); }

EarlyStoppingConfig EarlyStoppingConfigFromJson(const nlohmann::json& json,
                                                const std::string& source) {
  return io::ReadConfig<EarlyStoppingConfig>(json, source);
}

EarlyStopping::EarlyStopping(const EarlyStoppingConfig& config) : config_(config) {
  config_.ValidateOrThrow();
}

bool EarlyStopping::Update(double value, int64_t step) {
  bool improved = false;
  if (std::isfinite(value)) {
    if (best_step_ < 0) {
      improved = true;
    } else {
      const double gain = config_.maximize ? value - best_value_ : best_value_ - value;
      improved = gain > config_.min_delta;
    }
  }
  if (improved) {
    best_value_ = value;
    best_step_ = step;
    evaluations_since_best_ = 0;
  } else {
    ++evaluations_since_best_;
  }
  return improved;
}

nlohmann::json EarlyStopping::State() const {
  nlohmann::json state = {{"best_step", best_step_},
                          {"evaluations_since_best", evaluations_since_best_}};
  state["best_value"] = std::isfinite(best_value_) ? nlohmann::json(best_value_) : nullptr;
  return state;
}

void EarlyStopping::RestoreState(const nlohmann::json& state) {
  io::JsonFields fields(state, "early-stopping state");
  const int64_t best_step = fields.Required<int64_t>("best_step");
  const int since_best = fields.Required<int>("evaluations_since_best");
  const nlohmann::json& best_value = fields.RequiredValue("best_value");
  fields.RejectUnknownKeys();
  if (since_best < 0) {
    fields.ThrowFieldError("evaluations_since_best",
                           "must be >= 0, got " + std::to_string(since_best));
  }
  if (best_value.is_null() != (best_step < 0) ||
      !(best_value.is_null() || best_value.is_number())) {
    fields.ThrowFieldError("best_value",
                           "must be a number when best_step >= 0 and null before, "
                           "got " +
                               io::JsonValueForMessage(best_value));
  }
  best_step_ = best_step;
  evaluations_since_best_ = since_best;
  best_value_ =
      best_value.is_null() ? std::numeric_limits<double>::quiet_NaN() : best_value.get<double>();
}

void CheckLossFinite(double loss, int64_t step, const std::filesystem::path& last_good_checkpoint) {
  if (!std::isfinite(loss)) ThrowNonFinite("loss", loss, step, last_good_checkpoint);
}

void CheckLossesFinite(const std::map<std::string, double>& losses, int64_t step,
                       const std::filesystem::path& last_good_checkpoint) {
  for (const auto& [name, value] : losses) {
    if (!std::isfinite(value)) {
      ThrowNonFinite("loss " + core::Quote(name), value, step, last_good_checkpoint);
    }
  }
}

}  // namespace graspose::learn
