// Many unfolding episodes in a row (thesis 4.2.6, Tables 4.3 and 4.4): each seed's episode
// written as it ends, so that a stopped run resumes where it stopped, with the table of outcome
// cases, the failure kinds and their causes summed over the episodes.
//
// Output layout in the run folder:
//   unfold_config.json       the episode config (every field)
//   episode_SEED.json        one per episode (unfold_episode.h ToJson, plus "cause")
//   episode_SEED.png         filmstrips: every episode of a run of at most 5, else the first
//                            success and the first episode of each failure kind to finish
//   unfold_summary.json      the summary below
//
// Causes of a failed episode, the first that applies (the issue's "where the failures come
// from"):
//   initial     the initial regrasp did not hold a corner (MakeInitialState);
//   classifier  in some step the perception typed a corner otherwise than the exact labels do
//               (the edge classifier's error);
//   typing      in some step the exact labels typed a corner otherwise than the simulator's
//               truth (corner typing's error, whatever the classifier did);
//   reach       a grasp, slide or unfold point beyond the free arm's reach;
//   grasp       a missed grasp or hem, or a slide that ended at the held corner;
//   unfold      right corners, reached and grasped, and still not spread: the planner's budget
//               or the cloth's physics (a fold that stayed folded).
// Episodes run on `workers` threads, one cloth world each; results do not depend on it.
#pragma once

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "graspose/cloth/unfold/unfold_episode.h"

namespace graspose::cloth {

/// Why a failed episode failed ("none" for a success); see the preamble.
const char* UnfoldCauseName(const UnfoldEpisode& episode);
/// All cause names, in the preamble's order ("initial" ... "unfold").
std::vector<std::string> UnfoldCauseNames();

struct UnfoldRunOptions {
  /// Episodes' seeds: first_seed, first_seed + 1, ... (attempts of them, in [1, 100000]).
  uint64_t first_seed = 1;
  int attempts = 1;
  /// Threads running episodes, in [1, 64].
  int workers = 1;
  /// Also write the first episode's frames as a video here (empty: none).
  std::string video;
  /// Print a line per episode on stderr.
  bool progress = true;

  /// Throws std::invalid_argument naming the field and value when one is out of range.
  void ValidateOrThrow() const;
};

/// Runs (or resumes) the episodes into `out` and returns unfold_summary.json's content:
/// cloth, perception, attempts, successes, cases {O_O, X_O, O_X, X_X} (corner classification
/// right in every step / the cloth spread), classified_steps, correctly_classified_steps,
/// typed_steps, correctly_typed_steps (unfold_episode.h's UnfoldEpisode), failures and
/// causes (counts by name), mean_wall_s and episodes [{seed, success, failure, cause}].
/// `classifier` is required for the classifier perception. Throws std::invalid_argument for a
/// bad config or options; an episode file that does not parse names itself.
nlohmann::json RunUnfoldEpisodes(const UnfoldConfig& config, UnfoldPerception perception,
                                 const EdgeClassifier* classifier, const std::filesystem::path& out,
                                 const UnfoldRunOptions& options);

/// The summary in a few lines of text (the command's output).
std::string UnfoldSummaryText(const nlohmann::json& summary);

}  // namespace graspose::cloth
