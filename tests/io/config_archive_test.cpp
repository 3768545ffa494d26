// The config archives (config_archive.h) on a toy config: one Serialize names every field for
// the writer and the reader; nested objects read over their base; enums, arrays of objects,
// validation and unknown keys give messages with the dotted field.
#include "graspose/io/config_archive.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <vector>

#include "graspose/core/error.h"
#include "support/common/error_messages.h"

namespace graspose::toy {

enum class Shape { kRound, kSquare };
constexpr core::EnumName<Shape> kShapeNames[] = {{Shape::kRound, "round"},
                                                 {Shape::kSquare, "square"}};

struct Lens {
  double focal_mm = 8.0;
  void ValidateOrThrow() const {
    GRASPOSE_CHECK_ARG(focal_mm > 0, "Lens: focal_mm (" << focal_mm << ") must be > 0");
  }
};

struct Marker {
  int id = 0;
  std::vector<double> corner_m = {0, 0};
};

struct Rig {
  int cameras = 2;
  std::string name = "bench";
  Shape shape = Shape::kRound;
  Lens lens;
  std::vector<Marker> markers;
  void ValidateOrThrow() const {
    GRASPOSE_CHECK_ARG(cameras >= 1, "Rig: cameras (" << cameras << ") must be >= 1");
  }
};

template <typename Archive>
void Serialize(Archive& a, Lens& c) {
  a.Field("focal_mm", c.focal_mm);
}
template <typename Archive>
void Serialize(Archive& a, Marker& c) {
  a.Field("id", c.id);
  a.Field("corner_m", c.corner_m);
}
template <typename Archive>
void Serialize(Archive& a, Rig& c) {
  a.Field("cameras", c.cameras);
  a.Field("name", c.name);
  a.Enum("shape", c.shape, kShapeNames, "rig shape");
  a.Object("lens", c.lens);
  a.ObjectArray("markers", c.markers);
}

namespace {

using nlohmann::json;
using ::testing::HasSubstr;
using testing::MessageOf;

TEST(ConfigArchive, WritesEveryFieldOnce) {
  Rig rig;
  rig.markers = {Marker{3, {0.1, 0.2}}};
  EXPECT_EQ(io::WriteConfig(rig), json({{"cameras", 2},
                                        {"name", "bench"},
                                        {"shape", "round"},
                                        {"lens", {{"focal_mm", 8.0}}},
                                        {"markers", {{{"id", 3}, {"corner_m", {0.1, 0.2}}}}}}));
}

TEST(ConfigArchive, ReadsAPartialObjectOverTheBase) {
  Rig base;
  base.lens.focal_mm = 12.0;
  base.name = "preset";
  const json patch = {{"cameras", 3}, {"shape", "square"}, {"markers", {{{"id", 7}}}}};
  const Rig rig = io::ReadConfig<Rig>(patch, "rig.json", base);
  EXPECT_EQ(rig.cameras, 3);
  EXPECT_EQ(rig.name, "preset");
  EXPECT_EQ(rig.shape, Shape::kSquare);
  EXPECT_EQ(rig.lens.focal_mm, 12.0);
  ASSERT_EQ(rig.markers.size(), 1u);
  EXPECT_EQ(rig.markers[0].id, 7);
  EXPECT_EQ(rig.markers[0].corner_m, (std::vector<double>{0, 0}));
  // A nested object reads over the base's nested config too.
  const Rig nested = io::ReadConfig<Rig>(json{{"lens", json::object()}}, "rig.json", base);
  EXPECT_EQ(nested.lens.focal_mm, 12.0);
}

TEST(ConfigArchive, MessagesNameTheFileAndTheDottedField) {
  const auto message = [](const json& patch) {
    return MessageOf<std::invalid_argument>([&] { io::ReadConfig<Rig>(patch, "rig.json"); });
  };
  EXPECT_THAT(message({{"cameras", "two"}}),
              HasSubstr("rig.json: field \"cameras\": expected an integer, got \"two\""));
  EXPECT_THAT(message({{"shape", "oval"}}),
              HasSubstr("rig.json: field \"shape\": rig shape \"oval\" is not known; expected "
                        "\"round\" or \"square\""));
  EXPECT_THAT(message({{"lens", {{"focal", 8}}}}),
              HasSubstr("rig.json: unknown field \"lens.focal\" (accepted fields: \"focal_mm\")"));
  EXPECT_THAT(message({{"lens", {{"focal_mm", -1}}}}),
              HasSubstr("rig.json: field \"lens\": Lens: focal_mm (-1) must be > 0"));
  EXPECT_THAT(message({{"markers", {{{"id", 1}, {"size", 2}}}}}),
              HasSubstr("unknown field \"markers[0].size\""));
  EXPECT_THAT(message({{"cameras", 0}}), HasSubstr("rig.json: Rig: cameras (0) must be >= 1"));
  EXPECT_THAT(message({{"lens", 5}}), HasSubstr("field \"lens\""));
}

TEST(ConfigArchive, ReadConfigFieldsLeavesValidationToTheCaller) {
  const Rig rig = io::ReadConfigFields<Rig>(json{{"cameras", 0}}, "rig.json");
  EXPECT_EQ(rig.cameras, 0);
}

}  // namespace
}  // namespace graspose::toy
