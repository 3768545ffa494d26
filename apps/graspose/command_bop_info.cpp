// graspose bop-info: summarise (and so validate) a BOP dataset split.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>

#include "command.h"
#include "graspose/core/error.h"
#include "graspose/io/bop_dataset.h"
#include "graspose/rigid/object/object.h"

namespace graspose::app {
namespace {

struct BopInfoOptions {
  std::string input;
  std::string split = "test";
  bool check_files = false;
  std::string write_objects;
};

// The model file of `obj_id` in the dataset's models folder (obj_NNNNNN.ply), if present.
std::optional<std::filesystem::path> BopModelMesh(const std::filesystem::path& models_dir,
                                                  int obj_id) {
  const std::filesystem::path mesh = models_dir / io::BopModelFileName(obj_id);
  if (std::filesystem::is_regular_file(mesh)) return mesh;
  return std::nullopt;
}

}  // namespace

Command RegisterBopInfoCommand(CLI::App& parent, GlobalOptions& options) {
  auto* settings = new BopInfoOptions();  // Lives as long as the process, like the CLI app.
  Command command;
  command.app = parent.add_subcommand(
      "bop-info",
      "Read a BOP dataset (LINEMOD, LM-O, or one graspose wrote) and summarise a split: scenes, "
      "images, objects, annotations; every file is parsed, so this also validates it");
  command.app->footer(
      "Example:\n"
      "  graspose bop-info --input datasets/lm --split test --check-files --json\n"
      "  graspose bop-info --input datasets/lm --write-objects objects/lm\n"
      "  graspose train --input datasets/lm/train --object objects/lm/obj_000002.json ...\n"
      "--input may also be a split folder or a single scene folder. Rotations that are not\n"
      "orthonormal beyond rounding (some BOP releases store few digits) are projected onto SO(3)\n"
      "and counted (projected_rotations).");
  command.app->add_option("--input", settings->input, "Dataset root, split or scene folder")
      ->required()
      ->check(CLI::ExistingDirectory);
  command.app->add_option("--split", settings->split, "Split under the root")
      ->capture_default_str();
  command.app->add_flag("--check-files", settings->check_files,
                        "Also check that every image listed has its RGB file");
  command.app->add_option("--write-objects", settings->write_objects,
                          "Write an object file per model of models_info.json into this folder "
                          "(obj_NNNNNN.json: box, symmetry, mesh), for train, predict and eval");
  AddGlobalFlags(*command.app, options);
  command.run = [settings] {
    namespace fs = std::filesystem;
    const fs::path input = settings->input;
    // Accept a scene folder, a split folder, or a dataset root.
    std::vector<fs::path> scene_dirs;
    fs::path root;
    if (fs::exists(input / "scene_camera.json")) {
      scene_dirs.push_back(input);
    } else {
      fs::path split_dir = input;
      if (fs::is_directory(input / settings->split)) {
        root = input;
        split_dir = input / settings->split;
      }
      for (int id : io::ListBopSceneIds(split_dir)) {
        scene_dirs.push_back(io::BopSceneDir(split_dir, id));
      }
    }
    GRASPOSE_CHECK_RUNTIME(!scene_dirs.empty(),
                           "no BOP scenes in " << core::Quote(settings->input)
                                               << " (looked for NNNNNN/scene_camera.json in it "
                                                  "and in its "
                                               << core::Quote(settings->split) << " split)");
    CommandResult result;
    result.data["input"] = settings->input;
    std::map<int, int64_t> instances_per_object;
    int64_t images = 0, missing_rgb = 0;
    io::BopRotationRepairs repairs;
    nlohmann::json scenes = nlohmann::json::array();
    for (const fs::path& scene_dir : scene_dirs) {
      const io::BopScene scene = io::ReadBopScene(scene_dir);
      images += static_cast<int64_t>(scene.size());
      repairs.Merge(scene.rotation_repairs());
      for (const auto& [image_id, entry] : scene.images()) {
        for (const io::BopGtEntry& gt : entry.gt) ++instances_per_object[gt.obj_id];
        if (settings->check_files && !scene.FindColorImage(image_id)) ++missing_rgb;
      }
      scenes.push_back({{"scene_id", scene.scene_id()},
                        {"images", scene.size()},
                        {"has_gt", scene.has_gt()},
                        {"has_gt_info", scene.has_gt_info()},
                        {"projected_rotations", scene.rotation_repairs().count}});
    }
    result.data["scenes"] = scenes;
    result.data["images"] = images;
    result.data["projected_rotations"] = repairs.count;
    result.data["largest_rotation_deviation"] = repairs.largest_deviation;
    nlohmann::json objects = nlohmann::json::object();
    for (const auto& [obj_id, count] : instances_per_object) {
      objects[std::to_string(obj_id)] = count;
    }
    result.data["instances_per_object"] = objects;
    if (settings->check_files) result.data["missing_rgb"] = missing_rgb;
    const fs::path models_info = root / "models" / "models_info.json";
    if (!root.empty() && fs::exists(models_info)) {
      const auto info = io::ReadBopModelsInfo(models_info);
      nlohmann::json models = nlohmann::json::object();
      for (const auto& [obj_id, object] : info) {
        models[std::to_string(obj_id)] = {{"diameter_m", object.diameter_m},
                                          {"symmetric", object.IsSymmetric()}};
      }
      result.data["models"] = models;
      if (!settings->write_objects.empty()) {
        const fs::path out = settings->write_objects;
        fs::create_directories(out);
        nlohmann::json written = nlohmann::json::array();
        for (const auto& [obj_id, object] : info) {
          std::optional<fs::path> mesh = BopModelMesh(models_info.parent_path(), obj_id);
          // Relative to the object file, as ReadObjectFile resolves it.
          if (mesh.has_value()) mesh = fs::relative(fs::absolute(*mesh), fs::absolute(out));
          const std::string name = "obj_" + io::BopIdString(obj_id);
          const fs::path file = out / (name + ".json");
          rigid::WriteObjectFile(file, rigid::ObjectFromBopModel(object, name, mesh));
          written.push_back(file.string());
        }
        result.data["object_files"] = written;
      }
    }
    GRASPOSE_CHECK_ARG(settings->write_objects.empty() || result.data.contains("object_files"),
                       "--write-objects needs the dataset root (with models/models_info.json) as "
                       "--input, got "
                           << core::Quote(settings->input));
    std::ostringstream text;
    text << settings->input << ": " << scene_dirs.size() << " scenes, " << images << " images, "
         << instances_per_object.size() << " objects annotated";
    if (settings->check_files) text << ", " << missing_rgb << " images without an RGB file";
    if (result.data.contains("object_files")) {
      text << "; wrote " << result.data["object_files"].size() << " object files to "
           << settings->write_objects;
    }
    if (repairs.count > 0) {
      text << "; " << repairs.count << " rotations projected onto SO(3) (largest deviation "
           << repairs.largest_deviation << ", at " << repairs.largest_where << ")";
    }
    result.text = text.str();
    return result;
  };
  return command;
}

}  // namespace graspose::app
