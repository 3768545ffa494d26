#include "graspose/io/run_folder.h"

#include <set>

#include "graspose/core/error.h"
#include "graspose/io/json_config.h"

namespace graspose::io {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::optional<std::string> Difference(const json& a, const json& b, const std::string& path) {
  const auto describe = [&]() {
    return (path.empty() ? std::string("(top level)") : path) + ": " + JsonValueForMessage(a) +
           " then, now " + JsonValueForMessage(b);
  };
  if (a.is_object() && b.is_object()) {
    std::set<std::string> keys;
    for (const auto& item : a.items()) keys.insert(item.key());
    for (const auto& item : b.items()) keys.insert(item.key());
    for (const std::string& key : keys) {
      const std::string child = path.empty() ? key : path + "." + key;
      if (!a.contains(key) || !b.contains(key)) {
        return child + ": " + (a.contains(key) ? "set then, absent now" : "absent then, set now");
      }
      if (auto difference = Difference(a.at(key), b.at(key), child)) return difference;
    }
    return std::nullopt;
  }
  if (a.is_array() && b.is_array()) {
    if (a.size() != b.size()) return describe();
    for (size_t i = 0; i < a.size(); ++i) {
      if (auto difference = Difference(a[i], b[i], path + "[" + std::to_string(i) + "]")) {
        return difference;
      }
    }
    return std::nullopt;
  }
  if (a != b) return describe();
  return std::nullopt;
}

}  // namespace

std::optional<std::string> FirstJsonDifference(const json& then, const json& now) {
  return Difference(then, now, "");
}

json WithoutFields(json config, const std::vector<std::string>& volatile_fields) {
  if (!config.is_object()) return config;
  for (const std::string& key : volatile_fields) config.erase(key);
  return config;
}

bool OpenRunFolder(const fs::path& dir, const json& config, const RunFolderOptions& options) {
  GRASPOSE_CHECK_INTERNAL(!options.config_file.empty(), "OpenRunFolder: no config file name");
  const fs::path path = dir / options.config_file;
  bool resumed = false;
  if (fs::exists(path)) {
    const json stored = ReadJsonFile(path);
    const json then = options.resolve ? options.resolve(stored, path.string()) : stored;
    const std::optional<std::string> difference =
        FirstJsonDifference(WithoutFields(then, options.volatile_fields),
                            WithoutFields(config, options.volatile_fields));
    GRASPOSE_CHECK_ARG(!difference.has_value(),
                       "output folder " << core::Quote(dir.string()) << " holds " << options.what
                                        << " made with other settings (" << *difference
                                        << "); resume with the same settings or choose another "
                                           "output folder");
    resumed = true;
  } else if (fs::is_directory(dir) && !fs::is_empty(dir)) {
    GRASPOSE_CHECK_ARG(options.may_adopt && options.may_adopt(dir),
                       "output folder " << core::Quote(dir.string())
                                        << " is not empty and holds no " << options.config_file
                                        << ": it is not " << options.what
                                        << "; choose an empty or new folder");
  }
  fs::create_directories(dir);
  WriteJsonFile(path, config);
  return resumed;
}

}  // namespace graspose::io
