// graspose cloth train | edges | eval: the edge detectors of thesis 4.2.4 (training on cloth
// datasets, classifying real or simulated depth images, and Table 4.5).
#include <ATen/Parallel.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cloth/cloth_commands.h"
#include "graspose/cloth/corners/corner_types.h"
#include "graspose/cloth/dataset/cloth_dataset.h"
#include "graspose/cloth/detect/edge_classifier.h"
#include "graspose/cloth/train/edge_eval.h"
#include "graspose/cloth/train/edge_train.h"
#include "graspose/core/error.h"
#include "graspose/core/format.h"
#include "graspose/core/process.h"
#include "graspose/io/atomic_file.h"
#include "graspose/io/camera_file.h"
#include "graspose/io/config_archive.h"
#include "graspose/io/image_io.h"
#include "graspose/io/json_config.h"
#include "graspose/learn/torch_setup.h"

namespace graspose::app {
namespace {

namespace fs = std::filesystem;
using core::Percent;

}  // namespace

void SetUpClothThreads(const GlobalOptions& options) {
  at::set_num_threads(options.threads > 0 ? options.threads : core::HardwareThreads());
}

fs::path ClothModelFolder(const std::string& path) {
  const fs::path dir(path);
  if (!fs::exists(dir / cloth::kEdgeModelFile) &&
      fs::exists(dir / "model" / cloth::kEdgeModelFile)) {
    return dir / "model";
  }
  return dir;
}

cloth::ClothSpec ClothFromOption(const std::string& option, const cloth::ClothSpec& fallback) {
  if (option.empty()) return fallback;
  const bool file = option.size() > 5 && option.compare(option.size() - 5, 5, ".json") == 0;
  return file ? cloth::ClothSpecFromJson(io::ReadJsonFile(option), option)
              : cloth::BuiltinCloth(option);
}

namespace {

// The edge classifier batches its patches, so unlike a single pose estimate it gains from every
// core (docs/BENCHMARKS.md, "Cloth edges": 2 threads ~1.7x one): --threads 0 is one per core.
constexpr const char* kEdgeThreadsHelp = "libtorch threads (0: one per core)";

core::ProgressOptions Progress(const GlobalOptions& options) {
  core::ProgressOptions progress;
  progress.quiet = options.quiet;
  return progress;
}

// ----- train -----

struct TrainOptions {
  std::vector<std::string> data = {"out/cloth/training"};
  std::string out = "out/cloth/edges";
  std::string config;
  int64_t local_steps = 0;
  int64_t global_steps = 0;
  std::string labels;
  int max_frames = -1;
  int64_t seed = -1;
};

CommandResult RunTrain(const TrainOptions& settings, const GlobalOptions& options) {
  cloth::EdgeTrainConfig config;
  if (!settings.config.empty()) {
    config = io::ReadConfig<cloth::EdgeTrainConfig>(io::ReadJsonFile(settings.config),
                                                    settings.config, config);
  }
  if (settings.local_steps > 0) config.local.steps = settings.local_steps;
  if (settings.global_steps > 0) config.global.steps = settings.global_steps;
  if (!settings.labels.empty()) {
    config.labels = settings.labels == "exact" ? cloth::EdgeLabelSource::kExact
                                               : cloth::EdgeLabelSource::kColour;
  }
  if (settings.max_frames >= 0) config.max_frames = settings.max_frames;
  if (settings.seed >= 0) config.seed = settings.seed;
  if (options.threads > 0) config.threads = options.threads;
  std::vector<fs::path> datasets(settings.data.begin(), settings.data.end());
  const cloth::EdgeTrainSummary summary =
      cloth::TrainEdgeDetectors(datasets, config, settings.out, Progress(options));
  CommandResult result;
  result.data = cloth::ToJson(summary);
  std::ostringstream text;
  text << "trained the cloth edge detectors on " << summary.train_frames << " frames ("
       << summary.train_edge_pixels << " edge pixels) into " << settings.out << "\n"
       << "  local detector:  " << summary.local.steps << " steps, validation accuracy "
       << Percent(summary.local.best_accuracy) << " (exact labels "
       << Percent(summary.local.best_accuracy_exact) << ")\n"
       << "  global detector: " << summary.global.steps << " steps, validation accuracy "
       << Percent(summary.global.best_accuracy) << " (exact labels "
       << Percent(summary.global.best_accuracy_exact) << ")\n";
  if (summary.interrupted) {
    text << "  interrupted: rerun the same command to continue\n";
  } else {
    text << "  fused (beta " << config.beta << "): " << Percent(summary.fused_accuracy)
         << " (exact labels " << Percent(summary.fused_accuracy_exact) << ") on "
         << summary.val_frames << " held-out frames\n"
         << "  model: " << (fs::path(settings.out) / "model").string() << "\n";
  }
  result.text = text.str();
  return result;
}

// ----- edges -----

struct EdgesOptions {
  std::string model = "out/cloth/edges";
  std::string depth;
  std::string images;
  std::string dataset;
  int frame = 0;
  std::string camera;
  double z_ee_m = 0.0;
  double beta = 0.6;
  int max_local_patches = 256;
  std::string out = "out/cloth/edges_view";
};

struct DepthInput {
  fs::path path;
  std::string name;
  double z_ee_m = 0.0;  // 0: estimate
};

CommandResult RunEdges(const EdgesOptions& settings, const GlobalOptions& options) {
  SetUpClothThreads(options);
  const cloth::EdgeClassifier model = cloth::EdgeClassifier::Load(ClothModelFolder(settings.model));
  cloth::EdgeClassifyOptions classify;
  classify.beta = settings.beta;
  classify.max_local_patches = settings.max_local_patches;
  classify.ValidateOrThrow();
  // What to classify, and the camera.
  std::vector<DepthInput> inputs;
  camera::Intrinsics intrinsics;
  const int sources =
      !settings.depth.empty() + !settings.images.empty() + !settings.dataset.empty();
  GRASPOSE_CHECK_ARG(sources == 1, "give one of --depth, --images or --dataset");
  if (!settings.dataset.empty()) {
    const cloth::ClothDatasetIndex index = cloth::ReadClothDataset(settings.dataset);
    GRASPOSE_CHECK_ARG(
        settings.frame >= 0 && settings.frame < static_cast<int>(index.frames.size()),
        "--frame " << settings.frame << " is not in the dataset's 0.." << index.frames.size() - 1);
    const cloth::ClothDatasetFrame& f = index.frames[static_cast<size_t>(settings.frame)];
    intrinsics = index.intrinsics;
    inputs.push_back(
        {f.depth, f.depth.stem().string(), settings.z_ee_m > 0.0 ? settings.z_ee_m : f.z_ee_m});
  } else {
    GRASPOSE_CHECK_ARG(!settings.camera.empty(),
                       "--camera FILE is needed with --depth and --images (the depth camera's "
                       "intrinsics: OpenCV YAML or BOP camera JSON)");
    intrinsics = io::ReadCameraFile(settings.camera);
    if (!settings.depth.empty()) {
      inputs.push_back({settings.depth, fs::path(settings.depth).stem().string(), settings.z_ee_m});
    } else {
      GRASPOSE_CHECK_ARG(fs::is_directory(settings.images),
                         "--images " << core::Quote(settings.images) << " is not a folder");
      std::vector<fs::path> files;
      for (const auto& entry : fs::directory_iterator(settings.images)) {
        const std::string ext = entry.path().extension().string();
        if (entry.is_regular_file() && (ext == ".png" || ext == ".tif" || ext == ".tiff")) {
          files.push_back(entry.path());
        }
      }
      std::sort(files.begin(), files.end());
      GRASPOSE_CHECK_ARG(!files.empty(), "--images " << core::Quote(settings.images)
                                                     << " holds no PNG or TIFF depth image");
      for (const fs::path& file : files)
        inputs.push_back({file, file.stem().string(), settings.z_ee_m});
    }
  }
  CommandResult result;
  result.data["frames"] = nlohmann::json::array();
  std::ostringstream text;
  for (const DepthInput& input : inputs) {
    const cv::Mat depth_m = io::ReadDepthImage(input.path);
    double z_ee = input.z_ee_m;
    if (z_ee <= 0.0) {
      try {
        z_ee = cloth::EstimateClothDepth(depth_m);
      } catch (const std::invalid_argument& error) {
        GRASPOSE_THROW_ARG(core::Quote(input.path.string()) << ": " << error.what());
      }
    }
    cloth::ClassifiedEdges edges;
    try {
      edges = model.Classify(depth_m, intrinsics, z_ee, classify);
    } catch (const std::invalid_argument& error) {
      GRASPOSE_THROW_ARG(core::Quote(input.path.string()) << ": " << error.what());
    }
    const fs::path overlay = fs::path(settings.out) / (input.name + "_edges.png");
    const fs::path json_file = fs::path(settings.out) / (input.name + "_edges.json");
    // The two lateral corners and their types (thesis 4.2.2), with their 3D points in C.
    const cloth::DepthEdges& band_edges = edges.frame.edges;
    const std::array<cloth::LateralCorner, 2> corners = cloth::TypeLateralCorners(
        band_edges.band,
        cloth::EdgeLabelImage(band_edges.band.size(), band_edges.pixels, edges.physical),
        cloth::CornerTypingConfig{});
    cv::Mat overlay_image = cloth::DrawEdgeOverlay(edges, depth_m);
    cloth::DrawLateralCorners(overlay_image, corners);
    io::WriteImage(overlay, overlay_image);
    nlohmann::json frame = cloth::EdgesToJson(edges, intrinsics, depth_m);
    nlohmann::json corner_list = nlohmann::json::array();
    const camera::PinholeCamera camera(intrinsics);
    for (const cloth::LateralCorner& corner : corners) {
      nlohmann::json entry = cloth::ToJson(corner);
      const cv::Point grasp = corner.GraspPixel();
      const std::optional<double> z = cloth::DepthAt(depth_m, grasp, 3, band_edges.band);
      if (z) {
        const Eigen::Vector3d p_C = camera.BackProject(Eigen::Vector2d(grasp.x, grasp.y), *z);
        entry["grasp_point_C"] = {p_C.x(), p_C.y(), p_C.z()};
      } else {
        entry["grasp_point_C"] = nullptr;
      }
      corner_list.push_back(entry);
    }
    frame["lateral_corners"] = corner_list;
    frame["depth"] = input.path.string();
    frame["z_ee_estimated"] = input.z_ee_m <= 0.0;
    io::WriteJsonFile(json_file, frame);
    const double ms = 1e3 * (edges.edges_s + edges.input_s + edges.local_s + edges.global_s);
    text << input.path.string() << ": " << edges.frame.edges.pixels.size() << " edge pixels, "
         << edges.PhysicalCount() << " physical (green), "
         << edges.frame.edges.pixels.size() - static_cast<size_t>(edges.PhysicalCount())
         << " fold (red), corners " << cloth::CornerTypeName(corners[0].type) << " (left) / "
         << cloth::CornerTypeName(corners[1].type) << " (right), Z_EE " << core::Fixed(z_ee, 3)
         << " m" << (input.z_ee_m <= 0.0 ? " (estimated)" : "") << ", " << core::Fixed(ms, 0)
         << " ms -> " << overlay.string() << "\n";
    result.data["frames"].push_back(
        {{"depth", input.path.string()},
         {"overlay", overlay.string()},
         {"json", json_file.string()},
         {"edge_pixels", edges.frame.edges.pixels.size()},
         {"physical_pixels", edges.PhysicalCount()},
         {"z_ee_m", z_ee},
         {"corners",
          {cloth::CornerTypeName(corners[0].type), cloth::CornerTypeName(corners[1].type)}},
         {"milliseconds", ms}});
  }
  result.text = text.str();
  return result;
}

// ----- eval -----

struct EvalOptions {
  std::string model = "out/cloth/edges";
  std::vector<std::string> data;
  std::string out;
  double beta = 0.6;
  int max_local_patches = 256;
  bool unsampled = false;
  int max_frames = 0;
};

CommandResult RunEval(const EvalOptions& settings, const GlobalOptions& options) {
  SetUpClothThreads(options);
  const cloth::EdgeClassifier model = cloth::EdgeClassifier::Load(ClothModelFolder(settings.model));
  cloth::EdgeEvalOptions eval;
  eval.classify.beta = settings.beta;
  eval.classify.max_local_patches = settings.max_local_patches;
  eval.unsampled = settings.unsampled;
  eval.max_frames = settings.max_frames;
  eval.threads = options.threads;
  std::vector<fs::path> datasets(settings.data.begin(), settings.data.end());
  const std::vector<cloth::EdgeDatasetEval> evals =
      cloth::EvaluateEdgeModel(model, datasets, eval, Progress(options));
  CommandResult result;
  result.data["datasets"] = nlohmann::json::array();
  for (const cloth::EdgeDatasetEval& e : evals) result.data["datasets"].push_back(cloth::ToJson(e));
  result.data["beta"] = settings.beta;
  const std::string table = cloth::EdgeEvalTable(evals);
  if (!settings.out.empty()) {
    io::WriteJsonFile(fs::path(settings.out) / "edge_eval.json", result.data);
    io::WriteFileAtomically(fs::path(settings.out) / "edge_eval.md", table);
    const cv::Mat examples = cloth::EdgeExamplesImage(evals);
    if (!examples.empty()) io::WriteImage(fs::path(settings.out) / "edge_examples.png", examples);
  }
  std::ostringstream text;
  text << "pixel accuracy on the edges V_d (thesis Table 4.5), against the exact labels unless "
          "said:\n"
       << table;
  for (const cloth::EdgeDatasetEval& e : evals) {
    text << e.cloth << ": silhouette edges " << Percent(e.fused.exact_silhouette)
         << ", edges over another layer " << Percent(e.fused.exact_layered) << " ("
         << Percent(1.0 - e.silhouette_share) << " of the pixels); "
         << core::Fixed(1e3 * e.seconds_per_frame, 0) << " ms per frame";
    if (e.fused_unsampled_exact >= 0.0) {
      text << "; every pixel through the local detector: " << Percent(e.fused_unsampled_exact);
    }
    text << "\n";
  }
  result.text = text.str();
  return result;
}

}  // namespace

void RegisterClothEdgeCommands(CLI::App& cloth, GlobalOptions& options,
                               std::vector<ClothSubcommand>* subcommands) {
  auto* train_settings = new TrainOptions();  // Live as long as the process.
  CLI::App* train = cloth.add_subcommand(
      "train",
      "Train the local (patch CNN) and global (FCN) edge detectors on cloth datasets, through the "
      "shared training loop: progress, checkpoints, resume, curves (thesis 4.2.4)");
  train->footer(
      "Example:\n"
      "  graspose cloth train --data out/cloth/training --out out/cloth/edges --json\n"
      "Output: model/ (edge_model.json, local/, global/: the model for cloth edges and eval),\n"
      "local_curve.png, global_curve.png, *_accuracy.png, *_metrics.jsonl, checkpoints,\n"
      "edge_train_summary.json. Rerun the same command to resume.");
  train->add_option("--data", train_settings->data, "Cloth dataset folders (cloth generate)")
      ->capture_default_str();
  train->add_option("--out", train_settings->out, "Output folder (a run folder: rerun to resume)")
      ->capture_default_str();
  train->add_option("--config", train_settings->config, "JSON config (EdgeTrainConfig fields)")
      ->check(CLI::ExistingFile);
  train->add_option("--local-steps", train_settings->local_steps, "Local detector's steps")
      ->check(IntRange(1, 10000000));
  train->add_option("--global-steps", train_settings->global_steps, "Global detector's steps")
      ->check(IntRange(1, 10000000));
  train
      ->add_option("--labels", train_settings->labels,
                   "colour (the painted hem, default) or exact (the simulator's border)")
      ->check(CLI::IsMember({"colour", "exact"}));
  train
      ->add_option("--max-frames", train_settings->max_frames,
                   "Training frames used (0: all; for the dataset-size study)")
      ->check(AtLeast(0));
  train->add_option("--seed", train_settings->seed, "Seed of the weights and draws (>= 0)")
      ->check(AtLeast(0));
  AddGlobalFlags(*train, options);
  DescribeThreads(*train, "libtorch threads (0: one per core)");
  subcommands->push_back(
      {train, [train_settings, &options] { return RunTrain(*train_settings, options); }});

  auto* edges_settings = new EdgesOptions();
  CLI::App* edges = cloth.add_subcommand(
      "edges",
      "Classify the edges of depth images (16-bit mm) as physical (the hem, green) or fold (red) "
      "with a trained model, and type the two lateral corners (real, backward, forward_visible, "
      "forward_hidden, hem); writes an overlay PNG and a JSON of the edge pixels and corners with "
      "their 3D points in the camera frame");
  edges->footer(
      "Examples:\n"
      "  graspose cloth edges --model out/cloth/edges --depth kinect.png --camera kinect.yml\n"
      "  graspose cloth edges --model out/cloth/edges --dataset out/cloth/A --frame 3 --json\n"
      "Without --z-ee the holding gripper's depth is the nearest large surface's.");
  edges->add_option("--model", edges_settings->model, "Model folder, or a cloth train folder")
      ->capture_default_str();
  edges->add_option("--depth", edges_settings->depth, "A depth image (16-bit PNG/TIFF, mm)")
      ->check(CLI::ExistingFile);
  edges->add_option("--images", edges_settings->images, "A folder of depth images");
  edges->add_option("--dataset", edges_settings->dataset, "A cloth dataset folder (with --frame)");
  edges->add_option("--frame", edges_settings->frame, "Frame of --dataset")->check(AtLeast(0));
  edges
      ->add_option("--camera", edges_settings->camera,
                   "Depth camera intrinsics (OpenCV YAML/XML or BOP camera JSON)")
      ->check(CLI::ExistingFile);
  edges
      ->add_option("--z-ee", edges_settings->z_ee_m,
                   "Depth of the holding gripper in the camera (m); default: estimated")
      ->check(CLI::Range(0.0, 20.0));
  edges->add_option("--beta", edges_settings->beta, "Weight of the local detector (eq. 4.6)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  edges
      ->add_option("--max-local-patches", edges_settings->max_local_patches,
                   "Edge pixels the local detector runs on (the rest take their cell's result)")
      ->check(IntRange(1, 100000))
      ->capture_default_str();
  edges->add_option("--out", edges_settings->out, "Output folder")->capture_default_str();
  AddGlobalFlags(*edges, options);
  DescribeThreads(*edges, kEdgeThreadsHelp);
  subcommands->push_back(
      {edges, [edges_settings, &options] { return RunEdges(*edges_settings, options); }});

  auto* eval_settings = new EvalOptions();
  CLI::App* eval = cloth.add_subcommand(
      "eval",
      "Score an edge model on cloth datasets: pixel accuracy of local, global and fused "
      "detectors against the exact and colour labels, beside the thesis's Table 4.5");
  eval->footer(
      "Example:\n"
      "  graspose cloth eval --model out/cloth/edges --data out/cloth/A --data out/cloth/B \\\n"
      "      --out out/cloth/eval --json\n"
      "Output (with --out): edge_eval.json, edge_eval.md (the table), edge_examples.png (a few\n"
      "frames per cloth: classified edges, and right/wrong against the exact labels).");
  eval->add_option("--model", eval_settings->model, "Model folder, or a cloth train folder")
      ->capture_default_str();
  eval->add_option("--data", eval_settings->data, "Cloth dataset folders")->required();
  eval->add_option("--out", eval_settings->out, "Folder for the table and JSON");
  eval->add_option("--beta", eval_settings->beta, "Weight of the local detector (eq. 4.6)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  eval->add_option("--max-local-patches", eval_settings->max_local_patches,
                   "Edge pixels the local detector runs on per frame")
      ->check(IntRange(1, 100000))
      ->capture_default_str();
  eval->add_flag("--unsampled", eval_settings->unsampled,
                 "Also score with every edge pixel through the local detector (slow)");
  eval->add_option("--max-frames", eval_settings->max_frames, "Frames per dataset (0: all)")
      ->check(AtLeast(0));
  AddGlobalFlags(*eval, options);
  DescribeThreads(*eval, kEdgeThreadsHelp);
  subcommands->push_back(
      {eval, [eval_settings, &options] { return RunEval(*eval_settings, options); }});
}

}  // namespace graspose::app
