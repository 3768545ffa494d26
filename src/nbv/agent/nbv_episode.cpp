#include "graspose/nbv/agent/nbv_episode.h"

#include <algorithm>
#include <cmath>

#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/core/math.h"
#include "graspose/core/random.h"
#include "graspose/io/config_archive.h"
#include "graspose/io/json_config.h"

namespace graspose::nbv {
namespace {

constexpr uint64_t kHeldOutTag = 0x4E42565445535400ULL;   // "NBVTEST"
constexpr uint64_t kRandomViewTag = 0x52414E44564945ULL;  // "RANDVIE"

}  // namespace

std::string ToString(ViewPolicy policy) {
  switch (policy) {
    case ViewPolicy::kRandom:
      return "random";
    case ViewPolicy::kTopDown:
      return "top_down";
    case ViewPolicy::kOrbit:
      return "orbit";
    case ViewPolicy::kLearned:
      return "learned";
  }
  return "unknown";
}

ViewPolicy ParseViewPolicy(const std::string& name) {
  for (const ViewPolicy policy :
       {ViewPolicy::kRandom, ViewPolicy::kTopDown, ViewPolicy::kOrbit, ViewPolicy::kLearned}) {
    if (ToString(policy) == name) return policy;
  }
  GRASPOSE_THROW_ARG("unknown view policy " << core::Quote(name)
                                            << " (expected random, top_down, orbit, learned)");
}

void BaselineConfig::ValidateOrThrow() const {
  random.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(random_attempts >= 1 && random_attempts <= 1000,
                     "baselines random_attempts must be in [1, 1000], got " << random_attempts);
  GRASPOSE_CHECK_ARG(top_down_height_m > 0.0 && top_down_height_m <= 1.0,
                     "baselines top_down_height_m must be in (0, 1], got " << top_down_height_m);
  GRASPOSE_CHECK_ARG(orbit_views >= 1 && orbit_views <= 64,
                     "baselines orbit_views must be in [1, 64], got " << orbit_views);
  GRASPOSE_CHECK_ARG(orbit_distance_m > 0.0 && orbit_distance_m <= 1.0,
                     "baselines orbit_distance_m must be in (0, 1], got " << orbit_distance_m);
  GRASPOSE_CHECK_ARG(
      orbit_elevation_deg > 0.0 && orbit_elevation_deg <= 90.0,
      "baselines orbit_elevation_deg must be in (0, 90], got " << orbit_elevation_deg);
  GRASPOSE_CHECK_ARG(last_estimates >= 1 && last_estimates <= 1000,
                     "baselines last_estimates must be in [1, 1000], got " << last_estimates);
}

template <typename Archive>
void Serialize(Archive& a, BaselineConfig& c) {
  a.Object("random", c.random);
  a.Field("random_attempts", c.random_attempts);
  a.Field("top_down_height_m", c.top_down_height_m);
  a.Field("orbit_views", c.orbit_views);
  a.Field("orbit_distance_m", c.orbit_distance_m);
  a.Field("orbit_elevation_deg", c.orbit_elevation_deg);
  a.Field("last_estimates", c.last_estimates);
}
GRASPOSE_INSTANTIATE_SERIALIZE(BaselineConfig);

nlohmann::json ToJson(const NbvEpisodeResult& result) {
  return {{"policy", ToString(result.policy)},
          {"seed", result.seed},
          {"occluders", result.occluders},
          {"score_deg", core::Degrees(result.score_rad)},
          {"start_view_deg", core::Degrees(result.start_view_rad)},
          {"views", result.views},
          {"unplaced", result.unplaced},
          {"collisions", result.collisions},
          {"final_visible_fraction", result.final_visible_fraction},
          {"final_red_fraction", result.final_red_fraction},
          {"return", result.episode_return}};
}

NbvEpisodeResult NbvEpisodeResultFromJson(const nlohmann::json& json, const std::string& source) {
  io::JsonFields fields(json, source);
  NbvEpisodeResult result;
  result.policy = ParseViewPolicy(fields.Required<std::string>("policy"));
  result.seed = fields.Required<uint64_t>("seed");
  result.occluders = fields.Required<int>("occluders");
  result.score_rad = core::Radians(fields.Required<double>("score_deg"));
  result.start_view_rad = core::Radians(fields.Required<double>("start_view_deg"));
  result.views = fields.Required<int>("views");
  result.unplaced = fields.Required<int>("unplaced");
  result.collisions = fields.Required<int>("collisions");
  result.final_visible_fraction = fields.Required<double>("final_visible_fraction");
  result.final_red_fraction = fields.Required<double>("final_red_fraction");
  result.episode_return = fields.Required<double>("return");
  return result;
}

NbvEpisodeResult RunNbvEpisode(NbvEnv& env, ViewPolicy policy, uint64_t seed,
                               const rl::SacAgent* agent, const BaselineConfig& baselines,
                               const NbvViewCallback& on_view) {
  baselines.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(policy != ViewPolicy::kLearned || agent != nullptr,
                     "RunNbvEpisode: the learned policy needs a trained agent");
  NbvEpisodeResult result;
  result.policy = policy;
  result.seed = seed;
  result.occluders = env.config().world.occluders;
  std::vector<float> observation = env.Reset(seed);
  if (on_view) on_view(env);
  const NbvScenario& scenario = env.world().scenario();
  const auto place = [&](const geometry::RigidTransform& X_WT) {
    const ArmWorld::Placement placement = env.PlaceCamera(X_WT);
    if (placement == ArmWorld::Placement::kPlaced) {
      if (on_view) on_view(env);
      return true;
    }
    ++result.unplaced;
    return false;
  };
  switch (policy) {
    case ViewPolicy::kRandom: {
      core::Rng rng(core::MixSeed(seed ^ kRandomViewTag));
      for (int attempt = 0; attempt < baselines.random_attempts; ++attempt) {
        if (place(RandomView(scenario, rng, baselines.random))) break;
      }
      break;
    }
    case ViewPolicy::kTopDown:
      place(TopDownView(scenario, baselines.top_down_height_m));
      break;
    case ViewPolicy::kOrbit:
      for (const geometry::RigidTransform& X_WT :
           OrbitViews(scenario, baselines.orbit_views, baselines.orbit_distance_m,
                      baselines.orbit_elevation_deg)) {
        place(X_WT);
      }
      break;
    case ViewPolicy::kLearned: {
      core::Rng unused(0);
      while (true) {
        const rl::StepResult step =
            env.Step(agent->Act(observation, /*deterministic=*/true, unused));
        result.episode_return += step.reward;
        observation = step.observation;
        if (on_view) on_view(env);
        if (step.terminated || step.truncated) break;
      }
      break;
    }
  }
  const std::vector<NbvViewRecord>& views = env.views();
  result.views = static_cast<int>(views.size()) - 1;
  for (const NbvViewRecord& view : views) result.collisions += view.collided ? 1 : 0;
  result.start_view_rad = views.front().error_rad;
  result.score_rad = env.LastEstimatesScore(baselines.last_estimates, /*first=*/1);
  result.final_visible_fraction = views.back().visibility.fraction;
  result.final_red_fraction = views.back().visibility.red_fraction;
  return result;
}

uint64_t HeldOutEpisodeSeed(uint64_t seed, int64_t episode) {
  return core::MixSeed(core::MixSeed(seed ^ kHeldOutTag) + static_cast<uint64_t>(episode)) >> 1;
}

nlohmann::json ToJson(const NbvPolicyScore& score) {
  return {{"policy", ToString(score.policy)},
          {"occluders", score.occluders},
          {"episodes", score.episodes},
          {"mean_rad", score.score.mean},
          {"ci95_low_rad", score.score.low},
          {"ci95_high_rad", score.score.high},
          {"median_rad", score.median_rad},
          {"under_30deg", score.under_30deg},
          {"views", score.views},
          {"unplaced", score.unplaced},
          {"collisions", score.collisions},
          {"final_red_fraction", score.final_red_fraction}};
}

NbvPolicyScore ScoreEpisodes(const std::vector<NbvEpisodeResult>& results) {
  GRASPOSE_CHECK_ARG(!results.empty(), "ScoreEpisodes: no episode");
  NbvPolicyScore score;
  score.policy = results.front().policy;
  score.occluders = results.front().occluders;
  score.episodes = static_cast<int>(results.size());
  std::vector<double> scores;
  for (const NbvEpisodeResult& result : results) {
    scores.push_back(result.score_rad);
    score.under_30deg += result.score_rad < core::Radians(30.0) ? 1.0 : 0.0;
    score.views += result.views;
    score.unplaced += result.unplaced;
    score.collisions += result.collisions;
    score.final_red_fraction += result.final_red_fraction;
  }
  const double n = static_cast<double>(results.size());
  score.under_30deg /= n;
  score.views /= n;
  score.unplaced /= n;
  score.collisions /= n;
  score.final_red_fraction /= n;
  score.score = core::BootstrapMeanInterval(scores);
  score.median_rad = core::ComputeErrorStats(scores).median;
  return score;
}

}  // namespace graspose::nbv
