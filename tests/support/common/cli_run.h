// Runs the graspose executable for the CLI tests (the target defines GRASPOSE_CLI_PATH).
#pragma once

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

#include "graspose/io/atomic_file.h"
#include "support/common/temp_dir.h"

namespace graspose::testing {

/// Exit code and output of one run.
struct RunResult {
  int exit_code = -1;
  std::string out;  ///< stdout
  std::string err;  ///< stderr
};

/// Runs the CLI with `arguments` (already shell-quoted), capturing stdout and stderr separately.
inline RunResult RunCli(const std::string& arguments) {
  TempDir dir;
  const std::string err_path = (dir / "stderr.txt").string();
  const std::string command = std::string(GRASPOSE_CLI_PATH) + " " + arguments + " 2>" + err_path;
  RunResult result;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return result;
  std::array<char, 4096> buffer;
  size_t count;
  while ((count = fread(buffer.data(), 1, buffer.size(), pipe)) > 0) {
    result.out.append(buffer.data(), count);
  }
  const int status = pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  result.err = io::ReadFileToString(err_path);
  return result;
}

}  // namespace graspose::testing
