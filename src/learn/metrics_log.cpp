#include "graspose/learn/metrics_log.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <sstream>
#include <utility>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "graspose/core/error.h"
#include "graspose/core/log.h"
#include "graspose/io/atomic_file.h"
#include "graspose/io/image_io.h"
#include "graspose/io/json_config.h"

namespace graspose::learn {
namespace {

namespace fs = std::filesystem;

const std::set<std::string>& ReservedKeys() {
  static const std::set<std::string> keys = {"step", "epoch", "lr", "time_s"};
  return keys;
}

nlohmann::ordered_json NumberOrNull(double value) {
  return std::isfinite(value) ? nlohmann::ordered_json(value) : nlohmann::ordered_json(nullptr);
}

// One line of the file, keys in a fixed order for people reading it.
std::string LineOf(const MetricsEntry& entry) {
  nlohmann::ordered_json line;
  line["step"] = entry.step;
  line["epoch"] = entry.epoch;
  line["lr"] = NumberOrNull(entry.learning_rate);
  line["time_s"] = NumberOrNull(entry.time_s);
  for (const auto& [name, value] : entry.values) line[name] = NumberOrNull(value);
  return line.dump() + "\n";
}

double ReadNumberOrNull(const io::JsonFields& fields, const std::string& key) {
  const nlohmann::json& value = fields.RequiredValue(key);
  if (value.is_null()) return std::numeric_limits<double>::quiet_NaN();
  if (!value.is_number()) {
    fields.ThrowFieldError(key, "expected a number or null, got " + io::JsonValueForMessage(value));
  }
  return value.get<double>();
}

void CheckEntry(const MetricsEntry& entry) {
  GRASPOSE_CHECK_ARG(entry.step >= 0 && entry.epoch >= 0, "metrics entry: step ("
                                                              << entry.step << ") and epoch ("
                                                              << entry.epoch << ") must be >= 0");
  for (const auto& item : entry.values) {
    GRASPOSE_CHECK_ARG(!item.first.empty(), "metrics entry at step " << entry.step
                                                                     << ": a value has an empty "
                                                                     << "name");
    GRASPOSE_CHECK_ARG(ReservedKeys().count(item.first) == 0,
                       "metrics entry at step " << entry.step << ": value name "
                                                << core::Quote(item.first)
                                                << " is reserved (step, epoch, lr, time_s)");
  }
}

// ----- plotting -----

const cv::Scalar kBlack(0, 0, 0);
const cv::Scalar kGrey(200, 200, 200);
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr double kFontScale = 0.45;
// Distinct line colours (BGR), after matplotlib's tab10.
const std::vector<cv::Scalar> kPalette = {
    {180, 119, 31}, {14, 127, 255},  {44, 160, 44},   {40, 39, 214},  {189, 103, 148},
    {75, 86, 140},  {194, 119, 227}, {127, 127, 127}, {34, 189, 188}, {207, 190, 23}};

std::string FormatTick(double value) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.4g", value);
  return text;
}

// Round tick positions covering [low, high]: multiples of 1, 2 or 5 x 10^k, about 6 of them.
std::vector<double> NiceTicks(double low, double high) {
  const double span = high - low;
  const double raw = span / 6.0;
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  double step = magnitude;
  for (const double factor : {1.0, 2.0, 5.0, 10.0}) {
    step = factor * magnitude;
    if (span / step <= 8.0) break;
  }
  std::vector<double> ticks;
  for (double tick = std::ceil(low / step) * step; tick <= high + 1e-9 * span; tick += step) {
    ticks.push_back(std::abs(tick) < 1e-12 * span ? 0.0 : tick);
  }
  return ticks;
}

double ValueOf(const MetricsEntry& entry, const std::string& key) {
  if (key == "lr") return entry.learning_rate;
  const auto found = entry.values.find(key);
  return found == entry.values.end() ? std::numeric_limits<double>::quiet_NaN() : found->second;
}

}  // namespace

nlohmann::json ToJson(const MetricsEntry& entry) { return nlohmann::json::parse(LineOf(entry)); }

MetricsEntry MetricsEntryFromJson(const nlohmann::json& json, const std::string& source) {
  io::JsonFields fields(json, source);
  MetricsEntry entry;
  entry.step = fields.Required<int64_t>("step");
  entry.epoch = fields.ValueOr<int64_t>("epoch", 0);
  if (fields.Has("lr")) entry.learning_rate = ReadNumberOrNull(fields, "lr");
  if (fields.Has("time_s")) entry.time_s = ReadNumberOrNull(fields, "time_s");
  for (const auto& item : json.items()) {
    if (ReservedKeys().count(item.key()) > 0) continue;
    entry.values[item.key()] = ReadNumberOrNull(fields, item.key());
  }
  fields.RejectUnknownKeys();
  try {
    CheckEntry(entry);
  } catch (const std::invalid_argument& error) {
    GRASPOSE_THROW_ARG(source << ": " << error.what());
  }
  return entry;
}

std::vector<MetricsEntry> ReadMetricsLog(const fs::path& path) {
  const std::string text = io::ReadFileToString(path);
  std::vector<MetricsEntry> entries;
  size_t start = 0;
  int line_number = 0;
  while (start < text.size()) {
    ++line_number;
    const size_t end = text.find('\n', start);
    const bool complete = end != std::string::npos;
    const std::string line = text.substr(start, complete ? end - start : std::string::npos);
    start = complete ? end + 1 : text.size();
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::string source =
        "metrics log " + core::Quote(path.string()) + ", line " + std::to_string(line_number);
    nlohmann::json json;
    try {
      json = io::ParseJsonText(line, source, "metrics log");
    } catch (const std::invalid_argument& error) {
      if (complete) throw;
      GRASPOSE_LOG(kWarning) << source << ": dropping a torn last line (an interrupted write)";
      break;
    }
    entries.push_back(MetricsEntryFromJson(json, source));
  }
  return entries;
}

MetricsLog::MetricsLog(fs::path path, std::vector<MetricsEntry> entries)
    : path_(std::move(path)), entries_(std::move(entries)) {
  stream_.open(path_, std::ios::binary | std::ios::app);
  GRASPOSE_CHECK_RUNTIME(stream_.is_open(), "cannot open metrics log "
                                                << core::Quote(path_.string()) << " for appending");
}

MetricsLog MetricsLog::Create(const fs::path& path) {
  io::WriteFileAtomically(path, std::string_view());
  return MetricsLog(path, {});
}

MetricsLog MetricsLog::Resume(const fs::path& path, int64_t resume_step) {
  GRASPOSE_CHECK_ARG(resume_step >= 0,
                     "MetricsLog::Resume: resume_step (" << resume_step << ") must be >= 0");
  std::error_code error;
  if (!fs::exists(path, error)) return Create(path);
  std::vector<MetricsEntry> entries = ReadMetricsLog(path);
  const auto first_dropped =
      std::find_if(entries.begin(), entries.end(),
                   [&](const MetricsEntry& entry) { return entry.step > resume_step; });
  const size_t dropped = static_cast<size_t>(entries.end() - first_dropped);
  entries.erase(first_dropped, entries.end());
  std::string text;
  for (const MetricsEntry& entry : entries) text += LineOf(entry);
  // Rewrite even when nothing was dropped: it also removes a torn last line.
  io::WriteFileAtomically(path, text);
  if (dropped > 0) {
    GRASPOSE_LOG(kInfo) << "metrics log " << core::Quote(path.string()) << ": dropped " << dropped
                        << " entries after the resumed step " << resume_step;
  }
  return MetricsLog(path, std::move(entries));
}

void MetricsLog::Append(const MetricsEntry& entry) {
  CheckEntry(entry);
  GRASPOSE_CHECK_ARG(entries_.empty() || entry.step >= entries_.back().step,
                     "MetricsLog::Append: step " << entry.step << " is before the last logged step "
                                                 << entries_.back().step);
  const std::string line = LineOf(entry);
  stream_.write(line.data(), static_cast<std::streamsize>(line.size()));
  stream_.flush();
  GRASPOSE_CHECK_RUNTIME(stream_.good(),
                         "cannot append to metrics log " << core::Quote(path_.string()));
  entries_.push_back(entry);
}

void TrainingCurveOptions::ValidateOrThrow() const {
  GRASPOSE_CHECK_ARG(width_px >= 200 && width_px <= 8000 && height_px >= 200 && height_px <= 8000,
                     "TrainingCurveOptions: width_px (" << width_px << ") and height_px ("
                                                        << height_px << ") must be in [200, 8000]");
}

void WriteTrainingCurvePng(const std::vector<MetricsEntry>& entries, const fs::path& path,
                           const std::vector<std::string>& keys,
                           const TrainingCurveOptions& options) {
  options.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(!keys.empty(), "WriteTrainingCurvePng: no keys to plot");
  for (const std::string& key : keys) {
    const bool present = std::any_of(entries.begin(), entries.end(), [&](const MetricsEntry& e) {
      return key == "lr" ? std::isfinite(e.learning_rate) : e.values.count(key) > 0;
    });
    GRASPOSE_CHECK_ARG(present, "WriteTrainingCurvePng: key " << core::Quote(key)
                                                              << " occurs in none of the "
                                                              << entries.size() << " entries");
  }
  const auto drawable = [&](double value) {
    return std::isfinite(value) && (!options.log_scale || value > 0);
  };
  const auto transform = [&](double value) {
    return options.log_scale ? std::log10(value) : value;
  };
  double x_min = std::numeric_limits<double>::infinity(), x_max = -x_min;
  double y_min = x_min, y_max = -x_min;
  for (const MetricsEntry& entry : entries) {
    for (const std::string& key : keys) {
      const double value = ValueOf(entry, key);
      if (!drawable(value)) continue;
      x_min = std::min(x_min, static_cast<double>(entry.step));
      x_max = std::max(x_max, static_cast<double>(entry.step));
      y_min = std::min(y_min, transform(value));
      y_max = std::max(y_max, transform(value));
    }
  }
  GRASPOSE_CHECK_ARG(std::isfinite(y_min), "WriteTrainingCurvePng: none of the keys has a "
                                               << (options.log_scale ? "positive " : "finite ")
                                               << "value to plot");
  if (x_max - x_min < 1) x_max = x_min + 1;
  if (y_max - y_min < 1e-12 * std::max(1.0, std::abs(y_max))) {
    const double pad = options.log_scale ? 0.5 : std::max(1e-6, 0.1 * std::abs(y_max));
    y_min -= pad;
    y_max += pad;
  } else {
    const double pad = 0.05 * (y_max - y_min);
    y_min -= pad;
    y_max += pad;
  }

  cv::Mat image(options.height_px, options.width_px, CV_8UC3, cv::Scalar(255, 255, 255));
  const int left = 80, right = options.width_px - 20;
  const int top = options.title.empty() ? 20 : 45, bottom = options.height_px - 50;
  const auto to_pixel = [&](double step, double y) {
    const double u = (step - x_min) / (x_max - x_min);
    const double v = (y - y_min) / (y_max - y_min);
    return cv::Point(static_cast<int>(std::lround(left + u * (right - left))),
                     static_cast<int>(std::lround(bottom - v * (bottom - top))));
  };
  // Grid, ticks and labels.
  for (const double tick : NiceTicks(x_min, x_max)) {
    const cv::Point p = to_pixel(tick, y_min);
    cv::line(image, {p.x, top}, {p.x, bottom}, kGrey, 1);
    const std::string label = FormatTick(tick);
    int baseline = 0;
    const cv::Size size = cv::getTextSize(label, kFont, kFontScale, 1, &baseline);
    cv::putText(image, label, {p.x - size.width / 2, bottom + 18}, kFont, kFontScale, kBlack, 1,
                cv::LINE_AA);
  }
  std::vector<double> y_ticks;
  if (options.log_scale && y_max - y_min >= 2.0) {
    for (double decade = std::ceil(y_min); decade <= y_max; decade += 1.0)
      y_ticks.push_back(decade);
  } else {
    y_ticks = NiceTicks(y_min, y_max);
  }
  for (const double tick : y_ticks) {
    const cv::Point p = to_pixel(x_min, tick);
    cv::line(image, {left, p.y}, {right, p.y}, kGrey, 1);
    const std::string label = FormatTick(options.log_scale ? std::pow(10.0, tick) : tick);
    int baseline = 0;
    const cv::Size size = cv::getTextSize(label, kFont, kFontScale, 1, &baseline);
    cv::putText(image, label, {left - 6 - size.width, p.y + size.height / 2}, kFont, kFontScale,
                kBlack, 1, cv::LINE_AA);
  }
  cv::rectangle(image, {left, top}, {right, bottom}, kBlack, 1);
  cv::putText(
      image, options.x_label,
      {(left + right) / 2 - 4 * static_cast<int>(options.x_label.size()), options.height_px - 12},
      kFont, kFontScale, kBlack, 1, cv::LINE_AA);
  if (options.log_scale) {
    cv::putText(image, "log scale", {8, top - 6 > 10 ? top - 6 : 12}, kFont, kFontScale, kBlack, 1,
                cv::LINE_AA);
  }
  if (!options.title.empty()) {
    cv::putText(image, options.title, {left, 28}, kFont, 0.6, kBlack, 1, cv::LINE_AA);
  }
  // Curves: consecutive drawable points are joined; anything else leaves a gap.
  for (size_t k = 0; k < keys.size(); ++k) {
    const cv::Scalar colour = kPalette[k % kPalette.size()];
    std::optional<cv::Point> previous;
    for (const MetricsEntry& entry : entries) {
      if (options.join_across_absent && keys[k] != "lr" && entry.values.count(keys[k]) == 0) {
        continue;
      }
      const double value = ValueOf(entry, keys[k]);
      if (!drawable(value)) {
        previous.reset();
        continue;
      }
      const cv::Point point = to_pixel(static_cast<double>(entry.step), transform(value));
      if (previous.has_value()) {
        cv::line(image, *previous, point, colour, 2, cv::LINE_AA);
      } else {
        cv::circle(image, point, 2, colour, cv::FILLED, cv::LINE_AA);
      }
      previous = point;
    }
  }
  // Legend in the top-right corner of the plot.
  int legend_width = 0;
  for (const std::string& key : keys) {
    int baseline = 0;
    legend_width =
        std::max(legend_width, cv::getTextSize(key, kFont, kFontScale, 1, &baseline).width);
  }
  const int row = 18;
  const cv::Rect box(right - legend_width - 50, top + 8, legend_width + 42,
                     row * static_cast<int>(keys.size()) + 8);
  cv::rectangle(image, box, cv::Scalar(255, 255, 255), cv::FILLED);
  cv::rectangle(image, box, kBlack, 1);
  for (size_t k = 0; k < keys.size(); ++k) {
    const int y = box.y + 4 + row * static_cast<int>(k) + row / 2;
    cv::line(image, {box.x + 6, y}, {box.x + 28, y}, kPalette[k % kPalette.size()], 2, cv::LINE_AA);
    cv::putText(image, keys[k], {box.x + 34, y + 5}, kFont, kFontScale, kBlack, 1, cv::LINE_AA);
  }
  io::WriteImage(path, image);
}

}  // namespace graspose::learn
