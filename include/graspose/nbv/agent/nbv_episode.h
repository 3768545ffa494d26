// Next-best-view episodes of every policy, and the evaluation of thesis Table 5.1 and Fig. 5.7.
//
// The policies (thesis 5.2.2, baselines.h):
//  - random: one random viewpoint round the objects' centre, facing it (redrawn when the arm
//    cannot reach it, at most random_attempts times);
//  - top_down: one view straight above the objects' centre;
//  - orbit: orbit_views views round the centre at 45 deg elevation, in turn;
//  - learned: the SAC policy, deterministic (tanh of its mean), for the world's horizon.
// The baselines put the camera at their views directly (NbvEnv::PlaceCamera: IK, no path); a
// view the arm cannot reach, or reaches only through something, is skipped and counted.
// Score (Table 5.1): the rotation error of the mean of the last five estimates of the policy's
// own views (the start view counts only when a baseline placed none). The single-view figure
// of Fig. 5.7 is the start view's error: the camera where every episode begins.
#pragma once

#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "graspose/core/statistics.h"
#include "graspose/nbv/agent/nbv_env.h"
#include "graspose/nbv/policy/baselines.h"
#include "graspose/rl/sac.h"

namespace graspose::nbv {

enum class ViewPolicy { kRandom, kTopDown, kOrbit, kLearned };

/// "random", "top_down", "orbit", "learned".
std::string ToString(ViewPolicy policy);
/// The policy named `name`; throws std::invalid_argument naming it and the choices.
ViewPolicy ParseViewPolicy(const std::string& name);

/// The baselines' settings.
struct BaselineConfig {
  RandomViewRanges random;
  /// Random viewpoints tried before the random baseline gives up, in [1, 1000]. Default 20.
  int random_attempts = 20;
  /// Top-down height above the centre (m), in (0, 1]. Default 0.35.
  double top_down_height_m = 0.35;
  /// Orbit: views, in [1, 64] (default 6), distance (m, (0, 1], default 0.3), elevation (deg,
  /// (0, 90], default 45).
  int orbit_views = 6;
  double orbit_distance_m = 0.3;
  double orbit_elevation_deg = 45.0;
  /// Estimates averaged for the score, in [1, 1000]. Default 5 (Table 5.1).
  int last_estimates = 5;

  /// Throws std::invalid_argument naming the field and its value when one is out of range.
  void ValidateOrThrow() const;
};

template <typename Archive>
void Serialize(Archive& archive, BaselineConfig& config);

/// One episode's outcome.
struct NbvEpisodeResult {
  ViewPolicy policy = ViewPolicy::kLearned;
  uint64_t seed = 0;
  int occluders = 0;
  /// Table 5.1's score (rad), and the start view's error (rad).
  double score_rad = 0.0;
  double start_view_rad = 0.0;
  /// Views made after the start view; baseline views not placed; refused moves.
  int views = 0;
  int unplaced = 0;
  int collisions = 0;
  /// The last view's visible fractions of the cube's surface and of its red face.
  double final_visible_fraction = 0.0;
  double final_red_fraction = 0.0;
  /// The sum of the rewards (the learned policy; 0 for baselines).
  double episode_return = 0.0;
};

nlohmann::json ToJson(const NbvEpisodeResult& result);
/// Reads what ToJson wrote (angles in degrees); throws naming `source` and the field.
NbvEpisodeResult NbvEpisodeResultFromJson(const nlohmann::json& json, const std::string& source);

/// Called after each view of an episode (filmstrips, videos).
using NbvViewCallback = std::function<void(NbvEnv& env)>;

/// Plays one episode of `policy` on `env` for scenario seed `seed`. `agent` is required for
/// kLearned (std::invalid_argument otherwise). The random baseline's draws come from `seed`.
NbvEpisodeResult RunNbvEpisode(NbvEnv& env, ViewPolicy policy, uint64_t seed,
                               const rl::SacAgent* agent, const BaselineConfig& baselines,
                               const NbvViewCallback& on_view = {});

/// The held-out scenario seeds of Table 5.1 and Fig. 5.7: episode i of a table seeded `seed`.
/// Disjoint in practice from training (rl::TrainingEpisodeSeed) and evaluation seeds (another
/// tag through core::MixSeed). In [0, 2^63), as seeds in JSON files are.
uint64_t HeldOutEpisodeSeed(uint64_t seed, int64_t episode);

/// A row of Table 5.1: one policy over one scenario's episodes.
struct NbvPolicyScore {
  ViewPolicy policy = ViewPolicy::kLearned;
  int occluders = 0;
  int episodes = 0;
  /// The mean score (rad) with its 95% bootstrap interval, and the median.
  core::MeanInterval score;
  double median_rad = 0.0;
  /// Episodes whose score is under 30 deg.
  double under_30deg = 0.0;
  /// Means per episode: views, unplaced views, collisions, final red fraction.
  double views = 0.0;
  double unplaced = 0.0;
  double collisions = 0.0;
  double final_red_fraction = 0.0;
};

nlohmann::json ToJson(const NbvPolicyScore& score);

/// Scores episodes of one policy and scenario (all of `results`).
NbvPolicyScore ScoreEpisodes(const std::vector<NbvEpisodeResult>& results);

}  // namespace graspose::nbv
