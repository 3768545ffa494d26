#include "graspose/io/atomic_file.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>

#include "support/common/temp_dir.h"

namespace graspose::io {
namespace {

namespace fs = std::filesystem;
using testing::FileNames;
using ::testing::HasSubstr;

TEST(AtomicFile, WritesAndCreatesParents) {
  testing::TempDir dir;
  const fs::path path = dir / "a/b/c.txt";
  WriteFileAtomically(path, "hello");
  EXPECT_EQ(ReadFileToString(path), "hello");
  EXPECT_EQ(FileNames(path.parent_path()), std::vector<std::string>{"c.txt"});
}

TEST(AtomicFile, ReplacesExistingFile) {
  testing::TempDir dir;
  const fs::path path = dir / "x.json";
  WriteFileAtomically(path, "old");
  WriteFileAtomically(path, std::vector<unsigned char>{'n', 'e', 'w'});
  EXPECT_EQ(ReadFileToString(path), "new");
}

TEST(AtomicFile, UncommittedStreamLeavesOldFileAndNoTemporary) {
  testing::TempDir dir;
  const fs::path path = dir / "scene_gt.json";
  WriteFileAtomically(path, "complete");
  {
    AtomicOutputFile file(path);
    file.stream() << "half-writ";
    // Destroyed without Commit(), as when an exception or Ctrl-C interrupts a write.
  }
  EXPECT_EQ(ReadFileToString(path), "complete");
  EXPECT_EQ(FileNames(dir.path()), std::vector<std::string>{"scene_gt.json"});
}

TEST(AtomicFile, CommittedStreamPublishes) {
  testing::TempDir dir;
  const fs::path path = dir / "out.txt";
  AtomicOutputFile file(path);
  file.stream() << "line " << 1 << "\n";
  EXPECT_FALSE(fs::exists(path));
  file.Commit();
  EXPECT_EQ(ReadFileToString(path), "line 1\n");
}

TEST(AtomicFile, UnwritableFolderNamesThePath) {
  testing::TempDir dir;
  WriteFileAtomically(dir / "file", "x");
  try {
    // A path below a regular file cannot be created.
    WriteFileAtomically(dir / "file/inside.txt", "y");
    FAIL();
  } catch (const std::runtime_error& error) {
    EXPECT_THAT(error.what(), HasSubstr("inside.txt"));
  }
}

TEST(AtomicFile, ReadMissingFileNamesIt) {
  try {
    ReadFileToString("/nonexistent/graspose.txt");
    FAIL();
  } catch (const std::runtime_error& error) {
    EXPECT_THAT(error.what(), HasSubstr("/nonexistent/graspose.txt"));
  }
}

}  // namespace
}  // namespace graspose::io
