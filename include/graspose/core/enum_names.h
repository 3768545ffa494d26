// The one way graspose names its enums in configs, files and messages, and parses them back.
//
// Each enum has one table of (value, name) pairs, private to the file that owns the enum:
//
//   constexpr core::EnumName<BoardType> kBoardTypeNames[] = {
//       {BoardType::kGrid, "grid"}, {BoardType::kCharuco, "charuco"}};
//   std::string BoardTypeName(BoardType t) { return core::EnumNameOf(kBoardTypeNames, t,
//   "BoardType"); } BoardType ParseBoardType(const std::string& s) {
//     return core::ParseEnumName(kBoardTypeNames, s, "board type");
//   }
//
// and config archives (io/config_archive.h) read and write enum fields through the same table.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "graspose/core/error.h"

namespace graspose::core {

/// One enum value and the name it has in configs and files.
template <typename Enum>
struct EnumName {
  Enum value;
  const char* name;
};

/// The name of `value` in `table`. Throws core::InternalError, naming `type_name` (the C++ enum)
/// and the value, when the table lacks it.
template <typename Enum, std::size_t N>
const char* EnumNameOf(const EnumName<Enum> (&table)[N], Enum value, const char* type_name) {
  for (const EnumName<Enum>& entry : table) {
    if (entry.value == value) return entry.name;
  }
  GRASPOSE_CHECK_INTERNAL(false, "unknown " << type_name << " " << static_cast<int>(value));
  return "";
}

/// The names of `table`, quoted and joined as a message lists them: `"a", "b" or "c"`.
template <typename Enum, std::size_t N>
std::string ExpectedEnumNames(const EnumName<Enum> (&table)[N]) {
  std::string expected;
  for (std::size_t i = 0; i < N; ++i) {
    if (i > 0) expected += i + 1 == N ? " or " : ", ";
    expected += Quote(table[i].name);
  }
  return expected;
}

/// The value named `text` in `table`. Throws std::invalid_argument
/// `<what> "text" is not known; expected "a", "b" or "c"` for any other text.
template <typename Enum, std::size_t N>
Enum ParseEnumName(const EnumName<Enum> (&table)[N], const std::string& text, const char* what) {
  for (const EnumName<Enum>& entry : table) {
    if (text == entry.name) return entry.value;
  }
  GRASPOSE_THROW_ARG(what << " " << Quote(text) << " is not known; expected "
                          << ExpectedEnumNames(table));
}

/// Every value of `table`, in table order.
template <typename Enum, std::size_t N>
std::vector<Enum> EnumValues(const EnumName<Enum> (&table)[N]) {
  std::vector<Enum> values;
  values.reserve(N);
  for (const EnumName<Enum>& entry : table) values.push_back(entry.value);
  return values;
}

}  // namespace graspose::core
