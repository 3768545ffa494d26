// A progress report for long loops.
//
// On a terminal it redraws one live line (count, percent, rate, ETA and a status text such as
// the current loss) at most `redraw_interval_s` apart. When stderr is not a terminal (CI, logs,
// pipes) it prints a plain line every `line_interval_s` seconds and a final line, so logs stay
// short and readable.
#pragma once

#include <cstdint>
#include <functional>
#include <iosfwd>
#include <string>

#include "graspose/core/format.h"  // FormatDuration (the bar prints durations with it)

namespace graspose::core {

/// How a ProgressBar reports. Every field has a working default.
struct ProgressOptions {
  /// Where to write; nullptr means std::cerr.
  std::ostream* stream = nullptr;
  /// -1: detect with isatty(stderr); 0: plain lines; 1: live bar.
  int terminal = -1;
  /// Seconds between live redraws on a terminal (default 0.1 s).
  double redraw_interval_s = 0.1;
  /// Seconds between plain lines when not a terminal (default 5 s).
  double line_interval_s = 5.0;
  /// Print nothing at all (the CLI's --quiet).
  bool quiet = false;
  /// Clock in seconds; empty means std::chrono::steady_clock. Tests inject a fake clock.
  std::function<double()> now_s;
};

/// Reports progress of a loop of `total` items (0 when unknown).
class ProgressBar {
 public:
  /// `label` names the work ("capture"); `total` may be 0 when unknown.
  ProgressBar(std::string label, int64_t total, ProgressOptions options = {});
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;
  /// Calls Finish() if it was not called.
  ~ProgressBar();

  /// Adds `count` finished items and reports if it is time.
  void Advance(int64_t count = 1);
  /// Sets the finished count (for resumed jobs) and reports if it is time.
  void Set(int64_t done);
  /// Replaces the status text shown after the rate ("loss 0.031").
  void SetStatus(std::string status);
  /// Prints the final line. Idempotent.
  void Finish();

  /// Items finished so far.
  int64_t done() const { return done_; }
  /// Items per second since construction (0 before any time has passed).
  double rate_per_s() const;

 private:
  double Now() const;
  void MaybeReport(bool force);
  std::string Line() const;

  std::string label_;
  int64_t total_;
  ProgressOptions options_;
  std::ostream* stream_;
  bool terminal_;
  int64_t done_ = 0;
  int64_t start_done_ = 0;
  std::string status_;
  double start_s_;
  double last_report_s_;
  bool finished_ = false;
};

}  // namespace graspose::core
