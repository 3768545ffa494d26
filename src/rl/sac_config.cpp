#include "graspose/rl/sac_config.h"

#include <cmath>

#include "graspose/core/error.h"
#include "graspose/core/random.h"
#include "graspose/io/config_archive.h"

namespace graspose::rl {

void SacConfig::ValidateOrThrow() const {
  GRASPOSE_CHECK_ARG(!hidden.empty() && hidden.size() <= 8,
                     "sac.hidden must list 1 to 8 layer widths, got " << hidden.size());
  for (size_t i = 0; i < hidden.size(); ++i) {
    GRASPOSE_CHECK_ARG(hidden[i] >= 1 && hidden[i] <= 4096,
                       "sac.hidden[" << i << "] must be in [1, 4096], got " << hidden[i]);
  }
  GRASPOSE_CHECK_ARG(learning_rate > 0.0 && learning_rate <= 1.0,
                     "sac.learning_rate must be in (0, 1], got " << learning_rate);
  GRASPOSE_CHECK_ARG(gamma >= 0.0 && gamma < 1.0, "sac.gamma must be in [0, 1), got " << gamma);
  GRASPOSE_CHECK_ARG(tau > 0.0 && tau <= 1.0, "sac.tau must be in (0, 1], got " << tau);
  GRASPOSE_CHECK_ARG(batch_size >= 1 && batch_size <= 65536,
                     "sac.batch_size must be in [1, 65536], got " << batch_size);
  GRASPOSE_CHECK_ARG(initial_temperature > 0.0 && std::isfinite(initial_temperature),
                     "sac.initial_temperature must be > 0, got " << initial_temperature);
  GRASPOSE_CHECK_ARG(
      target_entropy_per_dim >= -10.0 && target_entropy_per_dim <= 10.0,
      "sac.target_entropy_per_dim must be in [-10, 10], got " << target_entropy_per_dim);
  GRASPOSE_CHECK_ARG(log_std_min >= -30.0 && log_std_max <= 10.0 && log_std_min < log_std_max,
                     "sac.log_std_min (" << log_std_min << ") and log_std_max (" << log_std_max
                                         << ") must satisfy -30 <= min < max <= 10");
}

template <typename Archive>
void Serialize(Archive& a, SacConfig& c) {
  a.Field("hidden", c.hidden);
  a.Field("learning_rate", c.learning_rate);
  a.Field("gamma", c.gamma);
  a.Field("tau", c.tau);
  a.Field("batch_size", c.batch_size);
  a.Field("auto_temperature", c.auto_temperature);
  a.Field("initial_temperature", c.initial_temperature);
  a.Field("target_entropy_per_dim", c.target_entropy_per_dim);
  a.Field("log_std_min", c.log_std_min);
  a.Field("log_std_max", c.log_std_max);
}
GRASPOSE_INSTANTIATE_SERIALIZE(SacConfig);

nlohmann::json ToJson(const SacConfig& config) { return io::WriteConfig(config); }

SacConfig SacConfigFromJson(const nlohmann::json& json, const std::string& source) {
  return io::ReadConfig<SacConfig>(json, source);
}

void SacTrainingConfig::ValidateOrThrow() const {
  sac.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(total_steps >= 1, "total_steps must be >= 1, got " << total_steps);
  GRASPOSE_CHECK_ARG(learning_starts >= 0, "learning_starts must be >= 0, got " << learning_starts);
  GRASPOSE_CHECK_ARG(gradient_steps >= 1 && gradient_steps <= 64,
                     "gradient_steps must be in [1, 64], got " << gradient_steps);
  GRASPOSE_CHECK_ARG(buffer_size >= 1, "buffer_size must be >= 1, got " << buffer_size);
  GRASPOSE_CHECK_ARG(eval_every >= 1, "eval_every must be >= 1, got " << eval_every);
  GRASPOSE_CHECK_ARG(eval_episodes >= 1 && eval_episodes <= 10000,
                     "eval_episodes must be in [1, 10000], got " << eval_episodes);
  GRASPOSE_CHECK_ARG(checkpoint_every >= 1,
                     "checkpoint_every must be >= 1, got " << checkpoint_every);
  GRASPOSE_CHECK_ARG(seed < (uint64_t{1} << 63), "seed must be below 2^63, got " << seed);
}

template <typename Archive>
void Serialize(Archive& a, SacTrainingConfig& c) {
  a.Object("sac", c.sac);
  a.Field("total_steps", c.total_steps);
  a.Field("learning_starts", c.learning_starts);
  a.Field("gradient_steps", c.gradient_steps);
  a.Field("buffer_size", c.buffer_size);
  a.Field("eval_every", c.eval_every);
  a.Field("eval_episodes", c.eval_episodes);
  a.Field("checkpoint_every", c.checkpoint_every);
  a.Field("seed", c.seed);
}
GRASPOSE_INSTANTIATE_SERIALIZE(SacTrainingConfig);

nlohmann::json ToJson(const SacTrainingConfig& config) { return io::WriteConfig(config); }

SacTrainingConfig SacTrainingConfigFromJson(const nlohmann::json& json, const std::string& source) {
  return io::ReadConfig<SacTrainingConfig>(json, source);
}

uint64_t TrainingEpisodeSeed(uint64_t seed, int64_t episode) {
  return core::MixSeed(core::MixSeed(seed) ^ (2 * static_cast<uint64_t>(episode)));
}

uint64_t EvaluationEpisodeSeed(uint64_t seed, int64_t episode) {
  return core::MixSeed(core::MixSeed(seed) ^ (2 * static_cast<uint64_t>(episode) + 1));
}

}  // namespace graspose::rl
