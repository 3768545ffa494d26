// Enum name tables (enum_names.h): naming, parsing with the expected names listed, and the
// values in table order.
#include "graspose/core/enum_names.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <vector>

namespace graspose::core {
namespace {

enum class Fruit { kApple, kPear, kPlum };
constexpr EnumName<Fruit> kFruitNames[] = {
    {Fruit::kApple, "apple"}, {Fruit::kPear, "pear"}, {Fruit::kPlum, "plum"}};

TEST(EnumNames, NameAndParseAreInverse) {
  for (Fruit fruit : EnumValues(kFruitNames)) {
    EXPECT_EQ(ParseEnumName(kFruitNames, EnumNameOf(kFruitNames, fruit, "Fruit"), "fruit"), fruit);
  }
  EXPECT_EQ(EnumValues(kFruitNames),
            (std::vector<Fruit>{Fruit::kApple, Fruit::kPear, Fruit::kPlum}));
}

TEST(EnumNames, AnUnknownNameListsTheKnownOnes) {
  try {
    ParseEnumName(kFruitNames, "Pear", "fruit");
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& error) {
    EXPECT_EQ(std::string(error.what()),
              "fruit \"Pear\" is not known; expected \"apple\", \"pear\" or \"plum\"");
  }
  EXPECT_EQ(ExpectedEnumNames(kFruitNames), "\"apple\", \"pear\" or \"plum\"");
}

TEST(EnumNames, AValueMissingFromTheTableIsAnInternalError) {
  EXPECT_THROW(EnumNameOf(kFruitNames, static_cast<Fruit>(7), "Fruit"), InternalError);
}

}  // namespace
}  // namespace graspose::core
