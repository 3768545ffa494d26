// graspose camera: read, check and convert camera intrinsics files.
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "command.h"
#include "graspose/core/math.h"
#include "graspose/io/camera_file.h"
#include "graspose/io/image_io.h"

namespace graspose::app {
namespace {

struct CameraOptions {
  std::string camera;
  std::string write;
  std::string image;
};

nlohmann::json IntrinsicsJson(const camera::Intrinsics& k) {
  const double kRadToDeg = 180.0 / core::kPi;
  return {{"width_px", k.width_px},
          {"height_px", k.height_px},
          {"fx", k.fx},
          {"fy", k.fy},
          {"cx", k.cx},
          {"cy", k.cy},
          {"distortion", k.distortion.ToArray()},
          {"fov_x_deg", 2 * std::atan(k.width_px / (2 * k.fx)) * kRadToDeg},
          {"fov_y_deg", 2 * std::atan(k.height_px / (2 * k.fy)) * kRadToDeg}};
}

}  // namespace

Command RegisterCameraCommand(CLI::App& parent, GlobalOptions& options) {
  auto* settings = new CameraOptions();  // Lives as long as the process, like the CLI app.
  Command command;
  command.app = parent.add_subcommand(
      "camera",
      "Read and check a camera intrinsics file (OpenCV YAML/XML or BOP camera JSON); "
      "optionally convert it or check it against an image's size");
  command.app->footer(
      "Example:\n"
      "  graspose camera --camera calib.yml --image frame0.png --write camera.json --json");
  command.app->add_option("--camera", settings->camera, "Intrinsics file (.yml/.yaml/.xml/.json)")
      ->required();
  command.app->add_option("--write", settings->write,
                          "Write the intrinsics to this file (format by extension)");
  command.app->add_option("--image", settings->image,
                          "An image from the camera: its size must match the intrinsics");
  AddGlobalFlags(*command.app, options);
  command.run = [settings] {
    camera::Intrinsics intrinsics;
    if (!settings->image.empty()) {
      const cv::Mat image = io::ReadColorImage(settings->image);
      intrinsics = io::ReadCameraFile(settings->camera, image.cols, image.rows);
      io::CheckImageSize(intrinsics, image.cols, image.rows, "image " + settings->image);
    } else {
      intrinsics = io::ReadCameraFile(settings->camera);
    }
    if (!settings->write.empty()) io::WriteCameraFile(settings->write, intrinsics);

    CommandResult result;
    result.data["camera"] = settings->camera;
    result.data["intrinsics"] = IntrinsicsJson(intrinsics);
    if (!settings->write.empty()) result.data["written"] = settings->write;
    std::ostringstream text;
    text << settings->camera << ": " << intrinsics.width_px << "x" << intrinsics.height_px
         << " px, fx " << intrinsics.fx << ", fy " << intrinsics.fy << ", cx " << intrinsics.cx
         << ", cy " << intrinsics.cy
         << (intrinsics.distortion.IsZero() ? ", no distortion" : ", with distortion");
    if (!settings->image.empty()) text << "; matches " << settings->image;
    if (!settings->write.empty()) text << "; written to " << settings->write;
    result.text = text.str();
    return result;
  };
  return command;
}

}  // namespace graspose::app
