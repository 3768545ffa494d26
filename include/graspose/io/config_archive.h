// Configs name each field once: one visitor per config, in the style of Drake's
// Serialize(Archive*), drives both its JSON writer and its reader.
//
//   // In the config's header, in its namespace (found by argument-dependent lookup):
//   template <typename Archive>
//   void Serialize(Archive& archive, SimCaptureConfig& config);
//   // In its .cpp: the definition, instantiated for the two archives (so that configs nesting
//   // it in other files link), then ToJson and FromJson in one line each.
//   template <typename Archive>
//   void Serialize(Archive& a, SimCaptureConfig& c) {
//     a.Field("frames", c.frames);                                  // int, double, bool,
//     a.Enum("mode", c.mode, kSimCaptureModeNames, "sim-capture mode");  // string, arrays...
//     a.Object("schedule", c.schedule);            // a nested config with its own Serialize
//   }
//   GRASPOSE_INSTANTIATE_SERIALIZE(SimCaptureConfig)
//   nlohmann::json ToJson(const SimCaptureConfig& c) { return io::WriteConfig(c); }
//   SimCaptureConfig SimCaptureConfigFromJson(const nlohmann::json& j, const std::string& s) {
//     return io::ReadConfig<SimCaptureConfig>(j, s);
//   }
//
// The writer writes every field. The reader reads a partial object over a base config (the
// in-class defaults, or a preset): an absent key keeps the base's value, a nested object is
// read over the base's nested config, and an unknown key is an error that names it and lists
// the accepted ones. Messages come from JsonFields (json_config.h) and name the file and the
// dotted field: `train.json: field "schedule.kind": learning-rate schedule "cos" is not
// known; expected "constant", "step" or "cosine"`. ReadConfig then runs ValidateOrThrow().
//
// The archives' methods return whether the field was present (always true when writing), so a
// reader with rules between fields (a preset's schedule following "steps") can read the
// fields with ReadConfigFields() and apply its rules before validating.
#pragma once

#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "graspose/core/enum_names.h"
#include "graspose/io/json_config.h"

namespace graspose::io {

namespace internal {

/// Whether a config has ValidateOrThrow().
template <typename T, typename = void>
struct HasValidate : std::false_type {};
template <typename T>
struct HasValidate<T, std::void_t<decltype(std::declval<const T&>().ValidateOrThrow())>>
    : std::true_type {};

}  // namespace internal

/// Writes a config's fields into a JSON object.
class JsonWriteArchive {
 public:
  template <typename T>
  bool Field(const char* name, const T& value) {
    json_[name] = value;
    return true;
  }
  template <typename E, std::size_t N>
  bool Enum(const char* name, const E& value, const core::EnumName<E> (&table)[N],
            const char* /*what*/) {
    json_[name] = core::EnumNameOf(table, value, name);
    return true;
  }
  template <typename Config>
  bool Object(const char* name, const Config& value);
  /// An array of nested configs.
  template <typename Config>
  bool ObjectArray(const char* name, const std::vector<Config>& values);

  /// The object written so far.
  nlohmann::json& json() { return json_; }

 private:
  nlohmann::json json_ = nlohmann::json::object();
};

/// Reads a config's fields from a JSON object over the config's current values.
class JsonReadArchive {
 public:
  /// Reads from `fields` (which must outlive the archive).
  explicit JsonReadArchive(const JsonFields& fields) : fields_(fields) {}

  template <typename T>
  bool Field(const char* name, T& value) {
    return fields_.ReadIfPresent(name, &value);
  }
  template <typename E, std::size_t N>
  bool Enum(const char* name, E& value, const core::EnumName<E> (&table)[N], const char* what) {
    if (!fields_.Has(name)) {
      fields_.AcceptKey(name);
      return false;
    }
    ReadParsedIfPresent(
        fields_, name,
        [&](const std::string& text) { return core::ParseEnumName(table, text, what); }, &value);
    return true;
  }
  template <typename Config>
  bool Object(const char* name, Config& value) {
    const std::optional<JsonFields> child = fields_.OptionalObject(name);
    if (!child.has_value()) return false;
    JsonReadArchive archive(*child);
    Serialize(archive, value);
    child->RejectUnknownKeys();
    // A nested config is checked where it is read, so that the message names its field.
    if constexpr (internal::HasValidate<Config>::value) {
      ValidateConfigFrom(value, fields_.Describe(name));
    }
    return true;
  }
  /// An array of nested configs, each read over a default-constructed one; replaces `values`.
  template <typename Config>
  bool ObjectArray(const char* name, std::vector<Config>& values) {
    if (!fields_.Has(name)) {
      fields_.AcceptKey(name);
      return false;
    }
    std::vector<Config> read;
    for (const JsonFields& element : fields_.RequiredObjectArray(name)) {
      Config value;
      JsonReadArchive archive(element);
      Serialize(archive, value);
      element.RejectUnknownKeys();
      if constexpr (internal::HasValidate<Config>::value) {
        ValidateConfigFrom(value, element.source() + ": field \"" + element.prefix() + "\"");
      }
      read.push_back(std::move(value));
    }
    values = std::move(read);
    return true;
  }

  /// The fields being read (for rules between fields).
  const JsonFields& fields() const { return fields_; }

 private:
  const JsonFields& fields_;
};

/// Every field of `config`, as its Serialize() names them.
template <typename Config>
nlohmann::json WriteConfig(const Config& config) {
  JsonWriteArchive archive;
  // The writer only reads the fields; Serialize takes them non-const for the reader's sake.
  Serialize(archive, const_cast<Config&>(config));
  return std::move(archive.json());
}

/// The fields of `json` read over `base`, unknown keys rejected; not validated. Throws
/// std::invalid_argument naming `source` and the dotted field.
template <typename Config>
Config ReadConfigFields(const nlohmann::json& json, const std::string& source, Config base = {}) {
  const JsonFields fields(json, source);
  JsonReadArchive archive(fields);
  Serialize(archive, base);
  fields.RejectUnknownKeys();
  return base;
}

/// ReadConfigFields(), then config.ValidateOrThrow() with its message prefixed by `source`.
template <typename Config>
Config ReadConfig(const nlohmann::json& json, const std::string& source, Config base = {}) {
  Config config = ReadConfigFields(json, source, std::move(base));
  ValidateConfigFrom(config, source);
  return config;
}

template <typename Config>
bool JsonWriteArchive::Object(const char* name, const Config& value) {
  json_[name] = WriteConfig(value);
  return true;
}

template <typename Config>
bool JsonWriteArchive::ObjectArray(const char* name, const std::vector<Config>& values) {
  nlohmann::json array = nlohmann::json::array();
  for (const Config& value : values) array.push_back(WriteConfig(value));
  json_[name] = std::move(array);
  return true;
}

}  // namespace graspose::io

/// Instantiates Serialize(Archive&, Type&) for both archives; in the .cpp that defines it.
#define GRASPOSE_INSTANTIATE_SERIALIZE(Type)                         \
  template void Serialize(::graspose::io::JsonWriteArchive&, Type&); \
  template void Serialize(::graspose::io::JsonReadArchive&, Type&)
