#include "graspose/io/json_config.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "graspose/core/error.h"
#include "graspose/core/random.h"
#include "graspose/io/atomic_file.h"
#include "support/common/error_messages.h"
#include "support/common/temp_dir.h"

namespace graspose::io {
namespace {

using nlohmann::json;
using ::testing::AllOf;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using testing::MessageOf;
using ::testing::Not;

// ---------------------------------------------------------------------------------------------
// The worked example every XxxConfig in graspose follows. It is written here, in the test, so
// that the pattern is compiled and exercised; real configs live beside the code they configure.

/// Where a capture is written (an example nested config).
struct ExampleDatasetConfig {
  /// BOP split folder name under the dataset root ("train", "test"), not empty.
  std::string split = "train";
  /// Scene id, in [0, 999999] (6-digit folder name).
  int scene_id = 1;

  /// Throws std::invalid_argument naming the field and value.
  void ValidateOrThrow() const {
    GRASPOSE_CHECK_ARG(!split.empty(), "dataset.split must not be empty");
    GRASPOSE_CHECK_ARG(scene_id >= 0 && scene_id <= 999999,
                       "dataset.scene_id (" << scene_id << ") must be in [0, 999999]");
  }
};

/// A capture job's settings (an example top-level config).
struct ExampleCaptureConfig {
  /// Frames per second to keep from the video (Hz), finite and > 0.
  double fps = 10.0;
  /// Stop after this many frames; unset: the whole video.
  std::optional<int> max_frames;
  /// Side length of a board marker (m), finite and > 0.
  double marker_length_m = 0.04;
  /// Refine marker corners to subpixel accuracy.
  bool refine_corners = true;
  /// Object ids to label.
  std::vector<int> object_ids = {1};
  /// Where to write.
  ExampleDatasetConfig dataset;

  /// Throws std::invalid_argument naming the field and value.
  void ValidateOrThrow() const {
    GRASPOSE_CHECK_ARG(std::isfinite(fps) && fps > 0,
                       "fps (" << fps << ") must be a finite, positive value");
    GRASPOSE_CHECK_ARG(!max_frames.has_value() || *max_frames > 0,
                       "max_frames (" << *max_frames << ") must be positive");
    GRASPOSE_CHECK_ARG(
        std::isfinite(marker_length_m) && marker_length_m > 0,
        "marker_length_m (" << marker_length_m << ") must be a finite, positive value");
    dataset.ValidateOrThrow();
  }
};

/// Every field, so the resolved config written next to an output is complete.
json ToJson(const ExampleCaptureConfig& config) {
  json out;
  out["fps"] = config.fps;
  if (config.max_frames.has_value()) out["max_frames"] = *config.max_frames;
  out["marker_length_m"] = config.marker_length_m;
  out["refine_corners"] = config.refine_corners;
  out["object_ids"] = config.object_ids;
  out["dataset"] = {{"split", config.dataset.split}, {"scene_id", config.dataset.scene_id}};
  return out;
}

/// Absent fields keep their defaults; unknown fields and wrong types throw with the file and
/// the field's dotted name; the result is validated.
ExampleCaptureConfig ExampleCaptureConfigFromJson(const json& document, const std::string& source) {
  ExampleCaptureConfig config;
  const JsonFields fields(document, source);
  fields.ReadIfPresent("fps", &config.fps);
  config.max_frames = fields.Optional<int>("max_frames");
  fields.ReadIfPresent("marker_length_m", &config.marker_length_m);
  fields.ReadIfPresent("refine_corners", &config.refine_corners);
  fields.ReadIfPresent("object_ids", &config.object_ids);
  if (const std::optional<JsonFields> dataset = fields.OptionalObject("dataset")) {
    dataset->ReadIfPresent("split", &config.dataset.split);
    dataset->ReadIfPresent("scene_id", &config.dataset.scene_id);
    dataset->RejectUnknownKeys();
  }
  fields.RejectUnknownKeys();
  config.ValidateOrThrow();
  return config;
}

// The documented example: a user's capture.json.
constexpr const char* kExampleCaptureJson = R"({
  "fps": 5,
  "max_frames": 300,
  "marker_length_m": 0.035,
  "object_ids": [1, 5],
  "dataset": {"split": "test", "scene_id": 12}
})";

// ---------------------------------------------------------------------------------------------

TEST(ReadJsonFile, ParsesAValidFile) {
  testing::TempDir dir;
  WriteFileAtomically(dir / "a.json", R"({"x": [1, 2.5, "s"], "y": {"z": true}})");
  const json document = ReadJsonFile(dir / "a.json");
  EXPECT_EQ(document["x"][1].get<double>(), 2.5);
  EXPECT_EQ(document["y"]["z"].get<bool>(), true);
}

TEST(ReadJsonFile, ParseErrorNamesFileLineAndColumn) {
  testing::TempDir dir;
  const auto path = dir / "a.json";
  // The stray comma on line 3 sits in column 8.
  WriteFileAtomically(path, "{\n  \"a\": 1,\n  \"b\": ,\n  \"c\": 2\n}\n");
  const std::string message = MessageOf<std::invalid_argument>([&] { ReadJsonFile(path); });
  EXPECT_THAT(message, HasSubstr("config " + core::Quote(path.string()) +
                                 ": parse error at line 3, column 8: "));
  // nlohmann's own prefix is stripped; its reason is kept.
  EXPECT_THAT(message, Not(HasSubstr("json.exception")));
  EXPECT_THAT(message, HasSubstr("syntax error"));
}

TEST(ReadJsonFile, ParseErrorAtEndOfTruncatedFile) {
  testing::TempDir dir;
  const auto path = dir / "cut.json";
  WriteFileAtomically(path, "{\"a\": [1, 2,\n");
  const std::string message =
      MessageOf<std::invalid_argument>([&] { ReadJsonFile(path, "BOP file"); });
  EXPECT_THAT(message,
              HasSubstr("BOP file " + core::Quote(path.string()) + ": parse error at line "));
}

TEST(ReadJsonFile, EmptyFileIsAParseError) {
  testing::TempDir dir;
  WriteFileAtomically(dir / "empty.json", "");
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { ReadJsonFile(dir / "empty.json"); }),
              HasSubstr("parse error at line 1, column 1"));
}

TEST(ReadJsonFile, MissingFileIsARuntimeErrorNamingThePath) {
  testing::TempDir dir;
  EXPECT_THAT(MessageOf<std::runtime_error>([&] { ReadJsonFile(dir / "nope.json"); }),
              HasSubstr("nope.json"));
}

TEST(ParseJsonText, LineAndColumnCountFromOne) {
  EXPECT_THAT(MessageOf<std::invalid_argument>([] { ParseJsonText("[1, x]", "inline"); }),
              HasSubstr("config \"inline\": parse error at line 1, column 5:"));
  EXPECT_THAT(MessageOf<std::invalid_argument>([] { ParseJsonText("[1,\n\n  x]", "inline"); }),
              HasSubstr("parse error at line 3, column 3:"));
}

TEST(WriteJsonFile, RoundTripsDoublesExactly) {
  // Shortest round-trip formatting must give back the very same double, over many magnitudes.
  core::Rng rng(20240611);
  json values = json::array();
  std::vector<double> expected;
  for (int i = 0; i < 2000; ++i) {
    const double value = rng.Normal() * std::pow(10.0, rng.UniformInt(-12, 12));
    values.push_back(value);
    expected.push_back(value);
  }
  for (double edge : {0.0, -0.0, 1.0 / 3.0, 0.1, std::numeric_limits<double>::min(),
                      std::numeric_limits<double>::max(), std::numeric_limits<double>::denorm_min(),
                      std::nextafter(1.0, 2.0)}) {
    values.push_back(edge);
    expected.push_back(edge);
  }
  testing::TempDir dir;
  WriteJsonFile(dir / "numbers.json", json{{"v", values}});
  const json back = ReadJsonFile(dir / "numbers.json");
  ASSERT_EQ(back["v"].size(), expected.size());
  for (size_t i = 0; i < expected.size(); ++i) {
    const double read = back["v"][i].get<double>();
    EXPECT_EQ(std::memcmp(&read, &expected[i], sizeof(double)), 0)
        << "value " << i << ": wrote " << expected[i] << ", read " << read;
  }
}

TEST(WriteJsonFile, WritesIndentedTextWithFinalNewlineAndNoTemporaryFiles) {
  testing::TempDir dir;
  WriteJsonFile(dir / "sub" / "a.json", json{{"k", 1}}, 4);
  EXPECT_EQ(ReadFileToString(dir / "sub" / "a.json"), "{\n    \"k\": 1\n}\n");
  WriteJsonFile(dir / "sub" / "b.json", json{{"k", 1}}, -1);
  EXPECT_EQ(ReadFileToString(dir / "sub" / "b.json"), "{\"k\":1}\n");
  int files = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(dir / "sub")) {
    ++files;
  }
  EXPECT_EQ(files, 2);
}

TEST(WriteJsonFile, RejectsNonFiniteNumbersAndKeepsTheOldFile) {
  testing::TempDir dir;
  const auto path = dir / "a.json";
  WriteJsonFile(path, json{{"ok", 1}});
  json bad = {{"a", {1.0, std::numeric_limits<double>::quiet_NaN()}}};
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { WriteJsonFile(path, bad); }),
              AllOf(HasSubstr(path.string()), HasSubstr("\"/a/1\"")));
  bad = {{"b", {{"c", std::numeric_limits<double>::infinity()}}}};
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { WriteJsonFile(path, bad); }),
              HasSubstr("\"/b/c\""));
  EXPECT_EQ(ReadJsonFile(path), json({{"ok", 1}}));
}

TEST(JsonFields, RejectsANonObject) {
  const json array = json::array({1});
  EXPECT_EQ(MessageOf<std::invalid_argument>([&] { JsonFields(array, "a.json"); }),
            "a.json: expected a JSON object, got [1]");
  const json document = {{"dataset", 3}};
  const JsonFields fields(document, "a.json");
  EXPECT_EQ(MessageOf<std::invalid_argument>([&] { fields.RequiredObject("dataset"); }),
            "a.json: field \"dataset\": expected an object, got 3");
}

TEST(JsonFields, RequiredFieldsAndTheirMessages) {
  const json document = ParseJsonText(
      R"({"dataset": {"scene_id": "abc", "split": "train", "fps": 2.5}, "n": 7})", "a.json");
  const JsonFields fields(document, "a.json");
  EXPECT_EQ(fields.Required<int>("n"), 7);
  const JsonFields dataset = fields.RequiredObject("dataset");
  EXPECT_EQ(dataset.Required<std::string>("split"), "train");
  EXPECT_EQ(dataset.Required<double>("fps"), 2.5);
  EXPECT_EQ(MessageOf<std::invalid_argument>([&] { dataset.Required<int>("scene_id"); }),
            "a.json: field \"dataset.scene_id\": expected an integer, got \"abc\"");
  EXPECT_EQ(MessageOf<std::invalid_argument>([&] { dataset.Required<int>("frames"); }),
            "a.json: missing required field \"dataset.frames\"");
  EXPECT_EQ(MessageOf<std::invalid_argument>([&] { fields.RequiredObject("camera"); }),
            "a.json: missing required field \"camera\"");
}

TEST(JsonFields, OptionalFieldsKeepDefaultsButStillCheckTypes) {
  const json document = {{"a", 2}, {"s", "x"}, {"null", nullptr}};
  const JsonFields fields(document, "a.json");
  EXPECT_EQ(fields.Optional<int>("a"), std::optional<int>(2));
  EXPECT_EQ(fields.Optional<int>("absent"), std::nullopt);
  EXPECT_EQ(fields.ValueOr<int>("absent", 9), 9);
  EXPECT_EQ(fields.ValueOr<int>("a", 9), 2);
  double value = 4.5;
  EXPECT_FALSE(fields.ReadIfPresent("absent", &value));
  EXPECT_EQ(value, 4.5);
  EXPECT_TRUE(fields.ReadIfPresent("a", &value));
  EXPECT_EQ(value, 2.0);
  EXPECT_EQ(MessageOf<std::invalid_argument>([&] { fields.Optional<double>("s"); }),
            "a.json: field \"s\": expected a number, got \"x\"");
  // null is a value of the wrong type, not a way to say "absent".
  EXPECT_EQ(MessageOf<std::invalid_argument>([&] { fields.Optional<int>("null"); }),
            "a.json: field \"null\": expected an integer, got null");
}

TEST(JsonFields, IntegerConversionIsExactAndRangeChecked) {
  const json document = ParseJsonText(
      R"({"int": 5, "float_int": 5.0, "fraction": 5.5, "big": 30000000000, "neg": -3,
          "huge": 1e30, "text": "5", "flag": true})",
      "n.json");
  const JsonFields fields(document, "n.json");
  EXPECT_EQ(fields.Required<int>("int"), 5);
  // Some writers emit integers as 5.0; the value is still an exact integer.
  EXPECT_EQ(fields.Required<int>("float_int"), 5);
  EXPECT_EQ(fields.Required<int>("neg"), -3);
  EXPECT_EQ(fields.Required<int64_t>("big"), 30000000000LL);
  EXPECT_EQ(MessageOf<std::invalid_argument>([&] { fields.Required<int>("fraction"); }),
            "n.json: field \"fraction\": expected an integer, got 5.5");
  EXPECT_EQ(MessageOf<std::invalid_argument>([&] { fields.Required<int>("big"); }),
            "n.json: field \"big\": expected an integer, got 30000000000");
  EXPECT_THROW(fields.Required<int64_t>("huge"), std::invalid_argument);
  EXPECT_THROW(fields.Required<int>("text"), std::invalid_argument);
  EXPECT_THROW(fields.Required<int>("flag"), std::invalid_argument);
}

TEST(JsonFields, OtherScalarTypesAreStrict) {
  const json document = ParseJsonText(R"({"one": 1, "yes": true, "word": "w"})", "t.json");
  const JsonFields fields(document, "t.json");
  EXPECT_EQ(fields.Required<double>("one"), 1.0);
  EXPECT_EQ(fields.Required<bool>("yes"), true);
  EXPECT_EQ(MessageOf<std::invalid_argument>([&] { fields.Required<bool>("one"); }),
            "t.json: field \"one\": expected a boolean (true or false), got 1");
  EXPECT_EQ(MessageOf<std::invalid_argument>([&] { fields.Required<std::string>("one"); }),
            "t.json: field \"one\": expected a string, got 1");
  EXPECT_EQ(MessageOf<std::invalid_argument>([&] { fields.Required<double>("word"); }),
            "t.json: field \"word\": expected a number, got \"w\"");
}

TEST(JsonFields, NonFiniteNumbersAreRejected) {
  // From text, an out-of-range literal is a parse failure naming the source.
  EXPECT_THAT(MessageOf<std::invalid_argument>([] { ParseJsonText(R"({"x": 1e999})", "t.json"); }),
              HasSubstr("config \"t.json\": cannot parse: "));
  // Built in code, a JSON value can hold infinity; no graspose field accepts it.
  const json document = {{"inf", std::numeric_limits<double>::infinity()}};
  const JsonFields fields(document, "t.json");
  EXPECT_THAT(MessageOf<std::invalid_argument>([&] { fields.Required<double>("inf"); }),
              HasSubstr("field \"inf\": expected a finite number"));
}

TEST(JsonFields, ArraysNameTheBadElement) {
  const json document = ParseJsonText(
      R"({"K": [1, 2, 3, 4, 5, 6, 7, 8, 9], "short": [1, 2], "mixed": [1, 2, "x"],
          "nested": [[1, 2], [3, "y"]], "names": ["a", "b"]})",
      "arr.json");
  const JsonFields fields(document, "arr.json");
  const auto K = fields.Required<std::array<double, 9>>("K");
  EXPECT_EQ(K[8], 9.0);
  EXPECT_THAT(fields.Required<std::vector<std::string>>("names"), ElementsAre("a", "b"));
  EXPECT_EQ(
      MessageOf<std::invalid_argument>([&] { fields.Required<std::array<double, 9>>("short"); }),
      "arr.json: field \"short\": expected an array of 9 numbers, got [1,2]");
  EXPECT_EQ(
      MessageOf<std::invalid_argument>([&] { fields.Required<std::vector<double>>("mixed"); }),
      "arr.json: field \"mixed[2]\": expected a number, got \"x\"");
  EXPECT_EQ(MessageOf<std::invalid_argument>(
                [&] { fields.Required<std::vector<std::vector<int>>>("nested"); }),
            "arr.json: field \"nested[1][1]\": expected an integer, got \"y\"");
  EXPECT_EQ(MessageOf<std::invalid_argument>([&] { fields.Required<std::vector<int>>("names"); }),
            "arr.json: field \"names[0]\": expected an integer, got \"a\"");
  EXPECT_THAT(fields.Required<std::vector<int>>("K"), ElementsAre(1, 2, 3, 4, 5, 6, 7, 8, 9));
}

TEST(JsonFields, ObjectArraysNameTheElement) {
  const json document = ParseJsonText(
      R"({"symmetries": [{"axis": [0, 0, 1]}, {"axis": "z"}], "bad": [1]})", "m.json");
  const JsonFields fields(document, "m.json");
  const std::vector<JsonFields> symmetries = fields.RequiredObjectArray("symmetries");
  ASSERT_EQ(symmetries.size(), 2u);
  EXPECT_EQ((symmetries[0].Required<std::array<double, 3>>("axis")[2]), 1.0);
  EXPECT_EQ(MessageOf<std::invalid_argument>(
                [&] { symmetries[1].Required<std::array<double, 3>>("axis"); }),
            "m.json: field \"symmetries[1].axis\": expected an array of 3 numbers, got \"z\"");
  EXPECT_EQ(MessageOf<std::invalid_argument>([&] { fields.RequiredObjectArray("bad"); }),
            "m.json: field \"bad[0]\": expected an object, got 1");
  EXPECT_TRUE(fields.OptionalObjectArray("absent").empty());
}

TEST(JsonFields, RejectUnknownKeysNamesTheKeyAndListsTheAcceptedOnes) {
  const json document = {{"scene_id", 1}, {"split", "train"}, {"scen_id", 2}};
  const JsonFields fields(document, "a.json", "dataset");
  fields.Required<int>("scene_id");
  fields.Optional<std::string>("split");
  fields.Optional<int>("max_images");  // absent, but an accepted key
  EXPECT_THAT(fields.UnknownKeys(), ElementsAre("scen_id"));
  EXPECT_EQ(MessageOf<std::invalid_argument>([&] { fields.RejectUnknownKeys(); }),
            "a.json: unknown field \"dataset.scen_id\" (accepted fields: \"max_images\", "
            "\"scene_id\", \"split\")");
  fields.AcceptKey("scen_id");
  EXPECT_NO_THROW(fields.RejectUnknownKeys());
}

TEST(JsonFields, HasDoesNotCountAsAccepting) {
  const json document = {{"x", 1}};
  const JsonFields fields(document, "a.json");
  EXPECT_TRUE(fields.Has("x"));
  EXPECT_FALSE(fields.Has("y"));
  EXPECT_EQ(MessageOf<std::invalid_argument>([&] { fields.RejectUnknownKeys(); }),
            "a.json: unknown field \"x\" (accepted fields: none)");
}

TEST(JsonFields, ThrowFieldErrorNamesTheField) {
  const json document = {{"fps", -3}};
  const JsonFields fields(document, "cfg.json", "capture");
  EXPECT_EQ(fields.Describe("fps"), "cfg.json: field \"capture.fps\"");
  EXPECT_EQ(MessageOf<std::invalid_argument>([&] { fields.ThrowFieldError("fps", "must be > 0"); }),
            "cfg.json: field \"capture.fps\": must be > 0");
}

TEST(JsonValueForMessage, ShortensLongValues) {
  const std::string text = JsonValueForMessage(json(std::vector<int>(100, 7)));
  EXPECT_LE(text.size(), 70u);
  EXPECT_THAT(text, ::testing::EndsWith("..."));
  EXPECT_EQ(JsonValueForMessage(json("abc")), "\"abc\"");
}

TEST(ExampleCaptureConfig, DocumentedExampleLoads) {
  const ExampleCaptureConfig config = ExampleCaptureConfigFromJson(
      ParseJsonText(kExampleCaptureJson, "capture.json"), "capture.json");
  EXPECT_EQ(config.fps, 5.0);
  EXPECT_EQ(config.max_frames, std::optional<int>(300));
  EXPECT_EQ(config.marker_length_m, 0.035);
  EXPECT_EQ(config.refine_corners, true);  // absent: default
  EXPECT_THAT(config.object_ids, ElementsAre(1, 5));
  EXPECT_EQ(config.dataset.split, "test");
  EXPECT_EQ(config.dataset.scene_id, 12);
}

TEST(ExampleCaptureConfig, EmptyObjectGivesTheDefaults) {
  const ExampleCaptureConfig config = ExampleCaptureConfigFromJson(json::object(), "empty");
  const ExampleCaptureConfig defaults;
  EXPECT_EQ(ToJson(config), ToJson(defaults));
}

TEST(ExampleCaptureConfig, RoundTripsThroughAFile) {
  ExampleCaptureConfig config;
  config.fps = 1.0 / 3.0;
  config.max_frames = 17;
  config.marker_length_m = 0.0123456789012345;
  config.refine_corners = false;
  config.object_ids = {3, 1, 4};
  config.dataset = {"val", 999999};
  testing::TempDir dir;
  WriteJsonFile(dir / "resolved.json", ToJson(config));
  const ExampleCaptureConfig back =
      ExampleCaptureConfigFromJson(ReadJsonFile(dir / "resolved.json"), "resolved.json");
  EXPECT_EQ(back.fps, config.fps);
  EXPECT_EQ(back.max_frames, config.max_frames);
  EXPECT_EQ(back.marker_length_m, config.marker_length_m);
  EXPECT_EQ(back.refine_corners, config.refine_corners);
  EXPECT_EQ(back.object_ids, config.object_ids);
  EXPECT_EQ(back.dataset.split, config.dataset.split);
  EXPECT_EQ(back.dataset.scene_id, config.dataset.scene_id);
}

TEST(ExampleCaptureConfig, UnknownKeysAreRejectedAtEveryLevel) {
  EXPECT_EQ(MessageOf<std::invalid_argument>([] {
              ExampleCaptureConfigFromJson(json{{"fsp", 3}}, "capture.json");
            }),
            "capture.json: unknown field \"fsp\" (accepted fields: \"dataset\", \"fps\", "
            "\"marker_length_m\", \"max_frames\", \"object_ids\", \"refine_corners\")");
  EXPECT_EQ(MessageOf<std::invalid_argument>([] {
              ExampleCaptureConfigFromJson(json{{"dataset", {{"scene", 3}}}}, "capture.json");
            }),
            "capture.json: unknown field \"dataset.scene\" (accepted fields: \"scene_id\", "
            "\"split\")");
}

TEST(ExampleCaptureConfig, WrongTypesAndInvalidValuesAreRejected) {
  EXPECT_EQ(MessageOf<std::invalid_argument>([] {
              ExampleCaptureConfigFromJson(json{{"dataset", {{"scene_id", "abc"}}}}, "a.json");
            }),
            "a.json: field \"dataset.scene_id\": expected an integer, got \"abc\"");
  EXPECT_EQ(MessageOf<std::invalid_argument>([] {
              ExampleCaptureConfigFromJson(json{{"fps", -3}}, "a.json");
            }),
            "fps (-3) must be a finite, positive value");
  EXPECT_THAT(MessageOf<std::invalid_argument>([] {
                ExampleCaptureConfigFromJson(json{{"object_ids", {1, 2.5}}}, "a.json");
              }),
              HasSubstr("field \"object_ids[1]\": expected an integer, got 2.5"));
}

}  // namespace
}  // namespace graspose::io
