// Unfolding a hanging cloth in closed loop (thesis 4.2.5, Fig. 4.12): the robot holds the
// cloth by a corner, types its lateral corners from the classified depth edges and acts with
// the free gripper until it holds two consecutive corners and the cloth spreads.
//
// Actions (all in the cloth world, cloth_world.h):
//  - Grasp: the free gripper goes to the 3D point of a pixel (the sensor's depth there, else
//    the median of the band within 3 px) and pinches the nearest particle within
//    `grasp_radius_m`; a point beyond the free arm's reach is not tried. A pinch on the hem
//    within `corner_seek_particles` of a corner slides to its tip.
//  - Rotate: the holder turns the cloth by `rotate_deg` about the vertical.
//  - Shake: the holder moves down and up `shake_cycles` times by `shake_amplitude_m`.
//  - Follow-Edge (Fig. 4.14): the free gripper pinches the hem at the start A of the traced
//    hem and slides along it in the direction of the trace's end B until the hem turns (a
//    corner). The simulated pinch slides by passing from one border particle to the next,
//    pulling `slide_pull_m` outward at each to keep the hem taut.
//  - Unfold: the free gripper moves level with the holder, away from it on its side, until the
//    hem between the two grasps is taut (`taut_fraction` of its rest length: the simulator
//    stands in for the force a real arm would feel).
// After Unfold the robot looks again: when the cloth's silhouette fills at least
// `looks_spread_fill` of its smallest enclosing rectangle it stops. Otherwise (with
// `recover_after_unfold`) it shakes with both arms and looks again, then slides the free pinch
// outward along the hem to the corner and unfolds again; failing that it lets go with the free
// gripper, shakes, and starts again (at most `max_unfold_attempts` Unfolds in all).
//
// Every episode ends: after `max_actions` actions, `max_rotations` rotations or `max_shakes`
// shakes without a corner, or when the robot believes the cloth spread. Success is judged by
// the simulator (cloth_state.h), never by the robot's own check.
//
// Perception, three ways (the baselines):
//  - classifier: the trained edge classifier (the method);
//  - exact: the simulator's exact hem labels on the same edges (an upper bound for the method);
//  - extreme: no edge classes: always grasp the lateral extreme point farther from the holder
//    and unfold (what the classifier buys).
// Deterministic for a seed: the initial state (MakeInitialState), the sensor noise per step.
#pragma once

#include <array>
#include <cstdint>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>
#include <vector>

#include "graspose/cloth/corners/corner_types.h"
#include "graspose/cloth/dataset/cloth_dataset.h"
#include "graspose/cloth/detect/edge_classifier.h"
#include "graspose/cloth/unfold/cloth_state.h"
#include "graspose/cloth/world/cloth_world.h"

namespace graspose::cloth {

enum class UnfoldAction { kGrasp, kRotate, kShake, kFollowEdge, kUnfold };
inline constexpr int kUnfoldActionCount = 5;
/// "grasp", "rotate", "shake", "follow_edge", "unfold".
const char* UnfoldActionName(UnfoldAction action);

/// The planner's choice from the two typed lateral corners (Fig. 4.12).
struct PlannedAction {
  UnfoldAction action = UnfoldAction::kShake;
  /// The side acted on (Grasp, Follow-Edge), the pixel to grasp and the hem to follow.
  Side side = Side::kLeft;
  cv::Point grasp_pixel;
  std::vector<cv::Point> hem_path;
};

/// Fig. 4.12: a real corner -> Grasp it; folded forward with its corner visible -> Grasp the
/// corner; folded forward, hidden, or the hem -> Follow-Edge; folded backward -> Rotate;
/// neither side typed -> Shake. Where both sides qualify, the earlier rule wins, then the left
/// side.
PlannedAction PlanUnfoldAction(const std::array<LateralCorner, 2>& corners);

enum class UnfoldPerception { kClassifier, kExactLabels, kLateralExtreme };
/// "classifier", "exact", "extreme"; parsed back by ParseUnfoldPerception (throws
/// std::invalid_argument listing the names).
const char* UnfoldPerceptionName(UnfoldPerception perception);
UnfoldPerception ParseUnfoldPerception(const std::string& name);

struct UnfoldConfig {
  /// The world (its cloth is the one unfolded), the sensor, the edges (the classifier's model
  /// brings its own) and the labels of the exact baseline.
  ClothWorldConfig world;
  DepthSensorConfig sensor;
  DepthEdgeConfig edges;
  HemColourConfig hem;
  ExactHemConfig exact;
  CornerTypingConfig corners;
  ClothStateConfig state;
  EdgeClassifyOptions classify;
  /// Most actions of an episode, in [1, 200], and most Rotate and Shake actions without a
  /// corner found, each in [0, 50].
  int max_actions = 12;
  int max_rotations = 3;
  int max_shakes = 3;
  /// Most Unfold actions (each after a Grasp or Follow-Edge), in [1, 20].
  int max_unfold_attempts = 3;
  /// Simulated seconds to settle: the initial state's two hangs, and after each action, each
  /// in [0, 10].
  double initial_settle_s = 2.5;
  double action_settle_s = 1.5;
  /// Rotate's turn (deg), in (0, 360]. Default 180: a corner folded backward comes to the front.
  double rotate_deg = 180.0;
  /// Shake: cycles in [1, 10] and amplitude (m) in (0, 0.3].
  int shake_cycles = 3;
  double shake_amplitude_m = 0.08;
  /// Grasp: the farthest particle a pinch closes on from the aimed point (m), in (0, 0.1].
  double grasp_radius_m = 0.03;
  /// The free arm: its shoulder relative to the holding point (W, m) and its reach (m), in
  /// (0, 3]. Default: a shoulder 0.45 m towards the camera and 0.1 m above the holding point,
  /// reaching 1.0 m (Baxter's arm reaches 1.04 m).
  std::array<double, 3> free_shoulder_m = {0.0, -0.45, 0.1};
  double free_reach_m = 1.0;
  /// Follow-Edge: pull outward per particle (m), in [0, 0.05], and the longest slide as a
  /// multiple of the cloth's longer side, in (0, 3].
  double slide_pull_m = 0.01;
  double max_slide_sides = 1.2;
  /// Unfold: how taut the hem between the grasps is pulled, in (0, 1].
  double taut_fraction = 0.98;
  /// The robot's own check after Unfold: silhouette area over its smallest enclosing
  /// rectangle's, in (0, 1].
  double looks_spread_fill = 0.75;
  /// Grasp: a pinch that closes on the hem within this many particles of a corner slides to
  /// the corner's tip (a real gripper closing on a corner takes its tip), in [0, 10]; 0: never.
  /// Default 3 (9 cm on the built-in cloths).
  int corner_seek_particles = 3;
  /// After an Unfold that does not look spread: shake with both arms, then slide the free
  /// pinch outward along the hem to the corner and unfold again (each within the budgets).
  bool recover_after_unfold = true;
  /// Keep each step's overlay for the filmstrip (costs memory, ~0.6 MB a step).
  bool keep_frames = true;

  /// Throws std::invalid_argument naming the field and value when one is out of range, or
  /// when the holding point is beyond the free arm's reach ("an unreachable gripper pose").
  void ValidateOrThrow() const;
};

/// Names every field for the config archives (io/config_archive.h).
template <typename Archive>
void Serialize(Archive& archive, UnfoldConfig& config);

/// Why an episode failed (or kNone).
enum class UnfoldFailure {
  kNone,
  /// The initial regrasp did not hold a corner (thesis 4.2.1's observation failed).
  kInitialNotCorner,
  /// No corner found: the rotation or shake budget ran out.
  kNoCornerFound,
  /// The robot's check said spread, the simulator says not (a wrong corner held, or folded).
  kFalseSpread,
  /// Unfolded max_unfold_attempts times without the cloth looking spread.
  kNotSpread,
  /// The action budget ran out.
  kStepLimit,
  /// The cloth left the view (no edges in the band).
  kLostCloth,
};
inline constexpr int kUnfoldFailureCount = 7;
/// "none", "initial_not_corner", "no_corner_found", "false_spread", "not_spread", "step_limit",
/// "lost_cloth".
const char* UnfoldFailureName(UnfoldFailure failure);

/// Things that went wrong on the way (counted per episode; an episode may recover).
struct UnfoldEvents {
  int unreachable = 0;    ///< grasp or slide points beyond the free arm's reach
  int missed_grasps = 0;  ///< no particle within grasp_radius_m of the aimed point
  int missed_hems = 0;    ///< Follow-Edge found no hem particle to pinch
  int slid_to_held = 0;   ///< Follow-Edge ended at the held corner
  int not_spread = 0;     ///< an Unfold that did not look spread
};

/// One step: what the robot saw and did.
struct UnfoldStep {
  UnfoldAction action = UnfoldAction::kShake;
  Side side = Side::kLeft;
  /// The corner types the perception gave, those typed from the exact labels, and the truth.
  std::array<CornerType, 2> perceived{CornerType::kUnknown, CornerType::kUnknown};
  std::array<CornerType, 2> exact{CornerType::kUnknown, CornerType::kUnknown};
  std::array<CornerType, 2> truth{CornerType::kUnknown, CornerType::kUnknown};
  /// The particle the free gripper holds after the action (-1 when none), and a short note.
  int free_particle = -1;
  std::string note;
  /// Follow-Edge: the border particles the pinch passed, in order (the first pinched, the last
  /// where it stopped); empty for other actions.
  std::vector<int> slide_path;
};

struct UnfoldEpisode {
  uint64_t seed = 0;
  UnfoldPerception perception = UnfoldPerception::kClassifier;
  std::string cloth;
  bool success = false;
  UnfoldFailure failure = UnfoldFailure::kNone;
  std::vector<UnfoldStep> steps;
  UnfoldEvents events;
  SpreadState final_state;
  int unfold_attempts = 0;
  /// Corner classification (the thesis's Table 4.3-4.4 column, "the success ratio in edge
  /// classification" at the corners): steps whose two lateral corners the perception typed as
  /// the same typing does on the exact labels, and whether all were. Only the classifier
  /// perception has such steps (exact agrees with itself; extreme types nothing).
  int classified_steps = 0;
  int correctly_classified_steps = 0;
  bool classification_correct() const { return correctly_classified_steps == classified_steps; }
  /// Corner typing against the simulator's truth (cloth_state.h), from the exact labels, so
  /// that it measures the typing alone: steps with a known truth, and those whose two corners
  /// the exact labels typed as the truth. Not counted for the extreme baseline.
  int typed_steps = 0;
  int correctly_typed_steps = 0;
  /// Simulated and wall-clock seconds.
  double simulated_s = 0.0;
  double wall_s = 0.0;
  /// The overlays of each look (when keep_frames), for the filmstrip.
  std::vector<cv::Mat> frames;
};
nlohmann::json ToJson(const UnfoldEpisode& episode);

/// Runs one episode for `seed`. `classifier` is needed for UnfoldPerception::kClassifier and
/// ignored otherwise (throws std::invalid_argument when missing).
UnfoldEpisode RunUnfoldEpisode(const UnfoldConfig& config, UnfoldPerception perception,
                               const EdgeClassifier* classifier, uint64_t seed);

/// The episode's frames side by side (at most `columns` a row, each scaled to `tile_width_px`)
/// under a title line: CV_8UC3. Throws std::invalid_argument when it has no frames.
cv::Mat UnfoldFilmstrip(const UnfoldEpisode& episode, int columns = 6, int tile_width_px = 256);

/// A depth image (CV_32FC1 m or CV_16UC1 mm) in grey (near bright) with the label image's
/// edges on it (1 fold red, 2 physical green): CV_8UC3.
cv::Mat DrawLabelOverlay(const cv::Mat& depth, const cv::Mat& labels, const cv::Mat& band);

}  // namespace graspose::cloth
