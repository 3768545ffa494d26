#include "graspose/io/camera_file.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <limits>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "graspose/io/atomic_file.h"
#include "support/common/camera_fixtures.h"
#include "support/common/temp_dir.h"

namespace graspose::io {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using testing::LinemodCamera;

// The task asks round trips to agree to 1e-12; both writers print 17 significant digits (or the
// shortest exact form), so values actually come back bit-identical.
constexpr double kRoundTripTolerance = 1e-12;

camera::Intrinsics FiveCoefficientCamera() {
  camera::Intrinsics intrinsics;
  intrinsics.width_px = 1280;
  intrinsics.height_px = 720;
  // Values with full double mantissas so that a writer that rounds to fewer digits fails.
  intrinsics.fx = 912.34567890123456;
  intrinsics.fy = 909.87654321098765;
  intrinsics.cx = 641.23456789012345;
  intrinsics.cy = 358.76543210987654;
  intrinsics.distortion.k1 = 0.12345678901234567;
  intrinsics.distortion.k2 = -0.23456789012345678;
  intrinsics.distortion.p1 = 1.2345678901234567e-4;
  intrinsics.distortion.p2 = -9.8765432109876543e-4;
  intrinsics.distortion.k3 = 0.034567890123456789;
  return intrinsics;
}

camera::Intrinsics RationalCamera() {
  camera::Intrinsics intrinsics = FiveCoefficientCamera();
  intrinsics.distortion.k4 = 0.45678901234567891;
  intrinsics.distortion.k5 = -0.056789012345678912;
  intrinsics.distortion.k6 = 6.7890123456789123e-3;
  return intrinsics;
}

void ExpectSameIntrinsics(const camera::Intrinsics& actual, const camera::Intrinsics& expected,
                          double tolerance) {
  EXPECT_EQ(actual.width_px, expected.width_px);
  EXPECT_EQ(actual.height_px, expected.height_px);
  EXPECT_NEAR(actual.fx, expected.fx, tolerance);
  EXPECT_NEAR(actual.fy, expected.fy, tolerance);
  EXPECT_NEAR(actual.cx, expected.cx, tolerance);
  EXPECT_NEAR(actual.cy, expected.cy, tolerance);
  const std::array<double, 8> a = actual.distortion.ToArray();
  const std::array<double, 8> e = expected.distortion.ToArray();
  for (int i = 0; i < 8; ++i) EXPECT_NEAR(a[i], e[i], tolerance) << "coefficient " << i;
}

void WriteText(const fs::path& path, const std::string& text) {
  std::ofstream stream(path, std::ios::binary);
  ASSERT_TRUE(stream) << "cannot write " << path;
  stream << text;
}

// The message of the std::runtime_error that ReadCameraFile(path) throws; fails the test if it
// throws nothing or something else, and checks that the message names the file.
std::string ReadError(const fs::path& path) {
  try {
    ReadCameraFile(path);
  } catch (const std::runtime_error& e) {
    const std::string message = e.what();
    EXPECT_THAT(message, HasSubstr("camera file \"" + path.string() + "\""));
    return message;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected std::runtime_error, got: " << e.what();
    return "";
  }
  ADD_FAILURE() << "expected ReadCameraFile(" << path << ") to throw";
  return "";
}

// A valid OpenCV YAML camera with the given distortion block and size lines.
std::string OpenCvYaml(const std::string& camera_matrix_data, const std::string& distortion,
                       const std::string& size_lines = "image_width: 640\nimage_height: 480\n") {
  return "%YAML:1.0\n---\n" + size_lines +
         "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [" +
         camera_matrix_data + "]\n" + distortion;
}

const char kGoodK[] = "600., 0., 320., 0., 610., 240., 0., 0., 1.";
const char kFiveCoefficients[] =
    "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n"
    "   data: [ 0.1, -0.2, 0.001, 0.002, 0.05 ]\n";

TEST(CameraFile, OpenCvRoundTripIsExact) {
  testing::TempDir dir;
  camera::Intrinsics no_distortion = FiveCoefficientCamera();
  no_distortion.distortion = camera::Distortion();
  for (const std::string name : {"camera.yml", "camera.yaml", "camera.xml", "CAMERA.YML"}) {
    for (const camera::Intrinsics& intrinsics :
         {FiveCoefficientCamera(), RationalCamera(), no_distortion}) {
      SCOPED_TRACE(name);
      const fs::path path = dir / name;
      WriteCameraFile(path, intrinsics);
      ExpectSameIntrinsics(ReadCameraFile(path), intrinsics, kRoundTripTolerance);
    }
  }
}

TEST(CameraFile, WritesTheStandardOpenCvLayout) {
  // Other OpenCV tools must read what we write: check it with cv::FileStorage directly.
  testing::TempDir dir;
  for (const std::string name : {"five.yml", "rational.xml"}) {
    const bool rational = name == "rational.xml";
    const camera::Intrinsics intrinsics = rational ? RationalCamera() : FiveCoefficientCamera();
    const fs::path path = dir / name;
    WriteCameraFile(path, intrinsics);
    if (!rational) {
      EXPECT_THAT(ReadFileToString(path), ::testing::StartsWith("%YAML:1.0"));
    }
    cv::FileStorage storage(path.string(), cv::FileStorage::READ);
    ASSERT_TRUE(storage.isOpened()) << path;
    EXPECT_EQ(static_cast<int>(storage["image_width"]), 1280);
    EXPECT_EQ(static_cast<int>(storage["image_height"]), 720);
    cv::Mat k, d;
    storage["camera_matrix"] >> k;
    storage["distortion_coefficients"] >> d;
    ASSERT_EQ(k.rows, 3);
    ASSERT_EQ(k.cols, 3);
    EXPECT_EQ(k.at<double>(0, 0), intrinsics.fx);
    EXPECT_EQ(k.at<double>(0, 2), intrinsics.cx);
    EXPECT_EQ(k.at<double>(1, 1), intrinsics.fy);
    EXPECT_EQ(k.at<double>(1, 2), intrinsics.cy);
    EXPECT_EQ(k.at<double>(2, 2), 1.0);
    EXPECT_EQ(k.at<double>(0, 1), 0.0);
    // calibrateCamera's 5 coefficients, or 8 with the rational model.
    ASSERT_EQ(d.rows, 1);
    ASSERT_EQ(d.cols, rational ? 8 : 5);
    EXPECT_EQ(d.at<double>(0, 4), intrinsics.distortion.k3);
    if (rational) {
      EXPECT_EQ(d.at<double>(0, 7), intrinsics.distortion.k6);
    }
  }
}

TEST(CameraFile, WriteOverwritesAtomically) {
  testing::TempDir dir;
  const fs::path path = dir / "sub" / "camera.yml";
  WriteCameraFile(path, FiveCoefficientCamera());  // Creates the parent folder.
  WriteCameraFile(path, LinemodCamera());
  ExpectSameIntrinsics(ReadCameraFile(path), LinemodCamera(), 0.0);
  // No temporary file is left beside it.
  int entries = 0;
  for (const auto& entry : fs::directory_iterator(path.parent_path())) {
    ++entries;
    EXPECT_EQ(entry.path().filename(), "camera.yml");
  }
  EXPECT_EQ(entries, 1);
}

TEST(CameraFile, ReadsTheRealArucoTutorialCameras) {
  const fs::path folder = testing::TestDataDir() / "aruco_tutorial" / "camera";

  // Calibrated from the tutorial's four ChArUco images; numbers as printed in the file.
  const fs::path charuco = folder / "tutorial_camera_charuco.yml";
  const camera::Intrinsics a = ReadCameraFile(charuco);
  EXPECT_EQ(a.width_px, 640);
  EXPECT_EQ(a.height_px, 480);
  EXPECT_EQ(a.fx, 4.5251072219637672e+02);
  EXPECT_EQ(a.fy, 4.5676707935146891e+02);
  EXPECT_EQ(a.cx, 3.1770297317353277e+02);
  EXPECT_EQ(a.cy, 2.7775155919135995e+02);
  EXPECT_EQ(a.distortion.k1, 1.2136925618707872e-01);
  EXPECT_EQ(a.distortion.k2, -1.0854664722560681e+00);
  EXPECT_EQ(a.distortion.p1, 1.1786843796668460e-04);
  EXPECT_EQ(a.distortion.p2, -4.6240686046485508e-04);
  EXPECT_EQ(a.distortion.k3, 2.9542589406810080e+00);
  EXPECT_EQ(a.distortion.k4, 0.0);

  // The single-marker tutorial's camera: a 5x1 column and no image size in the file; the
  // tutorial images are 640x480.
  const fs::path params = folder / "tutorial_camera_params.yml";
  EXPECT_THAT(ReadError(params), HasSubstr("field image_width is missing"));
  const camera::Intrinsics b = ReadCameraFile(params, 640, 480);
  EXPECT_EQ(b.width_px, 640);
  EXPECT_EQ(b.height_px, 480);
  EXPECT_EQ(b.fx, 628.158);
  EXPECT_EQ(b.fy, 628.156);
  EXPECT_EQ(b.cx, 324.099);
  EXPECT_EQ(b.cy, 260.908);
  EXPECT_EQ(b.distortion.k1, 0.0995485);
  EXPECT_EQ(b.distortion.k2, -0.206384);
  EXPECT_EQ(b.distortion.p1, 0.00754589);
  EXPECT_EQ(b.distortion.p2, 0.00336531);
  EXPECT_EQ(b.distortion.k3, 0.0);
  // A size in the file wins over the fallback.
  EXPECT_EQ(ReadCameraFile(charuco, 1920, 1080).width_px, 640);

  // Every other .yml in the folder (detector parameters, dictionary) is real OpenCV YAML that
  // is not a camera: it must be refused by name, not misread.
  int files = 0;
  for (const auto& entry : fs::directory_iterator(folder)) {
    if (entry.path().extension() != ".yml") continue;
    ++files;
    SCOPED_TRACE(entry.path().string());
    if (entry.path() == charuco || entry.path() == params) continue;
    EXPECT_THAT(ReadError(entry.path()), HasSubstr("field camera_matrix is missing"));
  }
  EXPECT_EQ(files, 4);
}

TEST(CameraFile, ReadsHandWrittenOpenCvVariants) {
  testing::TempDir dir;
  // 4 coefficients as a 4x1 column.
  WriteText(dir / "four.yml",
            OpenCvYaml(kGoodK,
                       "distortion_coefficients: !!opencv-matrix\n   rows: 4\n   cols: 1\n"
                       "   dt: d\n   data: [ 0.1, -0.2, 0.001, 0.002 ]\n"));
  const camera::Intrinsics four = ReadCameraFile(dir / "four.yml");
  EXPECT_EQ(four.fx, 600.0);
  EXPECT_EQ(four.fy, 610.0);
  EXPECT_EQ(four.distortion.ToArray(),
            (std::array<double, 8>{0.1, -0.2, 0.001, 0.002, 0, 0, 0, 0}));
  // 8 coefficients as a plain list of numbers.
  WriteText(dir / "eight.yaml",
            OpenCvYaml(kGoodK, "distortion_coefficients: [ 1, 2, 3, 4, 5, 6, 7, 8 ]\n"));
  EXPECT_EQ(ReadCameraFile(dir / "eight.yaml").distortion.ToArray(),
            (std::array<double, 8>{1, 2, 3, 4, 5, 6, 7, 8}));
  // camera_matrix as a flat row-major list of 9 numbers.
  WriteText(dir / "flat_k.yml",
            "%YAML:1.0\nimage_width: 64\nimage_height: 48\n"
            "camera_matrix: [ 60, 0, 32, 0, 61, 24, 0, 0, 1 ]\n" +
                std::string(kFiveCoefficients));
  const camera::Intrinsics flat = ReadCameraFile(dir / "flat_k.yml");
  EXPECT_EQ(flat.fy, 61.0);
  EXPECT_EQ(flat.cx, 32.0);
  EXPECT_EQ(flat.cy, 24.0);
  // A single-precision matrix converts exactly for these values.
  WriteText(dir / "float.yml",
            OpenCvYaml(kGoodK,
                       "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n"
                       "   dt: f\n   data: [ 0.5, -0.25, 0., 0., 0.125 ]\n"));
  EXPECT_EQ(ReadCameraFile(dir / "float.yml").distortion.k3, 0.125);
  // Hand-written XML.
  WriteText(dir / "camera.xml",
            "<?xml version=\"1.0\"?>\n<opencv_storage>\n<image_width>320</image_width>\n"
            "<image_height>240</image_height>\n<camera_matrix type_id=\"opencv-matrix\">\n"
            "  <rows>3</rows><cols>3</cols><dt>d</dt>\n"
            "  <data>300. 0. 160. 0. 301. 120. 0. 0. 1.</data></camera_matrix>\n"
            "<distortion_coefficients type_id=\"opencv-matrix\">\n"
            "  <rows>5</rows><cols>1</cols><dt>d</dt>\n"
            "  <data>0.01 0.02 0.003 0.004 0.05</data></distortion_coefficients>\n"
            "</opencv_storage>\n");
  const camera::Intrinsics xml = ReadCameraFile(dir / "camera.xml");
  EXPECT_EQ(xml.width_px, 320);
  EXPECT_EQ(xml.fy, 301.0);
  EXPECT_EQ(xml.cy, 120.0);
  EXPECT_EQ(xml.distortion.k3, 0.05);
}

TEST(CameraFile, BadOpenCvFilesNameTheFileAndField) {
  testing::TempDir dir;
  const auto error_for = [&](const std::string& name, const std::string& text) {
    WriteText(dir / name, text);
    return ReadError(dir / name);
  };
  EXPECT_THAT(ReadError(dir / "missing.yml"), HasSubstr("does not exist"));
  EXPECT_THAT(error_for("empty.yml", ""), HasSubstr("cannot parse"));
  EXPECT_THAT(error_for("malformed.yml", "%YAML:1.0\ncamera_matrix: [ 1, 2\nimage_width: 6"),
              HasSubstr("cannot parse"));
  // OpenCV needs its header; a header-less (ROS-style) file gets told so.
  EXPECT_THAT(error_for("no_header.yml", OpenCvYaml(kGoodK, kFiveCoefficients).substr(14)),
              HasSubstr("must start with \"%YAML:1.0\""));
  EXPECT_THAT(error_for("malformed.xml", "<?xml version=\"1.0\"?>\n<opencv_storage>\n<a>"),
              HasSubstr("cannot parse"));
  EXPECT_THAT(error_for("no_k.yml", "%YAML:1.0\nimage_width: 640\n"),
              HasSubstr("field camera_matrix is missing"));
  EXPECT_THAT(error_for("no_d.yml", OpenCvYaml(kGoodK, "")),
              HasSubstr("field distortion_coefficients is missing"));
  EXPECT_THAT(error_for("twelve.yml",
                        OpenCvYaml(kGoodK,
                                   "distortion_coefficients: !!opencv-matrix\n   rows: 1\n"
                                   "   cols: 12\n   dt: d\n   data: [ 0, 0, 0, 0, 0, 0, 0, 0, "
                                   "0, 0, 0, 0 ]\n")),
              HasSubstr("field distortion_coefficients has 12 values; supported: 4, 5 or 8"));
  EXPECT_THAT(error_for("three.yml", OpenCvYaml(kGoodK, "distortion_coefficients: [ 0, 0, 0 ]\n")),
              HasSubstr("distortion_coefficients has 3 values"));
  EXPECT_THAT(error_for("grid.yml", OpenCvYaml(kGoodK,
                                               "distortion_coefficients: !!opencv-matrix\n"
                                               "   rows: 2\n   cols: 4\n   dt: d\n"
                                               "   data: [ 0, 0, 0, 0, 0, 0, 0, 0 ]\n")),
              HasSubstr("field distortion_coefficients must be 1xN or Nx1, got 2x4"));
  EXPECT_THAT(error_for("zero_fx.yml",
                        OpenCvYaml("0., 0., 320., 0., 610., 240., 0., 0., 1.", kFiveCoefficients)),
              HasSubstr("field camera_matrix: fx (0) must be a finite, positive value"));
  EXPECT_THAT(error_for("nan_k1.yml",
                        OpenCvYaml(kGoodK, "distortion_coefficients: [ .nan, 0, 0, 0, 0 ]\n")),
              HasSubstr("field distortion_coefficients: distortion k1 (nan)"));
  EXPECT_THAT(error_for("skew.yml", OpenCvYaml("600., 0.5, 320., 0., 610., 240., 0., 0., 1.",
                                               kFiveCoefficients)),
              HasSubstr("field camera_matrix has skew (K[0][1] = 0.5)"));
  EXPECT_THAT(error_for("last_row.yml", OpenCvYaml("600., 0., 320., 0., 610., 240., 0., 0., 2.",
                                                   kFiveCoefficients)),
              HasSubstr("field camera_matrix: the last row must be [0, 0, 1], got [0, 0, 2]"));
  EXPECT_THAT(error_for("k_3x4.yml",
                        "%YAML:1.0\nimage_width: 640\nimage_height: 480\n"
                        "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 4\n   dt: d\n"
                        "   data: [ 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0 ]\n" +
                            std::string(kFiveCoefficients)),
              HasSubstr("field camera_matrix must be 3x3, got 3x4"));
  EXPECT_THAT(error_for("k_scalar.yml", "%YAML:1.0\ncamera_matrix: 5\n"),
              HasSubstr("field camera_matrix must be an opencv-matrix"));
  EXPECT_THAT(error_for("k_string.yml", "%YAML:1.0\ncamera_matrix: \"K\"\n"),
              HasSubstr("field camera_matrix must be an opencv-matrix"));
  EXPECT_THAT(error_for("width_text.yml", OpenCvYaml(kGoodK, kFiveCoefficients,
                                                     "image_width: \"640\"\nimage_height: 480\n")),
              HasSubstr("field image_width must be an integer"));
  EXPECT_THAT(error_for("height_zero.yml", OpenCvYaml(kGoodK, kFiveCoefficients,
                                                      "image_width: 640\nimage_height: 0\n")),
              HasSubstr("field image_height (0) must be a positive integer"));
  EXPECT_THAT(error_for("camera.txt", OpenCvYaml(kGoodK, kFiveCoefficients)),
              HasSubstr("unsupported extension \".txt\""));
  fs::create_directories(dir / "folder.yml");
  EXPECT_THAT(ReadError(dir / "folder.yml"), HasSubstr("is a folder"));
}

TEST(CameraFile, BopJsonRoundTrip) {
  testing::TempDir dir;
  camera::Intrinsics intrinsics = FiveCoefficientCamera();
  intrinsics.distortion = camera::Distortion();
  WriteCameraFile(dir / "camera.json", intrinsics);
  ExpectSameIntrinsics(ReadCameraFile(dir / "camera.json"), intrinsics, kRoundTripTolerance);
  EXPECT_EQ(ReadBopCameraJson(dir / "camera.json").depth_scale_mm, 1.0);

  BopCamera bop;
  bop.intrinsics = LinemodCamera();
  bop.depth_scale_mm = 0.1;
  WriteBopCameraJson(dir / "camera_primesense.json", bop);
  const BopCamera read = ReadBopCameraJson(dir / "camera_primesense.json");
  ExpectSameIntrinsics(read.intrinsics, bop.intrinsics, kRoundTripTolerance);
  EXPECT_EQ(read.depth_scale_mm, 0.1);
  // The BOP keys, as the BOP toolkit reads them.
  const std::string text = ReadFileToString(dir / "camera_primesense.json");
  for (const std::string key :
       {"\"cx\"", "\"cy\"", "\"fx\"", "\"fy\"", "\"width\"", "\"height\"", "\"depth_scale\""}) {
    EXPECT_THAT(text, HasSubstr(key));
  }
}

TEST(CameraFile, ReadsHandWrittenBopCameraJson) {
  testing::TempDir dir;
  // BOP's lm/camera.json, verbatim.
  WriteText(dir / "camera.json",
            "{\"cx\": 325.2611, \"cy\": 242.04899, \"depth_scale\": 1.0, \"fx\": 572.4114, "
            "\"fy\": 573.57043, \"height\": 480, \"width\": 640}");
  ExpectSameIntrinsics(ReadCameraFile(dir / "camera.json"), LinemodCamera(), 0.0);
  // depth_scale is optional (1 mm per unit) and other keys are ignored.
  WriteText(dir / "no_scale.json",
            "{\"fx\": 500, \"fy\": 501.5, \"cx\": 99.5, \"cy\": 79.5, \"width\": 200, "
            "\"height\": 160, \"comment\": \"rendered\"}");
  const BopCamera no_scale = ReadBopCameraJson(dir / "no_scale.json");
  EXPECT_EQ(no_scale.depth_scale_mm, 1.0);
  EXPECT_EQ(no_scale.intrinsics.fy, 501.5);
  EXPECT_EQ(no_scale.intrinsics.width_px, 200);
  EXPECT_TRUE(no_scale.intrinsics.distortion.IsZero());
  // Without a size, the fallback applies.
  WriteText(dir / "no_size.json", "{\"fx\": 500, \"fy\": 500, \"cx\": 320, \"cy\": 240}");
  EXPECT_THAT(ReadError(dir / "no_size.json"), HasSubstr("field width is missing"));
  EXPECT_EQ(ReadCameraFile(dir / "no_size.json", 640, 480).height_px, 480);
}

TEST(CameraFile, BadBopJsonFilesNameTheFileAndField) {
  testing::TempDir dir;
  const auto error_for = [&](const std::string& name, const std::string& text) {
    WriteText(dir / name, text);
    return ReadError(dir / name);
  };
  const std::string size = "\"width\": 640, \"height\": 480";
  EXPECT_THAT(ReadError(dir / "missing.json"), HasSubstr("does not exist"));
  EXPECT_THAT(error_for("malformed.json", "{\"fx\": 500,"), HasSubstr("cannot parse"));
  EXPECT_THAT(error_for("array.json", "[1, 2]"), HasSubstr("must hold a JSON object"));
  EXPECT_THAT(error_for("no_fy.json", "{\"fx\": 1, \"cx\": 1, \"cy\": 1, " + size + "}"),
              HasSubstr("field fy is missing"));
  EXPECT_THAT(
      error_for("text_cx.json", "{\"fx\": 1, \"fy\": 1, \"cx\": \"320\", \"cy\": 1, " + size + "}"),
      HasSubstr("field cx must be a number, got \"320\""));
  EXPECT_THAT(
      error_for("zero_fx.json", "{\"fx\": 0, \"fy\": 1, \"cx\": 1, \"cy\": 1, " + size + "}"),
      HasSubstr("fx (0) must be a finite, positive value"));
  EXPECT_THAT(error_for("half_width.json",
                        "{\"fx\": 1, \"fy\": 1, \"cx\": 1, \"cy\": 1, "
                        "\"width\": 640.5, \"height\": 480}"),
              HasSubstr("field width (640.5) must be a positive integer"));
  EXPECT_THAT(error_for("scale.json", "{\"fx\": 1, \"fy\": 1, \"cx\": 1, \"cy\": 1, " + size +
                                          ", \"depth_scale\": -1}"),
              HasSubstr("depth_scale (-1) must be a finite, positive value"));
  // A scene_camera.json is not a camera file: say so.
  EXPECT_THAT(error_for("scene_camera.json",
                        "{\"0\": {\"cam_K\": [572.4114, 0.0, 325.2611, 0.0, 573.57043, "
                        "242.04899, 0.0, 0.0, 1.0], \"depth_scale\": 1.0}}"),
              HasSubstr("looks like a BOP scene_camera.json"));
}

TEST(CameraFile, WriteRejectsBadInput) {
  testing::TempDir dir;
  camera::Intrinsics bad = LinemodCamera();
  bad.fx = -3;
  try {
    WriteCameraFile(dir / "bad.yml", bad);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("bad.yml"));
    EXPECT_THAT(e.what(), HasSubstr("fx (-3) must be a finite, positive value"));
  }
  // BOP JSON cannot hold distortion; dropping it silently would bias every pose.
  try {
    WriteCameraFile(dir / "camera.json", FiveCoefficientCamera());
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("cannot hold lens distortion"));
  }
  EXPECT_THROW(WriteCameraFile(dir / "camera.ini", LinemodCamera()), std::invalid_argument);
  BopCamera bop;
  bop.intrinsics = LinemodCamera();
  bop.depth_scale_mm = 0.0;
  EXPECT_THROW(WriteBopCameraJson(dir / "zero_scale.json", bop), std::invalid_argument);
  // Nothing was written.
  EXPECT_TRUE(fs::is_empty(dir.path()));
}

TEST(BopCamK, ConvertsBothWays) {
  const std::array<double, 9> cam_K = {572.4114,  0.0, 325.2611, 0.0, 573.57043,
                                       242.04899, 0.0, 0.0,      1.0};
  const camera::Intrinsics intrinsics = IntrinsicsFromBopCamK(cam_K, 640, 480);
  ExpectSameIntrinsics(intrinsics, LinemodCamera(), 0.0);
  EXPECT_EQ(BopCamKFromIntrinsics(intrinsics), cam_K);
  // K() of the result is cam_K read row-major.
  for (int i = 0; i < 9; ++i) EXPECT_EQ(intrinsics.K()(i / 3, i % 3), cam_K[i]) << i;
}

TEST(BopCamK, RejectsBadMatrices) {
  const auto error_for = [](std::array<double, 9> cam_K, int width_px = 640) -> std::string {
    try {
      IntrinsicsFromBopCamK(cam_K, width_px, 480);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "no error";
  };
  EXPECT_THAT(error_for({500, 1.5, 320, 0, 500, 240, 0, 0, 1}),
              HasSubstr("cam_K has skew (K[0][1] = 1.5); only zero skew is supported"));
  EXPECT_THAT(error_for({500, 0, 320, 2, 500, 240, 0, 0, 1}),
              HasSubstr("cam_K: K[1][0] (2) must be 0"));
  EXPECT_THAT(error_for({500, 0, 320, 0, 500, 240, 0, 0, 0}),
              HasSubstr("cam_K: the last row must be [0, 0, 1], got [0, 0, 0]"));
  EXPECT_THAT(error_for({500, 0, 320, 0, 500, 240, 0.1, 0, 1}), HasSubstr("last row"));
  EXPECT_THAT(error_for({0, 0, 320, 0, 500, 240, 0, 0, 1}),
              HasSubstr("cam_K: fx (0) must be a finite, positive value"));
  EXPECT_THAT(error_for({500, 0, 320, 0, std::numeric_limits<double>::quiet_NaN(), 240, 0, 0, 1}),
              HasSubstr("fy (nan)"));
  EXPECT_THAT(error_for({500, 0, 320, 0, 500, 240, 0, 0, 1}, 0), HasSubstr("width_px (0)"));
  try {
    BopCamKFromIntrinsics(FiveCoefficientCamera());
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("cannot hold lens distortion"));
  }
  camera::Intrinsics bad = LinemodCamera();
  bad.cy = std::numeric_limits<double>::infinity();
  EXPECT_THROW(BopCamKFromIntrinsics(bad), std::invalid_argument);
}

TEST(CheckImageSize, AcceptsTheCalibratedSizeOnly) {
  const camera::Intrinsics intrinsics = LinemodCamera();
  EXPECT_NO_THROW(CheckImageSize(intrinsics, 640, 480, "image"));
  try {
    CheckImageSize(intrinsics, 1280, 720, "frame 0 of \"video.mp4\"");
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "intrinsics are for 640x480 but frame 0 of \"video.mp4\" is 1280x720");
  }
  // Transposed sizes are a mismatch too (a portrait image with landscape intrinsics).
  EXPECT_THROW(CheckImageSize(intrinsics, 480, 640, "image"), std::invalid_argument);
  EXPECT_THROW(CheckImageSize(intrinsics, 640, 481, "image"), std::invalid_argument);
}

TEST(CameraFile, FallbackSizeMustBePositive) {
  testing::TempDir dir;
  WriteCameraFile(dir / "camera.yml", LinemodCamera());
  EXPECT_THROW(ReadCameraFile(dir / "camera.yml", 0, 480), std::invalid_argument);
  EXPECT_THROW(ReadCameraFile(dir / "camera.yml", 640, -1), std::invalid_argument);
}

}  // namespace
}  // namespace graspose::io
