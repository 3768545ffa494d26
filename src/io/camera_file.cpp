#include "graspose/io/camera_file.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "graspose/camera/opencv_camera.h"
#include "graspose/core/error.h"
#include "graspose/io/atomic_file.h"

namespace graspose::io {
namespace fs = std::filesystem;
namespace {

using Json = nlohmann::json;

enum class CameraFormat { kOpenCvYaml, kOpenCvXml, kBopJson };

// "No size given": ReadCameraFile(path) passes this and requires the size in the file.
constexpr int kNoSize = 0;

std::string FilePrefix(const fs::path& path) {
  return "camera file " + core::Quote(path.string()) + ": ";
}

std::string LowerExtension(const fs::path& path) {
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return extension;
}

CameraFormat FormatFromExtension(const fs::path& path) {
  const std::string extension = LowerExtension(path);
  if (extension == ".yml" || extension == ".yaml") return CameraFormat::kOpenCvYaml;
  if (extension == ".xml") return CameraFormat::kOpenCvXml;
  if (extension == ".json") return CameraFormat::kBopJson;
  GRASPOSE_THROW_ARG(FilePrefix(path)
                     << "unsupported extension " << core::Quote(path.extension().string())
                     << "; expected .yml, .yaml, .xml (OpenCV) or .json (BOP)");
}

// Reads the whole file with a message that starts with the file, as every other error does.
std::string ReadCameraFileText(const fs::path& path) {
  std::error_code error;
  const bool exists = fs::exists(path, error);
  GRASPOSE_CHECK_RUNTIME(exists, FilePrefix(path) << "the file does not exist");
  GRASPOSE_CHECK_RUNTIME(!fs::is_directory(path, error), FilePrefix(path)
                                                             << "is a folder, not a file");
  try {
    return ReadFileToString(path);
  } catch (const std::exception& e) {
    GRASPOSE_THROW_RUNTIME(FilePrefix(path) << "cannot read the file: " << e.what());
  }
}

// Checks that a row-major K is [fx 0 cx; 0 fy cy; 0 0 1]. `field` names K in messages.
void CheckKLayout(const std::array<double, 9>& k, const std::string& field) {
  GRASPOSE_CHECK_ARG(k[1] == 0.0,
                     field << " has skew (K[0][1] = " << k[1] << "); only zero skew is supported");
  GRASPOSE_CHECK_ARG(k[3] == 0.0, field << ": K[1][0] (" << k[3] << ") must be 0");
  GRASPOSE_CHECK_ARG(k[6] == 0.0 && k[7] == 0.0 && k[8] == 1.0,
                     field << ": the last row must be [0, 0, 1], got [" << k[6] << ", " << k[7]
                           << ", " << k[8] << "]");
}

camera::Intrinsics IntrinsicsFromK(const std::array<double, 9>& k, int width_px, int height_px) {
  camera::Intrinsics intrinsics;
  intrinsics.width_px = width_px;
  intrinsics.height_px = height_px;
  intrinsics.fx = k[0];
  intrinsics.cx = k[2];
  intrinsics.fy = k[4];
  intrinsics.cy = k[5];
  return intrinsics;
}

void CheckNoDistortion(const camera::Intrinsics& intrinsics, const std::string& context) {
  GRASPOSE_CHECK_ARG(intrinsics.distortion.IsZero(),
                     context << " cannot hold lens distortion (BOP images are undistorted); "
                                "undistort the images and use zero distortion, or write an "
                                "OpenCV .yml camera file");
}

// ---- OpenCV FileStorage ----------------------------------------------------------------------

// The numbers of an opencv-matrix node (or of a plain list of numbers) with its shape.
struct NumberMatrix {
  int rows = 0;
  int cols = 0;
  std::vector<double> values;  // Row-major.
};

NumberMatrix ReadNumberMatrix(const cv::FileNode& node, const std::string& field) {
  NumberMatrix matrix;
  if (node.isSeq()) {
    // A plain list [a, b, ...]: hand-written files use it for short vectors.
    for (const cv::FileNode& item : node) {
      GRASPOSE_CHECK_ARG(item.isReal() || item.isInt(),
                         "field " << field << " must hold numbers only");
      matrix.values.push_back(static_cast<double>(item));
    }
    matrix.rows = 1;
    matrix.cols = static_cast<int>(matrix.values.size());
    return matrix;
  }
  GRASPOSE_CHECK_ARG(node.isMap(), "field " << field
                                            << " must be an opencv-matrix (rows, cols, dt, data) "
                                               "or a list of numbers");
  cv::Mat mat;
  try {
    node >> mat;
  } catch (const cv::Exception& e) {
    GRASPOSE_THROW_ARG("field " << field << " is not a valid opencv-matrix: " << e.err);
  }
  GRASPOSE_CHECK_ARG(!mat.empty() && mat.channels() == 1 && mat.dims == 2,
                     "field " << field << " is not a valid opencv-matrix (rows, cols, dt, data)");
  cv::Mat mat_double;
  mat.convertTo(mat_double, CV_64F);
  matrix.rows = mat_double.rows;
  matrix.cols = mat_double.cols;
  for (int r = 0; r < mat_double.rows; ++r) {
    for (int c = 0; c < mat_double.cols; ++c) matrix.values.push_back(mat_double.at<double>(r, c));
  }
  return matrix;
}

// An image size field; `fallback` (kNoSize: none) is used when the field is absent.
int ReadSizeField(const cv::FileNode& node, const std::string& field, int fallback) {
  if (node.empty() || node.isNone()) {
    GRASPOSE_CHECK_ARG(fallback != kNoSize, "field " << field << " is missing");
    return fallback;
  }
  GRASPOSE_CHECK_ARG(node.isInt(), "field " << field << " must be an integer");
  const int value = static_cast<int>(node);
  GRASPOSE_CHECK_ARG(value > 0,
                     "field " << field << " (" << value << ") must be a positive integer");
  return value;
}

// Parses an OpenCV calibration file's text; throws std::invalid_argument naming the field.
camera::Intrinsics ParseOpenCvCamera(const std::string& text, int fallback_width_px,
                                     int fallback_height_px) {
  // cv::FileStorage only reads YAML that starts with its "%YAML:1.0" header (ROS camera_info
  // files, for one, have none): say so rather than just "unsupported format".
  const size_t first = text.find_first_not_of(" \t\r\n");
  const bool known_start = first != std::string::npos && (text.compare(first, 5, "%YAML") == 0 ||
                                                          text[first] == '<' || text[first] == '{');
  const std::string hint = known_start ? "" : " (OpenCV YAML must start with \"%YAML:1.0\")";
  cv::FileStorage storage;
  try {
    storage.open(text, cv::FileStorage::READ | cv::FileStorage::MEMORY);
  } catch (const cv::Exception& e) {
    GRASPOSE_THROW_ARG("cannot parse the file as OpenCV YAML/XML" << hint << ": " << e.err);
  }
  GRASPOSE_CHECK_ARG(storage.isOpened(), "cannot parse the file as OpenCV YAML/XML" << hint);
  const cv::FileNode root = storage.root();
  GRASPOSE_CHECK_ARG(root.isMap(), "the file must hold a map of named fields");

  const cv::FileNode k_node = root["camera_matrix"];
  GRASPOSE_CHECK_ARG(!k_node.empty() && !k_node.isNone(), "field camera_matrix is missing");
  const NumberMatrix k = ReadNumberMatrix(k_node, "camera_matrix");
  // 3x3, or a flat row-major list of 9 numbers.
  GRASPOSE_CHECK_ARG(k.values.size() == 9 && (k.rows == 3 || k.rows == 1),
                     "field camera_matrix must be 3x3, got " << k.rows << "x" << k.cols);
  std::array<double, 9> k_row_major;
  std::copy(k.values.begin(), k.values.end(), k_row_major.begin());
  CheckKLayout(k_row_major, "field camera_matrix");

  const cv::FileNode d_node = root["distortion_coefficients"];
  GRASPOSE_CHECK_ARG(!d_node.empty() && !d_node.isNone(),
                     "field distortion_coefficients is missing");
  const NumberMatrix d = ReadNumberMatrix(d_node, "distortion_coefficients");
  GRASPOSE_CHECK_ARG(
      d.rows == 1 || d.cols == 1,
      "field distortion_coefficients must be 1xN or Nx1, got " << d.rows << "x" << d.cols);
  const int count = static_cast<int>(d.values.size());
  GRASPOSE_CHECK_ARG(
      count == 4 || count == 5 || count == 8,
      "field distortion_coefficients has " << count << " values; supported: 4, 5 or 8");

  const int width_px = ReadSizeField(root["image_width"], "image_width", fallback_width_px);
  const int height_px = ReadSizeField(root["image_height"], "image_height", fallback_height_px);

  camera::Intrinsics intrinsics = IntrinsicsFromK(k_row_major, width_px, height_px);
  intrinsics.distortion = camera::Distortion::FromVector(d.values.data(), count);
  try {
    intrinsics.ValidateOrThrow();
  } catch (const std::invalid_argument& e) {
    const bool about_distortion = std::string(e.what()).rfind("distortion", 0) == 0;
    GRASPOSE_THROW_ARG("field " << (about_distortion ? "distortion_coefficients" : "camera_matrix")
                                << ": " << e.what());
  }
  return intrinsics;
}

std::string FormatOpenCvCamera(const camera::Intrinsics& intrinsics, CameraFormat format) {
  const int flags = cv::FileStorage::WRITE | cv::FileStorage::MEMORY |
                    (format == CameraFormat::kOpenCvXml ? cv::FileStorage::FORMAT_XML
                                                        : cv::FileStorage::FORMAT_YAML);
  cv::FileStorage storage(format == CameraFormat::kOpenCvXml ? ".xml" : ".yml", flags);
  GRASPOSE_CHECK_INTERNAL(storage.isOpened(), "cv::FileStorage did not open in memory");
  storage << "image_width" << intrinsics.width_px;
  storage << "image_height" << intrinsics.height_px;
  storage << "camera_matrix" << camera::CvCameraMatrix(intrinsics);
  // calibrateCamera's usual 5 coefficients unless the rational model is in use.
  storage << "distortion_coefficients" << camera::CvDistortion(intrinsics.distortion);
  return storage.releaseAndGetString();
}

// ---- BOP JSON --------------------------------------------------------------------------------

double JsonNumber(const Json& object, const char* key) {
  const auto it = object.find(key);
  GRASPOSE_CHECK_ARG(it != object.end(), "field " << key << " is missing");
  GRASPOSE_CHECK_ARG(it->is_number(), "field " << key << " must be a number, got " << it->dump());
  return it->get<double>();
}

// An image size field; `fallback` (kNoSize: none) is used when the key is absent.
int JsonSize(const Json& object, const char* key, int fallback) {
  const auto it = object.find(key);
  if (it == object.end()) {
    GRASPOSE_CHECK_ARG(fallback != kNoSize, "field " << key << " is missing");
    return fallback;
  }
  GRASPOSE_CHECK_ARG(it->is_number(), "field " << key << " must be an integer, got " << it->dump());
  const double value = it->get<double>();
  GRASPOSE_CHECK_ARG(
      value == std::floor(value) && value > 0 && value <= std::numeric_limits<int>::max(),
      "field " << key << " (" << it->dump() << ") must be a positive integer");
  return static_cast<int>(value);
}

// True when the document looks like a scene_camera.json ({"0": {"cam_K": ...}, ...}).
bool LooksLikeSceneCamera(const Json& document) {
  if (document.contains("cam_K")) return true;
  return !document.empty() && document.begin()->is_object() && document.begin()->contains("cam_K");
}

// Parses a BOP camera JSON's text; throws std::invalid_argument naming the field.
BopCamera ParseBopCamera(const std::string& text, int fallback_width_px, int fallback_height_px) {
  Json document;
  try {
    document = Json::parse(text);
  } catch (const Json::exception& e) {
    GRASPOSE_THROW_ARG("cannot parse the file as JSON: " << e.what());
  }
  GRASPOSE_CHECK_ARG(document.is_object(),
                     "the file must hold a JSON object, got " << document.type_name());
  GRASPOSE_CHECK_ARG(!(LooksLikeSceneCamera(document) && !document.contains("fx")),
                     "field fx is missing: this looks like a BOP scene_camera.json (per-image "
                     "cam_K); a camera file is the dataset's camera.json with fx, fy, cx, cy, "
                     "width, height");
  BopCamera camera;
  camera::Intrinsics& intrinsics = camera.intrinsics;
  intrinsics.fx = JsonNumber(document, "fx");
  intrinsics.fy = JsonNumber(document, "fy");
  intrinsics.cx = JsonNumber(document, "cx");
  intrinsics.cy = JsonNumber(document, "cy");
  intrinsics.width_px = JsonSize(document, "width", fallback_width_px);
  intrinsics.height_px = JsonSize(document, "height", fallback_height_px);
  if (document.contains("depth_scale")) {
    camera.depth_scale_mm = JsonNumber(document, "depth_scale");
  }
  GRASPOSE_CHECK_ARG(
      std::isfinite(camera.depth_scale_mm) && camera.depth_scale_mm > 0,
      "depth_scale (" << camera.depth_scale_mm << ") must be a finite, positive value");
  // The JSON keys fx, fy, cx, cy are the names ValidateOrThrow uses.
  intrinsics.ValidateOrThrow();
  return camera;
}

std::string FormatBopCamera(const BopCamera& camera) {
  const camera::Intrinsics& intrinsics = camera.intrinsics;
  // nlohmann writes the shortest text that reads back to the same double.
  Json document = {
      {"cx", intrinsics.cx},         {"cy", intrinsics.cy}, {"depth_scale", camera.depth_scale_mm},
      {"fx", intrinsics.fx},         {"fy", intrinsics.fy}, {"height", intrinsics.height_px},
      {"width", intrinsics.width_px}};
  return document.dump(2) + "\n";
}

void ValidateBopCamera(const BopCamera& camera) {
  camera.intrinsics.ValidateOrThrow();
  CheckNoDistortion(camera.intrinsics, "a BOP camera JSON");
  GRASPOSE_CHECK_ARG(
      std::isfinite(camera.depth_scale_mm) && camera.depth_scale_mm > 0,
      "depth_scale_mm (" << camera.depth_scale_mm << ") must be a finite, positive value");
}

// Reads and parses one camera file, turning every content error into a runtime_error that
// starts with the file.
template <typename Parse>
auto ParseCameraFile(const fs::path& path, Parse parse) {
  const std::string text = ReadCameraFileText(path);
  try {
    return parse(text);
  } catch (const std::invalid_argument& e) {
    GRASPOSE_THROW_RUNTIME(FilePrefix(path) << e.what());
  }
}

camera::Intrinsics ReadCameraFileImpl(const fs::path& path, int width_px_if_missing,
                                      int height_px_if_missing) {
  CameraFormat format;
  try {
    format = FormatFromExtension(path);
  } catch (const std::invalid_argument& e) {
    GRASPOSE_THROW_RUNTIME(e.what());
  }
  if (format == CameraFormat::kBopJson) {
    return ParseCameraFile(path,
                           [&](const std::string& text) {
                             return ParseBopCamera(text, width_px_if_missing, height_px_if_missing);
                           })
        .intrinsics;
  }
  return ParseCameraFile(path, [&](const std::string& text) {
    return ParseOpenCvCamera(text, width_px_if_missing, height_px_if_missing);
  });
}

}  // namespace

camera::Intrinsics ReadCameraFile(const fs::path& path) {
  return ReadCameraFileImpl(path, kNoSize, kNoSize);
}

camera::Intrinsics ReadCameraFile(const fs::path& path, int width_px_if_missing,
                                  int height_px_if_missing) {
  GRASPOSE_CHECK_ARG(width_px_if_missing > 0 && height_px_if_missing > 0,
                     "ReadCameraFile: the fallback image size (" << width_px_if_missing << "x"
                                                                 << height_px_if_missing
                                                                 << ") must be positive");
  return ReadCameraFileImpl(path, width_px_if_missing, height_px_if_missing);
}

void WriteCameraFile(const fs::path& path, const camera::Intrinsics& intrinsics) {
  const CameraFormat format = FormatFromExtension(path);
  try {
    intrinsics.ValidateOrThrow();
  } catch (const std::invalid_argument& e) {
    GRASPOSE_THROW_ARG(FilePrefix(path) << "cannot write invalid intrinsics: " << e.what());
  }
  if (format == CameraFormat::kBopJson) {
    CheckNoDistortion(intrinsics, FilePrefix(path) + "a BOP camera JSON");
    BopCamera camera;
    camera.intrinsics = intrinsics;
    WriteFileAtomically(path, FormatBopCamera(camera));
    return;
  }
  WriteFileAtomically(path, FormatOpenCvCamera(intrinsics, format));
}

BopCamera ReadBopCameraJson(const fs::path& path) {
  return ParseCameraFile(
      path, [](const std::string& text) { return ParseBopCamera(text, kNoSize, kNoSize); });
}

void WriteBopCameraJson(const fs::path& path, const BopCamera& camera) {
  try {
    ValidateBopCamera(camera);
  } catch (const std::invalid_argument& e) {
    GRASPOSE_THROW_ARG(FilePrefix(path) << "cannot write: " << e.what());
  }
  WriteFileAtomically(path, FormatBopCamera(camera));
}

camera::Intrinsics IntrinsicsFromBopCamK(const std::array<double, 9>& cam_K, int width_px,
                                         int height_px) {
  CheckKLayout(cam_K, "cam_K");
  camera::Intrinsics intrinsics = IntrinsicsFromK(cam_K, width_px, height_px);
  try {
    intrinsics.ValidateOrThrow();
  } catch (const std::invalid_argument& e) {
    GRASPOSE_THROW_ARG("cam_K: " << e.what());
  }
  return intrinsics;
}

std::array<double, 9> BopCamKFromIntrinsics(const camera::Intrinsics& intrinsics) {
  intrinsics.ValidateOrThrow();
  CheckNoDistortion(intrinsics, "BOP cam_K");
  return {intrinsics.fx, 0.0, intrinsics.cx, 0.0, intrinsics.fy, intrinsics.cy, 0.0, 0.0, 1.0};
}

void CheckImageSize(const camera::Intrinsics& intrinsics, int width_px, int height_px,
                    const std::string& what) {
  GRASPOSE_CHECK_ARG(intrinsics.width_px == width_px && intrinsics.height_px == height_px,
                     "intrinsics are for " << intrinsics.width_px << "x" << intrinsics.height_px
                                           << " but " << what << " is " << width_px << "x"
                                           << height_px);
}

}  // namespace graspose::io
