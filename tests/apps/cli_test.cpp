// End-to-end tests of the graspose executable: exit codes, --help, --json and error messages.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "graspose/io/atomic_file.h"
#include "graspose/io/image_io.h"
#include "support/common/cli_run.h"
#include "support/common/temp_dir.h"

namespace graspose {
namespace {

using ::testing::HasSubstr;

using testing::RunCli;
using testing::RunResult;

constexpr const char* kCommands[] = {"version",
                                     "render-demo",
                                     "camera",
                                     "board",
                                     "calibrate",
                                     "sim-capture",
                                     "capture",
                                     "augment",
                                     "eval-labels",
                                     "bop-info",
                                     "train",
                                     "predict",
                                     "eval",
                                     "demo",
                                     "cloth",
                                     "cloth generate",
                                     "cloth train",
                                     "cloth edges",
                                     "cloth eval",
                                     "cloth unfold",
                                     "cloth demo",
                                     "rl",
                                     "rl pendulum",
                                     "nbv",
                                     "nbv world",
                                     "nbv estimator",
                                     "nbv autoencoder",
                                     "nbv train",
                                     "nbv eval",
                                     "nbv episode",
                                     "nbv demo"};

TEST(Cli, HelpListsSubcommands) {
  const RunResult run = RunCli("--help");
  EXPECT_EQ(run.exit_code, 0);
  for (const std::string name : kCommands) {
    EXPECT_THAT(run.out, HasSubstr(name.substr(0, name.find(' '))));  // "cloth generate": cloth
  }
}

TEST(Cli, EverySubcommandHelpHasAnExample) {
  for (const char* name : kCommands) {
    const RunResult run = RunCli(std::string(name) + " --help");
    EXPECT_EQ(run.exit_code, 0) << name;
    EXPECT_THAT(run.out, HasSubstr("Example")) << name;
    EXPECT_THAT(run.out, HasSubstr("--json")) << name;
  }
}

TEST(Cli, VersionJsonIsOneDocument) {
  const RunResult run = RunCli("version --json");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json result = nlohmann::json::parse(run.out);
  EXPECT_TRUE(result.contains("version"));
}

TEST(Cli, NoOrUnknownSubcommandIsAUserError) {
  EXPECT_EQ(RunCli("").exit_code, 1);
  const RunResult run = RunCli("fly");
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.err, HasSubstr("fly"));
}

TEST(Cli, AnOptionOutOfRangeSaysTheRangeInShort) {
  const RunResult frames = RunCli("sim-capture --out /nonexistent/x --frames -5");
  EXPECT_EQ(frames.exit_code, 1);
  EXPECT_THAT(frames.err, HasSubstr("--frames: -5 is not in [1, 1000000]"));
  EXPECT_LT(frames.err.size(), 300u) << frames.err;
  const RunResult threads = RunCli("version --threads 2000");
  EXPECT_EQ(threads.exit_code, 1);
  EXPECT_THAT(threads.err, HasSubstr("2000 is not in [0, 1024]"));
  const RunResult seed = RunCli("sim-capture --out /nonexistent/x --seed 1.5");
  EXPECT_THAT(seed.err, HasSubstr("1.5 is not a whole number"));
}

TEST(Cli, ClothGenerateFilmsADatasetAndNamesABadCloth) {
  testing::TempDir dir;
  io::WriteFileAtomically(dir / "tiny.json",
                          R"({"world": {"image_width_px": 128, "image_height_px": 106,
                                        "focal_px": 91.25},
                              "initial_settle_s": 1.0, "settle_s": 0.1,
                              "edges": {"min_component_px": 10}})");
  const RunResult run = RunCli("cloth generate --config " + (dir / "tiny.json").string() +
                               " --cloth D --rounds 1 --frames-per-turn 1 --quiet --json --out " +
                               (dir / "d").string());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json result = nlohmann::json::parse(run.out);
  EXPECT_EQ(result.at("cloth"), "D");
  EXPECT_EQ(result.at("rounds"), 1);
  const RunResult bad = RunCli("cloth generate --cloth E --out " + (dir / "e").string());
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_THAT(bad.err, HasSubstr("cloth \"E\" is not built in"));
  EXPECT_EQ(std::count(bad.err.begin(), bad.err.end(), '\n'), 1) << bad.err;
}

TEST(Cli, ClothTrainEdgesAndEvalRunEndToEnd) {
  testing::TempDir dir;
  io::WriteFileAtomically(dir / "tiny.json",
                          R"({"world": {"image_width_px": 128, "image_height_px": 106,
                                        "focal_px": 91.25},
                              "initial_settle_s": 1.0, "settle_s": 0.1,
                              "edges": {"min_component_px": 10}})");
  const std::string data = (dir / "d").string();
  ASSERT_EQ(RunCli("cloth generate --config " + (dir / "tiny.json").string() +
                   " --cloth D --rounds 2 --frames-per-turn 2 --quiet --out " + data)
                .exit_code,
            0);
  io::WriteFileAtomically(dir / "train.json",
                          R"({"model": {"edges": {"min_component_px": 10},
                                        "input": {"local_px_per_m": 91.25, "global_px_per_m": 45.6,
                                                  "global_width_px": 64, "global_height_px": 64},
                                        "global_net": {"base_channels": 4}},
                              "local": {"steps": 3, "batch_size": 8, "eval_every": 3},
                              "global": {"steps": 2, "batch_size": 1, "eval_every": 2},
                              "val_fraction": 0.5, "val_patches": 64})");
  const std::string model = (dir / "run").string();
  const RunResult train = RunCli("cloth train --data " + data + " --config " +
                                 (dir / "train.json").string() + " --quiet --json --out " + model);
  ASSERT_EQ(train.exit_code, 0) << train.err;
  EXPECT_EQ(nlohmann::json::parse(train.out).at("local").at("steps"), 3);

  const RunResult edges = RunCli("cloth edges --model " + model + " --dataset " + data +
                                 " --frame 0 --quiet --json --out " + (dir / "view").string());
  ASSERT_EQ(edges.exit_code, 0) << edges.err;
  const nlohmann::json frames = nlohmann::json::parse(edges.out).at("frames");
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_TRUE(std::filesystem::exists(frames[0].at("overlay").get<std::string>()));
  EXPECT_GT(frames[0].at("edge_pixels").get<int>(), 0);
  EXPECT_EQ(frames[0].at("corners").size(), 2u);

  // One short unfolding episode with the model, then bad configs: one line naming the value.
  io::WriteFileAtomically(dir / "unfold.json",
                          R"({"world": {"image_width_px": 128, "image_height_px": 106,
                                        "focal_px": 91.25},
                              "edges": {"min_component_px": 10},
                              "initial_settle_s": 0.5, "action_settle_s": 0.2})");
  io::WriteFileAtomically(dir / "small_cloth.json",
                          R"({"name": "small", "width_m": 0.27, "height_m": 0.27})");
  const RunResult unfold =
      RunCli("cloth unfold --perception classifier --model " + model + " --config " +
             (dir / "unfold.json").string() + " --cloth " + (dir / "small_cloth.json").string() +
             " --max-actions 1 --workers 2 --quiet --json --out " + (dir / "unfold").string());
  ASSERT_EQ(unfold.exit_code, 0) << unfold.err;
  EXPECT_EQ(nlohmann::json::parse(unfold.out).at("attempts"), 1);
  EXPECT_EQ(nlohmann::json::parse(unfold.out).at("cloth"), "small");
  EXPECT_TRUE(std::filesystem::exists(dir / "unfold" / "episode_1.json"));
  io::WriteFileAtomically(dir / "zero.json", R"({"max_actions": 0})");
  const RunResult zero = RunCli("cloth unfold --config " + (dir / "zero.json").string() +
                                " --out " + (dir / "zero").string());
  EXPECT_EQ(zero.exit_code, 1);
  EXPECT_THAT(zero.err, HasSubstr("max_actions (0) must be in [1, 200]"));
  EXPECT_EQ(std::count(zero.err.begin(), zero.err.end(), '\n'), 1) << zero.err;
  io::WriteFileAtomically(dir / "reach.json", R"({"free_reach_m": 0.2})");
  const RunResult reach = RunCli("cloth unfold --config " + (dir / "reach.json").string() +
                                 " --out " + (dir / "reach").string());
  EXPECT_THAT(reach.err, HasSubstr("an unreachable gripper pose"));
  const RunResult other = RunCli("cloth unfold --perception classifier --model " +
                                 (dir / "none").string() + " --out " + (dir / "o").string());
  EXPECT_THAT(other.err, HasSubstr("edge_model.json is missing"));

  const RunResult eval = RunCli("cloth eval --model " + model + " --data " + data +
                                " --quiet --json --out " + (dir / "eval").string());
  ASSERT_EQ(eval.exit_code, 0) << eval.err;
  EXPECT_TRUE(std::filesystem::exists(dir / "eval" / "edge_eval.md"));

  // A colour image given as depth, and a missing camera: one line naming the problem.
  io::WriteImage(dir / "colour.png", cv::Mat(106, 128, CV_8UC3, cv::Scalar(1, 2, 3)));
  io::WriteFileAtomically(dir / "cam.json",
                          R"({"fx": 91.25, "fy": 91.25, "cx": 63.5, "cy": 52.5, "width": 128,
                              "height": 106, "depth_scale": 1.0})");
  const RunResult colour =
      RunCli("cloth edges --model " + model + " --depth " + (dir / "colour.png").string() +
             " --camera " + (dir / "cam.json").string() + " --out " + (dir / "x").string());
  EXPECT_NE(colour.exit_code, 0);
  EXPECT_THAT(colour.err, HasSubstr("colour.png"));
  EXPECT_EQ(std::count(colour.err.begin(), colour.err.end(), '\n'), 1) << colour.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "x"));
  const RunResult no_camera =
      RunCli("cloth edges --model " + model + " --depth " + (dir / "colour.png").string());
  EXPECT_THAT(no_camera.err, HasSubstr("--camera FILE is needed"));
  const RunResult no_model =
      RunCli("cloth edges --model " + (dir / "none").string() + " --dataset " + data);
  EXPECT_THAT(no_model.err, HasSubstr("edge_model.json is missing"));
}

// The cloth demo's quick variant: every stage once, the report's three tables, and a rerun that
// resumes every stage instead of redoing it.
TEST(Cli, ClothDemoQuickWritesTheTablesAndResumes) {
  testing::TempDir dir;
  const std::string out = (dir / "demo").string();
  const RunResult first = RunCli("cloth demo --quick --quiet --json --out " + out);
  ASSERT_EQ(first.exit_code, 0) << first.err;
  const nlohmann::json result = nlohmann::json::parse(first.out);
  EXPECT_EQ(result.at("unseen").size(), 4u);
  EXPECT_EQ(result.at("training").at("classifier").at("attempts"), 1);
  const std::string report = io::ReadFileToString(dir / "demo" / "cloth_demo_report.md");
  for (const char* part : {"Table 4.3", "Table 4.4", "Table 4.5", "lateral extreme", "| D |"})
    EXPECT_THAT(report, HasSubstr(part)) << part;
  const auto written = std::filesystem::last_write_time(dir / "demo" / "unfold" /
                                                        "training_classifier" / "episode_1.json");
  const RunResult again = RunCli("cloth demo --quick --quiet --json --out " + out);
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(std::filesystem::last_write_time(dir / "demo" / "unfold" / "training_classifier" /
                                             "episode_1.json"),
            written);
  EXPECT_EQ(nlohmann::json::parse(again.out).at("training"), result.at("training"));
}

TEST(Cli, BadCameraFileIsOneLineNamingTheFile) {
  testing::TempDir dir;
  io::WriteFileAtomically(dir / "cam.yml", "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n");
  const RunResult run = RunCli("camera --camera " + (dir / "cam.yml").string());
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.err, HasSubstr("cam.yml"));
  EXPECT_THAT(run.err, HasSubstr("camera_matrix"));
  EXPECT_EQ(std::count(run.err.begin(), run.err.end(), '\n'), 1) << run.err;
}

TEST(Cli, CameraConvertsRealTutorialCalibration) {
  testing::TempDir dir;
  const auto yml = testing::TestDataDir() / "aruco_tutorial/camera/tutorial_camera_charuco.yml";
  const RunResult run =
      RunCli("camera --json --camera " + yml.string() + " --write " + (dir / "c.yml").string());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json result = nlohmann::json::parse(run.out);
  EXPECT_GT(result["intrinsics"]["fx"].get<double>(), 0);
  const RunResult again = RunCli("camera --json --camera " + (dir / "c.yml").string());
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(nlohmann::json::parse(again.out)["intrinsics"], result["intrinsics"]);
}

TEST(Cli, CameraRefusesToDropDistortionIntoBopJson) {
  testing::TempDir dir;
  const auto yml = testing::TestDataDir() / "aruco_tutorial/camera/tutorial_camera_charuco.yml";
  const RunResult run =
      RunCli("camera --camera " + yml.string() + " --write " + (dir / "c.json").string());
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.err, HasSubstr("distortion"));
  EXPECT_FALSE(std::filesystem::exists(dir / "c.json"));
}

TEST(Cli, RenderDemoWritesImagesAndJson) {
  testing::TempDir dir;
  const RunResult run = RunCli("render-demo --json --quiet --width 160 --height 120 --out " +
                               (dir / "demo").string());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json result = nlohmann::json::parse(run.out);
  EXPECT_TRUE(std::filesystem::exists(dir / "demo/rgb.png"));
  EXPECT_TRUE(std::filesystem::exists(dir / "demo/depth.png"));
  EXPECT_TRUE(std::filesystem::exists(dir / "demo/scene.json"));
  int visible = 0;
  for (const auto& [name, pixels] : result["visible_pixels"].items()) visible += pixels.get<int>();
  EXPECT_GT(visible, 0);
}

TEST(Cli, RenderDemoRejectsBadSizeNamingTheField) {
  testing::TempDir dir;
  const RunResult run = RunCli("render-demo --width 3 --out " + (dir / "demo").string());
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.err, HasSubstr("width_px"));
}

// calibrate on the tutorial's four ChArUco photos: the camera file capture reads, the report,
// the coverage picture and BOP camera.json; then the one-line errors.
TEST(Cli, CalibrateWritesTheCameraAndReportAndNamesBadInput) {
  testing::TempDir dir;
  const auto images = testing::TestDataDir() / "aruco_tutorial" / "images";
  std::filesystem::create_directories(dir / "photos");
  for (int i = 0; i < 4; ++i) {
    const std::string name = "img_0" + std::to_string(i) + ".jpg";
    std::filesystem::copy_file(images / name, dir / "photos" / name);
  }
  io::WriteFileAtomically(dir / "board.json",
                          R"({"type": "charuco", "squares_x": 5, "squares_y": 7,
                              "square_length_m": 0.04, "marker_length_m": 0.02,
                              "dictionary": "DICT_6X6_250"})");
  const std::string base = "calibrate --quiet --board " + (dir / "board.json").string();
  RunResult run = RunCli(base + " --input " + (dir / "photos").string() + " --out " +
                         (dir / "camera.yml").string() + " --bop-camera " +
                         (dir / "camera.json").string() + " --json");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json report = nlohmann::json::parse(run.out);
  EXPECT_EQ(report.at("counts").at("used"), 4);
  EXPECT_LT(report.at("rms_px").get<double>(), 0.3);
  for (const char* file :
       {"camera.yml", "camera.json", "camera_calibration.json", "camera_coverage.png"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / file)) << file;
  }
  // capture reads the camera file.
  EXPECT_THAT(io::ReadFileToString(dir / "camera.yml"), ::testing::HasSubstr("camera_matrix"));
  // Too few views.
  std::filesystem::create_directories(dir / "one");
  std::filesystem::copy_file(images / "img_00.jpg", dir / "one" / "img_00.jpg");
  run =
      RunCli(base + " --input " + (dir / "one").string() + " --out " + (dir / "one.yml").string());
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.err, HasSubstr("only 1 usable view (1 frame); calibration needs at least 3"));
  EXPECT_FALSE(std::filesystem::exists(dir / "one.yml"));
  // The board not found (a grid board file for ChArUco photos).
  io::WriteFileAtomically(dir / "grid.json",
                          R"({"type": "grid", "markers_x": 5, "markers_y": 7,
                              "marker_length_m": 0.04, "marker_separation_m": 0.01,
                              "dictionary": "DICT_4X4_50"})");
  run = RunCli("calibrate --quiet --board " + (dir / "grid.json").string() + " --input " +
               (dir / "photos").string() + " --out " + (dir / "grid.yml").string());
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.err, HasSubstr("board not found in any of the 4 frames"));
  // Mixed sizes.
  const cv::Mat small = io::ReadColorImage(images / "img_01.jpg")(cv::Rect(0, 0, 320, 240));
  io::WriteImage(dir / "one" / "img_01.png", small.clone());
  run = RunCli(base + " --input " + (dir / "one").string() + " --out " +
               (dir / "mixed.yml").string());
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.err, HasSubstr("mixed image sizes"));
  EXPECT_THAT(run.err, HasSubstr("img_01.png is 320 x 240 px but img_00.jpg is 640 x 480 px"));
}

TEST(Cli, BopInfoOnMissingScenesIsAUserError) {
  testing::TempDir dir;
  std::filesystem::create_directories(dir / "test");
  const RunResult run = RunCli("bop-info --input " + dir.path().string());
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.err, HasSubstr("no BOP scenes"));
}

}  // namespace
}  // namespace graspose

namespace graspose {
namespace {

// The README's capture flow, small: simulate a session, label it, augment it, score the labels.
TEST(Cli, CaptureFlowEndToEnd) {
  testing::TempDir dir;
  const std::string session = (dir / "session").string();
  const std::string labels = (dir / "labels").string();
  RunResult run = RunCli(
      "sim-capture --quiet --object tool --frames 6 --width 320 --height 240 "
      "--seed 3 --out " +
      session);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  run = RunCli("capture --quiet --json --input " + session + "/frames --camera " + session +
               "/camera.yml --board " + session + "/board.json --object " + session +
               "/object.json --out " + labels);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  run = RunCli("augment --quiet --variants 2 --input " + labels + "/train --out " +
               (dir / "augmented/train").string());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  run = RunCli("eval-labels --json --labels " + labels + " --ground-truth " + session);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json result = nlohmann::json::parse(run.out);
  EXPECT_GE(result["labelled_fraction"].get<double>(), 0.5) << run.out;
  // Sub-millimetre labels are typical (docs/BENCHMARKS.md); 5 mm is the issue's p95 bar.
  EXPECT_LT(result["translation_error_mm"]["max"].get<double>(), 5.0) << run.out;
}

TEST(Cli, CaptureWithWrongDictionarySaysSo) {
  testing::TempDir dir;
  const std::string session = (dir / "session").string();
  RunResult run =
      RunCli("sim-capture --quiet --frames 2 --width 320 --height 240 --out " + session);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  nlohmann::json board = nlohmann::json::parse(io::ReadFileToString(dir / "session/board.json"));
  board["dictionary"] = "DICT_4X4_50";
  io::WriteFileAtomically(dir / "board4.json", board.dump());
  run = RunCli("capture --quiet --input " + session + "/frames --camera " + session +
               "/camera.yml --board " + (dir / "board4.json").string() + " --object " + session +
               "/object.json --out " + (dir / "labels").string());
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.err, HasSubstr("dictionary"));
}

// SAC on a short Pendulum: trains, evaluates, resumes as done, evaluates the saved policy; bad
// configs and a missing policy get one line naming the value.
TEST(Cli, RlPendulumTrainsEvaluatesAndNamesBadInput) {
  testing::TempDir dir;
  io::WriteFileAtomically(dir / "tiny.json", R"({"training": {"sac": {"hidden": [16, 16],
      "batch_size": 32}, "learning_starts": 50, "eval_every": 100, "eval_episodes": 1},
      "pendulum": {"horizon": 50}})");
  const std::string out = (dir / "run").string();
  const std::string common = " --config " + (dir / "tiny.json").string() + " --out " + out;
  const RunResult run = RunCli("rl pendulum --seeds 4 --steps 200 --quiet --json" + common);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json result = nlohmann::json::parse(run.out);
  ASSERT_EQ(result.at("runs").size(), 1u);
  EXPECT_EQ(result.at("runs")[0].at("evaluations").size(), 2u);  // at 100 and 200
  EXPECT_TRUE(std::filesystem::exists(dir / "run" / "pendulum_eval.png"));
  EXPECT_TRUE(std::filesystem::exists(dir / "run" / "seed_4" / "checkpoint" / "replay.bin"));
  const RunResult policy =
      RunCli("rl pendulum --seeds 4 --json --policy " + out + "/seed_4" + common);
  ASSERT_EQ(policy.exit_code, 0) << policy.err;
  EXPECT_EQ(nlohmann::json::parse(policy.out).at("episodes"), 1);

  io::WriteFileAtomically(dir / "zero.json", R"({"pendulum": {"horizon": 0}})");
  const RunResult zero = RunCli("rl pendulum --config " + (dir / "zero.json").string() + " --out " +
                                (dir / "z").string());
  EXPECT_EQ(zero.exit_code, 1);
  EXPECT_THAT(zero.err, HasSubstr("horizon must be >= 1 step, got 0"));
  EXPECT_EQ(std::count(zero.err.begin(), zero.err.end(), '\n'), 1) << zero.err;
  const RunResult missing = RunCli("rl pendulum --policy " + (dir / "none").string());
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_THAT(missing.err, HasSubstr("does not exist"));
  EXPECT_EQ(std::count(missing.err.begin(), missing.err.end(), '\n'), 1) << missing.err;
}

TEST(Cli, NbvWorldDrivesTheScriptedPathAndNamesBadInput) {
  testing::TempDir dir;
  io::WriteFileAtomically(dir / "small.json", R"({"image_width_px": 48, "image_height_px": 48,
                                                  "horizon": 40})");
  const RunResult run = RunCli("nbv world --seed 2 --occluders 2 --frames 4 --json --config " +
                               (dir / "small.json").string() + " --out " + dir.path().string());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json result = nlohmann::json::parse(run.out);
  EXPECT_EQ(result.at("steps"), 40);  // the horizon cuts the path
  EXPECT_EQ(result.at("scenario").at("occluders").size(), 2u);
  EXPECT_GT(result.at("timing").at("steps_per_s").get<double>(), 0.0);
  EXPECT_TRUE(std::filesystem::exists(dir / "world_2.png"));
  for (const auto& [field, message] : std::vector<std::pair<std::string, std::string>>{
           {R"({"horizon": 0})", "horizon must be >= 1 step, got 0"},
           {R"({"max_translation_m": 0})", "max_translation_m must be in (0, 0.2] m, got 0"},
           {R"({"max_rotation_rad": -1})", "max_rotation_rad must be in (0, 0.5] rad, got -1"}}) {
    io::WriteFileAtomically(dir / "bad.json", field);
    const RunResult bad = RunCli("nbv world --config " + (dir / "bad.json").string() + " --out " +
                                 dir.path().string());
    EXPECT_EQ(bad.exit_code, 1) << field;
    EXPECT_THAT(bad.err, HasSubstr(message));
    EXPECT_EQ(std::count(bad.err.begin(), bad.err.end(), '\n'), 1) << bad.err;
  }
}

TEST(Cli, NbvEstimatorRendersTrainsAndResumes) {
  testing::TempDir dir;
  io::WriteFileAtomically(dir / "tiny.json", R"({"views": {"image_px": 32, "shard_size": 5,
      "world": {"image_width_px": 64, "image_height_px": 64}},
      "estimator": {"net": {"base_width": 4}, "training": {"batch_size": 4}}})");
  const std::string command = "nbv estimator --views 12 --epochs 2 --quiet --json --config " +
                              (dir / "tiny.json").string() + " --out " + (dir / "e").string();
  const RunResult run = RunCli(command);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json result = nlohmann::json::parse(run.out);
  EXPECT_EQ(result.at("views").at("views"), 12);
  EXPECT_EQ(result.at("estimator").at("epochs").size(), 2u);
  const RunResult again = RunCli(command);
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(nlohmann::json::parse(again.out).at("views").at("views_this_run"), 0);
  EXPECT_EQ(nlohmann::json::parse(again.out).at("estimator").at("steps"),
            result.at("estimator").at("steps"));
  // The autoencoder reads 64 px views: the 32 px set is refused by name.
  const RunResult ae = RunCli("nbv autoencoder --views " + (dir / "e" / "views").string() +
                              " --out " + (dir / "ae").string());
  EXPECT_EQ(ae.exit_code, 1);
  EXPECT_THAT(ae.err, HasSubstr("does not have 64 px images"));
  io::WriteFileAtomically(dir / "bad.json", R"({"estimator": {"training": {"epochs": 0}}})");
  const RunResult bad = RunCli("nbv estimator --config " + (dir / "bad.json").string() + " --out " +
                               (dir / "b").string());
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_THAT(bad.err, HasSubstr("estimator training.epochs must be in [1, 1000], got 0"));
  EXPECT_EQ(std::count(bad.err.begin(), bad.err.end(), '\n'), 1) << bad.err;
}

TEST(Cli, NbvTrainEvalAndEpisodeRunEndToEndOnTinyNetworks) {
  testing::TempDir dir;
  const std::string world = R"("world": {"image_width_px": 64, "image_height_px": 64)";
  io::WriteFileAtomically(dir / "estimator.json", R"({"views": {"shard_size": 12, )" + world +
                                                      R"(}}, "estimator": {"net": {"base_width": 4},
      "training": {"batch_size": 4, "val_fraction": 0.25}}})");
  const RunResult estimator =
      RunCli("nbv estimator --views 12 --epochs 1 --quiet --json --config " +
             (dir / "estimator.json").string() + " --out " + (dir / "e").string());
  ASSERT_EQ(estimator.exit_code, 0) << estimator.err;
  io::WriteFileAtomically(dir / "ae.json", R"({"latent": 8, "base_channels": 4,
      "training": {"epochs": 1, "batch_size": 4, "val_fraction": 0.25}})");
  const RunResult ae =
      RunCli("nbv autoencoder --quiet --json --config " + (dir / "ae.json").string() + " --views " +
             (dir / "e" / "views").string() + " --out " + (dir / "ae").string());
  ASSERT_EQ(ae.exit_code, 0) << ae.err;
  const std::string networks =
      " --estimator " + (dir / "e" / "estimator").string() + " --encoder " + (dir / "ae").string();
  io::WriteFileAtomically(dir / "train.json", R"({"env": {)" + world + R"(, "horizon": 6}},
      "training": {"total_steps": 24, "learning_starts": 12, "eval_every": 24,
                   "eval_episodes": 1, "checkpoint_every": 12,
                   "sac": {"hidden": [8], "batch_size": 4}}})");
  const RunResult train =
      RunCli("nbv train --quiet --json --config " + (dir / "train.json").string() + networks +
             " --out " + (dir / "train").string());
  ASSERT_EQ(train.exit_code, 0) << train.err;
  const nlohmann::json trained = nlohmann::json::parse(train.out);
  EXPECT_EQ(trained.at("run").at("steps"), 24);
  EXPECT_GT(trained.at("env_timing_per_view").at("render_ms").get<double>(), 0.0);
  EXPECT_TRUE(std::filesystem::exists(dir / "train" / "occ_0" / "returns.png"));
  // The 1-occluder policy from the 0-occluder one's networks.
  const RunResult from =
      RunCli("nbv train --quiet --json --occluders 1 --config " + (dir / "train.json").string() +
             networks + " --init-from " + (dir / "train" / "occ_0").string() + " --out " +
             (dir / "train").string());
  ASSERT_EQ(from.exit_code, 0) << from.err;

  const std::string eval =
      "nbv eval --quiet --json --occluders 0,1 --episodes 2 --chunk 1 "
      "--fig-epochs 1 --fig-episodes 2 --workers 2 --train " +
      (dir / "train").string() + networks + " --out " + (dir / "eval").string();
  const RunResult table = RunCli(eval);
  ASSERT_EQ(table.exit_code, 0) << table.err;
  const nlohmann::json result = nlohmann::json::parse(table.out);
  EXPECT_EQ(result.at("table_5_1").size(), 8u);  // 4 policies x 2 scenarios
  for (const nlohmann::json& row : result.at("table_5_1")) {
    EXPECT_EQ(row.at("episodes"), 2);
    EXPECT_LE(row.at("ci95_low_rad").get<double>(), row.at("mean_rad").get<double>());
    EXPECT_GE(row.at("ci95_high_rad").get<double>(), row.at("mean_rad").get<double>());
  }
  EXPECT_EQ(result.at("fig_5_7").size(), 1u);
  EXPECT_TRUE(std::filesystem::exists(dir / "eval" / "table_5_1.md"));
  EXPECT_TRUE(std::filesystem::exists(dir / "eval" / "fig_5_7.png"));
  // Rerun: every chunk is on disk, the table is the same.
  const RunResult again = RunCli(eval);
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(nlohmann::json::parse(again.out).at("table_5_1"), result.at("table_5_1"));

  const RunResult episode =
      RunCli("nbv episode --quiet --json --policy learned --seed 3 --frames 4 --train " +
             (dir / "train").string() + networks + " --out " + (dir / "ep").string() + " --video " +
             (dir / "ep.avi").string());
  ASSERT_EQ(episode.exit_code, 0) << episode.err;
  const nlohmann::json played = nlohmann::json::parse(episode.out);
  EXPECT_EQ(played.at("views").size(), 7u);  // the start view and 6 steps
  EXPECT_TRUE(std::filesystem::exists(dir / "ep" / "episode_learned_occ0_seed3.png"));
  EXPECT_GT(std::filesystem::file_size(dir / "ep.avi"), 0u);
}

TEST(Cli, NbvAgentCommandsNameBadInput) {
  testing::TempDir dir;
  for (const auto& [config, message] : std::vector<std::pair<std::string, std::string>>{
           {R"({"env": {"reward": {"k_d": -0.5}}})", "k_d"},
           {R"({"env": {"world": {"horizon": 0}}})", "horizon must be >= 1 step, got 0"},
           {R"({"policy": {}})", "unknown field \"policy\" (expected env, training)"}}) {
    io::WriteFileAtomically(dir / "bad.json", config);
    const RunResult bad = RunCli("nbv train --config " + (dir / "bad.json").string() + " --out " +
                                 (dir / "t").string());
    EXPECT_EQ(bad.exit_code, 1) << config;
    EXPECT_THAT(bad.err, HasSubstr(message));
    EXPECT_EQ(std::count(bad.err.begin(), bad.err.end(), '\n'), 1) << bad.err;
  }
  const RunResult horizon = RunCli("nbv train --horizon 0");
  EXPECT_NE(horizon.exit_code, 0);
  EXPECT_THAT(horizon.err, HasSubstr("--horizon"));
  const RunResult missing =
      RunCli("nbv eval --train " + (dir / "none").string() + " --out " + (dir / "e").string());
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_THAT(missing.err, HasSubstr("no trained policy for 0 occluder(s)"));
  EXPECT_EQ(std::count(missing.err.begin(), missing.err.end(), '\n'), 1) << missing.err;
  const RunResult policy = RunCli("nbv episode --policy spiral --out " + (dir / "p").string());
  EXPECT_EQ(policy.exit_code, 1);
  EXPECT_THAT(policy.err, HasSubstr("unknown view policy \"spiral\""));
  const RunResult no_run =
      RunCli("nbv episode --train " + (dir / "none").string() + " --out " + (dir / "p").string());
  EXPECT_EQ(no_run.exit_code, 1);
  EXPECT_THAT(no_run.err, HasSubstr("no trained policy"));
}

}  // namespace
}  // namespace graspose
