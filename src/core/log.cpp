#include "graspose/core/log.h"

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <mutex>

#include "graspose/core/enum_names.h"
#include "graspose/core/error.h"

namespace graspose::core {
namespace {

constexpr EnumName<LogLevel> kLogLevelNames[] = {{LogLevel::kDebug, "debug"},
                                                 {LogLevel::kInfo, "info"},
                                                 {LogLevel::kWarning, "warning"},
                                                 {LogLevel::kError, "error"},
                                                 {LogLevel::kSilent, "silent"}};

LogLevel InitialLevel() {
  const char* text = std::getenv("GRASPOSE_LOG_LEVEL");
  if (text == nullptr || *text == '\0') return LogLevel::kInfo;
  try {
    return ParseLogLevel(text);
  } catch (const std::invalid_argument&) {
    std::fprintf(stderr, "[warning] ignoring GRASPOSE_LOG_LEVEL=%s (not a log level)\n", text);
    return LogLevel::kInfo;
  }
}

std::atomic<int>& LevelStorage() {
  static std::atomic<int> level{static_cast<int>(InitialLevel())};
  return level;
}

std::mutex& LogMutex() {
  static std::mutex mutex;
  return mutex;
}

}  // namespace

void SetLogLevel(LogLevel level) { LevelStorage().store(static_cast<int>(level)); }

LogLevel GetLogLevel() { return static_cast<LogLevel>(LevelStorage().load()); }

bool IsLogEnabled(LogLevel level) {
  return level != LogLevel::kSilent && static_cast<int>(level) >= LevelStorage().load();
}

LogLevel ParseLogLevel(const std::string& text) {
  return ParseEnumName(kLogLevelNames, text, "log level");
}

const char* LogLevelName(LogLevel level) { return EnumNameOf(kLogLevelNames, level, "LogLevel"); }

void WriteLog(LogLevel level, const std::string& message) {
  if (!IsLogEnabled(level)) return;
  const auto now = std::chrono::system_clock::now();
  const std::time_t seconds = std::chrono::system_clock::to_time_t(now);
  std::tm local{};
  localtime_r(&seconds, &local);
  char stamp[16];
  std::strftime(stamp, sizeof(stamp), "%H:%M:%S", &local);
  std::lock_guard<std::mutex> lock(LogMutex());
  std::fprintf(stderr, "%s [%s] %s\n", stamp, LogLevelName(level), message.c_str());
  std::fflush(stderr);
}

}  // namespace graspose::core
