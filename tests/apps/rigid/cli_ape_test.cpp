// train, predict and eval through the graspose executable, on the synthetic APE dataset.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <torch/torch.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "graspose/io/atomic_file.h"
#include "graspose/io/camera_file.h"
#include "graspose/io/json_config.h"
#include "graspose/learn/checkpoint.h"
#include "graspose/rigid/ape/ape_config.h"
#include "graspose/rigid/ape/ape_network.h"
#include "graspose/rigid/ape/ape_train.h"
#include "graspose/rigid/object/object.h"
#include "support/common/cli_run.h"
#include "support/common/temp_dir.h"
#include "support/rigid/ape_synthetic.h"

namespace graspose {
namespace {

using ::testing::HasSubstr;
using testing::RunCli;
using testing::RunResult;

class CliApeTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    testing::WriteSyntheticApeSplit(dir_->path() / "data" / "train", 12, 3);
    rigid::WriteObjectFile(dir_->path() / "object.json", testing::SyntheticApeObject());
    io::WriteJsonFile(dir_->path() / "tiny.json", rigid::ToJson(testing::TinyApeTrainConfig(4)));
    io::WriteCameraFile(dir_->path() / "camera.yml", testing::SyntheticApeCamera());
    const RunResult run =
        RunCli("train --input " + Path("data") + " --object " + Path("object.json") + " --config " +
               Path("tiny.json") + " --out " + Path("model") + " --quiet --json");
    train_exit_ = run.exit_code;
    train_out_ = run.out + run.err;
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static std::string Path(const std::string& name) { return (dir_->path() / name).string(); }
  static testing::TempDir* dir_;
  static int train_exit_;
  static std::string train_out_;
};
testing::TempDir* CliApeTest::dir_ = nullptr;
int CliApeTest::train_exit_ = -1;
std::string CliApeTest::train_out_;

TEST_F(CliApeTest, TrainWritesAModelAndReportsJson) {
  ASSERT_EQ(train_exit_, 0) << train_out_;
  EXPECT_THAT(train_out_, HasSubstr("\"stop_reason\": \"completed\""));
  EXPECT_TRUE(std::filesystem::exists(Path("model") + "/model/manifest.json"));
}

TEST_F(CliApeTest, PredictOnABopSplitWritesLinesOverlaysAndResultsCsv) {
  ASSERT_EQ(train_exit_, 0) << train_out_;
  const RunResult run =
      RunCli("predict --model " + Path("model") + " --input " + Path("data/train") + " --out " +
             Path("pred") + " --overlay --min-score 0 --quiet --json");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(nlohmann::json::parse(run.out).at("frames"), 12);
  std::ifstream lines(Path("pred") + "/predictions.jsonl");
  int count = 0;
  for (std::string line; std::getline(lines, line);) {
    const nlohmann::json frame = nlohmann::json::parse(line);
    EXPECT_TRUE(frame.contains("X_CO")) << line;
    EXPECT_TRUE(frame.contains("grasps")) << line;
    ++count;
  }
  EXPECT_EQ(count, 12);
  const std::string csv = io::ReadFileToString(Path("pred") + "/results_ape.csv");
  EXPECT_THAT(csv, HasSubstr("scene_id,im_id,obj_id,score,R,t,time"));
  EXPECT_TRUE(std::filesystem::exists(Path("pred") + "/overlays/000000_000000.jpg"));

  // The CSV scores with eval.
  const RunResult eval =
      RunCli("eval --predictions " + Path("pred") + "/results_ape.csv" + " --ground-truth " +
             Path("data/train") + " --out " + Path("eval_csv") + " --quiet");
  ASSERT_EQ(eval.exit_code, 0) << eval.err;
  EXPECT_THAT(eval.out, HasSubstr("5cm/5deg"));
}

TEST_F(CliApeTest, PredictStreamsAnImageFolderWithRobotFrameGrasps) {
  ASSERT_EQ(train_exit_, 0) << train_out_;
  io::WriteFileAtomically(Path("X_RC.json"), R"({"R": [1,0,0, 0,1,0, 0,0,1], "t_m": [0.5, 0, 0]})");
  const RunResult run = RunCli("predict --model " + Path("model") + " --input " +
                               Path("data/train/000000/rgb") + " --camera " + Path("camera.yml") +
                               " --stream --min-score 0 --robot-from-camera " + Path("X_RC.json"));
  ASSERT_EQ(run.exit_code, 0) << run.err;
  std::istringstream lines(run.out);
  int count = 0;
  for (std::string line; std::getline(lines, line);) {
    const nlohmann::json frame = nlohmann::json::parse(line);
    ASSERT_TRUE(frame.contains("X_RO")) << line;
    // X_RC only translates by 0.5 m in x.
    const double x_C = frame["X_CO"]["t_m"][0];
    const double x_R = frame["X_RO"]["t_m"][0];
    EXPECT_NEAR(x_R - x_C, 0.5, 1e-9);
    ASSERT_EQ(frame["grasps"].size(), 1u);
    EXPECT_TRUE(frame["grasps"][0].contains("pregrasp_R"));
    ++count;
  }
  EXPECT_EQ(count, 12);
}

TEST_F(CliApeTest, EvalWithTheModelWritesTheTables) {
  ASSERT_EQ(train_exit_, 0) << train_out_;
  const RunResult run = RunCli("eval --model " + Path("model") + " --ground-truth " +
                               Path("data/train") + " --out " + Path("eval") + " --quiet");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_THAT(run.out, HasSubstr("block"));
  for (const char* file : {"eval.md", "eval.json", "instances.csv", "results_ape.csv"}) {
    EXPECT_TRUE(std::filesystem::exists(Path("eval") + "/" + file)) << file;
  }
  EXPECT_THAT(io::ReadFileToString(Path("eval") + "/eval.md"), HasSubstr("box"));
  // True boxes, taken as exact or refined by the model: the refined crops give other poses.
  const std::string truth = "eval --model " + Path("model") + " --ground-truth " +
                            Path("data/train") + " --ground-truth-boxes --quiet --out ";
  ASSERT_EQ(RunCli(truth + Path("eval_exact")).exit_code, 0);
  ASSERT_EQ(RunCli(truth + Path("eval_refined") + " --refine-boxes").exit_code, 0);
  // The poses of results_ape.csv (each line without its last field, the time).
  auto poses = [&](const std::string& dir) {
    std::istringstream lines(io::ReadFileToString(Path(dir) + "/results_ape.csv"));
    std::string line, out;
    while (std::getline(lines, line)) out += line.substr(0, line.rfind(',')) + "\n";
    return out;
  };
  const std::string exact = poses("eval_exact");
  EXPECT_GT(exact.size(), 100u);
  EXPECT_NE(poses("eval_refined"), exact);
  // --refine-boxes needs --ground-truth-boxes.
  const RunResult alone = RunCli("eval --model " + Path("model") + " --ground-truth " +
                                 Path("data/train") + " --refine-boxes --out " + Path("eval_bad"));
  EXPECT_EQ(alone.exit_code, 1);
  EXPECT_THAT(alone.err, HasSubstr("--ground-truth-boxes"));
  // --threads sets libtorch's threads for the evaluation.
  const RunResult threads =
      RunCli("eval --model " + Path("model") + " --ground-truth " + Path("data/train") + " --out " +
             Path("eval_threads") + " --threads 3 --log-level info");
  ASSERT_EQ(threads.exit_code, 0) << threads.err;
  EXPECT_THAT(threads.err, HasSubstr("3 threads"));
}

TEST_F(CliApeTest, BadInputsAreOneLineUserErrors) {
  ASSERT_EQ(train_exit_, 0) << train_out_;
  // A folder of images needs intrinsics.
  RunResult run = RunCli("predict --model " + Path("model") + " --input " +
                         Path("data/train/000000/rgb") + " --out " + Path("p2"));
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.err, HasSubstr("--camera"));
  // Intrinsics of another size.
  camera::Intrinsics other = testing::SyntheticApeCamera();
  other.width_px = 640;
  other.height_px = 480;
  io::WriteCameraFile(Path("other.yml"), other);
  run = RunCli("predict --model " + Path("model") + " --input " + Path("data/train/000000/rgb") +
               " --camera " + Path("other.yml") + " --out " + Path("p3"));
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.err, HasSubstr("640x480"));
  // Not a model folder.
  run = RunCli("predict --model " + Path("data") + " --input " + Path("data/train") + " --out " +
               Path("p4"));
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.err, HasSubstr("manifest.json"));
  // An empty dataset.
  std::filesystem::create_directories(Path("empty"));
  run = RunCli("train --input " + Path("empty") + " --object " + Path("object.json") + " --out " +
               Path("m2"));
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_THAT(run.err, HasSubstr("no BOP scenes"));
}

// A dataset as BOP ships LINEMOD and LM-O: several objects per image, no masks, millimetre
// meshes with vertex colours, the models' origin at their centre. bop-info reads it and writes
// the object files; train learns one object among its neighbours; eval scores it with the mesh.
TEST(CliBop, LinemodLayoutWithoutMasksTrainsAndEvaluates) {
  testing::TempDir dir;
  const std::string root = (dir / "lm").string();
  testing::WriteSyntheticLinemodDataset(root, 12, 4, 5);
  RunResult run = RunCli("bop-info --input " + root +
                         " --split train --check-files --json "
                         "--write-objects " +
                         (dir / "objects").string());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json info = nlohmann::json::parse(run.out);
  EXPECT_EQ(info.at("images"), 12);
  EXPECT_EQ(info.at("missing_rgb"), 0);
  EXPECT_EQ(info.at("projected_rotations"), 0);
  EXPECT_EQ(info.at("instances_per_object"), nlohmann::json({{"1", 12}, {"2", 12}, {"3", 12}}));
  EXPECT_EQ(info.at("object_files").size(), 3u);
  // The object file keeps the model's centred box and finds the mesh (mm) beside models_info.
  const rigid::ObjectConfig object = rigid::ReadObjectFile(dir / "objects" / "obj_000002.json");
  EXPECT_EQ(object.obj_id, 2);
  EXPECT_TRUE(object.box_min_m.has_value());
  EXPECT_NEAR(object.Box().Centre().norm(), 0.0, 1e-12);
  EXPECT_NEAR(object.Box().Size().z(), 0.08, 1e-12);
  ASSERT_TRUE(object.mesh.has_value());
  EXPECT_TRUE(std::filesystem::exists(*object.mesh));
  EXPECT_DOUBLE_EQ(object.mesh_scale_to_m, 1e-3);

  const std::string tiny = (dir / "tiny.json").string();
  io::WriteJsonFile(tiny, rigid::ToJson(testing::TinyApeTrainConfig(4)));
  run = RunCli("train --input " + root + "/train --object " +
               (dir / "objects" / "obj_000002.json").string() + " --config " + tiny + " --out " +
               (dir / "model").string() + " --quiet --json");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const nlohmann::json trained = nlohmann::json::parse(run.out);
  EXPECT_EQ(trained.at("stop_reason"), "completed");
  EXPECT_EQ(trained.at("train_images").get<int>() + trained.at("val_images").get<int>(), 12);

  run = RunCli("eval --model " + (dir / "model").string() + " --ground-truth " + root +
               "/test --out " + (dir / "eval").string() + " --quiet --json");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string report = io::ReadFileToString(dir / "eval" / "eval.json");
  EXPECT_THAT(report, HasSubstr("\"model_points_source\": \"mesh\""));
  // Only object 2 is scored: 4 test images, one instance each.
  const nlohmann::json eval = nlohmann::json::parse(report);
  EXPECT_THAT(eval.dump(), HasSubstr("\"instances\":4"));
}

// Data-parallel training through the executable, two ranks on the loopback address.
class CliDistributedTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    // 48 images: 36 for training, enough for one global batch of 32.
    testing::WriteSyntheticApeSplit(dir_->path() / "data" / "train", 48, 11);
    rigid::WriteObjectFile(dir_->path() / "object.json", testing::SyntheticApeObject());
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static std::string Path(const std::string& name) { return (dir_->path() / name).string(); }
  // A tiny config at `batch_size` in `micro_batches` parts, 3 steps.
  static std::string Config(const std::string& name, int batch_size, int micro_batches) {
    nlohmann::json config = rigid::ToJson(testing::TinyApeTrainConfig(3));
    config["batch_size"] = batch_size;
    config["micro_batches"] = micro_batches;
    config["eval_every"] = 3;
    config["checkpoint_every"] = 3;
    io::WriteJsonFile(Path(name), config);
    return Path(name);
  }
  static std::string TrainArgs(const std::string& config, const std::string& out) {
    return std::string(GRASPOSE_CLI_PATH) + " train --input " + Path("data") + " --object " +
           Path("object.json") + " --config " + config + " --out " + Path(out) + " --quiet";
  }
  static int Port() { return 20000 + static_cast<int>(getpid() * 13) % 30000; }
  static testing::TempDir* dir_;
};
testing::TempDir* CliDistributedTest::dir_ = nullptr;

// The weights of a model folder's checkpoint.
std::vector<torch::Tensor> CheckpointWeights(const std::string& model_dir) {
  const rigid::ApeNetworkConfig network = testing::TinyApeTrainConfig(3).network;
  rigid::ApeNetwork net(network);
  learn::LoadCheckpoint(std::filesystem::path(model_dir) / rigid::kApeCheckpointDir, *net, nullptr);
  return net->parameters();
}

TEST_F(CliDistributedTest, TwoRanksAtBatch16LearnWhatOneProcessAtBatch32InTwoPartsLearns) {
  const std::string master = " --world-size 2 --master 127.0.0.1:" + std::to_string(Port());
  const std::string half = Config("half.json", 16, 1);
  const std::string command =
      "(" + TrainArgs(half, "rank1") + master + " --rank 1 >" + Path("rank1.log") +
      " 2>&1; echo $? >" + Path("rank1.code") + ") & (" + TrainArgs(half, "rank0") + master +
      " --rank 0 >" + Path("rank0.log") + " 2>&1; echo $? >" + Path("rank0.code") + "); wait";
  ASSERT_EQ(std::system(command.c_str()), 0);
  for (const char* rank : {"rank0", "rank1"}) {
    ASSERT_EQ(io::ReadFileToString(Path(rank) + ".code"), "0\n")
        << io::ReadFileToString(Path(rank) + ".log");
  }
  EXPECT_THAT(io::ReadFileToString(Path("rank0.log")),
              HasSubstr("rank 0 of 2 (the model is here)"));
  EXPECT_TRUE(std::filesystem::exists(Path("rank0") + "/model/manifest.json"));
  EXPECT_FALSE(std::filesystem::exists(Path("rank1") + "/model"));

  const RunResult one =
      RunCli("train --input " + Path("data") + " --object " + Path("object.json") + " --config " +
             Config("whole.json", 32, 2) + " --out " + Path("one") + " --quiet");
  ASSERT_EQ(one.exit_code, 0) << one.err;
  // Three Adam steps: the weights agree to float rounding (the sums of the gradients differ in
  // the order of their additions only).
  constexpr double kWeightTolerance = 1e-5;
  const std::vector<torch::Tensor> rank0 = CheckpointWeights(Path("rank0"));
  const std::vector<torch::Tensor> rank1 = CheckpointWeights(Path("rank1"));
  const std::vector<torch::Tensor> single = CheckpointWeights(Path("one"));
  ASSERT_EQ(rank0.size(), single.size());
  double largest = 0.0;
  for (size_t i = 0; i < single.size(); ++i) {
    largest = std::max(largest, (rank0[i] - single[i]).abs().max().item<double>());
    EXPECT_TRUE(torch::equal(rank0[i], rank1[i])) << "parameter " << i;
  }
  EXPECT_LT(largest, kWeightTolerance);
  std::cout << "largest weight difference, 2 ranks vs 1 process in 2 parts: " << largest << "\n";
  // One batch of 32 in one part is another training (batch norm sees 32 samples at once): the
  // comparison above can tell them apart.
  const RunResult whole =
      RunCli("train --input " + Path("data") + " --object " + Path("object.json") + " --config " +
             Config("one_part.json", 32, 1) + " --out " + Path("one_part") + " --quiet");
  ASSERT_EQ(whole.exit_code, 0) << whole.err;
  const std::vector<torch::Tensor> one_part = CheckpointWeights(Path("one_part"));
  double other = 0.0;
  for (size_t i = 0; i < single.size(); ++i) {
    other = std::max(other, (one_part[i] - single[i]).abs().max().item<double>());
  }
  std::cout << "largest weight difference, 1 part vs 2 parts: " << other << "\n";
  EXPECT_GT(other, 100 * kWeightTolerance);
  // The logged losses agree too.
  const auto loss_at_3 = [&](const std::string& run) {
    std::istringstream lines(io::ReadFileToString(Path(run) + "/" + rigid::kApeMetricsFile));
    std::string line;
    double loss = -1.0;
    while (std::getline(lines, line)) {
      const nlohmann::json entry = nlohmann::json::parse(line);
      if (entry.contains("loss")) loss = entry.at("loss").get<double>();
    }
    return loss;
  };
  EXPECT_NEAR(loss_at_3("rank0"), loss_at_3("one"), 1e-4 * loss_at_3("one"));
  EXPECT_EQ(loss_at_3("rank0"), loss_at_3("rank1"));
}

TEST_F(CliDistributedTest, ADeadRankStopsTheOtherWithAClearError) {
  const std::string master =
      " --world-size 2 --timeout 15 --master 127.0.0.1:" + std::to_string(Port() + 1);
  nlohmann::json config = nlohmann::json::parse(io::ReadFileToString(Config("long.json", 8, 1)));
  config["steps"] = 100000;
  config["eval_every"] = 100000;
  io::WriteJsonFile(Path("long.json"), config);
  // Rank 1 is killed after 8 s, in the middle of training.
  const std::string command = "(timeout -s KILL 8 " + TrainArgs(Path("long.json"), "dead1") +
                              master + " --rank 1 >/dev/null 2>&1) & (" +
                              TrainArgs(Path("long.json"), "dead0") + master + " --rank 0 2>" +
                              Path("dead0.err") + "; echo $? >" + Path("dead0.code") + "); wait";
  const auto start = std::chrono::steady_clock::now();
  std::system(command.c_str());
  const double waited =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(io::ReadFileToString(Path("dead0.code")), "1\n");
  const std::string err = io::ReadFileToString(Path("dead0.err"));
  EXPECT_THAT(err, HasSubstr("distributed training (rank 0 of 2)"));
  EXPECT_THAT(err, HasSubstr("rerun every rank with the same command"));
  EXPECT_LT(waited, 60.0);
}

// The main job at its smallest: every stage runs, the report has the tables, and a rerun
// skips the finished stages.
TEST(CliDemo, RunsEveryStageAndResumes) {
  testing::TempDir dir;
  const std::string args = "demo --out " + (dir / "demo").string() +
                           " --objects drill --frames 24 --sessions 2 --test-frames 6 --steps 4 "
                           "--workspace-frames 5 --quiet";
  const RunResult run = RunCli(args);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_THAT(run.out, HasSubstr("| drill | 6 |"));
  EXPECT_THAT(run.out, HasSubstr("Orientation error (deg)"));
  // Both protocols, named.
  EXPECT_THAT(run.out, HasSubstr("## new session, no board"));
  EXPECT_THAT(run.out, HasSubstr("## same session, unseen backgrounds"));
  for (const char* file :
       {"demo_report.md", "demo_report.json", "drill/model/model/manifest.json",
        "drill/labels/capture_summary.json", "drill/labels_2/capture_summary.json",
        "drill/session_2/session.json", "drill/eval/eval.md", "drill/eval/results_ape.csv",
        "drill/test_session/ground_truth/000000/scene_gt.json",
        "drill/same_session/ground_truth/000001/scene_gt.json", "drill/eval_same_session/eval.md",
        "drill/workspace/frames/000004.jpg"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / "demo" / file)) << file;
  }
  // Training blended the object onto the workspace pictures and the procedural backgrounds.
  const nlohmann::json trained =
      io::ReadJsonFile(dir / "demo" / "drill" / "model" / "train_config.json");
  EXPECT_EQ(trained.at("data").at("backgrounds_dir"),
            (dir / "demo" / "drill" / "workspace" / "frames").string());
  EXPECT_EQ(trained.at("data").at("procedural_background_probability"), 0.5);
  const std::string model_before =
      io::ReadFileToString(dir / "demo" / "drill" / "model" / "train_summary.json");
  const RunResult again = RunCli(args + " --json");
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(io::ReadFileToString(dir / "demo" / "drill" / "model" / "train_summary.json"),
            model_before)
      << "the finished training was run again";
  const nlohmann::json again_report = nlohmann::json::parse(again.out);
  EXPECT_EQ(again_report.at("drill").at("evaluated_instances"), 6);
  EXPECT_EQ(again_report.at("drill").at("protocol"), "new session, no board");
  EXPECT_THAT(io::ReadFileToString(dir / "demo" / "drill" / "eval_same_session" / "eval.md"),
              HasSubstr("# Pose evaluation: same session, unseen backgrounds"));
  // The training sessions' last 10% of views: one of each session's 12 frames.
  EXPECT_EQ(again_report.at("drill").at("same_session").at("evaluated_instances"), 2);
  // A finished model is reused when --steps changes, and the report names its own steps.
  std::string nine_steps = args;
  nine_steps.replace(nine_steps.find("--steps 4"), 9, "--steps 9");
  const RunResult other_steps = RunCli(nine_steps);
  ASSERT_EQ(other_steps.exit_code, 0) << other_steps.err;
  EXPECT_THAT(other_steps.out, HasSubstr(", 4 training steps"));
  // Too few workspace pictures to keep every 5th for validation: named before any work.
  const RunResult few_pictures =
      RunCli("demo --out " + (dir / "pictures").string() + " --workspace-frames 3 --quiet");
  EXPECT_NE(few_pictures.exit_code, 0);
  EXPECT_THAT(few_pictures.err, HasSubstr("--workspace-frames 3"));
  EXPECT_FALSE(std::filesystem::exists(dir / "pictures" / "drill"));
  // A typo in an object name is a one-line user error.
  const RunResult typo = RunCli("demo --out " + (dir / "typo").string() + " --objects dril");
  EXPECT_EQ(typo.exit_code, 1);
  EXPECT_THAT(typo.err, HasSubstr("dril"));
  // Too few frames for the sessions.
  const RunResult few =
      RunCli("demo --out " + (dir / "few").string() + " --frames 5 --sessions 3 --quiet");
  EXPECT_EQ(few.exit_code, 1);
  EXPECT_THAT(few.err, HasSubstr("--frames 5 gives 1 frames to each of 3 sessions"));
}

}  // namespace
}  // namespace graspose
