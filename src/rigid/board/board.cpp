#include "graspose/rigid/board/board.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <sstream>

#include "board_internal.h"
#include "graspose/core/enum_names.h"
#include "graspose/core/error.h"
#include "graspose/io/json_config.h"

namespace graspose::rigid {
namespace {

constexpr double kMetresPerInch = 0.0254;
constexpr double kMetresPerMm = 0.001;
// Far beyond any printable board; keeps the arithmetic (and the images) bounded.
constexpr int kMaxMarkersPerSide = 1000;
// Largest image DrawBoardImage() or BoardTexture() makes (pixels): A3 at 1000 dpi fits.
constexpr double kMaxImagePixels = 268435456.0;  // 2^28
// Rows rendered at a time: bounds the float coverage buffer to a few tens of MB.
constexpr int kRenderStripRows = 512;

// Print annotation geometry (mm): the scale bar hangs below the board, then its labels, then
// the caption. Sized for reading at arm's length; the band height is their sum.
constexpr double kScaleBarLengthM = 0.1;
constexpr double kBarGapMm = 4.0;       // board bottom to the tallest tick's top
constexpr double kMajorTickMm = 4.0;    // ticks at 0, 5 and 10 cm
constexpr double kMinorTickMm = 2.5;    // the other centimetres
constexpr double kTickWidthMm = 0.3;    // centred on the exact centimetre
constexpr double kBaselineMm = 0.5;     // the bar itself, between the end ticks' centres
constexpr double kLabelGapMm = 1.5;     // baseline to the labels' tops
constexpr double kTextHeightMm = 2.5;   // cap height of every text
constexpr double kCaptionGapMm = 3.0;   // labels (or board) to the first caption line
constexpr double kCaptionLineMm = 4.5;  // caption line pitch
constexpr int kCaptionLines = 2;

const std::vector<std::string> kDictionaryNames = {
    "DICT_4X4_50",         "DICT_4X4_100",       "DICT_4X4_250",       "DICT_4X4_1000",
    "DICT_5X5_50",         "DICT_5X5_100",       "DICT_5X5_250",       "DICT_5X5_1000",
    "DICT_6X6_50",         "DICT_6X6_100",       "DICT_6X6_250",       "DICT_6X6_1000",
    "DICT_7X7_50",         "DICT_7X7_100",       "DICT_7X7_250",       "DICT_7X7_1000",
    "DICT_ARUCO_ORIGINAL", "DICT_APRILTAG_16h5", "DICT_APRILTAG_25h9", "DICT_APRILTAG_36h10",
    "DICT_APRILTAG_36h11"};

std::optional<int> PredefinedDictionaryId(const std::string& name) {
  for (size_t i = 0; i < kDictionaryNames.size(); ++i) {
    if (kDictionaryNames[i] == name) return static_cast<int>(i);
  }
  return std::nullopt;
}

std::string ToUpper(std::string text) {
  for (char& c : text) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return text;
}

std::string UnknownDictionaryMessage(const std::string& name) {
  std::ostringstream message;
  message << "dictionary (" << core::Quote(name) << ") is not an OpenCV predefined dictionary; ";
  // A wrong letter case is the usual typo ("DICT_6x6_250"): name the intended spelling.
  for (const std::string& known : kDictionaryNames) {
    if (ToUpper(known) == ToUpper(name)) {
      message << "did you mean " << core::Quote(known) << "? ";
      break;
    }
  }
  message << "expected a name such as \"DICT_6X6_250\" (all: ";
  for (size_t i = 0; i < kDictionaryNames.size(); ++i) {
    message << (i == 0 ? "" : ", ") << kDictionaryNames[i];
  }
  message << "), or a dictionary_file";
  return message.str();
}

bool IsFinitePositive(double value) { return std::isfinite(value) && value > 0.0; }

// "ids 0..34" for messages.
std::string IdRange(const BoardConfig& config) {
  return "ids " + std::to_string(config.first_marker_id) + ".." +
         std::to_string(static_cast<long long>(config.first_marker_id) + config.MarkerCount() - 1);
}

void CheckIdsInDictionary(const BoardConfig& config, int dictionary_size,
                          const std::string& dictionary_name) {
  const long long last_id = static_cast<long long>(config.first_marker_id) + config.MarkerCount();
  GRASPOSE_CHECK_ARG(last_id <= dictionary_size,
                     "the board needs marker "
                         << IdRange(config) << " (first_marker_id " << config.first_marker_id
                         << ", " << config.MarkerCount() << " markers) but " << dictionary_name
                         << " has only " << dictionary_size << " markers (ids 0.."
                         << dictionary_size - 1 << ")");
}

// An axis-aligned black rectangle [x0, x1) x [y0, y1) (board metres, or pixel edges).
struct Rect {
  double x0, y0, x1, y1;
};

// The marker's black cells as horizontal runs, in board metres, for a marker whose top-left
// corner is (left, top). bits: n x n, 1 = white (OpenCV's convention); the border is black.
void AppendMarkerCells(const cv::Mat& bits, double left, double top, double side,
                       std::vector<Rect>* cells) {
  const int n = bits.rows;
  const int cells_per_side = n + 2;
  for (int row = 0; row < cells_per_side; ++row) {
    int run_start = -1;
    for (int col = 0; col <= cells_per_side; ++col) {
      bool black = false;
      if (col < cells_per_side) {
        const bool border =
            row == 0 || col == 0 || row == cells_per_side - 1 || col == cells_per_side - 1;
        black = border || bits.at<uchar>(row - 1, col - 1) == 0;
      }
      if (black && run_start < 0) run_start = col;
      if (!black && run_start >= 0) {
        // Exact cell edges: run ends are computed from the cell index, never accumulated.
        cells->push_back({left + side * run_start / cells_per_side,
                          top + side * row / cells_per_side, left + side * col / cells_per_side,
                          top + side * (row + 1) / cells_per_side});
        run_start = -1;
      }
    }
  }
}

// Every black area of the board in board metres.
std::vector<Rect> BoardBlackCells(const BoardConfig& config) {
  const cv::Ptr<cv::aruco::Dictionary> dictionary = internal::LoadDictionary(config);
  const std::map<int, std::array<Eigen::Vector3d, 4>> corners = BoardMarkerCorners(config);
  std::vector<Rect> cells;
  for (const auto& [id, marker] : corners) {
    const cv::Mat bits = cv::aruco::Dictionary::getBitsFromByteList(
        dictionary->bytesList.rowRange(id, id + 1), dictionary->markerSize);
    AppendMarkerCells(bits, marker[0].x(), marker[0].y(), config.marker_length_m, &cells);
  }
  if (config.type == BoardType::kCharuco) {
    const double s = config.square_length_m;
    for (int j = 0; j < config.squares_y; ++j) {
      for (int i = 0; i < config.squares_x; ++i) {
        if (i % 2 == j % 2) cells.push_back({i * s, j * s, (i + 1) * s, (j + 1) * s});
      }
    }
  }
  return cells;
}

// Adds the exact area of `rect` (pixel-edge coordinates: pixel (c, r) covers [c, c+1) x
// [r, r+1)) to each pixel of `coverage`, whose row 0 is image row `row_offset`.
void AddCoverage(const Rect& rect, int row_offset, cv::Mat1f* coverage) {
  const int r_begin = std::max(static_cast<int>(std::floor(rect.y0)) - row_offset, 0);
  const int r_end = std::min(static_cast<int>(std::ceil(rect.y1)) - row_offset, coverage->rows);
  const int c_begin = std::max(static_cast<int>(std::floor(rect.x0)), 0);
  const int c_end = std::min(static_cast<int>(std::ceil(rect.x1)), coverage->cols);
  for (int r = r_begin; r < r_end; ++r) {
    const double top = r + row_offset;
    const double wy = std::min(rect.y1, top + 1.0) - std::max(rect.y0, top);
    if (wy <= 0.0) continue;
    float* row = coverage->ptr<float>(r);
    for (int c = c_begin; c < c_end; ++c) {
      const double wx = std::min(rect.x1, c + 1.0) - std::max(rect.x0, static_cast<double>(c));
      if (wx > 0.0) row[c] += static_cast<float>(wx * wy);
    }
  }
}

// Darkens `image` (CV_8UC1, white where nothing is drawn) by the exact area coverage of the
// disjoint rectangles (pixel-edge coordinates), strip by strip to bound memory.
void RenderRectangles(const std::vector<Rect>& rects, cv::Mat* image) {
  for (int strip_top = 0; strip_top < image->rows; strip_top += kRenderStripRows) {
    const int rows = std::min(kRenderStripRows, image->rows - strip_top);
    cv::Mat1f coverage(rows, image->cols, 0.0f);
    bool touched = false;
    for (const Rect& rect : rects) {
      if (rect.y1 <= strip_top || rect.y0 >= strip_top + rows) continue;
      AddCoverage(rect, strip_top, &coverage);
      touched = true;
    }
    if (!touched) continue;
    for (int r = 0; r < rows; ++r) {
      const float* cov = coverage.ptr<float>(r);
      uchar* out = image->ptr<uchar>(strip_top + r);
      for (int c = 0; c < image->cols; ++c) {
        if (cov[c] <= 0.0f) continue;
        const double white = std::clamp(1.0 - static_cast<double>(cov[c]), 0.0, 1.0);
        out[c] = static_cast<uchar>(std::min<double>(out[c], std::lround(255.0 * white)));
      }
    }
  }
}

// Board metres to pixel-edge coordinates: u_edge = offset + x * scale.
Rect ToPixelEdges(const Rect& rect, double offset_x, double offset_y, double scale_x,
                  double scale_y) {
  return {offset_x + rect.x0 * scale_x, offset_y + rect.y0 * scale_y, offset_x + rect.x1 * scale_x,
          offset_y + rect.y1 * scale_y};
}

struct PaperSizeMm {
  double width, height;
};

PaperSizeMm PaperSize(const BoardPrintOptions& options) {
  if (options.paper == "A4") return {210.0, 297.0};
  if (options.paper == "A3") return {297.0, 420.0};
  if (options.paper == "Letter") return {215.9, 279.4};
  return {options.paper_width_mm, options.paper_height_mm};
}

std::string FormatMm(double metres) {
  char text[32];
  std::snprintf(text, sizeof(text), "%g mm", metres / kMetresPerMm);
  return text;
}

std::vector<std::string> Caption(const BoardConfig& config, const BoardPrintOptions& options) {
  std::ostringstream line1;
  if (config.type == BoardType::kGrid) {
    line1 << "Grid board " << config.markers_x << " x " << config.markers_y << " markers, marker "
          << FormatMm(config.marker_length_m) << ", separation "
          << FormatMm(config.marker_separation_m);
  } else {
    line1 << "ChArUco board " << config.squares_x << " x " << config.squares_y
          << " squares, square " << FormatMm(config.square_length_m) << ", marker "
          << FormatMm(config.marker_length_m);
  }
  line1 << ", "
        << (config.dictionary_file.empty() ? config.dictionary
                                           : config.dictionary_file.filename().string())
        << ", " << IdRange(config);
  std::string line2 = "Print at 100% (no fit to page). ";
  line2 += options.draw_scale_bar
               ? "Check that the scale bar measures 10 cm."
               : "Check that one marker measures " + FormatMm(config.marker_length_m) + ".";
  return {line1.str(), line2};
}

// Hershey fonts are sized by a scale factor; this is the factor whose digits are `height_px`
// tall (getTextSize's height is the cap height at the given scale).
double FontScaleForHeight(double height_px, int thickness) {
  int baseline = 0;
  const cv::Size at_one =
      cv::getTextSize("0123456789", cv::FONT_HERSHEY_SIMPLEX, 1.0, thickness, &baseline);
  return height_px / std::max(at_one.height, 1);
}

// Draws `text` with its cap height `height_px`, horizontally centred on `centre_u`, its top at
// row `top_v`, shrunk to at most `max_width_px` wide.
void DrawText(const std::string& text, double centre_u, double top_v, double height_px,
              double max_width_px, cv::Mat* image) {
  const int thickness = std::max(1, static_cast<int>(std::lround(height_px / 12.0)));
  double scale = FontScaleForHeight(height_px, thickness);
  int baseline = 0;
  cv::Size size = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, thickness, &baseline);
  if (size.width > max_width_px && size.width > 0) {
    scale *= max_width_px / size.width;
    size = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, thickness, &baseline);
  }
  const cv::Point origin(static_cast<int>(std::lround(centre_u - size.width / 2.0)),
                         static_cast<int>(std::lround(top_v + size.height)));
  cv::putText(*image, text, origin, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0), thickness,
              cv::LINE_AA);
}

void CheckImageSizeOrThrow(double width_px, double height_px, const std::string& what) {
  GRASPOSE_CHECK_ARG(width_px * height_px <= kMaxImagePixels,
                     what << " would be " << width_px << " x " << height_px
                          << " pixels, more than the limit of " << kMaxImagePixels
                          << "; lower the resolution");
}

}  // namespace

namespace internal {

cv::Ptr<cv::aruco::Dictionary> LoadDictionary(const BoardConfig& config) {
  config.ValidateOrThrow();
  if (config.dictionary_file.empty()) {
    const cv::Ptr<cv::aruco::Dictionary> dictionary =
        cv::aruco::getPredefinedDictionary(*PredefinedDictionaryId(config.dictionary));
    GRASPOSE_CHECK_INTERNAL(!dictionary.empty(), "no dictionary for " << config.dictionary);
    return dictionary;
  }
  const std::string path = config.dictionary_file.string();
  // Checked here: OpenCV would also log an error of its own for a missing file.
  GRASPOSE_CHECK_RUNTIME(std::filesystem::is_regular_file(config.dictionary_file),
                         "dictionary_file " << core::Quote(path) << " does not exist");
  cv::Ptr<cv::aruco::Dictionary> dictionary = cv::makePtr<cv::aruco::Dictionary>();
  bool ok = false;
  try {
    cv::FileStorage storage(path, cv::FileStorage::READ);
    GRASPOSE_CHECK_RUNTIME(storage.isOpened(),
                           "dictionary_file " << core::Quote(path) << " cannot be opened");
    ok = dictionary->readDictionary(storage.root());
  } catch (const cv::Exception& error) {
    GRASPOSE_THROW_RUNTIME("dictionary_file "
                           << core::Quote(path)
                           << " is not a readable OpenCV YAML/XML file: " << error.what());
  }
  GRASPOSE_CHECK_RUNTIME(ok && dictionary->markerSize > 0 && dictionary->bytesList.rows > 0,
                         "dictionary_file " << core::Quote(path)
                                            << " is not an aruco dictionary (expected fields "
                                               "nmarkers, markersize and marker_0, marker_1, ...)");
  CheckIdsInDictionary(config, dictionary->bytesList.rows, "dictionary_file " + core::Quote(path));
  return dictionary;
}

cv::Ptr<cv::aruco::CharucoBoard> MakeCharucoBoard(
    const BoardConfig& config, const cv::Ptr<cv::aruco::Dictionary>& dictionary) {
  config.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(config.type == BoardType::kCharuco, "the board is not a ChArUco board");
  std::vector<int> ids(config.MarkerCount());
  for (int i = 0; i < config.MarkerCount(); ++i) ids[i] = config.first_marker_id + i;
  cv::Ptr<cv::aruco::CharucoBoard> board = cv::aruco::CharucoBoard::create(
      config.squares_x, config.squares_y, static_cast<float>(config.square_length_m),
      static_cast<float>(config.marker_length_m), dictionary);
  // OpenCV 4.6's CharucoBoard always starts at id 0; its corner interpolation looks markers up
  // through `ids`, so shifting them is all a first_marker_id needs.
  board->setIds(ids);
  return board;
}

}  // namespace internal

namespace {
constexpr core::EnumName<BoardType> kBoardTypeNames[] = {{BoardType::kGrid, "grid"},
                                                         {BoardType::kCharuco, "charuco"}};
}  // namespace

std::string BoardTypeName(BoardType type) {
  return core::EnumNameOf(kBoardTypeNames, type, "BoardType");
}

BoardType ParseBoardType(const std::string& text) {
  return core::ParseEnumName(kBoardTypeNames, text, "board type");
}

int BoardConfig::MarkerCount() const {
  if (type == BoardType::kGrid) return markers_x * markers_y;
  return squares_x * squares_y / 2;
}

int BoardConfig::CharucoCornerCount() const {
  if (type == BoardType::kGrid) return 0;
  return (squares_x - 1) * (squares_y - 1);
}

void BoardConfig::ValidateOrThrow() const {
  GRASPOSE_CHECK_ARG(type == BoardType::kGrid || type == BoardType::kCharuco,
                     "type (" << static_cast<int>(type) << ") is not a BoardType");
  GRASPOSE_CHECK_ARG(
      IsFinitePositive(marker_length_m),
      "marker_length_m (" << marker_length_m << ") must be a finite, positive value");
  if (type == BoardType::kGrid) {
    GRASPOSE_CHECK_ARG(markers_x >= 1 && markers_x <= kMaxMarkersPerSide,
                       "markers_x (" << markers_x << ") must be in [1, " << kMaxMarkersPerSide
                                     << "] for a grid board");
    GRASPOSE_CHECK_ARG(markers_y >= 1 && markers_y <= kMaxMarkersPerSide,
                       "markers_y (" << markers_y << ") must be in [1, " << kMaxMarkersPerSide
                                     << "] for a grid board");
    GRASPOSE_CHECK_ARG(IsFinitePositive(marker_separation_m),
                       "marker_separation_m (" << marker_separation_m
                                               << ") must be a finite, positive value for a grid "
                                                  "board (markers that touch cannot be detected)");
  } else {
    GRASPOSE_CHECK_ARG(squares_x >= 2 && squares_x <= kMaxMarkersPerSide,
                       "squares_x (" << squares_x << ") must be in [2, " << kMaxMarkersPerSide
                                     << "] for a ChArUco board");
    GRASPOSE_CHECK_ARG(squares_y >= 2 && squares_y <= kMaxMarkersPerSide,
                       "squares_y (" << squares_y << ") must be in [2, " << kMaxMarkersPerSide
                                     << "] for a ChArUco board");
    GRASPOSE_CHECK_ARG(std::isfinite(square_length_m) && square_length_m > marker_length_m,
                       "square_length_m (" << square_length_m
                                           << ") must be finite and greater than marker_length_m ("
                                           << marker_length_m << ") for a ChArUco board");
  }
  GRASPOSE_CHECK_ARG(first_marker_id >= 0,
                     "first_marker_id (" << first_marker_id << ") must be >= 0");
  GRASPOSE_CHECK_ARG(object_offset_m.allFinite(),
                     "object_offset_m (" << object_offset_m.transpose() << ") must be finite");
  GRASPOSE_CHECK_ARG(dictionary.empty() != dictionary_file.empty(),
                     "give exactly one of dictionary ("
                         << core::Quote(dictionary) << ") and dictionary_file ("
                         << core::Quote(dictionary_file.string()) << ")");
  if (!dictionary.empty()) {
    const std::optional<int> id = PredefinedDictionaryId(dictionary);
    GRASPOSE_CHECK_ARG(id.has_value(), UnknownDictionaryMessage(dictionary));
    CheckIdsInDictionary(*this, cv::aruco::getPredefinedDictionary(*id)->bytesList.rows,
                         dictionary);
  }
}

nlohmann::json ToJson(const BoardConfig& config) {
  nlohmann::json json;
  json["type"] = BoardTypeName(config.type);
  if (config.type == BoardType::kGrid) {
    json["markers_x"] = config.markers_x;
    json["markers_y"] = config.markers_y;
    json["marker_length_m"] = config.marker_length_m;
    json["marker_separation_m"] = config.marker_separation_m;
  } else {
    json["squares_x"] = config.squares_x;
    json["squares_y"] = config.squares_y;
    json["square_length_m"] = config.square_length_m;
    json["marker_length_m"] = config.marker_length_m;
  }
  if (config.dictionary_file.empty()) {
    json["dictionary"] = config.dictionary;
  } else {
    json["dictionary_file"] = config.dictionary_file.string();
  }
  json["first_marker_id"] = config.first_marker_id;
  json["object_offset_m"] = {config.object_offset_m.x(), config.object_offset_m.y(),
                             config.object_offset_m.z()};
  return json;
}

BoardConfig BoardConfigFromJson(const nlohmann::json& json, const std::string& source,
                                const std::filesystem::path& base_dir) {
  io::JsonFields fields(json, source);
  BoardConfig config;
  const std::string type_name = fields.Required<std::string>("type");
  try {
    config.type = ParseBoardType(type_name);
  } catch (const std::invalid_argument& error) {
    fields.ThrowFieldError("type", error.what());
  }
  // The other type's size fields are a mistake (a grid file edited into a ChArUco one), not
  // something to ignore.
  const bool grid = config.type == BoardType::kGrid;
  const std::vector<std::string> other_fields =
      grid ? std::vector<std::string>{"squares_x", "squares_y", "square_length_m"}
           : std::vector<std::string>{"markers_x", "markers_y", "marker_separation_m"};
  for (const std::string& key : other_fields) {
    if (fields.Has(key)) {
      fields.ThrowFieldError(key, "is not used by a board of type " + core::Quote(type_name));
    }
  }
  if (grid) {
    config.markers_x = fields.Required<int>("markers_x");
    config.markers_y = fields.Required<int>("markers_y");
    config.marker_separation_m = fields.Required<double>("marker_separation_m");
  } else {
    config.squares_x = fields.Required<int>("squares_x");
    config.squares_y = fields.Required<int>("squares_y");
    config.square_length_m = fields.Required<double>("square_length_m");
  }
  config.marker_length_m = fields.Required<double>("marker_length_m");
  const std::optional<std::string> dictionary_file =
      fields.Optional<std::string>("dictionary_file");
  if (dictionary_file.has_value()) {
    if (fields.Has("dictionary")) {
      fields.ThrowFieldError("dictionary",
                             "give either \"dictionary\" or \"dictionary_file\", not both");
    }
    if (dictionary_file->empty()) fields.ThrowFieldError("dictionary_file", "is empty");
    config.dictionary.clear();
    config.dictionary_file = *dictionary_file;
    if (config.dictionary_file.is_relative() && !base_dir.empty()) {
      config.dictionary_file = base_dir / config.dictionary_file;
    }
  } else {
    fields.ReadIfPresent("dictionary", &config.dictionary);
  }
  fields.ReadIfPresent("first_marker_id", &config.first_marker_id);
  std::array<double, 3> offset{0.0, 0.0, 0.0};
  fields.ReadIfPresent("object_offset_m", &offset);
  config.object_offset_m = Eigen::Vector3d(offset[0], offset[1], offset[2]);
  fields.RejectUnknownKeys();
  io::ValidateConfigFrom(config, source);
  return config;
}

BoardConfig ReadBoardFile(const std::filesystem::path& path) {
  const std::string source = "board file " + core::Quote(path.string());
  nlohmann::json json;
  try {
    json = io::ReadJsonFile(path, "board file");
  } catch (const std::runtime_error& error) {
    GRASPOSE_THROW_RUNTIME(source << ": " << error.what());
  }
  return BoardConfigFromJson(json, source, path.parent_path());
}

void WriteBoardFile(const std::filesystem::path& path, const BoardConfig& config) {
  config.ValidateOrThrow();
  io::WriteJsonFile(path, ToJson(config));
}

const std::vector<std::string>& PredefinedDictionaryNames() { return kDictionaryNames; }

BoardDictionaryInfo LoadBoardDictionaryInfo(const BoardConfig& config) {
  const cv::Ptr<cv::aruco::Dictionary> dictionary = internal::LoadDictionary(config);
  return {dictionary->markerSize, dictionary->bytesList.rows};
}

Eigen::Vector2d BoardSize(const BoardConfig& config) {
  config.ValidateOrThrow();
  if (config.type == BoardType::kGrid) {
    return {config.markers_x * config.marker_length_m +
                (config.markers_x - 1) * config.marker_separation_m,
            config.markers_y * config.marker_length_m +
                (config.markers_y - 1) * config.marker_separation_m};
  }
  return {config.squares_x * config.square_length_m, config.squares_y * config.square_length_m};
}

geometry::RigidTransform BoardToObject(const BoardConfig& config) {
  const Eigen::Vector2d size = BoardSize(config);
  const Eigen::Matrix3d R_BO = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();
  const Eigen::Vector3d p_BO =
      Eigen::Vector3d(size.x() / 2.0, size.y() / 2.0, 0.0) + R_BO * config.object_offset_m;
  return geometry::RigidTransform(R_BO, p_BO);
}

std::map<int, std::array<Eigen::Vector3d, 4>> BoardMarkerCorners(const BoardConfig& config) {
  config.ValidateOrThrow();
  std::vector<Eigen::Vector2d> top_lefts;
  const double l = config.marker_length_m;
  if (config.type == BoardType::kGrid) {
    const double pitch = config.marker_length_m + config.marker_separation_m;
    for (int j = 0; j < config.markers_y; ++j) {
      for (int i = 0; i < config.markers_x; ++i) top_lefts.emplace_back(i * pitch, j * pitch);
    }
  } else {
    const double s = config.square_length_m;
    const double inset = (s - l) / 2.0;
    for (int j = 0; j < config.squares_y; ++j) {
      for (int i = 0; i < config.squares_x; ++i) {
        if (i % 2 != j % 2) top_lefts.emplace_back(i * s + inset, j * s + inset);
      }
    }
  }
  std::map<int, std::array<Eigen::Vector3d, 4>> corners;
  for (size_t k = 0; k < top_lefts.size(); ++k) {
    const double x = top_lefts[k].x();
    const double y = top_lefts[k].y();
    corners[config.first_marker_id + static_cast<int>(k)] = {
        Eigen::Vector3d(x, y, 0.0), Eigen::Vector3d(x + l, y, 0.0),
        Eigen::Vector3d(x + l, y + l, 0.0), Eigen::Vector3d(x, y + l, 0.0)};
  }
  return corners;
}

std::map<int, Eigen::Vector3d> BoardMarkerCentres(const BoardConfig& config) {
  std::map<int, Eigen::Vector3d> centres;
  for (const auto& [id, corners] : BoardMarkerCorners(config)) {
    centres[id] = (corners[0] + corners[2]) / 2.0;
  }
  return centres;
}

geometry::RigidTransform BoardToMarker(const BoardConfig& config, int marker_id) {
  const std::map<int, Eigen::Vector3d> centres = BoardMarkerCentres(config);
  const auto found = centres.find(marker_id);
  GRASPOSE_CHECK_ARG(found != centres.end(), "marker id " << marker_id << " is not on the board ("
                                                          << IdRange(config) << ")");
  return geometry::RigidTransform(Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal(), found->second);
}

std::vector<Eigen::Vector3d> BoardCharucoCorners(const BoardConfig& config) {
  config.ValidateOrThrow();
  std::vector<Eigen::Vector3d> corners;
  if (config.type != BoardType::kCharuco) return corners;
  const double s = config.square_length_m;
  for (int j = 0; j + 1 < config.squares_y; ++j) {
    for (int i = 0; i + 1 < config.squares_x; ++i) {
      corners.emplace_back((i + 1) * s, (j + 1) * s, 0.0);
    }
  }
  return corners;
}

void BoardPrintOptions::ValidateOrThrow() const {
  GRASPOSE_CHECK_ARG(std::isfinite(dpi) && dpi >= 50.0 && dpi <= 1200.0,
                     "dpi (" << dpi << ") must be in [50, 1200]");
  GRASPOSE_CHECK_ARG(
      paper == "A4" || paper == "A3" || paper == "Letter" || paper == "custom",
      "paper (" << core::Quote(paper) << ") must be \"A4\", \"A3\", \"Letter\" or \"custom\"");
  if (paper == "custom") {
    GRASPOSE_CHECK_ARG(IsFinitePositive(paper_width_mm),
                       "paper_width_mm (" << paper_width_mm
                                          << ") must be a finite, positive value for a custom "
                                             "paper");
    GRASPOSE_CHECK_ARG(IsFinitePositive(paper_height_mm),
                       "paper_height_mm (" << paper_height_mm
                                           << ") must be a finite, positive value for a custom "
                                              "paper");
  }
  GRASPOSE_CHECK_ARG(std::isfinite(margin_mm) && margin_mm >= 0.0,
                     "margin_mm (" << margin_mm << ") must be finite and >= 0");
  GRASPOSE_CHECK_ARG(
      orientation == PaperOrientation::kAuto || orientation == PaperOrientation::kPortrait ||
          orientation == PaperOrientation::kLandscape,
      "orientation (" << static_cast<int>(orientation) << ") is not a PaperOrientation");
}

BoardPrintLayout ComputeBoardPrintLayout(const BoardConfig& config,
                                         const BoardPrintOptions& options) {
  options.ValidateOrThrow();
  const Eigen::Vector2d board_mm = BoardSize(config) / kMetresPerMm;
  const PaperSizeMm paper = PaperSize(options);
  const double short_mm = std::min(paper.width, paper.height);
  const double long_mm = std::max(paper.width, paper.height);
  const double band_mm =
      (options.draw_scale_bar ? kBarGapMm + kMajorTickMm + kBaselineMm + kLabelGapMm + kTextHeightMm
                              : 0.0) +
      kCaptionGapMm + kCaptionLines * kCaptionLineMm;
  const double bar_mm = options.draw_scale_bar ? kScaleBarLengthM / kMetresPerMm : 0.0;
  // The board is centred, so the annotation band needs its height on both sides of it.
  auto fits = [&](double width_mm, double height_mm) {
    return board_mm.x() + 2.0 * options.margin_mm <= width_mm &&
           bar_mm + 2.0 * options.margin_mm <= width_mm &&
           board_mm.y() + 2.0 * (options.margin_mm + band_mm) <= height_mm;
  };
  bool landscape = false;
  if (options.orientation == PaperOrientation::kLandscape) {
    landscape = true;
  } else if (options.orientation == PaperOrientation::kAuto) {
    landscape = !fits(short_mm, long_mm) && fits(long_mm, short_mm);
  }
  const double width_mm = landscape ? long_mm : short_mm;
  const double height_mm = landscape ? short_mm : long_mm;
  GRASPOSE_CHECK_ARG(
      fits(width_mm, height_mm),
      "the board (" << board_mm.x() << " x " << board_mm.y() << " mm) with " << options.margin_mm
                    << " mm margins and " << band_mm << " mm for the scale bar and caption below it"
                    << (options.draw_scale_bar ? " (the bar is 100 mm wide)" : "")
                    << " does not fit on " << options.paper << " paper (" << width_mm << " x "
                    << height_mm << " mm, " << (landscape ? "landscape" : "portrait")
                    << "); use larger paper, smaller margins or a smaller board");

  BoardPrintLayout layout;
  layout.landscape = landscape;
  layout.px_per_m = options.dpi / kMetresPerInch;
  const double px_per_mm = layout.px_per_m * kMetresPerMm;
  layout.width_px = static_cast<int>(std::lround(width_mm * px_per_mm));
  layout.height_px = static_cast<int>(std::lround(height_mm * px_per_mm));
  CheckImageSizeOrThrow(layout.width_px, layout.height_px, "the board image");
  const Eigen::Vector2d board_px = board_mm * px_per_mm;
  // The top-left corner on a pixel edge keeps the board's left and top edges crisp; centring
  // is then exact to half a pixel. A pixel-edge coordinate e is the pixel coordinate e - 0.5.
  const double left_edge = std::round((layout.width_px - board_px.x()) / 2.0);
  const double top_edge = std::round((layout.height_px - board_px.y()) / 2.0);
  layout.board_origin_px = Eigen::Vector2d(left_edge - 0.5, top_edge - 0.5);
  const double board_bottom = top_edge + board_px.y();
  layout.annotation_top_px = static_cast<int>(std::ceil(board_bottom));
  double cursor = board_bottom;
  if (options.draw_scale_bar) {
    layout.scale_bar_length_m = kScaleBarLengthM;
    const double baseline_centre =
        board_bottom + (kBarGapMm + kMajorTickMm + kBaselineMm / 2.0) * px_per_mm;
    layout.scale_bar_origin_px =
        Eigen::Vector2d(layout.width_px / 2.0 - kScaleBarLengthM * layout.px_per_m / 2.0 - 0.5,
                        baseline_centre - 0.5);
    cursor = board_bottom +
             (kBarGapMm + kMajorTickMm + kBaselineMm + kLabelGapMm + kTextHeightMm) * px_per_mm;
  }
  layout.annotation_bottom_px = static_cast<int>(
      std::ceil(cursor + (kCaptionGapMm + kCaptionLines * kCaptionLineMm) * px_per_mm));
  layout.caption = Caption(config, options);
  return layout;
}

cv::Mat DrawBoardImage(const BoardConfig& config, const BoardPrintOptions& options) {
  const BoardPrintLayout layout = ComputeBoardPrintLayout(config, options);
  const double px_per_mm = layout.px_per_m * kMetresPerMm;
  cv::Mat image(layout.height_px, layout.width_px, CV_8UC1, cv::Scalar(255));
  std::vector<Rect> rects;
  for (const Rect& cell : BoardBlackCells(config)) {
    rects.push_back(ToPixelEdges(cell, layout.board_origin_px.x() + 0.5,
                                 layout.board_origin_px.y() + 0.5, layout.px_per_m,
                                 layout.px_per_m));
  }
  double text_top = static_cast<double>(layout.annotation_top_px) + kCaptionGapMm * px_per_mm;
  const double max_text_width = layout.width_px - 2.0 * options.margin_mm * px_per_mm;
  if (options.draw_scale_bar) {
    // Pixel-edge coordinates of the 0 cm tick's centre at the baseline's centre line.
    const double u0 = layout.scale_bar_origin_px.x() + 0.5;
    const double v_base = layout.scale_bar_origin_px.y() + 0.5;
    const double half_base = kBaselineMm * px_per_mm / 2.0;
    const double half_tick = kTickWidthMm * px_per_mm / 2.0;
    const double cm_px = 0.01 * layout.px_per_m;
    rects.push_back({u0, v_base - half_base, u0 + 10.0 * cm_px, v_base + half_base});
    for (int k = 0; k <= 10; ++k) {
      const double u = u0 + k * cm_px;
      const double tick_px = (k % 5 == 0 ? kMajorTickMm : kMinorTickMm) * px_per_mm;
      // Ticks stand on the baseline; the part overlapping it is not drawn twice.
      rects.push_back(
          {u - half_tick, v_base - half_base - tick_px, u + half_tick, v_base - half_base});
    }
    const double label_top = v_base + half_base + kLabelGapMm * px_per_mm;
    const double label_height = kTextHeightMm * px_per_mm;
    DrawText("0", u0, label_top, label_height, cm_px * 4.0, &image);
    DrawText("5", u0 + 5.0 * cm_px, label_top, label_height, cm_px * 4.0, &image);
    DrawText("10 cm", u0 + 10.0 * cm_px, label_top, label_height, cm_px * 4.0, &image);
    text_top = label_top + label_height + kCaptionGapMm * px_per_mm;
  }
  RenderRectangles(rects, &image);
  for (size_t i = 0; i < layout.caption.size(); ++i) {
    DrawText(layout.caption[i], layout.width_px / 2.0, text_top + i * kCaptionLineMm * px_per_mm,
             kTextHeightMm * px_per_mm, max_text_width, &image);
  }
  return image;
}

cv::Mat BoardTexture(const BoardConfig& config, double px_per_m, double margin_m) {
  GRASPOSE_CHECK_ARG(IsFinitePositive(px_per_m),
                     "px_per_m (" << px_per_m << ") must be a finite, positive value");
  GRASPOSE_CHECK_ARG(std::isfinite(margin_m) && margin_m >= 0.0,
                     "margin_m (" << margin_m << ") must be finite and >= 0");
  const Eigen::Vector2d size_m = BoardSize(config) + Eigen::Vector2d::Constant(2.0 * margin_m);
  const double width = std::max(1.0, std::round(size_m.x() * px_per_m));
  const double height = std::max(1.0, std::round(size_m.y() * px_per_m));
  CheckImageSizeOrThrow(width, height, "the board texture");
  const double scale_x = width / size_m.x();
  const double scale_y = height / size_m.y();
  cv::Mat image(static_cast<int>(height), static_cast<int>(width), CV_8UC1, cv::Scalar(255));
  std::vector<Rect> rects;
  for (const Rect& cell : BoardBlackCells(config)) {
    rects.push_back(ToPixelEdges(cell, margin_m * scale_x, margin_m * scale_y, scale_x, scale_y));
  }
  RenderRectangles(rects, &image);
  return image;
}

}  // namespace graspose::rigid
