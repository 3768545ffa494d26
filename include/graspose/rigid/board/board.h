// Printed marker boards (thesis 3.3.1): the board description file, the board's geometry in its
// own frame, the fixed board-to-object transform, and images to print or to texture a simulator
// plane with.
//
// Frames (docs/notation.md):
//  - B, board: OpenCV 4.6 aruco's board frame. Origin at the board's top-left corner (as seen
//    from the front, the printed side), x right, y down, z into the board. Every marker corner
//    and ChArUco chessboard corner has z = 0.
//  - O, object: origin at the board centre plus BoardConfig::object_offset_m (the thesis: the
//    contact point between the board centre and the object defines the object origin), x along
//    board x, z UP, out of the printed side. So R_BO = diag(1, -1, -1) (180 deg about x).
//  - M, marker: OpenCV's single-marker frame: marker centre, x right, y up, z out of the board:
//    R_BM = diag(1, -1, -1) as well.
//
// Board layouts (identical to cv::aruco::GridBoard / CharucoBoard of OpenCV 4.6, so boards
// printed with OpenCV tools are read by graspose and vice versa):
//  - "grid": markers_x x markers_y markers of side marker_length_m, marker_separation_m apart,
//    row by row from the top-left, ids first_marker_id, first_marker_id + 1, ...; marker (i, j)
//    (column i, row j) has its top-left corner at (i, j) * (marker_length_m +
//    marker_separation_m). Size: markers_x * marker_length_m + (markers_x - 1) *
//    marker_separation_m by the same in y.
//  - "charuco": squares_x x squares_y chessboard squares of side square_length_m; square (i, j)
//    is black when i and j have the same parity (so the top-left square is black) and every
//    white square holds a marker of side marker_length_m at its centre, ids from
//    first_marker_id row by row. Chessboard (ChArUco) corner k = i + j * (squares_x - 1), for
//    i < squares_x - 1 and j < squares_y - 1, lies at ((i + 1), (j + 1)) * square_length_m.
//    Size: squares_x * square_length_m by squares_y * square_length_m.
//  - Every marker has a one-cell black border (OpenCV's markerBorderBits = 1): a marker of a
//    dictionary with n x n bits is (n + 2) x (n + 2) cells of side marker_length_m / (n + 2).
//  - Marker corners are listed in OpenCV's order: top-left, top-right, bottom-right,
//    bottom-left as printed (clockwise seen from the front).
#pragma once

#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "graspose/geometry/rigid_transform.h"

namespace graspose::rigid {

/// The kind of board.
enum class BoardType {
  kGrid,     ///< cv::aruco::GridBoard: a grid of markers ("grid").
  kCharuco,  ///< cv::aruco::CharucoBoard: a chessboard with markers in its white squares.
};

/// "grid" or "charuco".
std::string BoardTypeName(BoardType type);
/// Parses "grid" or "charuco"; throws std::invalid_argument naming the text and both words.
BoardType ParseBoardType(const std::string& text);

/// A printed marker board, as read from a board file (JSON). All lengths in metres. The
/// in-class defaults describe the OpenCV tutorial grid board (5 x 7 markers of 40 mm, 10 mm
/// apart, DICT_6X6_250); a ChArUco board must set square_length_m.
///
/// JSON (every field written by ToJson(); unknown keys are rejected):
///   {"type": "grid", "markers_x": 5, "markers_y": 7, "marker_length_m": 0.04,
///    "marker_separation_m": 0.01, "dictionary": "DICT_6X6_250", "first_marker_id": 0,
///    "object_offset_m": [0, 0, 0]}
///   {"type": "charuco", "squares_x": 5, "squares_y": 7, "square_length_m": 0.04,
///    "marker_length_m": 0.02, "dictionary_file": "tutorial_dict.yml"}
/// In a file, the size fields of the board's type are required (a board's dimensions are never
/// guessed) and those of the other type are rejected. Exactly one of `dictionary` and
/// `dictionary_file` is given (absent both: the default dictionary).
struct BoardConfig {
  /// Grid of markers or ChArUco board.
  BoardType type = BoardType::kGrid;
  /// Grid only: number of markers along board x (columns) and y (rows), >= 1 each.
  int markers_x = 5;
  int markers_y = 7;
  /// ChArUco only: number of chessboard squares along x and y, >= 2 each.
  int squares_x = 5;
  int squares_y = 7;
  /// Side of one marker, including its black border (m); finite, > 0.
  double marker_length_m = 0.04;
  /// Grid only: gap between neighbouring markers (m); finite, > 0.
  double marker_separation_m = 0.01;
  /// ChArUco only: side of one chessboard square (m); finite, > marker_length_m. 0 means "not
  /// set" and fails validation for a ChArUco board.
  double square_length_m = 0.0;
  /// An OpenCV predefined dictionary name (PredefinedDictionaryNames(), e.g. "DICT_6X6_250").
  /// Empty when dictionary_file is used.
  std::string dictionary = "DICT_6X6_250";
  /// A custom dictionary in OpenCV's YAML format (nmarkers, markersize, marker_<i>; as written
  /// by cv::aruco::Dictionary::writeDictionary). Empty when `dictionary` is used. A relative
  /// path in a board file is resolved against the board file's folder by ReadBoardFile().
  std::filesystem::path dictionary_file;
  /// Id of the first marker (top-left); the board uses ids first_marker_id ..
  /// first_marker_id + MarkerCount() - 1, which must exist in the dictionary; >= 0.
  int first_marker_id = 0;
  /// Object origin relative to the board centre, in the object frame O (m; z up out of the
  /// board): a non-zero value is for an object whose contact point is off the board centre.
  Eigen::Vector3d object_offset_m = Eigen::Vector3d::Zero();

  /// Throws std::invalid_argument naming the field, its value and what was expected:
  /// "marker_separation_m (0) must be a finite, positive value for a grid board",
  /// "dictionary (\"DICT_6x6_250\") is not an OpenCV predefined dictionary; expected a name
  /// such as \"DICT_6X6_250\" (all: ...)". For a predefined dictionary it also checks that the
  /// board's ids exist in it; a dictionary_file is only checked for being non-empty here (it is
  /// read, and the ids checked, when the board is used: see LoadBoardDictionaryInfo()).
  void ValidateOrThrow() const;

  /// Number of markers on the board (grid: markers_x * markers_y; ChArUco: the white squares,
  /// floor(squares_x * squares_y / 2)).
  int MarkerCount() const;
  /// Number of ChArUco chessboard corners ((squares_x - 1) * (squares_y - 1)); 0 for a grid.
  int CharucoCornerCount() const;
};

/// Every field of `config` (only the size fields of its type; `dictionary` or
/// `dictionary_file`, as a string). Does not validate.
nlohmann::json ToJson(const BoardConfig& config);

/// Reads a board from JSON (format above); `source` names the origin at the start of every
/// message. A relative dictionary_file is resolved against `base_dir` when `base_dir` is not
/// empty. Throws std::invalid_argument for a missing, mistyped, unknown or invalid field, with
/// the source and field in the message (ValidateOrThrow() messages are prefixed by `source`).
BoardConfig BoardConfigFromJson(const nlohmann::json& json, const std::string& source,
                                const std::filesystem::path& base_dir = {});

/// Reads a board file (JSON). Every message starts with `board file "<path>"`; throws
/// std::runtime_error if the file cannot be read and std::invalid_argument for bad content.
/// It does not read the dictionary_file (see LoadBoardDictionaryInfo()).
BoardConfig ReadBoardFile(const std::filesystem::path& path);

/// Writes ToJson(config) to `path` atomically, after ValidateOrThrow(). Throws
/// std::invalid_argument for an invalid config and std::runtime_error if the write fails.
void WriteBoardFile(const std::filesystem::path& path, const BoardConfig& config);

/// The 21 OpenCV predefined dictionary names, in OpenCV's enum order ("DICT_4X4_50", ...,
/// "DICT_APRILTAG_36h11").
const std::vector<std::string>& PredefinedDictionaryNames();

/// What a board's dictionary holds.
struct BoardDictionaryInfo {
  /// Bits per marker side (without the border), e.g. 6 for DICT_6X6_250.
  int marker_bits = 0;
  /// Number of markers in the dictionary.
  int marker_count = 0;
};

/// Loads the board's dictionary (predefined or dictionary_file) and returns its size. Throws
/// std::invalid_argument if the config is invalid or the board's ids do not all exist in the
/// dictionary (names the ids and the dictionary's size), std::runtime_error naming the file if
/// the dictionary_file cannot be read or is not a dictionary.
BoardDictionaryInfo LoadBoardDictionaryInfo(const BoardConfig& config);

/// The board's physical size (m): (width along board x, height along board y). Throws
/// std::invalid_argument if the config is invalid.
Eigen::Vector2d BoardSize(const BoardConfig& config);

/// X_BO, the pose of the object frame in the board frame: R_BO = diag(1, -1, -1) and
/// p_BO = (width / 2, height / 2, 0) + R_BO * object_offset_m. So X_CO = X_CB * X_BO. Throws
/// std::invalid_argument if the config is invalid.
geometry::RigidTransform BoardToObject(const BoardConfig& config);

/// The four corners of every marker in the board frame B (m; z = 0), keyed by marker id, in
/// OpenCV's corner order (top-left, top-right, bottom-right, bottom-left as printed). Throws
/// std::invalid_argument if the config is invalid.
std::map<int, std::array<Eigen::Vector3d, 4>> BoardMarkerCorners(const BoardConfig& config);

/// The centre of every marker in B (m), keyed by id: p_BM for the marker frame M.
std::map<int, Eigen::Vector3d> BoardMarkerCentres(const BoardConfig& config);

/// X_BM for marker `marker_id`: R_BM = diag(1, -1, -1), p_BM the marker centre (the OpenCV
/// single-marker frame, see the top of this file). Throws std::invalid_argument if the config
/// is invalid or the id is not on the board.
geometry::RigidTransform BoardToMarker(const BoardConfig& config, int marker_id);

/// The ChArUco chessboard corners in B (m; z = 0), index = ChArUco corner id (layout above).
/// Empty for a grid board. Throws std::invalid_argument if the config is invalid.
std::vector<Eigen::Vector3d> BoardCharucoCorners(const BoardConfig& config);

/// Paper orientation for DrawBoardImage().
enum class PaperOrientation {
  kAuto,       ///< Portrait if the board fits, else landscape.
  kPortrait,   ///< Long side vertical.
  kLandscape,  ///< Long side horizontal.
};

/// How to print a board. Paper sizes: "A4" 210 x 297 mm, "A3" 297 x 420 mm, "Letter" 215.9 x
/// 279.4 mm, or "custom" with paper_width_mm x paper_height_mm (portrait: width <= height is not
/// required; orientation swaps them when needed).
struct BoardPrintOptions {
  /// Print resolution (dots per inch); finite, in [50, 1200]. Pixels per metre = dpi / 0.0254.
  double dpi = 300.0;
  /// "A4", "A3", "Letter" or "custom".
  std::string paper = "A4";
  /// Custom paper size (mm); finite and > 0 when paper is "custom", ignored otherwise.
  double paper_width_mm = 0.0;
  double paper_height_mm = 0.0;
  /// Portrait, landscape, or whichever fits (portrait first).
  PaperOrientation orientation = PaperOrientation::kAuto;
  /// Smallest white margin between the board (or the annotations) and the paper edge (mm);
  /// finite, >= 0. Printers rarely print closer than 5 mm to the edge.
  double margin_mm = 10.0;
  /// Draw a 10 cm scale bar with 1 cm ticks below the board (to check the print scale).
  bool draw_scale_bar = true;

  /// Throws std::invalid_argument naming the field and value.
  void ValidateOrThrow() const;
};

/// Where DrawBoardImage() puts things. Pixel coordinates follow camera/pinhole_camera.h: the
/// centre of the top-left pixel is (0, 0), a pixel covers [u - 0.5, u + 0.5).
struct BoardPrintLayout {
  /// Image size (px): the paper at `dpi`.
  int width_px = 0;
  int height_px = 0;
  /// True when the paper is used in landscape orientation.
  bool landscape = false;
  /// Pixels per metre of board (dpi / 0.0254), the same along both axes.
  double px_per_m = 0.0;
  /// Pixel coordinates of the board origin (its top-left corner): the board point (x, y) in B
  /// is printed at (board_origin_px.x() + x * px_per_m, board_origin_px.y() + y * px_per_m).
  /// The board is centred on the paper to within half a pixel.
  Eigen::Vector2d board_origin_px = Eigen::Vector2d::Zero();
  /// Scale bar (when drawn): pixel coordinates of the centre of the 0 cm tick at the bar's
  /// baseline; tick k (0..10) is centred at u = scale_bar_origin_px.x() + k * 0.01 * px_per_m.
  Eigen::Vector2d scale_bar_origin_px = Eigen::Vector2d::Zero();
  /// Length of the scale bar (m): 0.1, or 0 when not drawn.
  double scale_bar_length_m = 0.0;
  /// Rows [top, bottom) of the band below the board that holds the scale bar and caption.
  int annotation_top_px = 0;
  int annotation_bottom_px = 0;
  /// The caption lines printed below the scale bar.
  std::vector<std::string> caption;
};

/// Computes the layout of DrawBoardImage() without drawing. Throws std::invalid_argument if the
/// config or options are invalid or the board and its annotations do not fit on the paper (the
/// message gives the board size, the paper size and the margins in mm).
BoardPrintLayout ComputeBoardPrintLayout(const BoardConfig& config,
                                         const BoardPrintOptions& options = {});

/// A printable image of the board at exact physical scale: CV_8UC1, white paper of the chosen
/// size at `dpi`, the board centred (see BoardPrintLayout), rendered with exact area coverage
/// (a pixel's grey level is its uncovered fraction, so a length of L metres spans exactly
/// L * dpi / 0.0254 pixels), then the scale bar and a caption (board type and size,
/// dictionary, ids, and "print at 100%; check the scale bar measures 10 cm") below it. Throws
/// as ComputeBoardPrintLayout() and LoadBoardDictionaryInfo().
cv::Mat DrawBoardImage(const BoardConfig& config, const BoardPrintOptions& options = {});

/// Just the board, as a texture for a simulator plane or a synthetic image: CV_8UC1 of
/// W = max(1, round((width + 2 margin_m) * px_per_m)) by H = max(1, round((height + 2
/// margin_m) * px_per_m)) pixels, white outside the board's black cells, rendered with exact
/// area coverage. The image spans exactly the board plus `margin_m` (m, >= 0) of white on each
/// side, so the scale is adjusted per axis to s_x = W / (width + 2 margin_m) and s_y = H /
/// (height + 2 margin_m) (within half a pixel of px_per_m over the whole image):
///   the board point (x, y) in B lies at texture pixel coordinates
///   (u, v) = ((x + margin_m) * s_x - 0.5, (y + margin_m) * s_y - 0.5),
/// with pixel centres at integers (camera/pinhole_camera.h). Stretching the image over a plane
/// of (width + 2 margin_m) x (height + 2 margin_m) metres therefore reproduces the board
/// exactly, with texture row 0 at board y = -margin_m. Throws std::invalid_argument if the
/// config is invalid, px_per_m is not finite and positive, margin_m is negative or the image
/// would exceed 2^28 pixels.
cv::Mat BoardTexture(const BoardConfig& config, double px_per_m, double margin_m = 0.0);

}  // namespace graspose::rigid
