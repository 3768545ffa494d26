// A temporary folder for a test, removed with its contents when the object goes away.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace graspose::testing {

/// Creates a fresh, empty folder under the system temp dir; removes it on destruction.
class TempDir {
 public:
  TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  ~TempDir();
  /// The folder.
  const std::filesystem::path& path() const { return path_; }
  /// path() / name.
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

/// The names of the entries in `dir`, sorted (to check that a write left no temporary file).
std::vector<std::string> FileNames(const std::filesystem::path& dir);

/// The repository's real test data, `tests/data/` (see tests/data/README.md). Fails the current
/// test with a clear message when it is missing (never skips silently).
std::filesystem::path TestDataDir();

}  // namespace graspose::testing
