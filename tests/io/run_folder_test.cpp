// Run folders (run_folder.h): a config is frozen, a rerun with the same config resumes, another
// config or a foreign folder is refused with the first differing field named.
#include "graspose/io/run_folder.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "graspose/io/json_config.h"
#include "support/common/error_messages.h"
#include "support/common/temp_dir.h"

namespace graspose::io {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using ::testing::HasSubstr;
using testing::MessageOf;
using testing::TempDir;

RunFolderOptions Options() {
  RunFolderOptions options;
  options.config_file = "run_config.json";
  options.what = "a test run";
  options.volatile_fields = {"threads"};
  return options;
}

json Config(int steps, int threads = 2) {
  return {{"steps", steps}, {"threads", threads}, {"schedule", {{"kind", "cosine"}, {"lr", 1e-3}}}};
}

TEST(FirstJsonDifference, NamesTheDottedPathAndBothValues) {
  EXPECT_FALSE(FirstJsonDifference(Config(3), Config(3)).has_value());
  json other = Config(3);
  other["schedule"]["lr"] = 2e-3;
  EXPECT_EQ(*FirstJsonDifference(Config(3), other), "schedule.lr: 0.001 then, now 0.002");
  other = Config(3);
  other["extra"] = {1, 2};
  EXPECT_EQ(*FirstJsonDifference(Config(3), other), "extra: absent then, set now");
  EXPECT_EQ(*FirstJsonDifference(json{{"a", {1, 2}}}, json{{"a", {1, 3}}}), "a[1]: 2 then, now 3");
  EXPECT_EQ(*FirstJsonDifference(json(1), json("1")), "(top level): 1 then, now \"1\"");
}

TEST(OpenRunFolder, FreezesTheConfigAndResumesWithTheSameOne) {
  TempDir dir;
  const fs::path run = dir / "runs" / "a";
  EXPECT_FALSE(OpenRunFolder(run, Config(3), Options()));
  EXPECT_EQ(ReadJsonFile(run / "run_config.json"), Config(3));
  EXPECT_TRUE(OpenRunFolder(run, Config(3), Options()));
  // A volatile field may change, and the file then holds the new value.
  EXPECT_TRUE(OpenRunFolder(run, Config(3, 8), Options()));
  EXPECT_EQ(ReadJsonFile(run / "run_config.json"), Config(3, 8));
}

TEST(OpenRunFolder, RefusesAnotherConfigNamingTheField) {
  TempDir dir;
  OpenRunFolder(dir / "a", Config(3), Options());
  EXPECT_THAT(
      MessageOf<std::invalid_argument>([&] { OpenRunFolder(dir / "a", Config(4), Options()); }),
      HasSubstr("holds a test run made with other settings (steps: 3 then, now 4); "
                "resume with the same settings"));
  EXPECT_EQ(ReadJsonFile(dir / "a" / "run_config.json"), Config(3)) << "nothing is overwritten";
}

TEST(OpenRunFolder, ComparesTheStoredConfigAsResolved) {
  TempDir dir;
  fs::create_directories(dir / "a");
  WriteJsonFile(dir / "a" / "run_config.json", json{{"steps", 3}});  // an older file
  RunFolderOptions options = Options();
  options.resolve = [](const json& stored, const std::string&) {
    json resolved = Config(stored.at("steps").get<int>());
    return resolved;
  };
  EXPECT_TRUE(OpenRunFolder(dir / "a", Config(3), options));
}

TEST(OpenRunFolder, UsesAForeignFolderOnlyWhenItMayAdoptIt) {
  TempDir dir;
  fs::create_directories(dir / "a");
  std::ofstream(dir / "a" / "notes.txt") << "mine";
  EXPECT_THAT(
      MessageOf<std::invalid_argument>([&] { OpenRunFolder(dir / "a", Config(3), Options()); }),
      HasSubstr("is not empty and holds no run_config.json: it is not a test run"));
  EXPECT_FALSE(fs::exists(dir / "a" / "run_config.json"));
  RunFolderOptions options = Options();
  options.may_adopt = [](const fs::path& folder) { return !fs::exists(folder / "scenes"); };
  EXPECT_FALSE(OpenRunFolder(dir / "a", Config(3), options));
}

}  // namespace
}  // namespace graspose::io
