// JSON files and field-by-field reading with error messages that name the file and the field.
//
// Configs are read and written through config_archive.h, which builds on JsonFields: one
// Serialize() per config names each field once. JsonFields reads any JSON object field by field:
//
//   JsonFields fields(json, "camera.json");
//   fields.ReadIfPresent("fps", &fps);                       // absent: keep the default
//   const std::string name = fields.Required<std::string>("name");   // absent: throws
//   fields.RejectUnknownKeys();                              // a typo is an error
//
// Messages look like
//   config "a.json": parse error at line 3, column 5: syntax error while parsing object ...
//   a.json: field "dataset.scene_id": expected an integer, got "abc"
//   a.json: missing required field "dataset.scene_id"
//   a.json: unknown field "dataset.scen_id" (accepted fields: "scene_id", "split")
// and are thrown as std::invalid_argument (bad content) or std::runtime_error (unreadable file).
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace graspose::io {

/// Reads and parses the JSON file at `path`. `kind` names the file in messages ("config",
/// "BOP file"). Throws std::runtime_error naming the path if it cannot be read, and
/// std::invalid_argument `<kind> "<path>": parse error at line L, column C: <reason>` if it is
/// not valid JSON.
nlohmann::json ReadJsonFile(const std::filesystem::path& path, std::string_view kind = "config");

/// Parses JSON text; `source` names its origin in the message, which has the same form as
/// ReadJsonFile's (`<kind> "<source>": parse error at line L, column C: ...`). Throws
/// std::invalid_argument.
nlohmann::json ParseJsonText(std::string_view text, const std::string& source,
                             std::string_view kind = "config");

/// Writes `json` to `path` atomically (see atomic_file.h) with `indent` spaces (>= 0; -1 for
/// one line) and a final newline. Numbers are written with the shortest text that reads back
/// to the same double. Throws std::invalid_argument naming the path and the JSON pointer of the
/// first non-finite number (JSON has no NaN or infinity), and std::runtime_error if the write
/// fails.
void WriteJsonFile(const std::filesystem::path& path, const nlohmann::json& json, int indent = 2);

/// Throws std::invalid_argument naming `source` and the JSON pointer of the first non-finite
/// number inside `json`.
void CheckJsonNumbersFinite(const nlohmann::json& json, const std::string& source);

/// A short, one-line rendering of a JSON value for messages: strings quoted, long values cut to
/// about 60 characters with "...".
std::string JsonValueForMessage(const nlohmann::json& value);

namespace internal {

/// The outcome of converting one JSON value: empty `expected` means success.
struct JsonConversionError {
  /// What was expected ("an integer", "an array of 9 numbers").
  std::string expected;
  /// Index path inside the value, e.g. "[3]" for the fourth element of an array.
  std::string where;
  /// The offending value (points into the converted document).
  const nlohmann::json* got = nullptr;
};

/// Converts JSON values to C++ types. Specialised for bool, int, int64_t, uint64_t, double,
/// std::string, nlohmann::json, std::vector<T> and std::array<T, N> of those.
template <typename T>
struct JsonConverter;

template <>
struct JsonConverter<bool> {
  static constexpr const char* kExpected = "a boolean (true or false)";
  static bool Convert(const nlohmann::json& value, bool* out, JsonConversionError* error);
};

template <>
struct JsonConverter<double> {
  static constexpr const char* kExpected = "a number";
  static bool Convert(const nlohmann::json& value, double* out, JsonConversionError* error);
};

template <>
struct JsonConverter<std::string> {
  static constexpr const char* kExpected = "a string";
  static bool Convert(const nlohmann::json& value, std::string* out, JsonConversionError* error);
};

template <>
struct JsonConverter<nlohmann::json> {
  static constexpr const char* kExpected = "a JSON value";
  static bool Convert(const nlohmann::json& value, nlohmann::json* out, JsonConversionError*) {
    *out = value;
    return true;
  }
};

/// Integers: JSON integers, and floats with an integral value (5.0, as some writers emit),
/// inside the range of T.
bool ConvertJsonInteger(const nlohmann::json& value, int64_t min, int64_t max, int64_t* out);

template <>
struct JsonConverter<int> {
  static constexpr const char* kExpected = "an integer";
  static bool Convert(const nlohmann::json& value, int* out, JsonConversionError* error) {
    int64_t wide = 0;
    if (!ConvertJsonInteger(value, std::numeric_limits<int>::min(), std::numeric_limits<int>::max(),
                            &wide)) {
      *error = {kExpected, "", &value};
      return false;
    }
    *out = static_cast<int>(wide);
    return true;
  }
};

template <>
struct JsonConverter<int64_t> {
  static constexpr const char* kExpected = "an integer";
  static bool Convert(const nlohmann::json& value, int64_t* out, JsonConversionError* error) {
    if (!ConvertJsonInteger(value, std::numeric_limits<int64_t>::min(),
                            std::numeric_limits<int64_t>::max(), out)) {
      *error = {kExpected, "", &value};
      return false;
    }
    return true;
  }
};

/// Seeds and counts stored as uint64_t: JSON integers in [0, 2^63 - 1].
template <>
struct JsonConverter<uint64_t> {
  static constexpr const char* kExpected = "an integer >= 0";
  static bool Convert(const nlohmann::json& value, uint64_t* out, JsonConversionError* error) {
    int64_t wide = 0;
    if (!ConvertJsonInteger(value, 0, std::numeric_limits<int64_t>::max(), &wide)) {
      *error = {kExpected, "", &value};
      return false;
    }
    *out = static_cast<uint64_t>(wide);
    return true;
  }
};

/// "an array of numbers" from "a number".
std::string ArrayOf(const std::string& element_expected, std::optional<size_t> count);

template <typename T>
struct JsonConverter<std::vector<T>> {
  static bool Convert(const nlohmann::json& value, std::vector<T>* out,
                      JsonConversionError* error) {
    const std::string expected = ArrayOf(JsonConverter<T>::kExpected, std::nullopt);
    if (!value.is_array()) {
      *error = {expected, "", &value};
      return false;
    }
    std::vector<T> result(value.size());
    for (size_t i = 0; i < value.size(); ++i) {
      if (!ConvertElement(value[i], i, &result[i], error)) return false;
    }
    *out = std::move(result);
    return true;
  }
  static bool ConvertElement(const nlohmann::json& element, size_t index, T* out,
                             JsonConversionError* error) {
    if (JsonConverter<T>::Convert(element, out, error)) return true;
    error->where = "[" + std::to_string(index) + "]" + error->where;
    return false;
  }
  static constexpr const char* kExpected = "an array";
};

template <typename T, size_t N>
struct JsonConverter<std::array<T, N>> {
  static bool Convert(const nlohmann::json& value, std::array<T, N>* out,
                      JsonConversionError* error) {
    if (!value.is_array() || value.size() != N) {
      *error = {ArrayOf(JsonConverter<T>::kExpected, N), "", &value};
      return false;
    }
    std::array<T, N> result{};
    for (size_t i = 0; i < N; ++i) {
      if (!JsonConverter<std::vector<T>>::ConvertElement(value[i], i, &result[i], error)) {
        return false;
      }
    }
    *out = result;
    return true;
  }
  static constexpr const char* kExpected = "an array";
};

}  // namespace internal

/// Reads one JSON object field by field, with the file and the field's full name in every
/// message. Keeps track of the keys it was asked about (present or not) so that
/// RejectUnknownKeys() can name a misspelt key and list the accepted ones.
///
/// Holds a pointer to `object`: the JSON value must outlive this reader and its children.
/// Not thread-safe (the set of asked-for keys is updated by const reads).
class JsonFields {
 public:
  /// Reads `object`, which must be a JSON object. `source` names the file (and, if useful, a
  /// position inside it: "scene_gt.json, image 3") at the start of every message; `prefix` is
  /// the dotted name of this object inside the document ("" for the top level, "dataset" for a
  /// nested one). Throws std::invalid_argument `<source>: expected a JSON object, got ...`
  /// (with `field "<prefix>"` when `prefix` is not empty) otherwise.
  JsonFields(const nlohmann::json& object, std::string source, std::string prefix = "");
  /// Deleted: the reader keeps a pointer, so a temporary JSON value would dangle.
  JsonFields(nlohmann::json&& object, std::string source, std::string prefix = "") = delete;

  /// True if `key` is present (does not count as asking for it).
  bool Has(const std::string& key) const;

  /// The value of `key` converted to T. Throws std::invalid_argument
  /// `<source>: missing required field "<name>"` if absent and
  /// `<source>: field "<name>": expected <what>, got <value>` if of the wrong type.
  template <typename T>
  T Required(const std::string& key) const {
    const nlohmann::json& value = RequiredValue(key);
    return ConvertOrThrow<T>(key, value);
  }

  /// The value of `key` converted to T, or nullopt if absent. Throws std::invalid_argument
  /// as Required() if present with the wrong type (null is a wrong type, not "absent").
  template <typename T>
  std::optional<T> Optional(const std::string& key) const {
    const nlohmann::json* value = Find(key);
    if (value == nullptr) return std::nullopt;
    return ConvertOrThrow<T>(key, *value);
  }

  /// The value of `key` converted to T, or `default_value` if absent; throws as Optional().
  template <typename T>
  T ValueOr(const std::string& key, const T& default_value) const {
    std::optional<T> value = Optional<T>(key);
    return value.has_value() ? *std::move(value) : default_value;
  }

  /// Overwrites `*field` with the value of `key` if present, so that an absent key keeps the
  /// config's in-class default. Returns whether the key was present; throws as Optional().
  template <typename T>
  bool ReadIfPresent(const std::string& key, T* field) const {
    std::optional<T> value = Optional<T>(key);
    if (!value.has_value()) return false;
    *field = *std::move(value);
    return true;
  }

  /// The raw JSON value of `key`. Throws std::invalid_argument if absent.
  const nlohmann::json& RequiredValue(const std::string& key) const;
  /// The raw JSON value of `key`, or nullptr if absent.
  const nlohmann::json* Find(const std::string& key) const;

  /// A reader for the nested object `key` (field names "<prefix>.<key>.<child>"). Throws
  /// std::invalid_argument if absent or not an object.
  JsonFields RequiredObject(const std::string& key) const;
  /// Same, or nullopt if absent.
  std::optional<JsonFields> OptionalObject(const std::string& key) const;
  /// Readers for each object in the array `key` (field names "<key>[i].<child>"). Throws
  /// std::invalid_argument if absent, not an array, or an element is not an object.
  std::vector<JsonFields> RequiredObjectArray(const std::string& key) const;
  /// Same, or an empty vector if absent.
  std::vector<JsonFields> OptionalObjectArray(const std::string& key) const;

  /// Declares `key` known without reading it (a field that is deliberately ignored).
  void AcceptKey(const std::string& key) const;
  /// Keys present in the object that were never asked for nor accepted, sorted.
  std::vector<std::string> UnknownKeys() const;
  /// Throws std::invalid_argument `<source>: unknown field "<name>" (accepted fields: "a",
  /// "b")` naming the first unknown key; call it after every field has been read.
  void RejectUnknownKeys() const;

  /// The full dotted name of `key` in this document ("dataset.scene_id").
  std::string FieldName(const std::string& key) const;
  /// `<source>: field "<name>"`, the start of a message about `key`.
  std::string Describe(const std::string& key) const;
  /// Throws std::invalid_argument `<source>: field "<name>": <message>` (for semantic checks
  /// while reading: "must be > 0, got -3").
  [[noreturn]] void ThrowFieldError(const std::string& key, const std::string& message) const;

  /// The file (and position) named in messages.
  const std::string& source() const { return source_; }
  /// The dotted name of this object in the document ("" at the top level).
  const std::string& prefix() const { return prefix_; }
  /// The object being read.
  const nlohmann::json& object() const { return *object_; }

 private:
  template <typename T>
  T ConvertOrThrow(const std::string& key, const nlohmann::json& value) const {
    T result{};
    internal::JsonConversionError error;
    if (!internal::JsonConverter<T>::Convert(value, &result, &error)) {
      ThrowConversionError(key, error);
    }
    return result;
  }
  [[noreturn]] void ThrowConversionError(const std::string& key,
                                         const internal::JsonConversionError& error) const;
  void MarkAsked(const std::string& key) const { asked_keys_.insert(key); }

  const nlohmann::json* object_;
  std::string source_;
  std::string prefix_;
  mutable std::set<std::string> asked_keys_;
};

/// Reads the optional string field `key` through `parse` (text -> T, throwing
/// std::invalid_argument for an unknown text) into `*value`; leaves `*value` as it is when the
/// key is absent. A text that `parse` rejects becomes a field error of `key` (see
/// JsonFields::ThrowFieldError()). For enum fields of XxxConfigFromJson readers.
template <typename T, typename Parse>
void ReadParsedIfPresent(const JsonFields& fields, const std::string& key, Parse parse, T* value) {
  if (auto text = fields.Optional<std::string>(key)) {
    try {
      *value = parse(*text);
    } catch (const std::invalid_argument& error) {
      fields.ThrowFieldError(key, error.what());
    }
  }
}

/// config.ValidateOrThrow(), its std::invalid_argument rethrown as `<source>: <message>`: the
/// last step of every XxxConfigFromJson reader.
template <typename Config>
void ValidateConfigFrom(const Config& config, const std::string& source) {
  try {
    config.ValidateOrThrow();
  } catch (const std::invalid_argument& error) {
    throw std::invalid_argument(source + ": " + error.what());
  }
}

}  // namespace graspose::io
