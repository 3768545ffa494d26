// Small training-loop helpers shared by the pipelines: learning-rate schedules, early
// stopping and the non-finite loss check. Free of torch: these live in graspose::learn_base,
// except SetLearningRate() and GetLearningRate(), whose optimizer type is forward-declared
// here and which are defined in graspose::learn (they need libtorch).
#pragma once

#include <cstdint>
#include <filesystem>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

namespace torch::optim {
class Optimizer;
}  // namespace torch::optim

namespace graspose::learn {

/// The shape of a learning-rate schedule after its warm-up.
enum class ScheduleKind {
  kConstant,  ///< base_learning_rate throughout.
  kStep,      ///< base_learning_rate * gamma^floor(t / step_size).
  kCosine,    ///< min + (base - min) (1 + cos(pi t / T)) / 2, T = total_steps - warmup_steps.
};

/// "constant", "step" or "cosine".
const char* ScheduleKindName(ScheduleKind kind);
/// Parses a ScheduleKindName(). Throws std::invalid_argument naming the text and the words.
ScheduleKind ParseScheduleKind(const std::string& text);

/// A learning-rate schedule over optimizer steps (step 0 is the first update).
struct LearningRateScheduleConfig {
  /// Schedule after the warm-up. Default cosine.
  ScheduleKind kind = ScheduleKind::kCosine;
  /// Peak learning rate, finite and > 0. Default 1e-3 (Adam).
  double base_learning_rate = 1e-3;
  /// Steps of linear warm-up, >= 0: step s < warmup_steps uses base * (s + 1) / warmup_steps.
  int64_t warmup_steps = 0;
  /// kStep: steps between decays, >= 1. Default 10000.
  int64_t step_size = 10000;
  /// kStep: decay factor, in (0, 1]. Default 0.1.
  double gamma = 0.1;
  /// kCosine: length of the whole run, > warmup_steps; later steps stay at the minimum.
  /// Default 100000.
  int64_t total_steps = 100000;
  /// kCosine: the final learning rate, in [0, base_learning_rate]. Default 0.
  double min_learning_rate = 0.0;

  /// Throws std::invalid_argument naming the field and its value when one is out of range.
  void ValidateOrThrow() const;
};

/// Names every field of a LearningRateScheduleConfig for the config archives (io/config_archive.h).
template <typename Archive>
void Serialize(Archive& archive, LearningRateScheduleConfig& config);
/// Every field of `config` ("kind" as its name).
nlohmann::json ToJson(const LearningRateScheduleConfig& config);
/// Reads a schedule config. Throws std::invalid_argument naming `source` and the field.
LearningRateScheduleConfig LearningRateScheduleConfigFromJson(const nlohmann::json& json,
                                                              const std::string& source);

/// Evaluates a LearningRateScheduleConfig; stateless, so a resumed run continues exactly.
class LearningRateSchedule {
 public:
  /// Throws std::invalid_argument if `config` is invalid.
  explicit LearningRateSchedule(const LearningRateScheduleConfig& config);
  /// The learning rate for optimizer step `step` (>= 0; throws std::invalid_argument if not).
  double At(int64_t step) const;
  /// The configuration.
  const LearningRateScheduleConfig& config() const { return config_; }

 private:
  LearningRateScheduleConfig config_;
};

/// Sets the learning rate of every parameter group of `optimizer`. Throws
/// std::invalid_argument unless `learning_rate` is finite and >= 0.
void SetLearningRate(torch::optim::Optimizer& optimizer, double learning_rate);
/// The learning rate of the first parameter group. Throws std::invalid_argument if there is
/// none.
double GetLearningRate(const torch::optim::Optimizer& optimizer);

/// When to stop training because a validation value stopped improving.
struct EarlyStoppingConfig {
  /// Evaluations without improvement before stopping, >= 1. Default 10.
  int patience = 10;
  /// The least change that counts as an improvement, finite and >= 0 (same unit as the
  /// value). Default 0: any strict improvement.
  double min_delta = 0.0;
  /// Higher is better (an accuracy) instead of lower (a loss). Default false.
  bool maximize = false;

  /// Throws std::invalid_argument naming the field and its value when one is out of range.
  void ValidateOrThrow() const;
};

/// Names every field of a EarlyStoppingConfig for the config archives (io/config_archive.h).
template <typename Archive>
void Serialize(Archive& archive, EarlyStoppingConfig& config);
/// Every field of `config`.
nlohmann::json ToJson(const EarlyStoppingConfig& config);
/// Reads an early-stopping config. Throws std::invalid_argument naming `source` and the field.
EarlyStoppingConfig EarlyStoppingConfigFromJson(const nlohmann::json& json,
                                                const std::string& source);

/// Tracks the best validation value and says when to stop.
class EarlyStopping {
 public:
  /// Throws std::invalid_argument if `config` is invalid.
  explicit EarlyStopping(const EarlyStoppingConfig& config);

  /// Records the value of one evaluation at `step`; returns true when it is an improvement
  /// (better than the best by more than min_delta; the first finite value always is). A NaN
  /// or infinite value is never an improvement.
  bool Update(double value, int64_t step);
  /// True once `patience` evaluations in a row brought no improvement.
  bool ShouldStop() const { return evaluations_since_best_ >= config_.patience; }

  /// The best value so far (NaN before the first finite one).
  double best_value() const { return best_value_; }
  /// The step of the best value (-1 before the first finite one).
  int64_t best_step() const { return best_step_; }
  /// Evaluations since the best one.
  int evaluations_since_best() const { return evaluations_since_best_; }

  /// The state to store in a checkpoint's manifest so that a resumed run continues the count:
  /// {"best_value": v or null, "best_step": s, "evaluations_since_best": n}.
  nlohmann::json State() const;
  /// Restores a State(). Throws std::invalid_argument naming the field if it is malformed.
  void RestoreState(const nlohmann::json& state);

 private:
  EarlyStoppingConfig config_;
  double best_value_ = std::numeric_limits<double>::quiet_NaN();
  int64_t best_step_ = -1;
  int evaluations_since_best_ = 0;
};

/// A loss became NaN or infinite. The message names the loss, the step and the folder that
/// still holds the last good checkpoint.
class NonFiniteLossError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Throws NonFiniteLossError "loss became NaN at step 120; the last good checkpoint is kept in
/// "run/model"" (or "+inf", "-inf"; "...; no checkpoint has been written yet" when
/// `last_good_checkpoint` is empty) unless `loss` is finite.
void CheckLossFinite(double loss, int64_t step, const std::filesystem::path& last_good_checkpoint);
/// The same for several named losses, naming the first bad one in key order:
/// "loss "rotation" became NaN at step 120; ...".
void CheckLossesFinite(const std::map<std::string, double>& losses, int64_t step,
                       const std::filesystem::path& last_good_checkpoint);

}  // namespace graspose::learn
