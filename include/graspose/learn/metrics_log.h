// The training metrics log: one JSON object per line (JSONL), appended as training goes, and
// training-curve plots drawn from it.
//
// A line looks like
//   {"step":200,"epoch":1,"lr":0.00095,"time_s":41.5,"loss":0.31,"val_rotation_deg":12.5}
// with the reserved keys step, epoch, lr and time_s, and one key per value. A value that is
// NaN or infinite (a diverged loss) is written as null and read back as NaN. Each line is
// written with one write and flushed, so an interrupted run loses at most a torn last line,
// which reading and resuming drop with a warning.
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace graspose::learn {

/// One line of the metrics log.
struct MetricsEntry {
  /// Optimizer steps taken, >= 0; non-decreasing along a log.
  int64_t step = 0;
  /// Epoch of the step, >= 0.
  int64_t epoch = 0;
  /// Learning rate at the step (NaN if not recorded: written as null).
  double learning_rate = std::numeric_limits<double>::quiet_NaN();
  /// Training time in seconds since the run started, carried across resumes by the caller.
  double time_s = 0.0;
  /// Losses and metrics by name (not "step", "epoch", "lr", "time_s"), in their own units;
  /// a name should carry a non-SI unit ("val_rotation_deg").
  std::map<std::string, double> values;
};

/// The JSON object of one line (non-finite numbers as null).
nlohmann::json ToJson(const MetricsEntry& entry);
/// Reads one line's object; `source` names the file and line. Throws std::invalid_argument
/// naming the field for a missing step or a value that is not a number or null.
MetricsEntry MetricsEntryFromJson(const nlohmann::json& json, const std::string& source);

/// Reads a whole log. A last line without its newline that does not parse (a torn write) is
/// dropped with a warning; any other bad line throws std::invalid_argument naming the file and
/// line number. Throws std::runtime_error if the file cannot be read.
std::vector<MetricsEntry> ReadMetricsLog(const std::filesystem::path& path);

/// An append-only metrics log file.
class MetricsLog {
 public:
  /// Starts a new, empty log at `path` (an existing file is replaced; parents are created).
  /// Throws std::runtime_error naming the path if it cannot be written.
  static MetricsLog Create(const std::filesystem::path& path);
  /// Reopens the log of a run resumed from a checkpoint taken at `resume_step`: entries with
  /// step <= resume_step are kept, later ones (written after that checkpoint, and lost with
  /// the run) are removed by rewriting the file atomically, and new entries are appended. A
  /// missing file starts a new log. Throws as ReadMetricsLog() and std::invalid_argument if
  /// resume_step < 0.
  static MetricsLog Resume(const std::filesystem::path& path, int64_t resume_step);

  MetricsLog(MetricsLog&&) = default;
  MetricsLog& operator=(MetricsLog&&) = default;

  /// Appends one line and flushes it. Throws std::invalid_argument if a value uses a reserved
  /// name or is empty, or if entry.step is below the last entry's step or negative;
  /// std::runtime_error if the write fails.
  void Append(const MetricsEntry& entry);

  /// Every entry of the log, the kept ones of a resumed log included.
  const std::vector<MetricsEntry>& entries() const { return entries_; }
  /// The file.
  const std::filesystem::path& path() const { return path_; }

 private:
  MetricsLog(std::filesystem::path path, std::vector<MetricsEntry> entries);

  std::filesystem::path path_;
  std::vector<MetricsEntry> entries_;
  std::ofstream stream_;
};

/// How WriteTrainingCurvePng draws.
struct TrainingCurveOptions {
  /// Image size in pixels, each in [200, 8000]. Default 900 x 540.
  int width_px = 900;
  /// See width_px.
  int height_px = 540;
  /// Logarithmic y axis (values <= 0 are skipped). Default false.
  bool log_scale = false;
  /// Title drawn above the plot; "" for none.
  std::string title;
  /// Label of the x axis (the entries' `step`): "step", or what the plot puts there instead
  /// ("training frames" for a dataset-size study).
  std::string x_label = "step";
  /// A key absent from an entry does not break its line (points measured at different steps
  /// per key, as in a study); false: absence leaves a gap like a non-finite value.
  bool join_across_absent = false;

  /// Throws std::invalid_argument naming the field if a size is out of range.
  void ValidateOrThrow() const;
};

/// Plots the values `keys` (value names, or "lr" for the learning rate) of `entries` against
/// step: axes with ticks and labels, one coloured line per key, a legend. Non-finite points
/// (and non-positive ones on a log scale) leave gaps, as do absent keys unless
/// options.join_across_absent. Written atomically through
/// io::WriteImage (the extension picks the format; .png is intended). Throws
/// std::invalid_argument if `keys` is empty, a key occurs in no entry, or no key has a
/// drawable point; std::runtime_error if the write fails.
void WriteTrainingCurvePng(const std::vector<MetricsEntry>& entries,
                           const std::filesystem::path& path, const std::vector<std::string>& keys,
                           const TrainingCurveOptions& options = {});

}  // namespace graspose::learn
