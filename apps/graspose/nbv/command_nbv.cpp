// graspose nbv: the next-best-view pipeline (thesis ch. 5). `nbv world` builds a scenario of the
// arm world for a seed, drives the wrist camera along a scripted path (up, over the cube, then
// round it at 45 deg elevation) and writes a filmstrip of the wrist camera beside a scene view,
// with the time a step spends in IK, MuJoCo and rendering.
#include <ATen/Parallel.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "command.h"
#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/core/math.h"
#include "graspose/core/process.h"
#include "graspose/geometry/rotation.h"
#include "graspose/io/atomic_file.h"
#include "graspose/io/config_archive.h"
#include "graspose/io/filmstrip.h"
#include "graspose/io/image_io.h"
#include "graspose/io/json_config.h"
#include "graspose/nbv/estimator/cube_estimator.h"
#include "graspose/nbv/estimator/cube_views.h"
#include "graspose/nbv/estimator/view_autoencoder.h"
#include "graspose/nbv/world/arm_world.h"
#include "nbv_commands.h"

namespace graspose::app {
namespace {

namespace fs = std::filesystem;
using Vector6d = Eigen::Matrix<double, 6, 1>;

struct WorldOptions {
  std::string out = "out/nbv/world";
  std::string config;
  int64_t seed = 1;
  int occluders = -1;
  int frames = 12;
};

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

// The scripted path: waypoints of the tool (camera) pose.
std::vector<geometry::RigidTransform> ScriptedPath(const nbv::ArmWorld& world) {
  const Eigen::Vector3d cube = world.scenario().X_WO.translation();
  const geometry::RigidTransform home = world.X_WT();
  std::vector<geometry::RigidTransform> path;
  path.emplace_back(home.rotation(), home.translation() + Eigen::Vector3d(0, 0, 0.1));
  path.push_back(nbv::ViewPose(cube + Eigen::Vector3d(0, 0, 0.35), cube));
  // Round the cube at 45 deg elevation, 30 cm away, from the robot's side to the far side.
  for (const double azimuth_deg : {-90.0, -45.0, 0.0, 45.0, 90.0, 135.0, 180.0}) {
    const double a = core::Radians(azimuth_deg);
    const Eigen::Vector3d offset(0.3 * std::cos(0.25 * core::kPi) * std::cos(a),
                                 0.3 * std::cos(0.25 * core::kPi) * std::sin(a),
                                 0.3 * std::sin(0.25 * core::kPi));
    path.push_back(nbv::ViewPose(cube + offset, cube));
  }
  return path;
}

CommandResult RunWorld(const WorldOptions& settings, const GlobalOptions& options) {
  nbv::ArmWorldConfig config;
  if (!settings.config.empty()) {
    config = nbv::ArmWorldConfigFromJson(io::ReadJsonFile(settings.config), settings.config);
  }
  if (settings.occluders >= 0) config.occluders = settings.occluders;
  config.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(settings.frames >= 1, "--frames must be >= 1, got " << settings.frames);

  nbv::ArmWorld world(config);
  world.Reset(static_cast<uint64_t>(settings.seed));
  const std::vector<geometry::RigidTransform> path = ScriptedPath(world);
  sim::RenderOptions render;
  render.segmentation = true;

  struct Frame {
    int step;
    cv::Mat wrist;
    cv::Mat scene;
  };
  std::vector<Frame> kept;
  nlohmann::json trajectory = nlohmann::json::array();
  double ik_s = 0.0, physics_s = 0.0, render_s = 0.0;
  int collisions = 0, reached = 0;
  const int per_waypoint = 60;
  std::vector<int> waypoint_steps;
  const auto render_wrist = [&] {
    const auto start = std::chrono::steady_clock::now();
    sim::RenderResult image = world.RenderWrist(render);
    render_s += Seconds(start);
    return image;
  };
  int visible_cube_px = 0, visible_red_px = 0;
  const int red_geom = world.world().GeomId("target_red_face");
  for (const geometry::RigidTransform& goal : path) {
    bool at_goal = false;
    for (int k = 0; k < per_waypoint && !world.done(); ++k) {
      const geometry::RigidTransform X = world.X_WT();
      at_goal = (X.translation() - goal.translation()).norm() < 1e-3 &&
                geometry::GeodesicAngle(X.rotation(), goal.rotation()) < core::Radians(0.1);
      if (at_goal) break;
      const nbv::ArmStep step = world.Step(nbv::PoseServo(X, goal, config));
      ik_s += step.ik_s;
      physics_s += step.physics_s;
      collisions += step.collided;
      const sim::RenderResult image = render_wrist();
      visible_cube_px = cv::countNonZero(image.body_id == world.target_body_id());
      visible_red_px = cv::countNonZero(image.geom_id == red_geom);
      const Eigen::Vector3d p = world.X_WT().translation();
      trajectory.push_back({{"step", world.steps()},
                            {"p_WT_m", {p.x(), p.y(), p.z()}},
                            {"collided", step.collided},
                            {"contacts", step.contacts},
                            {"cube_px", visible_cube_px},
                            {"red_px", visible_red_px}});
      kept.push_back({world.steps(), image.rgb, cv::Mat()});
    }
    reached += at_goal;
    waypoint_steps.push_back(world.steps());
  }
  GRASPOSE_CHECK_RUNTIME(!kept.empty(), "nbv world: the scripted path took no step");

  // The filmstrip: `frames` steps evenly spread, each the wrist camera beside the scene.
  std::vector<cv::Mat> tiles;
  const int count = std::min(settings.frames, static_cast<int>(kept.size()));
  std::vector<int> picks;
  for (int i = 0; i < count; ++i) {
    picks.push_back(count == 1 ? static_cast<int>(kept.size()) - 1
                               : i * (static_cast<int>(kept.size()) - 1) / (count - 1));
  }
  // Replay to render the scene views at the picked steps (the scene camera is slower).
  world.Reset(static_cast<uint64_t>(settings.seed));
  {
    size_t next_pick = 0;
    int step_index = 0;
    for (const geometry::RigidTransform& goal : path) {
      for (int k = 0; k < per_waypoint && !world.done() && next_pick < picks.size(); ++k) {
        const geometry::RigidTransform X = world.X_WT();
        if ((X.translation() - goal.translation()).norm() < 1e-3 &&
            geometry::GeodesicAngle(X.rotation(), goal.rotation()) < core::Radians(0.1)) {
          break;
        }
        world.Step(nbv::PoseServo(X, goal, config));
        if (step_index == picks[next_pick]) {
          cv::Mat wrist;
          cv::resize(kept[static_cast<size_t>(step_index)].wrist, wrist,
                     cv::Size(240, 240 * config.image_height_px / config.image_width_px), 0, 0,
                     cv::INTER_NEAREST);
          cv::Mat tile = io::SideBySide(wrist, world.RenderScene(320, 240));
          cv::putText(tile, "step " + std::to_string(world.steps()), cv::Point(6, 18),
                      cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
          tiles.push_back(tile);
          ++next_pick;
        }
        ++step_index;
      }
    }
  }
  const int steps = static_cast<int>(kept.size());
  const std::string stem = "world_" + std::to_string(settings.seed);
  const fs::path strip_path = fs::path(settings.out) / (stem + ".png");
  std::ostringstream title;
  title << "nbv world, seed " << settings.seed << ", " << config.occluders
        << " occluder(s): wrist camera | scene, " << steps << " scripted steps";
  io::WriteImage(strip_path, io::TileFilmstrip(tiles, 3, 560, title.str()));

  const double step_s = (ik_s + physics_s + render_s) / steps;
  CommandResult result;
  result.data = {{"seed", settings.seed},
                 {"config", nbv::ToJson(config)},
                 {"scenario", nbv::ToJson(world.scenario())},
                 {"steps", steps},
                 {"waypoints", path.size()},
                 {"waypoints_reached", reached},
                 {"waypoint_end_steps", waypoint_steps},
                 {"collisions", collisions},
                 {"last_view", {{"cube_px", visible_cube_px}, {"red_px", visible_red_px}}},
                 {"timing",
                  {{"steps_per_s", 1.0 / step_s},
                   {"ik_ms", 1e3 * ik_s / steps},
                   {"physics_ms", 1e3 * physics_s / steps},
                   {"render_ms", 1e3 * render_s / steps},
                   {"image_px", {config.image_width_px, config.image_height_px}}}},
                 {"filmstrip", strip_path.string()},
                 {"trajectory", trajectory}};
  io::WriteJsonFile(fs::path(settings.out) / (stem + ".json"), result.data);
  std::ostringstream text;
  text << "nbv world, seed " << settings.seed << ", " << config.occluders << " occluder(s)\n"
       << "  cube at (" << core::Fixed(world.scenario().X_WO.translation().x(), 3) << ", "
       << core::Fixed(world.scenario().X_WO.translation().y(), 3) << ") m, red face towards ("
       << core::Fixed(world.scenario().red_normal_W().x(), 2) << ", "
       << core::Fixed(world.scenario().red_normal_W().y(), 2) << ")\n"
       << "  scripted path: " << steps << " steps, " << reached << " of " << path.size()
       << " waypoints reached, " << collisions << " refused moves (collisions)\n"
       << "  a step (" << config.image_width_px << " x " << config.image_height_px
       << " RGB-D + segmentation): " << core::Fixed(1e3 * step_s, 2) << " ms = IK "
       << core::Fixed(1e3 * ik_s / steps, 3) << " + MuJoCo "
       << core::Fixed(1e3 * physics_s / steps, 3) << " + render "
       << core::Fixed(1e3 * render_s / steps, 2) << " ms (" << core::Fixed(1.0 / step_s, 0)
       << " steps/s)\n"
       << "  filmstrip: " << strip_path.string() << "\n";
  result.text = text.str();
  (void)options;
  return result;
}

struct EstimatorOptions {
  std::string out = "out/nbv/estimator";
  std::string config;
  int views = 0;
  int epochs = 0;
};

// `nbv estimator`: render the cube's views, then train the rotation network on them.
CommandResult RunEstimator(const EstimatorOptions& settings, const GlobalOptions& options) {
  nbv::CubeViewsConfig views;
  nbv::CubeEstimatorConfig estimator;
  {
    const nlohmann::json file = ReadConfigSections(settings.config, {"views", "estimator"});
    if (file.contains("views")) {
      views = io::ReadConfig<nbv::CubeViewsConfig>(file.at("views"), settings.config + ", views");
    }
    if (file.contains("estimator")) {
      estimator = io::ReadConfig<nbv::CubeEstimatorConfig>(file.at("estimator"),
                                                           settings.config + ", estimator");
    }
  }
  if (settings.views > 0) views.views = settings.views;
  if (settings.epochs > 0) estimator.training.epochs = settings.epochs;
  estimator.image_px = views.image_px;
  views.ValidateOrThrow();
  estimator.ValidateOrThrow();
  at::set_num_threads(options.threads > 0 ? options.threads : core::HardwareThreads());
  core::ProgressOptions progress;
  progress.quiet = options.quiet;
  const fs::path out(settings.out);
  const nbv::CubeViewsSummary made = nbv::GenerateCubeViews(views, out / "views", progress);
  CommandResult result;
  if (made.interrupted) {
    result.data = {{"views", nbv::ToJson(made)}};
    result.text = "interrupted while rendering the views: rerun the same command to continue\n";
    return result;
  }
  const nbv::CubeEstimatorSummary trained =
      nbv::TrainCubeEstimator(estimator, out / "views", out / "estimator", progress);
  result.data = {{"views", nbv::ToJson(made)}, {"estimator", nbv::ToJson(trained)}};
  std::ostringstream text;
  text << "nbv estimator: " << made.views << " views (" << made.views_this_run
       << " rendered this run, " << made.unreachable << " viewpoints out of reach, "
       << made.colliding << " through an object, " << made.cube_hidden << " show no cube)\n"
       << "  trained " << trained.steps << " steps on " << trained.train_views << " views in "
       << core::FormatDuration(trained.seconds) << " (" << trained.stop_reason << ")\n"
       << "  held-out rotation error by epoch (deg; views showing the red face):";
  for (const nbv::CubeEstimatorEpoch& epoch : trained.epochs) {
    text << " " << epoch.epoch << ": " << core::Fixed(epoch.val_error_deg, 1) << " ("
         << core::Fixed(epoch.val_error_red_visible_deg, 1) << ")";
  }
  text << "\n  best " << core::Fixed(trained.best_val_error_deg, 1) << " deg; model "
       << (out / "estimator" / "model").string() << ", every epoch's in "
       << (out / "estimator" / "epochs").string() << "\n";
  result.text = text.str();
  return result;
}

struct AutoencoderOptions {
  std::string views = "out/nbv/estimator/views";
  std::string out = "out/nbv/autoencoder";
  std::string config;
  int epochs = 0;
  int latent = 0;
};

// `nbv autoencoder`: the state's image encoder, trained on a cube view set.
CommandResult RunAutoencoder(const AutoencoderOptions& settings, const GlobalOptions& options) {
  nbv::ViewAutoencoderConfig config;
  if (!settings.config.empty()) {
    config = nbv::ViewAutoencoderConfigFromJson(io::ReadJsonFile(settings.config), settings.config);
  }
  if (settings.epochs > 0) config.training.epochs = settings.epochs;
  if (settings.latent > 0) config.latent = settings.latent;
  config.ValidateOrThrow();
  at::set_num_threads(options.threads > 0 ? options.threads : core::HardwareThreads());
  core::ProgressOptions progress;
  progress.quiet = options.quiet;
  const nbv::ViewAutoencoderSummary summary =
      nbv::TrainViewAutoencoder(config, settings.views, settings.out, progress);
  CommandResult result;
  result.data = nbv::ToJson(summary);
  std::ostringstream text;
  text << "nbv autoencoder: latent " << config.latent << ", " << summary.steps << " steps on "
       << summary.train_views << " views in " << core::FormatDuration(summary.seconds) << " ("
       << summary.stop_reason << ")\n"
       << "  held-out reconstruction RMSE " << core::Fixed(summary.best_val_rmse, 1)
       << " grey levels (predicting the mean image: " << core::Fixed(summary.mean_image_rmse, 1)
       << "); on the objects' pixels " << core::Fixed(summary.best_val_rmse_object, 1) << "\n"
       << "  reconstructions: " << (fs::path(settings.out) / "reconstructions.png").string()
       << "\n";
  result.text = text.str();
  return result;
}

}  // namespace

Command RegisterNbvCommand(CLI::App& parent, GlobalOptions& options) {
  Command command;
  command.app = parent.add_subcommand(
      "nbv",
      "Next best view (thesis ch. 5): the arm world with the wrist RGB-D camera, the red-faced "
      "cube and occluders");
  command.app->require_subcommand(1);
  command.app->footer(
      "Example:\n"
      "  graspose nbv world --seed 3 --occluders 2 --out out/nbv/world\n"
      "Commands: world, estimator, autoencoder, train, eval, episode, demo. Options of every\n"
      "command: --json, --quiet, --threads, --log-level.");
  auto* settings = new WorldOptions();  // Lives as long as the process.
  CLI::App* world = command.app->add_subcommand(
      "world",
      "Build a scenario for a seed and drive the wrist camera along a scripted path: up, over "
      "the cube, then round it at 45 deg elevation; write a filmstrip (wrist camera | scene)");
  world->footer(
      "Example:\n"
      "  graspose nbv world --seed 3 --occluders 1 --out out/nbv/world --json\n"
      "Output: world_SEED.png (filmstrip), world_SEED.json (config, scenario, per-step tool\n"
      "position, collisions, cube and red-face pixels seen, time per step in IK, MuJoCo and\n"
      "rendering).");
  world->add_option("--out", settings->out, "Output folder")->capture_default_str();
  world->add_option("--config", settings->config, "JSON config (ArmWorldConfig fields)")
      ->check(CLI::ExistingFile);
  world->add_option("--seed", settings->seed, "Scenario seed (>= 0)")
      ->check(AtLeast(0))
      ->capture_default_str();
  world
      ->add_option("--occluders", settings->occluders,
                   "Occluding boxes: 0, 1 (between cube and robot) or 2 (default: the config's, 0)")
      ->check(IntRange(0, 2));
  world->add_option("--frames", settings->frames, "Filmstrip tiles")
      ->check(IntRange(1, 100))
      ->capture_default_str();
  AddGlobalFlags(*world, options);
  DescribeThreads(*world, "unused (the world renders on one thread)");

  auto* estimator_settings = new EstimatorOptions();  // Lives as long as the process.
  CLI::App* estimator = command.app->add_subcommand(
      "estimator",
      "Render views of the cube round random scenarios and train the pose estimator on them "
      "(a ResNet with the SVD rotation layer, the geodesic loss over the cube's symmetry); "
      "every epoch's model is kept");
  estimator->footer(
      "Example:\n"
      "  graspose nbv estimator --views 4000 --epochs 25 --out out/nbv/estimator\n"
      "Output: views/ (cube_views.json, shard_NNNN.bin), estimator/ (model/, epochs/epoch_K/,\n"
      "checkpoint/, metrics.jsonl, curve.png). Rerun to resume. --config JSON:\n"
      "{\"views\": CubeViewsConfig fields, \"estimator\": CubeEstimatorConfig fields}.");
  estimator->add_option("--out", estimator_settings->out, "Output folder")->capture_default_str();
  estimator->add_option("--config", estimator_settings->config, "JSON config")
      ->check(CLI::ExistingFile);
  estimator->add_option("--views", estimator_settings->views, "Views to render (default 4000)")
      ->check(IntRange(2, 1000000));
  estimator->add_option("--epochs", estimator_settings->epochs, "Training epochs (default 25)")
      ->check(IntRange(1, 1000));
  AddGlobalFlags(*estimator, options);
  DescribeThreads(*estimator, "libtorch threads for training (0: one per core)");

  auto* ae_settings = new AutoencoderOptions();  // Lives as long as the process.
  CLI::App* autoencoder = command.app->add_subcommand(
      "autoencoder",
      "Train the state's image autoencoder (thesis Fig. 5.3) on a cube view set: its latent, "
      "with the joints, is what the policy observes");
  autoencoder->footer(
      "Example:\n"
      "  graspose nbv autoencoder --views out/nbv/estimator/views --latent 32 \\\n"
      "      --out out/nbv/autoencoder\n"
      "Output: model/, checkpoint/, metrics.jsonl, curve.png, reconstructions.png (held-out\n"
      "views above their reconstructions). Rerun to resume. --config: ViewAutoencoderConfig.");
  autoencoder->add_option("--views", ae_settings->views, "A cube view set (nbv estimator's views/)")
      ->capture_default_str();
  autoencoder->add_option("--out", ae_settings->out, "Output folder")->capture_default_str();
  autoencoder->add_option("--config", ae_settings->config, "JSON config")->check(CLI::ExistingFile);
  autoencoder->add_option("--epochs", ae_settings->epochs, "Epochs (default 20)")
      ->check(IntRange(1, 1000));
  autoencoder->add_option("--latent", ae_settings->latent, "Latent values (default 32)")
      ->check(IntRange(2, 1024));
  AddGlobalFlags(*autoencoder, options);
  DescribeThreads(*autoencoder, "libtorch threads for training (0: one per core)");
  auto* subcommands = new std::vector<NbvSubcommand>();  // Lives as long as the process.
  RegisterNbvAgentCommands(*command.app, options, subcommands);
  RegisterNbvDemoCommand(*command.app, options, subcommands);
  AddGlobalFlags(*command.app, options);
  command.run = [settings, world, estimator_settings, estimator, ae_settings, autoencoder,
                 subcommands, &options] {
    if (estimator->parsed()) return RunEstimator(*estimator_settings, options);
    if (autoencoder->parsed()) return RunAutoencoder(*ae_settings, options);
    for (const NbvSubcommand& subcommand : *subcommands) {
      if (subcommand.app->parsed()) return subcommand.run();
    }
    GRASPOSE_CHECK_INTERNAL(world->parsed(), "nbv: no subcommand ran");
    return RunWorld(*settings, options);
  };
  return command;
}

}  // namespace graspose::app
