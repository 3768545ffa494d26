#include "graspose/rigid/board/board.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <opencv2/aruco.hpp>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "graspose/core/random.h"
#include "graspose/geometry/rotation.h"
#include "graspose/io/json_config.h"
#include "support/common/temp_dir.h"
#include "support/rigid/rigid_synthetic.h"

namespace graspose::rigid {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using testing::TutorialCharucoBoard;
using testing::TutorialGridBoard;

// Board geometry is computed in double from the config; OpenCV's boards store float, whose
// rounding of values below 1 m is below 6e-8 m. 1e-6 m is far below any layout mistake (the
// smallest feature is a 10 mm separation).
constexpr double kOpenCvFloatTolerance = 1e-6;
// Exact double arithmetic on a handful of metres-scale values.
constexpr double kExactTolerance = 1e-12;
// The brief's bar for the printed image: a printed length must be right to within one pixel.
constexpr double kPrintPixelTolerance = 1.0;
// ArUco corners found with subpixel refinement on a clean, noise-free texture sit within a few
// tenths of a pixel of the true corner; 0.5 px still catches a half-cell layout shift (cells are
// >= 6 px here).
constexpr double kTextureCornerTolerance = 0.5;
// Grey levels: OpenCV's draw() resizes each marker with nearest-neighbour interpolation, which
// agrees exactly with our area coverage only where every cell is a whole number of pixels.
// Allow a few stray pixels at cell borders from OpenCV's resize rounding.
constexpr double kMaxDifferingPixelFraction = 1e-3;

std::filesystem::path TutorialDir() { return testing::TestDataDir() / "aruco_tutorial"; }

std::string InvalidArgumentMessage(const BoardConfig& board) {
  try {
    board.ValidateOrThrow();
  } catch (const std::invalid_argument& error) {
    return error.what();
  }
  ADD_FAILURE() << "ValidateOrThrow() accepted an invalid board";
  return "";
}

void ExpectSameBoard(const BoardConfig& a, const BoardConfig& b) {
  EXPECT_EQ(a.type, b.type);
  EXPECT_EQ(a.markers_x, b.markers_x);
  EXPECT_EQ(a.markers_y, b.markers_y);
  EXPECT_EQ(a.squares_x, b.squares_x);
  EXPECT_EQ(a.squares_y, b.squares_y);
  EXPECT_EQ(a.marker_length_m, b.marker_length_m);
  EXPECT_EQ(a.marker_separation_m, b.marker_separation_m);
  EXPECT_EQ(a.square_length_m, b.square_length_m);
  EXPECT_EQ(a.dictionary, b.dictionary);
  EXPECT_EQ(a.dictionary_file, b.dictionary_file);
  EXPECT_EQ(a.first_marker_id, b.first_marker_id);
  EXPECT_EQ(a.object_offset_m, b.object_offset_m);
}

void WriteText(const std::filesystem::path& path, const std::string& text) {
  std::ofstream(path) << text;
}

TEST(BoardConfig, DefaultIsTheOpenCvTutorialGridBoard) {
  const BoardConfig board;
  EXPECT_NO_THROW(board.ValidateOrThrow());
  EXPECT_EQ(board.type, BoardType::kGrid);
  EXPECT_EQ(board.MarkerCount(), 35);
  EXPECT_EQ(board.CharucoCornerCount(), 0);
  EXPECT_EQ(board.dictionary, "DICT_6X6_250");
}

TEST(BoardConfig, CountsMarkersAndCharucoCorners) {
  BoardConfig charuco = TutorialCharucoBoard();
  EXPECT_EQ(charuco.MarkerCount(), 17);  // 35 squares, 18 black (the top-left one is black)
  EXPECT_EQ(charuco.CharucoCornerCount(), 24);
  charuco.squares_x = 4;
  charuco.squares_y = 4;
  EXPECT_EQ(charuco.MarkerCount(), 8);
  EXPECT_EQ(charuco.CharucoCornerCount(), 9);
}

TEST(BoardConfig, InvalidValuesNameFieldAndValue) {
  BoardConfig board = TutorialGridBoard();
  board.marker_length_m = -0.04;
  EXPECT_THAT(InvalidArgumentMessage(board), HasSubstr("marker_length_m (-0.04)"));
  board = TutorialGridBoard();
  board.marker_length_m = std::nan("");
  EXPECT_THAT(InvalidArgumentMessage(board), HasSubstr("marker_length_m (nan)"));
  board = TutorialGridBoard();
  board.marker_separation_m = 0.0;
  EXPECT_THAT(InvalidArgumentMessage(board), HasSubstr("marker_separation_m (0)"));
  board = TutorialGridBoard();
  board.markers_x = 0;
  EXPECT_THAT(InvalidArgumentMessage(board), HasSubstr("markers_x (0)"));
  board = TutorialGridBoard();
  board.first_marker_id = -1;
  EXPECT_THAT(InvalidArgumentMessage(board), HasSubstr("first_marker_id (-1)"));
  board = TutorialGridBoard();
  board.object_offset_m.z() = INFINITY;
  EXPECT_THAT(InvalidArgumentMessage(board), HasSubstr("object_offset_m"));

  BoardConfig charuco = TutorialCharucoBoard();
  charuco.square_length_m = 0.02;  // equal to the marker: no white border around it
  EXPECT_THAT(InvalidArgumentMessage(charuco),
              AllOf(HasSubstr("square_length_m (0.02)"), HasSubstr("marker_length_m (0.02)")));
  charuco = TutorialCharucoBoard();
  charuco.squares_y = 1;
  EXPECT_THAT(InvalidArgumentMessage(charuco), HasSubstr("squares_y (1)"));
  // A grid does not care about the ChArUco fields and vice versa.
  board = TutorialGridBoard();
  board.square_length_m = -1.0;
  EXPECT_NO_THROW(board.ValidateOrThrow());
  charuco = TutorialCharucoBoard();
  charuco.marker_separation_m = -1.0;
  EXPECT_NO_THROW(charuco.ValidateOrThrow());
}

TEST(BoardConfig, UnknownDictionaryMessageListsValidNames) {
  BoardConfig board = TutorialGridBoard();
  board.dictionary = "DICT_6x6_250";
  const std::string message = InvalidArgumentMessage(board);
  EXPECT_THAT(message, HasSubstr("\"DICT_6x6_250\""));
  EXPECT_THAT(message, HasSubstr("did you mean \"DICT_6X6_250\""));
  EXPECT_THAT(message, HasSubstr("DICT_APRILTAG_36h11"));
  board.dictionary = "ARUCO";
  EXPECT_THAT(InvalidArgumentMessage(board),
              AllOf(HasSubstr("\"ARUCO\""), HasSubstr("such as \"DICT_6X6_250\""),
                    ::testing::Not(HasSubstr("did you mean"))));
}

TEST(BoardConfig, IdsMustExistInTheDictionary) {
  BoardConfig board = TutorialGridBoard();
  board.dictionary = "DICT_4X4_50";
  board.first_marker_id = 16;  // ids 16..50: one past the end
  EXPECT_THAT(InvalidArgumentMessage(board),
              AllOf(HasSubstr("ids 16..50"), HasSubstr("DICT_4X4_50 has only 50 markers")));
  board.first_marker_id = 15;  // ids 15..49: the last fits
  EXPECT_NO_THROW(board.ValidateOrThrow());
}

TEST(BoardConfig, ExactlyOneDictionarySource) {
  BoardConfig board = TutorialGridBoard();
  board.dictionary_file = "dict.yml";
  EXPECT_THAT(InvalidArgumentMessage(board), HasSubstr("exactly one of dictionary"));
  board.dictionary.clear();
  EXPECT_NO_THROW(board.ValidateOrThrow());
  board.dictionary_file.clear();
  EXPECT_THAT(InvalidArgumentMessage(board), HasSubstr("exactly one of dictionary"));
}

TEST(BoardConfigJson, GridRoundTrip) {
  BoardConfig board = TutorialGridBoard();
  board.markers_x = 3;
  board.first_marker_id = 7;
  board.object_offset_m = Eigen::Vector3d(0.01, -0.02, 0.003);
  const nlohmann::json json = ToJson(board);
  EXPECT_FALSE(json.contains("squares_x"));
  EXPECT_FALSE(json.contains("dictionary_file"));
  ExpectSameBoard(BoardConfigFromJson(json, "test"), board);
}

TEST(BoardConfigJson, CharucoRoundTripThroughFileResolvesRelativeDictionary) {
  testing::TempDir dir;
  std::filesystem::create_directories(dir / "boards");
  std::filesystem::copy_file(TutorialDir() / "camera" / "tutorial_dict.yml",
                             dir / "boards" / "tutorial_dict.yml");
  WriteText(dir / "boards" / "board.json",
            R"({"type": "charuco", "squares_x": 5, "squares_y": 7, "square_length_m": 0.04,
                "marker_length_m": 0.02, "dictionary_file": "tutorial_dict.yml"})");
  const BoardConfig board = ReadBoardFile(dir / "boards" / "board.json");
  EXPECT_EQ(board.type, BoardType::kCharuco);
  EXPECT_TRUE(board.dictionary.empty());
  EXPECT_EQ(board.dictionary_file, dir / "boards" / "tutorial_dict.yml");
  EXPECT_EQ(board.first_marker_id, 0);
  EXPECT_EQ(board.object_offset_m, Eigen::Vector3d::Zero());
  // Written with the resolved (absolute) path, it reads back identically from anywhere.
  WriteBoardFile(dir / "copy.json", board);
  ExpectSameBoard(ReadBoardFile(dir / "copy.json"), board);
  const BoardDictionaryInfo info = LoadBoardDictionaryInfo(board);
  EXPECT_EQ(info.marker_bits, 6);
  EXPECT_EQ(info.marker_count, 35);
}

TEST(BoardConfigJson, UnknownKeyIsRejected) {
  nlohmann::json json = ToJson(TutorialGridBoard());
  json["marker_lenght_m"] = 0.05;
  try {
    BoardConfigFromJson(json, "board file \"b.json\"");
    FAIL() << "an unknown key was accepted";
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), AllOf(HasSubstr("b.json"), HasSubstr("unknown field"),
                                    HasSubstr("marker_lenght_m")));
  }
}

TEST(BoardConfigJson, GridWithoutSeparationIsRejected) {
  nlohmann::json json = ToJson(TutorialGridBoard());
  json.erase("marker_separation_m");
  EXPECT_THAT([&] { BoardConfigFromJson(json, "b.json"); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  AllOf(HasSubstr("b.json"), HasSubstr("missing required field"),
                        HasSubstr("marker_separation_m"))));
}

TEST(BoardConfigJson, FieldsOfTheOtherTypeAreRejected) {
  nlohmann::json json = ToJson(TutorialGridBoard());
  json["square_length_m"] = 0.04;
  EXPECT_THAT([&] { BoardConfigFromJson(json, "b.json"); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  AllOf(HasSubstr("square_length_m"), HasSubstr("\"grid\""))));
  nlohmann::json charuco = ToJson(TutorialCharucoBoard());
  charuco["marker_separation_m"] = 0.01;
  EXPECT_THAT([&] { BoardConfigFromJson(charuco, "b.json"); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  AllOf(HasSubstr("marker_separation_m"), HasSubstr("\"charuco\""))));
}

TEST(BoardConfigJson, BadValuesAreRejectedWithSourceAndField) {
  nlohmann::json json = ToJson(TutorialGridBoard());
  json["marker_length_m"] = -0.04;
  EXPECT_THAT([&] { BoardConfigFromJson(json, "b.json"); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  AllOf(HasSubstr("b.json"), HasSubstr("marker_length_m (-0.04)"))));
  json = ToJson(TutorialGridBoard());
  json["type"] = "chessboard";
  EXPECT_THAT([&] { BoardConfigFromJson(json, "b.json"); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  AllOf(HasSubstr("\"type\""), HasSubstr("chessboard"), HasSubstr("charuco"))));
  json = ToJson(TutorialGridBoard());
  json["dictionary"] = "DICT_6X6_251";
  EXPECT_THAT(
      [&] { BoardConfigFromJson(json, "b.json"); },
      ::testing::ThrowsMessage<std::invalid_argument>(AllOf(
          HasSubstr("b.json"), HasSubstr("DICT_6X6_251"), HasSubstr("such as \"DICT_6X6_250\""))));
  json = ToJson(TutorialGridBoard());
  json["dictionary_file"] = "d.yml";
  EXPECT_THAT([&] { BoardConfigFromJson(json, "b.json"); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("not both")));
  json = ToJson(TutorialGridBoard());
  json["markers_x"] = 2.5;
  EXPECT_THAT([&] { BoardConfigFromJson(json, "b.json"); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  AllOf(HasSubstr("markers_x"), HasSubstr("integer"))));
}

TEST(ReadBoardFile, ErrorsNameTheFile) {
  testing::TempDir dir;
  const std::filesystem::path missing = dir / "missing.json";
  EXPECT_THAT([&] { ReadBoardFile(missing); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr(missing.string())));
  const std::filesystem::path broken = dir / "broken.json";
  WriteText(broken, "{\"type\": \"grid\",");
  EXPECT_THAT([&] { ReadBoardFile(broken); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  AllOf(HasSubstr(broken.string()), HasSubstr("parse error"))));
  const std::filesystem::path invalid = dir / "invalid.json";
  nlohmann::json json = ToJson(TutorialGridBoard());
  json["markers_y"] = 0;
  WriteText(invalid, json.dump());
  EXPECT_THAT([&] { ReadBoardFile(invalid); },
              ::testing::ThrowsMessage<std::invalid_argument>(AllOf(
                  HasSubstr("board file \"" + invalid.string()), HasSubstr("markers_y (0)"))));
}

TEST(LoadBoardDictionaryInfo, ChecksCustomDictionaryFile) {
  BoardConfig board = TutorialGridBoard();
  board.dictionary.clear();
  board.dictionary_file = TutorialDir() / "camera" / "tutorial_dict.yml";
  EXPECT_EQ(LoadBoardDictionaryInfo(board).marker_count, 35);
  // 36 markers do not fit in its 35.
  board.markers_x = 6;
  board.markers_y = 6;
  EXPECT_THAT(
      [&] { LoadBoardDictionaryInfo(board); },
      ::testing::ThrowsMessage<std::invalid_argument>(AllOf(
          HasSubstr("tutorial_dict.yml"), HasSubstr("ids 0..35"), HasSubstr("only 35 markers"))));
  board = TutorialGridBoard();
  board.dictionary.clear();
  board.dictionary_file = TutorialDir() / "camera" / "no_such_dict.yml";
  EXPECT_THAT([&] { LoadBoardDictionaryInfo(board); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("no_such_dict.yml")));
  // A valid YAML file that is not a dictionary (a camera calibration).
  board.dictionary_file = TutorialDir() / "camera" / "tutorial_camera_params.yml";
  EXPECT_THAT([&] { LoadBoardDictionaryInfo(board); },
              ::testing::ThrowsMessage<std::runtime_error>(
                  AllOf(HasSubstr("tutorial_camera_params.yml"), HasSubstr("not an aruco"))));
}

TEST(PredefinedDictionaryNames, MatchOpenCvEnumOrder) {
  const std::vector<std::string>& names = PredefinedDictionaryNames();
  ASSERT_EQ(names.size(), 21u);
  EXPECT_EQ(names[cv::aruco::DICT_4X4_50], "DICT_4X4_50");
  EXPECT_EQ(names[cv::aruco::DICT_6X6_250], "DICT_6X6_250");
  EXPECT_EQ(names[cv::aruco::DICT_ARUCO_ORIGINAL], "DICT_ARUCO_ORIGINAL");
  EXPECT_EQ(names[cv::aruco::DICT_APRILTAG_36h11], "DICT_APRILTAG_36h11");
  // Each name loads a dictionary of the size its name or OpenCV says.
  for (const std::string& name : names) {
    BoardConfig board = TutorialGridBoard();
    board.markers_x = 1;
    board.markers_y = 2;
    board.dictionary = name;
    EXPECT_NO_THROW(board.ValidateOrThrow()) << name;
    EXPECT_GE(LoadBoardDictionaryInfo(board).marker_count, 30) << name;
  }
}

TEST(BoardGeometry, SizesOfGridAndCharuco) {
  EXPECT_NEAR(BoardSize(TutorialGridBoard()).x(), 5 * 0.04 + 4 * 0.01, kExactTolerance);
  EXPECT_NEAR(BoardSize(TutorialGridBoard()).y(), 7 * 0.04 + 6 * 0.01, kExactTolerance);
  EXPECT_NEAR(BoardSize(TutorialCharucoBoard()).x(), 5 * 0.04, kExactTolerance);
  EXPECT_NEAR(BoardSize(TutorialCharucoBoard()).y(), 7 * 0.04, kExactTolerance);
  BoardConfig single = TutorialGridBoard();
  single.markers_x = 1;
  single.markers_y = 1;
  EXPECT_NEAR(BoardSize(single).x(), 0.04, kExactTolerance);
}

// Our layout must be OpenCV's, corner for corner, so boards made by OpenCV tools work.
TEST(BoardGeometry, MatchesOpenCvGridBoard) {
  BoardConfig board = TutorialGridBoard();
  board.markers_x = 4;
  board.markers_y = 3;
  board.first_marker_id = 11;
  const cv::Ptr<cv::aruco::GridBoard> opencv = cv::aruco::GridBoard::create(
      4, 3, 0.04f, 0.01f, cv::aruco::getPredefinedDictionary(cv::aruco::DICT_6X6_250), 11);
  const auto corners = BoardMarkerCorners(board);
  ASSERT_EQ(corners.size(), opencv->ids.size());
  for (size_t i = 0; i < opencv->ids.size(); ++i) {
    const int id = opencv->ids[i];
    ASSERT_EQ(corners.count(id), 1u) << id;
    for (int k = 0; k < 4; ++k) {
      const cv::Point3f& expected = opencv->objPoints[i][k];
      EXPECT_NEAR(corners.at(id)[k].x(), expected.x, kOpenCvFloatTolerance) << id << " " << k;
      EXPECT_NEAR(corners.at(id)[k].y(), expected.y, kOpenCvFloatTolerance) << id << " " << k;
      EXPECT_EQ(corners.at(id)[k].z(), 0.0);
    }
  }
  EXPECT_NEAR(BoardSize(board).x(), opencv->rightBottomBorder.x, kOpenCvFloatTolerance);
  EXPECT_NEAR(BoardSize(board).y(), opencv->rightBottomBorder.y, kOpenCvFloatTolerance);
  EXPECT_TRUE(BoardCharucoCorners(board).empty());
}

TEST(BoardGeometry, MatchesOpenCvCharucoBoard) {
  for (const auto& [squares_x, squares_y] : std::vector<std::pair<int, int>>{{5, 7}, {4, 4}}) {
    BoardConfig board = TutorialCharucoBoard();
    board.squares_x = squares_x;
    board.squares_y = squares_y;
    const cv::Ptr<cv::aruco::CharucoBoard> opencv = cv::aruco::CharucoBoard::create(
        squares_x, squares_y, 0.04f, 0.02f,
        cv::aruco::getPredefinedDictionary(cv::aruco::DICT_6X6_250));
    const auto corners = BoardMarkerCorners(board);
    ASSERT_EQ(corners.size(), opencv->ids.size());
    for (size_t i = 0; i < opencv->ids.size(); ++i) {
      const int id = opencv->ids[i];
      for (int k = 0; k < 4; ++k) {
        EXPECT_NEAR(corners.at(id)[k].x(), opencv->objPoints[i][k].x, kOpenCvFloatTolerance);
        EXPECT_NEAR(corners.at(id)[k].y(), opencv->objPoints[i][k].y, kOpenCvFloatTolerance);
      }
    }
    const std::vector<Eigen::Vector3d> chessboard = BoardCharucoCorners(board);
    ASSERT_EQ(chessboard.size(), opencv->chessboardCorners.size());
    for (size_t i = 0; i < chessboard.size(); ++i) {
      EXPECT_NEAR(chessboard[i].x(), opencv->chessboardCorners[i].x, kOpenCvFloatTolerance);
      EXPECT_NEAR(chessboard[i].y(), opencv->chessboardCorners[i].y, kOpenCvFloatTolerance);
      EXPECT_EQ(chessboard[i].z(), 0.0);
    }
  }
}

TEST(BoardGeometry, MarkerFrameIsOpenCvSingleMarkerFrame) {
  for (const BoardConfig& board : {TutorialGridBoard(), TutorialCharucoBoard()}) {
    const double half = board.marker_length_m / 2.0;
    // SOLVEPNP_IPPE_SQUARE / estimatePoseSingleMarkers object points, in the marker frame.
    const std::array<Eigen::Vector3d, 4> square = {
        Eigen::Vector3d(-half, half, 0), Eigen::Vector3d(half, half, 0),
        Eigen::Vector3d(half, -half, 0), Eigen::Vector3d(-half, -half, 0)};
    for (const auto& [id, corners] : BoardMarkerCorners(board)) {
      const geometry::RigidTransform X_BM = BoardToMarker(board, id);
      for (int k = 0; k < 4; ++k) {
        EXPECT_LT((X_BM * square[k] - corners[k]).norm(), kExactTolerance) << id << " " << k;
      }
      // z out of the printed side: opposite to the board's z.
      EXPECT_LT((X_BM.rotation().col(2) - Eigen::Vector3d(0, 0, -1)).norm(), kExactTolerance);
    }
  }
  EXPECT_THROW(BoardToMarker(TutorialGridBoard(), 35), std::invalid_argument);
}

TEST(BoardToObject, MapsBoardCentreToObjectOrigin) {
  BoardConfig board = TutorialGridBoard();
  const geometry::RigidTransform X_BO = BoardToObject(board);
  const Eigen::Vector3d centre_B(0.12, 0.17, 0.0);
  EXPECT_LT((X_BO * Eigen::Vector3d::Zero() - centre_B).norm(), kExactTolerance);
  EXPECT_LT((X_BO.inverse() * centre_B).norm(), kExactTolerance);
  EXPECT_LT((X_BO.rotation() - Eigen::Matrix3d(Eigen::Vector3d(1, -1, -1).asDiagonal())).norm(),
            kExactTolerance);
  // The offset is in the object frame: +z of O is up, out of the board (-z of B); +y of O is
  // -y of B.
  board.object_offset_m = Eigen::Vector3d(0.01, 0.02, 0.03);
  const geometry::RigidTransform X_BO_offset = BoardToObject(board);
  EXPECT_LT((X_BO_offset.translation() - Eigen::Vector3d(0.13, 0.15, -0.03)).norm(),
            kExactTolerance);
  EXPECT_LT((X_BO_offset.rotation() - X_BO.rotation()).norm(), kExactTolerance);
}

TEST(BoardToObject, ObjectZPointsTowardsACameraFacingTheBoard) {
  const BoardConfig board = TutorialCharucoBoard();
  const geometry::RigidTransform X_BO = BoardToObject(board);
  core::Rng rng(20240611);
  for (int i = 0; i < 200; ++i) {
    // A camera on the printed side (z_B < 0), looking at a point of the board.
    const Eigen::Vector3d p_BCamera(rng.Uniform(-0.5, 0.7), rng.Uniform(-0.5, 0.8),
                                    -rng.Uniform(0.1, 1.5));
    const Eigen::Vector3d target_B(rng.Uniform(0.0, 0.2), rng.Uniform(0.0, 0.28), 0.0);
    const Eigen::Vector3d forward = (target_B - p_BCamera).normalized();
    const Eigen::Vector3d right = forward.cross(Eigen::Vector3d(0, 1, 0)).normalized();
    Eigen::Matrix3d R_BC;
    R_BC << right, forward.cross(right), forward;
    const geometry::RigidTransform X_CB =
        geometry::RigidTransform(geometry::ProjectToSO3(R_BC), p_BCamera).inverse();
    const geometry::RigidTransform X_CO = X_CB * X_BO;
    // The object's z axis, in the camera frame, points back towards the camera's centre.
    const Eigen::Vector3d z_O_in_C = X_CO.rotation().col(2);
    const Eigen::Vector3d object_to_camera = -X_CO.translation();
    EXPECT_GT(z_O_in_C.dot(object_to_camera), 0.0) << i;
    // ... and against the viewing direction (the camera's +z).
    EXPECT_LT(z_O_in_C.z(), 0.0) << i;
  }
}

// Counts pixels whose grey levels differ by more than 127.
double DifferingPixelFraction(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat difference;
  cv::absdiff(a, b, difference);
  return static_cast<double>(cv::countNonZero(difference > 127)) / a.total();
}

TEST(BoardTexture, MatchesOpenCvDrawingAtWholeCellScale) {
  // 2000 px/m: a 40 mm marker is 80 px = 8 cells of 10 px, a 10 mm gap 20 px, a 40 mm square
  // 80 px, a 20 mm marker 40 px = 8 cells of 5 px. Every edge falls on a pixel edge.
  constexpr double kPxPerM = 2000.0;
  const cv::Ptr<cv::aruco::Dictionary> dictionary =
      cv::aruco::getPredefinedDictionary(cv::aruco::DICT_6X6_250);
  {
    const cv::Mat ours = BoardTexture(TutorialGridBoard(), kPxPerM);
    ASSERT_EQ(ours.cols, 480);
    ASSERT_EQ(ours.rows, 680);
    cv::Mat theirs;
    cv::aruco::GridBoard::create(5, 7, 0.04f, 0.01f, dictionary)
        ->draw(cv::Size(480, 680), theirs, 0, 1);
    EXPECT_LE(DifferingPixelFraction(ours, theirs), kMaxDifferingPixelFraction);
    // Whole-cell scale: every pixel is pure black or white.
    EXPECT_EQ(cv::countNonZero((ours > 0) & (ours < 255)), 0);
  }
  {
    const cv::Mat ours = BoardTexture(TutorialCharucoBoard(), kPxPerM);
    ASSERT_EQ(ours.cols, 400);
    ASSERT_EQ(ours.rows, 560);
    cv::Mat theirs;
    cv::aruco::CharucoBoard::create(5, 7, 0.04f, 0.02f, dictionary)
        ->draw(cv::Size(400, 560), theirs, 0, 1);
    EXPECT_LE(DifferingPixelFraction(ours, theirs), kMaxDifferingPixelFraction);
  }
}

TEST(BoardTexture, MappingFormulaLocatesDetectedCorners) {
  // A scale that puts no edge on a pixel edge, and a margin so that the markers have the white
  // quiet zone the detector needs.
  constexpr double kPxPerM = 2345.6;
  constexpr double kMargin = 0.012;
  for (BoardConfig board : {TutorialGridBoard(), TutorialCharucoBoard()}) {
    board.first_marker_id = 20;
    const cv::Mat texture = BoardTexture(board, kPxPerM, kMargin);
    const Eigen::Vector2d size = BoardSize(board) + Eigen::Vector2d::Constant(2 * kMargin);
    ASSERT_EQ(texture.cols, std::lround(size.x() * kPxPerM));
    ASSERT_EQ(texture.rows, std::lround(size.y() * kPxPerM));
    const double scale_x = texture.cols / size.x();
    const double scale_y = texture.rows / size.y();

    cv::Ptr<cv::aruco::DetectorParameters> parameters = cv::aruco::DetectorParameters::create();
    parameters->cornerRefinementMethod = cv::aruco::CORNER_REFINE_SUBPIX;
    std::vector<std::vector<cv::Point2f>> corners;
    std::vector<int> ids;
    cv::aruco::detectMarkers(texture, cv::aruco::getPredefinedDictionary(cv::aruco::DICT_6X6_250),
                             corners, ids, parameters);
    const auto expected = BoardMarkerCorners(board);
    ASSERT_EQ(ids.size(), expected.size());
    for (size_t i = 0; i < ids.size(); ++i) {
      ASSERT_EQ(expected.count(ids[i]), 1u) << ids[i];
      for (int k = 0; k < 4; ++k) {
        const Eigen::Vector3d& p_B = expected.at(ids[i])[k];
        const double u = (p_B.x() + kMargin) * scale_x - 0.5;
        const double v = (p_B.y() + kMargin) * scale_y - 0.5;
        EXPECT_NEAR(corners[i][k].x, u, kTextureCornerTolerance) << ids[i] << " " << k;
        EXPECT_NEAR(corners[i][k].y, v, kTextureCornerTolerance) << ids[i] << " " << k;
      }
    }
  }
}

TEST(BoardTexture, AreaCoverageKeepsTotalInk) {
  // The ink (sum of darkness) is the board's black area whatever the scale: exact area
  // coverage, no matter where the edges fall.
  const BoardConfig board = TutorialGridBoard();
  const cv::Mat reference = BoardTexture(board, 2000.0);
  const double black_area_m2 =
      (255.0 * reference.total() - cv::sum(reference)[0]) / 255.0 / (2000.0 * 2000.0);
  for (double px_per_m : {1234.5, 3001.7}) {
    const cv::Mat texture = BoardTexture(board, px_per_m);
    const Eigen::Vector2d size = BoardSize(board);
    const double area_per_px = (size.x() / texture.cols) * (size.y() / texture.rows);
    const double ink_m2 = (255.0 * texture.total() - cv::sum(texture)[0]) / 255.0 * area_per_px;
    // Grey levels are rounded to 1/255 on the edge pixels only: well below 0.5%.
    EXPECT_NEAR(ink_m2, black_area_m2, 0.005 * black_area_m2) << px_per_m;
  }
}

TEST(BoardTexture, RejectsBadArguments) {
  EXPECT_THROW(BoardTexture(TutorialGridBoard(), 0.0), std::invalid_argument);
  EXPECT_THROW(BoardTexture(TutorialGridBoard(), 1000.0, -0.01), std::invalid_argument);
  EXPECT_THROW(BoardTexture(TutorialGridBoard(), 1e9), std::invalid_argument);
}

// The side lengths (px) of a detected marker.
std::array<double, 4> SideLengths(const std::vector<cv::Point2f>& corners) {
  std::array<double, 4> sides{};
  for (int k = 0; k < 4; ++k) sides[k] = cv::norm(corners[(k + 1) % 4] - corners[k]);
  return sides;
}

// Boards that fit on portrait A4 with the annotation band (the tutorial boards do not).
BoardConfig SmallGridBoard() {
  BoardConfig board = TutorialGridBoard();
  board.markers_x = 3;  // 140 x 190 mm
  board.markers_y = 4;
  return board;
}

BoardConfig SmallCharucoBoard() {
  BoardConfig board = TutorialCharucoBoard();
  board.squares_x = 4;  // 160 x 200 mm
  board.squares_y = 5;
  return board;
}

TEST(DrawBoardImage, MarkersHaveTheirPhysicalSizeAtTheGivenDpi) {
  const BoardConfig board = SmallGridBoard();
  BoardPrintOptions options;  // A4 at 300 dpi
  const cv::Mat image = DrawBoardImage(board, options);
  ASSERT_EQ(image.type(), CV_8UC1);
  EXPECT_EQ(image.cols, 2480);  // 210 mm at 300 dpi
  EXPECT_EQ(image.rows, 3508);  // 297 mm
  const double expected_side_px = board.marker_length_m * options.dpi / 0.0254;

  // Every marker is found, with its printed id, at the printed size.
  cv::Ptr<cv::aruco::DetectorParameters> parameters = cv::aruco::DetectorParameters::create();
  parameters->cornerRefinementMethod = cv::aruco::CORNER_REFINE_SUBPIX;
  std::vector<std::vector<cv::Point2f>> corners;
  std::vector<int> ids;
  cv::aruco::detectMarkers(image, cv::aruco::getPredefinedDictionary(cv::aruco::DICT_6X6_250),
                           corners, ids, parameters);
  ASSERT_EQ(ids.size(), 12u);
  for (size_t i = 0; i < ids.size(); ++i) {
    for (double side : SideLengths(corners[i])) {
      EXPECT_NEAR(side, expected_side_px, kPrintPixelTolerance) << "marker " << ids[i];
    }
  }

  // Directly on the pixels: the ink along a row through the top border of marker 0 is the
  // marker's side (area coverage makes this exact up to grey-level rounding).
  const BoardPrintLayout layout = ComputeBoardPrintLayout(board, options);
  const double cell_px = expected_side_px / 8.0;
  const int row = static_cast<int>(std::lround(layout.board_origin_px.y() + cell_px / 2.0));
  const int left = static_cast<int>(std::floor(layout.board_origin_px.x())) - 2;
  double ink = 0.0;
  for (int c = left; c < left + static_cast<int>(expected_side_px) + 5; ++c) {
    ink += (255.0 - image.at<uchar>(row, c)) / 255.0;
  }
  EXPECT_NEAR(ink, expected_side_px, kPrintPixelTolerance);
  // The board is centred on the paper.
  const Eigen::Vector2d board_px = BoardSize(board) * layout.px_per_m;
  EXPECT_NEAR(layout.board_origin_px.x() + 0.5 + board_px.x() / 2.0, image.cols / 2.0, 0.5);
  EXPECT_NEAR(layout.board_origin_px.y() + 0.5 + board_px.y() / 2.0, image.rows / 2.0, 0.5);
}

TEST(DrawBoardImage, ScaleBarMeasuresTenCentimetres) {
  const BoardConfig board = SmallCharucoBoard();
  BoardPrintOptions options;
  options.dpi = 200;
  const cv::Mat image = DrawBoardImage(board, options);
  const BoardPrintLayout layout = ComputeBoardPrintLayout(board, options);
  ASSERT_EQ(layout.scale_bar_length_m, 0.1);
  const double cm_px = 0.01 * layout.px_per_m;
  // A row through the minor ticks, 1 mm above the baseline: only the 11 ticks are dark there.
  const int row =
      static_cast<int>(std::lround(layout.scale_bar_origin_px.y() - 1.0 * 1e-3 * layout.px_per_m));
  std::vector<double> centres;
  double weighted = 0.0, weight = 0.0;
  for (int c = 0; c < image.cols; ++c) {
    const double ink = (255.0 - image.at<uchar>(row, c)) / 255.0;
    if (ink > 0.0) {
      weighted += ink * c;
      weight += ink;
    } else if (weight > 0.0) {
      centres.push_back(weighted / weight);
      weighted = weight = 0.0;
    }
  }
  ASSERT_EQ(centres.size(), 11u);
  for (int k = 0; k <= 10; ++k) {
    EXPECT_NEAR(centres[k], layout.scale_bar_origin_px.x() + k * cm_px, kPrintPixelTolerance)
        << "tick " << k;
  }
  EXPECT_NEAR(centres[10] - centres[0], 0.1 * layout.px_per_m, kPrintPixelTolerance);
  // The baseline's ink along its centre row spans the bar (plus the half ticks at its ends).
  const int base_row = static_cast<int>(std::lround(layout.scale_bar_origin_px.y()));
  double base_ink = 0.0;
  for (int c = 0; c < image.cols; ++c) base_ink += (255.0 - image.at<uchar>(base_row, c)) / 255.0;
  EXPECT_NEAR(base_ink, 0.1 * layout.px_per_m, kPrintPixelTolerance);
}

TEST(DrawBoardImage, AnnotationsStayOutsideTheBoard) {
  for (bool draw_scale_bar : {true, false}) {
    const BoardConfig board = SmallGridBoard();
    BoardPrintOptions options;
    options.dpi = 150;
    options.draw_scale_bar = draw_scale_bar;
    const cv::Mat image = DrawBoardImage(board, options);
    const BoardPrintLayout layout = ComputeBoardPrintLayout(board, options);
    const Eigen::Vector2d board_px = BoardSize(board) * layout.px_per_m;
    const cv::Rect board_rect(static_cast<int>(std::floor(layout.board_origin_px.x() + 0.5)),
                              static_cast<int>(std::floor(layout.board_origin_px.y() + 0.5)),
                              static_cast<int>(std::ceil(board_px.x())) + 1,
                              static_cast<int>(std::ceil(board_px.y())) + 1);
    const cv::Rect band(0, layout.annotation_top_px, image.cols,
                        layout.annotation_bottom_px - layout.annotation_top_px);
    ASSERT_GE(band.y, board_rect.y + board_rect.height - 1);
    ASSERT_LE(band.y + band.height, image.rows);
    cv::Mat outside = image.clone();
    outside(board_rect).setTo(255);
    const int band_ink = cv::countNonZero(outside(band) < 128);
    outside(band).setTo(255);
    EXPECT_EQ(cv::countNonZero(outside < 255), 0) << "ink outside the board and the band";
    EXPECT_GT(band_ink, 100) << "no caption drawn";
    ASSERT_EQ(layout.caption.size(), 2u);
    EXPECT_THAT(layout.caption[0], AllOf(HasSubstr("DICT_6X6_250"), HasSubstr("40 mm")));
    EXPECT_THAT(layout.caption[1], HasSubstr("100%"));
    EXPECT_THAT(layout.caption[1], draw_scale_bar ? HasSubstr("scale bar measures 10 cm")
                                                  : HasSubstr("marker measures 40 mm"));
  }
}

TEST(DrawBoardImage, ChoosesLandscapeOrThrowsWhenTheBoardDoesNotFit) {
  BoardConfig wide = TutorialGridBoard();
  wide.markers_x = 5;  // 240 mm wide, 90 mm tall: only landscape A4 holds it
  wide.markers_y = 2;
  BoardPrintOptions options;
  options.dpi = 100;
  const BoardPrintLayout layout = ComputeBoardPrintLayout(wide, options);
  EXPECT_TRUE(layout.landscape);
  EXPECT_GT(layout.width_px, layout.height_px);
  options.orientation = PaperOrientation::kPortrait;
  EXPECT_THAT([&] { ComputeBoardPrintLayout(wide, options); },
              ::testing::ThrowsMessage<std::invalid_argument>(AllOf(
                  HasSubstr("240 x 90 mm"), HasSubstr("does not fit"), HasSubstr("210 x 297 mm"))));
  BoardConfig huge = TutorialGridBoard();
  huge.markers_x = 10;
  huge.markers_y = 10;
  options.orientation = PaperOrientation::kAuto;
  options.paper = "A3";
  EXPECT_THAT([&] { DrawBoardImage(huge, options); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  AllOf(HasSubstr("490 x 490 mm"), HasSubstr("A3"))));
  // Custom paper, big enough.
  options.paper = "custom";
  options.paper_width_mm = 600;
  options.paper_height_mm = 700;
  EXPECT_NO_THROW(ComputeBoardPrintLayout(huge, options));
}

TEST(BoardPrintOptions, InvalidValuesNameFieldAndValue) {
  BoardPrintOptions options;
  options.dpi = 0;
  EXPECT_THAT([&] { options.ValidateOrThrow(); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("dpi (0)")));
  options = BoardPrintOptions();
  options.paper = "B5";
  EXPECT_THAT([&] { options.ValidateOrThrow(); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("\"B5\"")));
  options = BoardPrintOptions();
  options.paper = "custom";
  options.paper_width_mm = 100;
  EXPECT_THAT([&] { options.ValidateOrThrow(); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("paper_height_mm (0)")));
  options = BoardPrintOptions();
  options.margin_mm = -1;
  EXPECT_THAT([&] { options.ValidateOrThrow(); },
              ::testing::ThrowsMessage<std::invalid_argument>(HasSubstr("margin_mm (-1)")));
}

}  // namespace
}  // namespace graspose::rigid
