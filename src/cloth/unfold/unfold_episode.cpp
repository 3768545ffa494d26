#include "graspose/cloth/unfold/unfold_episode.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "graspose/core/error.h"
#include "graspose/core/math.h"
#include "graspose/core/random.h"
#include "graspose/io/config_archive.h"
#include "graspose/io/filmstrip.h"

namespace graspose::cloth {

// The rooms' configs this one stores (only the unfolding's config archives name them).
template <typename Archive>
void Serialize(Archive& a, CornerTypingConfig& c) {
  a.Field("inner_radius_px", c.inner_radius_px);
  a.Field("outer_radius_px", c.outer_radius_px);
  a.Field("min_edge_px", c.min_edge_px);
  a.Field("outline_px", c.outline_px);
  a.Field("physical_fraction", c.physical_fraction);
  a.Field("max_corner_angle_deg", c.max_corner_angle_deg);
  a.Field("trace_px", c.trace_px);
  a.Field("corner_turn_deg", c.corner_turn_deg);
  a.Field("turn_span_px", c.turn_span_px);
}
template <typename Archive>
void Serialize(Archive& a, ClothStateConfig& c) {
  a.Field("corner_radius_particles", c.corner_radius_particles);
  a.Field("visible_tolerance_m", c.visible_tolerance_m);
  a.Field("min_area_ratio", c.min_area_ratio);
}
template <typename Archive>
void Serialize(Archive& a, EdgeClassifyOptions& c) {
  a.Field("beta", c.beta);
  a.Field("max_local_patches", c.max_local_patches);
  a.Field("batch_size", c.batch_size);
}

namespace {

using nlohmann::json;
constexpr uint64_t kSensorStream = 0x756e666f6c64;

void CheckRange(bool ok, const char* field, double value, const char* range) {
  GRASPOSE_CHECK_ARG(ok, "UnfoldConfig: " << field << " (" << value << ") must be in " << range);
}

Eigen::Vector3d Vec(const std::array<double, 3>& a) { return {a[0], a[1], a[2]}; }

geometry::RigidTransform At(const Eigen::Vector3d& p, const Eigen::Matrix3d& R) {
  return geometry::RigidTransform(R, p);
}

// What one look gives the planner.
struct Look {
  ClothObservation observation;
  cv::Mat band;     // the perception's band (CV_8UC1)
  cv::Mat labels;   // the perception's labels (0/1/2), empty for the extreme baseline
  cv::Mat depth_m;  // the sensor's reading in metres
  std::array<LateralCorner, 2> perceived;
  std::array<LateralCorner, 2> exact;
  std::array<TrueCorner, 2> truth;
  bool ok = false;
};

class Episode {
 public:
  Episode(const UnfoldConfig& config, UnfoldPerception perception, const EdgeClassifier* classifier,
          uint64_t seed)
      : config_(config),
        perception_(perception),
        classifier_(classifier),
        seed_(seed),
        world_(config.world) {
    hold_ = Vec(config.world.hold_position_m);
    shoulder_ = hold_ + Vec(config.free_shoulder_m);
    park_ = hold_ + Eigen::Vector3d(0.5, -0.4, 0.2);
  }

  UnfoldEpisode Run() {
    const auto start = std::chrono::steady_clock::now();
    result_.seed = seed_;
    result_.perception = perception_;
    result_.cloth = config_.world.cloth.name;
    const InitialState initial = MakeInitialState(world_, seed_, config_.initial_settle_s);
    world_.MoveGripper(Gripper::kFree, At(park_, Eigen::Matrix3d::Identity()));
    world_.Settle(config_.action_settle_s);
    if (!initial.near_corner) {
      Finish(UnfoldFailure::kInitialNotCorner, start);
      return std::move(result_);
    }
    int rotations = 0, shakes = 0;
    bool done = false;  // the robot believes the cloth spread
    while (static_cast<int>(result_.steps.size()) < config_.max_actions) {
      Look look = Observe();
      if (!look.ok) {
        Finish(UnfoldFailure::kLostCloth, start);
        return std::move(result_);
      }
      PlannedAction plan = perception_ == UnfoldPerception::kLateralExtreme
                               ? ExtremePlan(look)
                               : PlanUnfoldAction(look.perceived);
      UnfoldStep step;
      step.action = plan.action;
      step.side = plan.side;
      for (int s = 0; s < 2; ++s) {
        step.perceived[s] = look.perceived[s].type;
        step.exact[s] = look.exact[s].type;
        step.truth[s] = look.truth[s].type;
      }
      const bool known =
          look.truth[0].type != CornerType::kUnknown || look.truth[1].type != CornerType::kUnknown;
      if (perception_ != UnfoldPerception::kLateralExtreme && known) {
        ++result_.typed_steps;
        result_.correctly_typed_steps +=
            step.exact[0] == step.truth[0] && step.exact[1] == step.truth[1];
      }
      if (perception_ == UnfoldPerception::kClassifier) {
        ++result_.classified_steps;
        result_.correctly_classified_steps +=
            step.perceived[0] == step.exact[0] && step.perceived[1] == step.exact[1];
      }
      if (config_.keep_frames) result_.frames.push_back(DrawLook(look, plan));

      switch (plan.action) {
        case UnfoldAction::kRotate:
          if (++rotations > config_.max_rotations) {
            result_.steps.push_back(step);
            Finish(UnfoldFailure::kNoCornerFound, start);
            return std::move(result_);
          }
          Rotate();
          break;
        case UnfoldAction::kShake:
          if (++shakes > config_.max_shakes) {
            result_.steps.push_back(step);
            Finish(UnfoldFailure::kNoCornerFound, start);
            return std::move(result_);
          }
          Shake();
          break;
        case UnfoldAction::kGrasp:
        case UnfoldAction::kFollowEdge: {
          const bool held = plan.action == UnfoldAction::kGrasp
                                ? GraspAt(look, plan.grasp_pixel, plan.side, &step.note)
                                : FollowEdge(look, plan, &step.note, &step.slide_path);
          if (!held) {
            ParkFree();
            // A point the arm cannot reach: turn the cloth so the corner comes elsewhere.
            if (step.note == "unreachable") {
              ++rotations;
              Rotate();
            } else {
              ++shakes;
              Shake();
            }
            break;
          }
          step.free_particle = world_.Held(Gripper::kFree).value_or(-1);
          result_.steps.push_back(step);
          // Unfold is its own step.
          if (!UnfoldStepRecorded(plan.side)) {
            ParkFree();
            Shake();
            continue;
          }
          bool looks_spread = LooksSpread();
          if (config_.keep_frames)
            result_.frames.push_back(DrawAfterUnfold(looks_spread, "unfolded"));
          if (!looks_spread && config_.recover_after_unfold) looks_spread = Recover(plan.side);
          if (looks_spread) {
            done = true;  // the robot believes it is done: the loop ends below
            break;
          }
          ++result_.events.not_spread;
          if (result_.unfold_attempts >= config_.max_unfold_attempts) {
            Finish(UnfoldFailure::kNotSpread, start);
            return std::move(result_);
          }
          ParkFree();
          Shake();
          continue;
        }
        case UnfoldAction::kUnfold:
          break;
      }
      if (done) break;
      result_.steps.push_back(step);
    }
    // Spread is success however the loop ended; otherwise the robot either stopped believing
    // it spread, or ran out of actions.
    Finish(UnfoldFailure::kNone, start);
    if (!result_.success)
      result_.failure = done ? UnfoldFailure::kFalseSpread : UnfoldFailure::kStepLimit;
    return std::move(result_);
  }

 private:
  void Finish(UnfoldFailure failure, std::chrono::steady_clock::time_point start) {
    result_.final_state = EvaluateSpread(world_, config_.state);
    result_.success = failure == UnfoldFailure::kNone && result_.final_state.spread;
    result_.failure = failure;
    result_.simulated_s = world_.time_s();
    result_.wall_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }

  Look Observe() {
    Look look;
    const uint64_t sensor_seed = core::Rng(seed_).Fork(kSensorStream).Fork(++looks_).engine()();
    look.observation = ObserveCloth(world_, config_.sensor, config_.edges, config_.hem,
                                    config_.exact, sensor_seed);
    if (!look.observation.edges) return look;
    look.depth_m = DepthInMetres(look.observation.depth_mm);
    const DepthEdges& edges = *look.observation.edges;
    look.band = edges.band;
    look.truth = TrueLateralCorners(world_, look.observation.frame, config_.state);
    look.exact = TypeLateralCorners(edges.band, look.observation.exact_labels, config_.corners);
    switch (perception_) {
      case UnfoldPerception::kClassifier: {
        ClassifiedEdges classified;
        try {
          classified =
              classifier_->Classify(look.observation.depth_mm, world_.camera().intrinsics(),
                                    look.observation.X_CG.translation().z(), config_.classify);
        } catch (const std::invalid_argument&) {
          return look;
        }
        look.band = classified.frame.edges.band;
        look.labels =
            EdgeLabelImage(look.band.size(), classified.frame.edges.pixels, classified.physical);
        look.perceived = TypeLateralCorners(look.band, look.labels, config_.corners);
        break;
      }
      case UnfoldPerception::kExactLabels:
        look.labels = look.observation.exact_labels;
        look.perceived = look.exact;
        break;
      case UnfoldPerception::kLateralExtreme: {
        look.labels = cv::Mat::zeros(edges.band.size(), CV_8UC1);
        look.labels.setTo(1, edges.edges);
        const std::array<cv::Point, 2> extremes = LateralExtremes(edges.band);
        for (int s = 0; s < 2; ++s) {
          look.perceived[s].side = s == 0 ? Side::kLeft : Side::kRight;
          look.perceived[s].pixel = extremes[s];
        }
        break;
      }
    }
    look.ok = true;
    return look;
  }

  // The baseline without edge classes: the lateral extreme farther from the holder.
  PlannedAction ExtremePlan(const Look& look) const {
    const std::optional<Eigen::Vector2d> holder =
        world_.camera().Project(look.observation.X_CG.translation());
    const double u = holder ? (*holder)(0) : 0.5 * look.band.cols;
    const int s =
        std::abs(look.perceived[0].pixel.x - u) >= std::abs(look.perceived[1].pixel.x - u) ? 0 : 1;
    PlannedAction plan;
    plan.action = UnfoldAction::kGrasp;
    plan.side = look.perceived[s].side;
    plan.grasp_pixel = look.perceived[s].pixel;
    return plan;
  }

  // The 3D point (W) the sensor reads at `pixel`: its depth, else the band's median within 3 px.
  std::optional<Eigen::Vector3d> PointAt(const Look& look, cv::Point pixel) const {
    const std::optional<double> depth_m = DepthAt(look.depth_m, pixel, 3, look.band);
    if (!depth_m) return std::nullopt;
    return world_.X_WC() * world_.camera().BackProject(Eigen::Vector2d(pixel.x, pixel.y), *depth_m);
  }

  bool Reachable(const Eigen::Vector3d& p_W) const {
    return (p_W - shoulder_).norm() <= config_.free_reach_m;
  }

  // Moves the free gripper to p_W from the camera's side and pinches the nearest particle.
  bool GraspAt(const Look& look, cv::Point pixel, Side side, std::string* note) {
    const std::optional<Eigen::Vector3d> target = PointAt(look, pixel);
    if (!target) {
      ++result_.events.missed_grasps;
      *note = "no depth at the grasp point";
      return false;
    }
    if (!Reachable(*target)) {
      ++result_.events.unreachable;
      *note = "unreachable";
      return false;
    }
    const Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    world_.MoveGripper(Gripper::kFree, At(*target + Eigen::Vector3d(0.0, -0.08, 0.0), R));
    world_.MoveGripper(Gripper::kFree, At(*target, R));
    const Eigen::Matrix3Xd particles = world_.ParticlePositions();
    Eigen::Index nearest = 0;
    const double d2 = (particles.colwise() - *target).colwise().squaredNorm().minCoeff(&nearest);
    if (std::sqrt(d2) > config_.grasp_radius_m) {
      ++result_.events.missed_grasps;
      *note = "missed: nothing within the grasp radius";
      return false;
    }
    world_.Grasp(Gripper::kFree, static_cast<int>(nearest));
    *note = "grasped particle " + std::to_string(nearest);
    SeekCorner(side, note);
    return true;
  }

  // A pinch that closed on the hem near a corner slides along it to the corner's tip, when the
  // tip is within corner_seek_particles: a real gripper closing on a corner takes its tip.
  void SeekCorner(Side side, std::string* note) {
    if (config_.corner_seek_particles <= 0) return;
    const std::vector<int> loop = world_.BorderLoop();
    const auto it = std::find(loop.begin(), loop.end(), *world_.Held(Gripper::kFree));
    if (it == loop.end()) return;
    const int n = static_cast<int>(loop.size());
    const int k = static_cast<int>(it - loop.begin());
    const std::array<int, 4> corners = world_.CornerIndices();
    const auto is_corner = [&](int i) {
      return std::find(corners.begin(), corners.end(),
                       loop[static_cast<size_t>((i % n + n) % n)]) != corners.end();
    };
    for (int d = 0; d <= config_.corner_seek_particles; ++d) {
      for (int direction : {1, -1}) {
        if (!is_corner(k + direction * d)) continue;
        if (d == 0) return;
        std::string slide_note;
        if (const std::optional<int> end = SlideAlongHem(loop, k, direction, side, d, &slide_note))
          *note += ", slid " + std::to_string(d) + " to corner particle " +
                   std::to_string(loop[static_cast<size_t>(*end)]);
        return;
      }
    }
  }

  // Pinches the hem at the trace's start and slides along it towards the trace's end until the
  // hem turns.
  bool FollowEdge(const Look& look, const PlannedAction& plan, std::string* note,
                  std::vector<int>* slide_path) {
    if (plan.hem_path.size() < 2) {
      ++result_.events.missed_hems;
      *note = "no hem to follow";
      return false;
    }
    const size_t start_index = std::min<size_t>(plan.hem_path.size() - 1, 6);
    const std::optional<Eigen::Vector3d> a = PointAt(look, plan.hem_path[start_index]);
    const std::optional<Eigen::Vector3d> b = PointAt(look, plan.hem_path.back());
    if (!a || !b) {
      ++result_.events.missed_hems;
      *note = "no depth on the hem";
      return false;
    }
    if (!Reachable(*a) || !Reachable(*b)) {
      ++result_.events.unreachable;
      *note = "unreachable";
      return false;
    }
    const std::vector<int> loop = world_.BorderLoop();
    const Eigen::Matrix3Xd particles = world_.ParticlePositions();
    int best = -1;
    double best_d = config_.grasp_radius_m;
    for (size_t k = 0; k < loop.size(); ++k) {
      const double d = (particles.col(loop[k]) - *a).norm();
      if (d <= best_d) best_d = d, best = static_cast<int>(k);
    }
    if (best < 0) {
      ++result_.events.missed_hems;
      *note = "no hem within the grasp radius";
      return false;
    }
    const Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    world_.MoveGripper(Gripper::kFree, At(*a + Eigen::Vector3d(0.0, -0.08, 0.0), R));
    world_.MoveGripper(Gripper::kFree, At(particles.col(loop[best]), R));
    world_.Grasp(Gripper::kFree, loop[best]);
    // The direction along the hem that leads towards B.
    const int n = static_cast<int>(loop.size());
    const auto at = [&](int k) { return loop[static_cast<size_t>(((k % n) + n) % n)]; };
    const int direction =
        (particles.col(at(best + 1)) - *b).norm() <= (particles.col(at(best - 1)) - *b).norm() ? 1
                                                                                               : -1;
    const std::optional<int> end =
        SlideAlongHem(loop, best, direction, plan.side, -1, note, slide_path);
    if (!end) return false;
    const int k = *end;
    const std::optional<int> holder = world_.Held(Gripper::kHolder);
    if (holder &&
        NearCorner(world_, at(k), config_.state.corner_radius_particles) ==
            NearCorner(world_, *holder, config_.state.corner_radius_particles) &&
        NearCorner(world_, at(k), config_.state.corner_radius_particles)) {
      ++result_.events.slid_to_held;
      *note = "slid to the held corner";
      return false;
    }
    *note = "slid to particle " + std::to_string(at(k));
    return true;
  }

  // Slides the free gripper's pinch along the border loop from loop[k] in `direction` (+-1),
  // pulling outward towards `side`, at least one particle and on until it reaches a corner (a
  // pinch on a corner slides off it to the next), or `max_steps` particles (-1:
  // max_slide_sides of the cloth's longer side); returns the
  // loop index where it stopped, or nullopt (with `note`) when the pull leaves the arm's reach.
  // `path` (unless null) receives the particles pinched, the first one included.
  std::optional<int> SlideAlongHem(const std::vector<int>& loop, int k, int direction, Side side,
                                   int max_steps, std::string* note,
                                   std::vector<int>* path = nullptr) {
    const int n = static_cast<int>(loop.size());
    const auto at = [&](int i) { return loop[static_cast<size_t>(((i % n) + n) % n)]; };
    const ClothSpec& cloth = config_.world.cloth;
    const int max_slide =
        max_steps >= 0
            ? max_steps
            : static_cast<int>(std::ceil(config_.max_slide_sides *
                                         std::max(cloth.ParticlesX(), cloth.ParticlesY())));
    const std::array<int, 4> corners = world_.CornerIndices();
    const double outward = side == Side::kLeft ? -1.0 : 1.0;
    const Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    if (path != nullptr) path->push_back(at(k));
    for (int s = 0; s < max_slide; ++s) {
      if (s > 0 && std::find(corners.begin(), corners.end(), at(k)) != corners.end()) break;
      k += direction;
      if (path != nullptr) path->push_back(at(k));
      const Eigen::Matrix3Xd now = world_.ParticlePositions();
      world_.Grasp(Gripper::kFree, at(k));
      const Eigen::Vector3d pulled =
          Eigen::Vector3d(now.col(at(k))) + Eigen::Vector3d(outward * config_.slide_pull_m, 0, 0);
      if (!Reachable(pulled)) {
        ++result_.events.unreachable;
        *note = "unreachable";
        return std::nullopt;
      }
      world_.MoveGripper(Gripper::kFree, At(pulled, R));
      world_.Settle(0.02);
    }
    return ((k % n) + n) % n;
  }

  // After an Unfold that does not look spread: both arms shake the cloth down and up, so that a
  // flap folded over the spread part falls open.
  void ShakeBoth() {
    const std::array<geometry::RigidTransform, 2> up = {world_.X_WG(Gripper::kHolder),
                                                        world_.X_WG(Gripper::kFree)};
    const Eigen::Vector3d drop(0, 0, config_.shake_amplitude_m);
    for (int c = 0; c < config_.shake_cycles; ++c) {
      world_.MoveGrippers(geometry::RigidTransform(up[0].rotation(), up[0].translation() - drop),
                          geometry::RigidTransform(up[1].rotation(), up[1].translation() - drop));
      world_.MoveGrippers(up[0], up[1]);
    }
    world_.Settle(config_.action_settle_s);
  }

  // After an Unfold that does not look spread even when shaken: the free pinch is on the hem
  // but short of a corner. It slides along the hem towards the holder until the hem turns (the
  // corner between the two grasps), or, when it would reach the holder first (it holds a side
  // of the held corner), the other way. The simulator's border loop stands in for the robot
  // feeling the other hand and turning back.
  bool SlideOutward(std::string* note) {
    const std::optional<int> free = world_.Held(Gripper::kFree);
    const std::optional<int> holder = world_.Held(Gripper::kHolder);
    const std::vector<int> loop = world_.BorderLoop();
    const auto it = free ? std::find(loop.begin(), loop.end(), *free) : loop.end();
    const auto held = holder ? std::find(loop.begin(), loop.end(), *holder) : loop.end();
    if (it == loop.end() || held == loop.end()) {
      *note = "the pinch is not on the hem";
      return false;
    }
    const int n = static_cast<int>(loop.size());
    const int k = static_cast<int>(it - loop.begin());
    const int h = static_cast<int>(held - loop.begin());
    // Already at the corner next to the held one: sliding would only lose it.
    const std::optional<int> free_corner = NearCorner(world_, *free, 0.0);
    const std::optional<int> held_corner =
        NearCorner(world_, *holder, config_.state.corner_radius_particles);
    if (free_corner && held_corner && (*free_corner - *held_corner + 4) % 2 == 1) {
      *note = "the pinch holds the corner next to the held one";
      return false;
    }
    // Towards the holder along the shorter arc, unless no corner lies on it before the holder.
    const int forward = ((h - k) % n + n) % n;  // steps from k to h going +1
    int direction = forward <= n - forward ? 1 : -1;
    const int steps_to_holder = direction == 1 ? forward : n - forward;
    const std::array<int, 4> corners = world_.CornerIndices();
    bool corner_between = false;
    for (int step = 1; step < steps_to_holder; ++step) {
      const int particle = loop[static_cast<size_t>(((k + direction * step) % n + n) % n)];
      if (std::find(corners.begin(), corners.end(), particle) != corners.end()) {
        corner_between = NearCorner(world_, particle, 0.0) !=
                         NearCorner(world_, *holder, config_.state.corner_radius_particles);
        if (corner_between) break;
      }
    }
    if (!corner_between) direction = -direction;
    const Eigen::Vector3d p_free = world_.X_WG(Gripper::kFree).translation();
    const Eigen::Vector3d p_holder = world_.X_WG(Gripper::kHolder).translation();
    const Side side = p_free.x() < p_holder.x() ? Side::kLeft : Side::kRight;
    const std::optional<int> end = SlideAlongHem(loop, k, direction, side, -1, note);
    if (!end) return false;
    *note = "slid outward along the hem to particle " + std::to_string(loop[*end]);
    return true;
  }

  // After an Unfold that does not look spread, with both grasps still closed: shake with both
  // arms; if that does not spread it, the free pinch is on the hem short of a corner, so slide it
  // outward to the corner and unfold again. Returns whether the cloth then looks spread.
  bool Recover(Side side) {
    UnfoldStep shake;
    shake.action = UnfoldAction::kShake;
    shake.side = side;
    shake.note = "both arms";
    ShakeBoth();
    shake.free_particle = world_.Held(Gripper::kFree).value_or(-1);
    result_.steps.push_back(shake);
    bool looks_spread = LooksSpread();
    if (config_.keep_frames) result_.frames.push_back(DrawAfterUnfold(looks_spread, "shaken"));
    if (looks_spread || result_.unfold_attempts >= config_.max_unfold_attempts) return looks_spread;
    UnfoldStep slide;
    slide.action = UnfoldAction::kFollowEdge;
    slide.side = side;
    if (!SlideOutward(&slide.note)) {
      result_.steps.push_back(slide);
      return false;
    }
    slide.free_particle = world_.Held(Gripper::kFree).value_or(-1);
    result_.steps.push_back(slide);
    if (!UnfoldStepRecorded(side)) return false;
    looks_spread = LooksSpread();
    if (config_.keep_frames)
      result_.frames.push_back(DrawAfterUnfold(looks_spread, "slid and unfolded"));
    return looks_spread;
  }

  // Unfold as a step of its own: counted, recorded, and false when its pose is unreachable.
  bool UnfoldStepRecorded(Side side) {
    UnfoldStep unfold;
    unfold.action = UnfoldAction::kUnfold;
    unfold.side = side;
    ++result_.unfold_attempts;
    const bool reached = Unfold(&unfold.note);
    if (reached) {
      unfold.free_particle = world_.Held(Gripper::kFree).value_or(-1);
    } else {
      ++result_.events.unreachable;
      unfold.note = "unfold pose unreachable";
    }
    result_.steps.push_back(unfold);
    return reached;
  }

  // Pulls the free gripper level with the holder until the hem between them is taut.
  bool Unfold(std::string* note) {
    const int held = *world_.Held(Gripper::kHolder);
    const int free = *world_.Held(Gripper::kFree);
    const int nx = config_.world.cloth.ParticlesX();
    const double rest = std::hypot(held % nx - free % nx, held / nx - free / nx) *
                        config_.world.cloth.particle_spacing_m;
    const Eigen::Vector3d holder = world_.X_WG(Gripper::kHolder).translation();
    const Eigen::Vector3d now = world_.X_WG(Gripper::kFree).translation();
    const double sign = now.x() >= holder.x() ? 1.0 : -1.0;
    const Eigen::Vector3d target =
        holder + Eigen::Vector3d(sign * config_.taut_fraction * rest, 0.0, 0.0);
    if (!Reachable(target)) return false;
    // Out in front first, so that the pulled corner does not drag across the cloth.
    const Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    world_.MoveGripper(
        Gripper::kFree,
        At(Eigen::Vector3d(target.x(), now.y() - 0.05, 0.5 * (now.z() + target.z())), R));
    world_.MoveGripper(Gripper::kFree, At(target, R));
    world_.Settle(config_.action_settle_s);
    *note = "pulled to " + std::to_string(config_.taut_fraction * rest) + " m";
    return true;
  }

  bool LooksSpread() {
    const ClothObservation look =
        ObserveCloth(world_, config_.sensor, config_.edges, config_.hem, config_.exact,
                     core::Rng(seed_).Fork(kSensorStream).Fork(++looks_).engine()());
    last_check_ = look;
    if (!look.edges) return false;
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(look.edges->band.clone(), contours, cv::RETR_EXTERNAL,
                     cv::CHAIN_APPROX_SIMPLE);
    double best_area = 0.0;
    const std::vector<cv::Point>* best = nullptr;
    for (const auto& contour : contours) {
      const double area = cv::contourArea(contour);
      if (area > best_area) best_area = area, best = &contour;
    }
    if (best == nullptr) return false;
    const cv::RotatedRect box = cv::minAreaRect(*best);
    const double fill = best_area / std::max(1.0, static_cast<double>(box.size.area()));
    return fill >= config_.looks_spread_fill;
  }

  void Rotate() {
    world_.TurnGripper(Gripper::kHolder, core::Radians(config_.rotate_deg));
    world_.Settle(config_.action_settle_s);
  }

  void Shake() {
    const geometry::RigidTransform X_WG = world_.X_WG(Gripper::kHolder);
    const geometry::RigidTransform down(
        X_WG.rotation(), X_WG.translation() - Eigen::Vector3d(0, 0, config_.shake_amplitude_m));
    for (int c = 0; c < config_.shake_cycles; ++c) {
      world_.MoveGripper(Gripper::kHolder, down);
      world_.MoveGripper(Gripper::kHolder, X_WG);
    }
    world_.Settle(config_.action_settle_s);
  }

  void ParkFree() {
    world_.Release(Gripper::kFree);
    world_.MoveGripper(Gripper::kFree, At(park_, Eigen::Matrix3d::Identity()));
    world_.Settle(config_.action_settle_s);
  }

  cv::Mat DrawLook(const Look& look, const PlannedAction& plan) const {
    cv::Mat overlay = DrawLabelOverlay(look.observation.depth_mm, look.labels, look.band);
    if (perception_ != UnfoldPerception::kLateralExtreme)
      DrawLateralCorners(overlay, look.perceived);
    const cv::Point target = plan.action == UnfoldAction::kFollowEdge && !plan.hem_path.empty()
                                 ? plan.hem_path.back()
                                 : plan.grasp_pixel;
    if (plan.action == UnfoldAction::kGrasp || plan.action == UnfoldAction::kFollowEdge)
      cv::drawMarker(overlay, target, cv::Scalar(255, 255, 255), cv::MARKER_TILTED_CROSS, 14, 2);
    std::string text =
        std::to_string(result_.frames.size() + 1) + ": " + UnfoldActionName(plan.action);
    if (plan.action == UnfoldAction::kGrasp || plan.action == UnfoldAction::kFollowEdge)
      text += std::string(" ") + SideName(plan.side);
    text += "  truth " + std::string(CornerTypeName(look.truth[0].type)) + " / " +
            CornerTypeName(look.truth[1].type);
    cv::putText(overlay, text, cv::Point(8, 20), cv::FONT_HERSHEY_SIMPLEX, 0.5,
                cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
    return overlay;
  }

  cv::Mat DrawAfterUnfold(bool looks_spread, const std::string& what) const {
    cv::Mat overlay;
    if (last_check_.edges) {
      overlay =
          DrawLabelOverlay(last_check_.depth_mm, last_check_.exact_labels, last_check_.edges->band);
    } else {
      overlay = cv::Mat::zeros(world_.camera().height_px(), world_.camera().width_px(), CV_8UC3);
    }
    const SpreadState state = EvaluateSpread(world_, config_.state);
    const std::string text = std::to_string(result_.frames.size() + 1) + ": " + what + ", " +
                             (looks_spread ? "looks spread" : "does not look spread") + "; truth " +
                             (state.spread ? "spread" : "not spread");
    cv::putText(overlay, text, cv::Point(8, 20), cv::FONT_HERSHEY_SIMPLEX, 0.5,
                state.spread ? cv::Scalar(80, 255, 80) : cv::Scalar(80, 80, 255), 1, cv::LINE_AA);
    return overlay;
  }

  const UnfoldConfig& config_;
  UnfoldPerception perception_;
  const EdgeClassifier* classifier_;
  uint64_t seed_;
  ClothWorld world_;
  Eigen::Vector3d hold_, shoulder_, park_;
  UnfoldEpisode result_;
  uint64_t looks_ = 0;
  ClothObservation last_check_;
};

}  // namespace

const char* UnfoldActionName(UnfoldAction action) {
  switch (action) {
    case UnfoldAction::kGrasp:
      return "grasp";
    case UnfoldAction::kRotate:
      return "rotate";
    case UnfoldAction::kShake:
      return "shake";
    case UnfoldAction::kFollowEdge:
      return "follow_edge";
    case UnfoldAction::kUnfold:
      break;
  }
  return "unfold";
}

PlannedAction PlanUnfoldAction(const std::array<LateralCorner, 2>& corners) {
  PlannedAction plan;
  for (CornerType wanted :
       {CornerType::kReal, CornerType::kForwardVisible, CornerType::kForwardHidden,
        CornerType::kHem, CornerType::kFoldedBackward}) {
    for (const LateralCorner& corner : corners) {
      if (corner.type != wanted) continue;
      plan.side = corner.side;
      plan.grasp_pixel = corner.GraspPixel();
      plan.hem_path = corner.hem_path;
      switch (wanted) {
        case CornerType::kReal:
        case CornerType::kForwardVisible:
          plan.action = UnfoldAction::kGrasp;
          break;
        case CornerType::kForwardHidden:
        case CornerType::kHem:
          plan.action = UnfoldAction::kFollowEdge;
          break;
        default:
          plan.action = UnfoldAction::kRotate;
          break;
      }
      return plan;
    }
  }
  plan.action = UnfoldAction::kShake;
  return plan;
}

const char* UnfoldPerceptionName(UnfoldPerception perception) {
  switch (perception) {
    case UnfoldPerception::kClassifier:
      return "classifier";
    case UnfoldPerception::kExactLabels:
      return "exact";
    case UnfoldPerception::kLateralExtreme:
      break;
  }
  return "extreme";
}

UnfoldPerception ParseUnfoldPerception(const std::string& name) {
  for (UnfoldPerception p : {UnfoldPerception::kClassifier, UnfoldPerception::kExactLabels,
                             UnfoldPerception::kLateralExtreme}) {
    if (name == UnfoldPerceptionName(p)) return p;
  }
  throw std::invalid_argument("perception \"" + name +
                              "\" is not one of: classifier, exact, extreme");
}

const char* UnfoldFailureName(UnfoldFailure failure) {
  switch (failure) {
    case UnfoldFailure::kNone:
      return "none";
    case UnfoldFailure::kInitialNotCorner:
      return "initial_not_corner";
    case UnfoldFailure::kNoCornerFound:
      return "no_corner_found";
    case UnfoldFailure::kFalseSpread:
      return "false_spread";
    case UnfoldFailure::kNotSpread:
      return "not_spread";
    case UnfoldFailure::kStepLimit:
      return "step_limit";
    case UnfoldFailure::kLostCloth:
      break;
  }
  return "lost_cloth";
}

void UnfoldConfig::ValidateOrThrow() const {
  world.ValidateOrThrow();
  sensor.ValidateOrThrow();
  edges.ValidateOrThrow();
  hem.ValidateOrThrow();
  corners.ValidateOrThrow();
  state.ValidateOrThrow();
  classify.ValidateOrThrow();
  CheckRange(max_actions >= 1 && max_actions <= 200, "max_actions", max_actions, "[1, 200]");
  CheckRange(max_rotations >= 0 && max_rotations <= 50, "max_rotations", max_rotations, "[0, 50]");
  CheckRange(max_shakes >= 0 && max_shakes <= 50, "max_shakes", max_shakes, "[0, 50]");
  CheckRange(max_unfold_attempts >= 1 && max_unfold_attempts <= 20, "max_unfold_attempts",
             max_unfold_attempts, "[1, 20]");
  CheckRange(corner_seek_particles >= 0 && corner_seek_particles <= 10, "corner_seek_particles",
             corner_seek_particles, "[0, 10]");
  CheckRange(initial_settle_s >= 0 && initial_settle_s <= 10, "initial_settle_s", initial_settle_s,
             "[0, 10]");
  CheckRange(action_settle_s >= 0 && action_settle_s <= 10, "action_settle_s", action_settle_s,
             "[0, 10]");
  CheckRange(rotate_deg > 0 && rotate_deg <= 360, "rotate_deg", rotate_deg, "(0, 360]");
  CheckRange(shake_cycles >= 1 && shake_cycles <= 10, "shake_cycles", shake_cycles, "[1, 10]");
  CheckRange(shake_amplitude_m > 0 && shake_amplitude_m <= 0.3, "shake_amplitude_m",
             shake_amplitude_m, "(0, 0.3]");
  CheckRange(grasp_radius_m > 0 && grasp_radius_m <= 0.1, "grasp_radius_m", grasp_radius_m,
             "(0, 0.1]");
  CheckRange(free_reach_m > 0 && free_reach_m <= 3, "free_reach_m", free_reach_m, "(0, 3]");
  CheckRange(slide_pull_m >= 0 && slide_pull_m <= 0.05, "slide_pull_m", slide_pull_m, "[0, 0.05]");
  CheckRange(max_slide_sides > 0 && max_slide_sides <= 3, "max_slide_sides", max_slide_sides,
             "(0, 3]");
  CheckRange(taut_fraction > 0 && taut_fraction <= 1, "taut_fraction", taut_fraction, "(0, 1]");
  CheckRange(looks_spread_fill > 0 && looks_spread_fill <= 1, "looks_spread_fill",
             looks_spread_fill, "(0, 1]");
  const Eigen::Vector3d shoulder = Vec(free_shoulder_m);
  GRASPOSE_CHECK_ARG(shoulder.norm() <= free_reach_m,
                     "UnfoldConfig: free_shoulder_m ("
                         << shoulder.x() << ", " << shoulder.y() << ", " << shoulder.z()
                         << ") puts the holding point " << shoulder.norm()
                         << " m from the free arm's shoulder, "
                            "beyond its reach free_reach_m ("
                         << free_reach_m << "): an unreachable gripper pose");
}

template <typename Archive>
void Serialize(Archive& a, UnfoldConfig& c) {
  a.Object("world", c.world);
  a.Object("sensor", c.sensor);
  a.Object("edges", c.edges);
  a.Object("hem", c.hem);
  a.Object("exact", c.exact);
  a.Object("corners", c.corners);
  a.Object("state", c.state);
  a.Object("classify", c.classify);
  a.Field("max_actions", c.max_actions);
  a.Field("max_rotations", c.max_rotations);
  a.Field("max_shakes", c.max_shakes);
  a.Field("max_unfold_attempts", c.max_unfold_attempts);
  a.Field("initial_settle_s", c.initial_settle_s);
  a.Field("action_settle_s", c.action_settle_s);
  a.Field("rotate_deg", c.rotate_deg);
  a.Field("shake_cycles", c.shake_cycles);
  a.Field("shake_amplitude_m", c.shake_amplitude_m);
  a.Field("grasp_radius_m", c.grasp_radius_m);
  a.Field("free_shoulder_m", c.free_shoulder_m);
  a.Field("free_reach_m", c.free_reach_m);
  a.Field("slide_pull_m", c.slide_pull_m);
  a.Field("max_slide_sides", c.max_slide_sides);
  a.Field("taut_fraction", c.taut_fraction);
  a.Field("looks_spread_fill", c.looks_spread_fill);
  a.Field("recover_after_unfold", c.recover_after_unfold);
  a.Field("corner_seek_particles", c.corner_seek_particles);
  a.Field("keep_frames", c.keep_frames);
}
GRASPOSE_INSTANTIATE_SERIALIZE(UnfoldConfig);

json ToJson(const UnfoldEpisode& episode) {
  json steps = json::array();
  for (const UnfoldStep& step : episode.steps) {
    json types = json::object();
    for (int s = 0; s < 2; ++s) {
      types[s == 0 ? "left" : "right"] = {{"perceived", CornerTypeName(step.perceived[s])},
                                          {"exact", CornerTypeName(step.exact[s])},
                                          {"truth", CornerTypeName(step.truth[s])}};
    }
    steps.push_back({{"action", UnfoldActionName(step.action)},
                     {"side", SideName(step.side)},
                     {"corners", types},
                     {"free_particle", step.free_particle},
                     {"note", step.note},
                     {"slide_path", step.slide_path}});
  }
  return {{"seed", episode.seed},
          {"perception", UnfoldPerceptionName(episode.perception)},
          {"cloth", episode.cloth},
          {"success", episode.success},
          {"failure", UnfoldFailureName(episode.failure)},
          {"classification_correct", episode.classification_correct()},
          {"classified_steps", episode.classified_steps},
          {"correctly_classified_steps", episode.correctly_classified_steps},
          {"typed_steps", episode.typed_steps},
          {"correctly_typed_steps", episode.correctly_typed_steps},
          {"unfold_attempts", episode.unfold_attempts},
          {"events",
           {{"unreachable", episode.events.unreachable},
            {"missed_grasps", episode.events.missed_grasps},
            {"missed_hems", episode.events.missed_hems},
            {"slid_to_held", episode.events.slid_to_held},
            {"not_spread", episode.events.not_spread}}},
          {"final_state", ToJson(episode.final_state)},
          {"steps", steps},
          {"simulated_s", episode.simulated_s},
          {"wall_s", episode.wall_s}};
}

UnfoldEpisode RunUnfoldEpisode(const UnfoldConfig& config, UnfoldPerception perception,
                               const EdgeClassifier* classifier, uint64_t seed) {
  config.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(perception != UnfoldPerception::kClassifier || classifier != nullptr,
                     "RunUnfoldEpisode: the classifier perception needs an edge model");
  Episode episode(config, perception, classifier, seed);
  return episode.Run();
}

cv::Mat DrawLabelOverlay(const cv::Mat& depth, const cv::Mat& labels, const cv::Mat& band) {
  const cv::Mat depth_m = DepthInMetres(depth);
  GRASPOSE_CHECK_ARG(band.type() == CV_8UC1 && band.size() == depth_m.size(),
                     "DrawLabelOverlay: the band must be CV_8UC1 of the depth's size");
  double near = 0.0, far = 0.0;
  cv::minMaxLoc(depth_m, &near, &far, nullptr, nullptr, band & (depth_m > 0.0f));
  cv::Mat overlay(depth_m.size(), CV_8UC3, cv::Scalar(0, 0, 0));
  for (int r = 0; r < depth_m.rows; ++r) {
    for (int c = 0; c < depth_m.cols; ++c) {
      const float d = depth_m.at<float>(r, c);
      if (!band.at<uint8_t>(r, c) || !(d > 0.0f)) continue;
      const double t = far > near ? (d - near) / (far - near) : 0.0;
      const auto grey = static_cast<uint8_t>(std::lround(230.0 - 180.0 * t));
      overlay.at<cv::Vec3b>(r, c) = cv::Vec3b(grey, grey, grey);
    }
  }
  if (!labels.empty()) {
    overlay.setTo(cv::Scalar(0, 0, 255), labels == 1);
    overlay.setTo(cv::Scalar(0, 255, 0), labels == 2);
  }
  return overlay;
}

cv::Mat UnfoldFilmstrip(const UnfoldEpisode& episode, int columns, int tile_width_px) {
  GRASPOSE_CHECK_ARG(!episode.frames.empty(), "UnfoldFilmstrip: the episode kept no frames");
  const std::string title = "cloth " + episode.cloth + ", seed " + std::to_string(episode.seed) +
                            ", " + UnfoldPerceptionName(episode.perception) + ": " +
                            (episode.success ? "spread" : UnfoldFailureName(episode.failure));
  return io::TileFilmstrip(episode.frames, columns, tile_width_px, title,
                           episode.success ? cv::Scalar(120, 255, 120) : cv::Scalar(120, 120, 255));
}

}  // namespace graspose::cloth
