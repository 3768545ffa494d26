#include "graspose/core/progress.h"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <iostream>
#include <sstream>

namespace graspose::core {

ProgressBar::ProgressBar(std::string label, int64_t total, ProgressOptions options)
    : label_(std::move(label)),
      total_(total < 0 ? 0 : total),
      options_(std::move(options)),
      stream_(options_.stream != nullptr ? options_.stream : &std::cerr),
      terminal_(options_.terminal < 0 ? isatty(fileno(stderr)) != 0 : options_.terminal == 1) {
  start_s_ = Now();
  last_report_s_ = start_s_;
}

ProgressBar::~ProgressBar() { Finish(); }

double ProgressBar::Now() const {
  if (options_.now_s) return options_.now_s();
  using Clock = std::chrono::steady_clock;
  return std::chrono::duration<double>(Clock::now().time_since_epoch()).count();
}

void ProgressBar::Advance(int64_t count) {
  done_ += count;
  MaybeReport(false);
}

void ProgressBar::Set(int64_t done) {
  // A jump at the start (resuming) should not count towards the rate.
  if (done_ == 0 && start_done_ == 0 && Now() == start_s_) start_done_ = done;
  done_ = done;
  MaybeReport(false);
}

void ProgressBar::SetStatus(std::string status) { status_ = std::move(status); }

double ProgressBar::rate_per_s() const {
  const double elapsed = Now() - start_s_;
  return elapsed > 0 ? static_cast<double>(done_ - start_done_) / elapsed : 0.0;
}

std::string ProgressBar::Line() const {
  std::ostringstream out;
  out << label_ << " " << done_;
  if (total_ > 0) {
    out << "/" << total_ << " (" << std::fixed << std::setprecision(0)
        << 100.0 * static_cast<double>(done_) / static_cast<double>(total_) << "%)";
  }
  const double rate = rate_per_s();
  out << std::fixed << std::setprecision(rate < 10 ? 2 : 1) << ", " << rate << "/s";
  out << ", elapsed " << FormatDuration(Now() - start_s_);
  if (total_ > 0 && rate > 0 && done_ < total_) {
    out << ", ETA " << FormatDuration(static_cast<double>(total_ - done_) / rate);
  }
  if (!status_.empty()) out << ", " << status_;
  return out.str();
}

void ProgressBar::MaybeReport(bool force) {
  if (options_.quiet || finished_) return;
  const double now = Now();
  const double interval = terminal_ ? options_.redraw_interval_s : options_.line_interval_s;
  if (!force && now - last_report_s_ < interval) return;
  last_report_s_ = now;
  if (terminal_) {
    const int width = 28;
    std::string bar;
    if (total_ > 0) {
      const int filled = static_cast<int>(width * std::min<int64_t>(done_, total_) / total_);
      bar = "[" + std::string(filled, '#') + std::string(width - filled, '.') + "] ";
    }
    // \r returns to the line start; \033[K clears what a longer previous line left.
    *stream_ << "\r" << bar << Line() << "\033[K" << std::flush;
  } else {
    *stream_ << Line() << "\n" << std::flush;
  }
}

void ProgressBar::Finish() {
  if (finished_) return;
  MaybeReport(true);
  if (terminal_ && !options_.quiet) *stream_ << "\n" << std::flush;
  finished_ = true;
}

}  // namespace graspose::core
