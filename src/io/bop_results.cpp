#include "graspose/io/bop_results.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <optional>
#include <sstream>
#include <string_view>
#include <system_error>
#include <utility>

#include <nlohmann/json.hpp>

#include "graspose/core/error.h"
#include "graspose/core/log.h"
#include "graspose/geometry/rotation.h"
#include "graspose/io/atomic_file.h"
#include "graspose/io/bop_dataset.h"

namespace graspose::io {
namespace fs = std::filesystem;
namespace {

constexpr double kMillimetresPerMetre = 1e3;
// The BOP results CSV columns, in order.
constexpr std::array<const char*, 7> kCsvColumns = {"scene_id", "im_id", "obj_id", "score",
                                                    "R",        "t",     "time"};
constexpr const char* kCsvHeader = "scene_id,im_id,obj_id,score,R,t,time";
// BOP's "time unknown" value.
constexpr double kUnknownTime = -1.0;

// ----- numbers as text -----

// The shortest text that reads back to the same double. This is nlohmann's serializer, the one
// io/bop_dataset.cpp and io::WriteJsonFile write every number with, so the results CSV and the
// BOP and report JSON files agree digit for digit. `value` must be finite (JSON writes NaN and
// infinity as null).
std::string NumberText(double value) { return nlohmann::json(value).dump(); }

// ----- the results CSV -----

[[noreturn]] void ThrowFieldError(const std::string& where, std::string_view field,
                                  const std::string& message) {
  GRASPOSE_THROW_ARG(where << ": field " << core::Quote(std::string(field)) << ": " << message);
}

// Checks what both the writer and the reader require of a prediction; `where` names the line.
void CheckPrediction(const PosePrediction& prediction, const std::string& where) {
  const std::array<std::pair<const char*, int>, 3> ids = {{{"scene_id", prediction.scene_id},
                                                           {"im_id", prediction.im_id},
                                                           {"obj_id", prediction.obj_id}}};
  for (const auto& [field, id] : ids) {
    if (id < 0 || id > kBopMaxId) {
      ThrowFieldError(where, field,
                      std::to_string(id) + " must be in [0, " + std::to_string(kBopMaxId) +
                          "] (BOP ids have 6 digits)");
    }
  }
  if (!std::isfinite(prediction.score)) {
    ThrowFieldError(where, "score",
                    "must be a finite number, got " + std::to_string(prediction.score));
  }
  const double time_s = prediction.time_s;
  if (!(std::isfinite(time_s) && (time_s >= 0.0 || time_s == kUnknownTime))) {
    ThrowFieldError(where, "time",
                    std::to_string(time_s) + " must be >= 0 (s) or -1 (unknown, BOP's convention)");
  }
}

std::string_view Trim(std::string_view text) {
  const size_t begin = text.find_first_not_of(" \t");
  if (begin == std::string_view::npos) return {};
  const size_t end = text.find_last_not_of(" \t");
  return text.substr(begin, end - begin + 1);
}

// Splits one CSV line into fields. A field may be quoted ("..."), with "" for a quote inside;
// whitespace around fields and inside the quotes is dropped.
std::vector<std::string> SplitCsvLine(std::string_view line, const std::string& where) {
  std::vector<std::string> fields;
  size_t position = 0;
  while (true) {
    // Skip leading blanks.
    while (position < line.size() && (line[position] == ' ' || line[position] == '\t')) {
      ++position;
    }
    std::string field;
    if (position < line.size() && line[position] == '"') {
      ++position;
      bool closed = false;
      while (position < line.size()) {
        const char c = line[position++];
        if (c != '"') {
          field += c;
        } else if (position < line.size() && line[position] == '"') {
          field += '"';
          ++position;
        } else {
          closed = true;
          break;
        }
      }
      GRASPOSE_CHECK_ARG(closed, where << ": field " << fields.size() + 1
                                       << " has an opening quote but no closing quote");
      while (position < line.size() && (line[position] == ' ' || line[position] == '\t')) {
        ++position;
      }
      GRASPOSE_CHECK_ARG(
          position == line.size() || line[position] == ',',
          where << ": field " << fields.size() + 1 << " has text after its closing quote");
      field = std::string(Trim(field));
    } else {
      const size_t comma = line.find(',', position);
      const size_t end = comma == std::string_view::npos ? line.size() : comma;
      field = std::string(Trim(line.substr(position, end - position)));
      position = end;
    }
    fields.push_back(std::move(field));
    if (position >= line.size()) break;
    ++position;  // the comma
  }
  return fields;
}

// The whole of `text` as an int, or nullopt.
std::optional<int> ParseInt(std::string_view text) {
  int value = 0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || error != std::errc() || end != text.data() + text.size()) return std::nullopt;
  return value;
}

// The whole of `text` as a finite double, or nullopt.
std::optional<double> ParseFiniteDouble(std::string_view text) {
  double value = 0.0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || error != std::errc() || end != text.data() + text.size() ||
      !std::isfinite(value)) {
    return std::nullopt;
  }
  return value;
}

int ReadIdField(const std::string& text, const std::string& where, const char* field) {
  const std::optional<int> value = ParseInt(text);
  if (!value.has_value()) {
    ThrowFieldError(where, field, "expected an integer, got " + core::Quote(text));
  }
  return *value;
}

double ReadNumberField(const std::string& text, const std::string& where, const char* field) {
  const std::optional<double> value = ParseFiniteDouble(text);
  if (!value.has_value()) {
    ThrowFieldError(where, field, "expected a finite number, got " + core::Quote(text));
  }
  return *value;
}

// `count` whitespace-separated finite numbers.
std::vector<double> ReadNumberList(const std::string& text, size_t count, const std::string& where,
                                   const char* field) {
  std::vector<std::string> tokens;
  std::istringstream stream(text);
  for (std::string token; stream >> token;) tokens.push_back(token);
  if (tokens.size() != count) {
    ThrowFieldError(where, field,
                    "expected " + std::to_string(count) + " space-separated numbers, got " +
                        std::to_string(tokens.size()) + " (" + core::Quote(text) + ")");
  }
  std::vector<double> values;
  for (size_t i = 0; i < tokens.size(); ++i) {
    const std::optional<double> value = ParseFiniteDouble(tokens[i]);
    if (!value.has_value()) {
      ThrowFieldError(where, field,
                      "entry " + std::to_string(i) + ": expected a finite number, got " +
                          core::Quote(tokens[i]));
    }
    values.push_back(*value);
  }
  return values;
}

PosePrediction ParsePredictionLine(const std::vector<std::string>& fields, const std::string& where,
                                   BopRotationRepairs* repairs) {
  PosePrediction prediction;
  prediction.scene_id = ReadIdField(fields[0], where, "scene_id");
  prediction.im_id = ReadIdField(fields[1], where, "im_id");
  prediction.obj_id = ReadIdField(fields[2], where, "obj_id");
  prediction.score = ReadNumberField(fields[3], where, "score");
  const std::vector<double> r = ReadNumberList(fields[4], 9, where, "R");
  const std::vector<double> t_mm = ReadNumberList(fields[5], 3, where, "t");
  prediction.time_s = ReadNumberField(fields[6], where, "time");
  Eigen::Matrix3d R;
  R << r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8];
  double deviation = 0.0;
  if (const auto problem = BopRotationProblem(R, &deviation)) {
    ThrowFieldError(where, "R", *problem + " (9 numbers, row-major, expected)");
  }
  if (deviation > kBopRoundingDeviation) repairs->Add(deviation, where + ": R");
  const Eigen::Vector3d t(t_mm[0], t_mm[1], t_mm[2]);
  // Divided (not multiplied by 1e-3), as io/bop_dataset.cpp does, so 10.5 mm reads as the
  // double nearest 0.0105 m.
  prediction.X_CO = geometry::RigidTransform::FromProjectedRotation(R, t / kMillimetresPerMetre);
  CheckPrediction(prediction, where);
  return prediction;
}

}  // namespace

// ----- results CSV -----

void WriteBopResultsCsv(const fs::path& path, const std::vector<PosePrediction>& predictions) {
  std::string text = std::string(kCsvHeader) + "\n";
  for (size_t i = 0; i < predictions.size(); ++i) {
    const PosePrediction& prediction = predictions[i];
    const std::string where = "cannot write BOP results " + core::Quote(path.string()) + ", line " +
                              std::to_string(i + 2) + " (prediction " + std::to_string(i) + ")";
    CheckPrediction(prediction, where);
    const Eigen::Matrix3d& R = prediction.X_CO.rotation();
    const Eigen::Vector3d t_mm = prediction.X_CO.translation() * kMillimetresPerMetre;
    if (!t_mm.allFinite()) ThrowFieldError(where, "t", "is not finite in millimetres");
    std::string line = std::to_string(prediction.scene_id) + "," +
                       std::to_string(prediction.im_id) + "," + std::to_string(prediction.obj_id) +
                       "," + NumberText(prediction.score) + ",";
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) line += NumberText(R(r, c)) + (r == 2 && c == 2 ? "," : " ");
    }
    for (int k = 0; k < 3; ++k) line += NumberText(t_mm[k]) + (k == 2 ? "," : " ");
    line += NumberText(prediction.time_s);
    text += line + "\n";
  }
  WriteFileAtomically(path, text);
}

std::vector<PosePrediction> ReadBopResultsCsv(const fs::path& path) {
  const std::string text = ReadFileToString(path);
  const std::string file = "BOP results " + core::Quote(path.string());
  std::vector<PosePrediction> predictions;
  BopRotationRepairs repairs;
  bool header_seen = false;
  size_t line_number = 0;
  // A UTF-8 byte order mark (spreadsheets write one) is not part of the header.
  const std::string_view kByteOrderMark = "\xEF\xBB\xBF";
  const size_t first =
      text.compare(0, kByteOrderMark.size(), kByteOrderMark) == 0 ? kByteOrderMark.size() : 0;
  for (size_t start = first; start < text.size();) {
    size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    std::string_view line(text.data() + start, end - start);
    start = end + 1;
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (Trim(line).empty()) continue;
    const std::string where = file + ", line " + std::to_string(line_number);
    const std::vector<std::string> fields = SplitCsvLine(line, where);
    if (!header_seen) {
      const bool is_header =
          std::equal(fields.begin(), fields.end(), kCsvColumns.begin(), kCsvColumns.end());
      GRASPOSE_CHECK_ARG(is_header, where << ": expected the header " << core::Quote(kCsvHeader)
                                          << ", got " << core::Quote(std::string(line)));
      header_seen = true;
      continue;
    }
    GRASPOSE_CHECK_ARG(fields.size() == kCsvColumns.size(),
                       where << ": expected " << kCsvColumns.size() << " fields (" << kCsvHeader
                             << "), got " << fields.size());
    predictions.push_back(ParsePredictionLine(fields, where, &repairs));
  }
  GRASPOSE_CHECK_ARG(
      header_seen, file << ": the file is empty; expected the header " << core::Quote(kCsvHeader));
  if (repairs.count > 0) GRASPOSE_LOG(kWarning) << file << ": " << repairs.Describe();
  return predictions;
}

}  // namespace graspose::io
