#include "support/common/temp_dir.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <random>

namespace graspose::testing {

TempDir::TempDir() {
  static std::atomic<int> counter{0};
  std::random_device device;
  const auto name = "graspose_test_" + std::to_string(getpid()) + "_" + std::to_string(counter++) +
                    "_" + std::to_string(device() % 100000);
  path_ = std::filesystem::temp_directory_path() / name;
  std::filesystem::create_directories(path_);
}

TempDir::~TempDir() {
  std::error_code error;
  std::filesystem::remove_all(path_, error);
}

std::vector<std::string> FileNames(const std::filesystem::path& dir) {
  std::vector<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    names.push_back(entry.path().filename());
  }
  std::sort(names.begin(), names.end());
  return names;
}

std::filesystem::path TestDataDir() {
  const std::filesystem::path dir = GRASPOSE_TEST_DATA_DIR;
  if (!std::filesystem::is_directory(dir)) {
    ADD_FAILURE() << "test data folder " << dir
                  << " is missing: it is tests/data/ in the repository";
  }
  return dir;
}

}  // namespace graspose::testing
