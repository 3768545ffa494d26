// The accuracy-per-CPU-second study's curves (docs/BENCHMARKS.md, "Rigid objects IX"): reads
// the results.jsonl that bench/ape_scaling.sh appends to, prints a Markdown table and plots,
// per protocol, 5cm/5deg and the median errors against training steps, one line per object
// and configuration (the last row of a repeated run counts).
//
//   ape_scaling_plot RESULTS.jsonl OUT_DIR
// Writes OUT_DIR/ape_scaling_{new,same}_{5cm5deg,position,orientation}.png: the
// configurations measured at two budgets or more, one line each.
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "graspose/core/format.h"
#include "graspose/learn/metrics_log.h"

int main(int argc, char** argv) {
  using namespace graspose;
  using nlohmann::json;
  if (argc != 3) {
    std::cerr << "usage: ape_scaling_plot RESULTS.jsonl OUT_DIR\n";
    return 2;
  }
  std::ifstream in(argv[1]);
  if (!in) {
    std::cerr << "ape_scaling_plot: cannot read \"" << argv[1] << "\"\n";
    return 1;
  }
  // (object, config, sessions, steps) -> row; a later line replaces an earlier one. Rows scored
  // with another box_depth_weight than the default 0.5 are their own configuration, named
  // "... (depth net)" for 0 (or rows from before the field), "... (w 0.70)" otherwise.
  std::map<std::tuple<std::string, std::string, int, int64_t>, json> rows;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    if (line.empty()) continue;
    json row;
    try {
      row = json::parse(line);
      std::string config = row.at("config").get<std::string>();
      const double weight = row.value("box_depth_weight", 0.0);
      if (weight == 0.0) {
        config += " (depth net)";
      } else if (weight != 0.5) {
        config += " (w " + core::Fixed(weight, 2) + ")";
      }
      rows[{row.at("object").get<std::string>(), config, row.at("sessions").get<int>(),
            row.at("steps").get<int64_t>()}] = row;
    } catch (const json::exception& error) {
      std::cerr << "ape_scaling_plot: \"" << argv[1] << "\" line " << number << ": " << error.what()
                << "\n";
      return 1;
    }
  }
  std::cout << "| object | config | sessions | steps | trained | new session: 5cm/5deg | median "
               "position / orientation | same session: 5cm/5deg | median position / "
               "orientation |\n|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& [key, row] : rows) {
    const auto& [object, config, sessions, steps] = key;
    std::cout << "| " << object << " | " << config << " | " << sessions << " | " << steps << " | "
              << row.at("trained_steps").get<int64_t>() << " ("
              << row.at("stop_reason").get<std::string>() << ")";
    for (const char* protocol : {"new", "same"}) {
      const json& p = row.at(protocol);
      std::cout << " | " << core::Percent(p.at("rate_5cm5deg").get<double>()) << "% | "
                << core::Fixed(p.at("median_position_error_cm").get<double>(), 1) << " cm / "
                << core::Fixed(p.at("median_orientation_error_deg").get<double>(), 1) << " deg";
    }
    std::cout << " |\n";
  }
  const std::filesystem::path out = argv[2];
  std::filesystem::create_directories(out);
  // Curves: the configurations measured at two budgets or more (single points are in the
  // table).
  std::map<std::string, int> budgets;
  const auto name_of = [](const std::tuple<std::string, std::string, int, int64_t>& key) {
    const auto& [object, config, sessions, steps] = key;
    return object + " " + config + (sessions == 6 ? "" : " " + std::to_string(sessions) + "s");
  };
  for (const auto& entry : rows) ++budgets[name_of(entry.first)];
  struct Metric {
    const char* file;
    const char* title;
    const char* field;
    double scale;
    bool log_scale;
  };
  const Metric metrics[] = {
      {"5cm5deg", "5cm/5deg (%)", "rate_5cm5deg", 100.0, false},
      {"position", "median position error (cm)", "median_position_error_cm", 1.0, true},
      {"orientation", "median orientation error (deg)", "median_orientation_error_deg", 1.0, true},
  };
  for (const std::string protocol : {"new", "same"}) {
    for (const Metric& metric : metrics) {
      std::map<int64_t, learn::MetricsEntry> by_step;
      std::set<std::string> keys;
      for (const auto& [key, row] : rows) {
        const std::string name = name_of(key);
        if (budgets[name] < 2) continue;
        const int64_t steps = std::get<3>(key);
        by_step[steps].step = steps;
        by_step[steps].values[name] =
            metric.scale * row.at(protocol).at(metric.field).get<double>();
        keys.insert(name);
      }
      if (keys.empty()) continue;
      std::vector<learn::MetricsEntry> entries;
      for (const auto& [step, entry] : by_step) entries.push_back(entry);
      learn::TrainingCurveOptions options;
      options.join_across_absent = true;
      options.log_scale = metric.log_scale;
      options.x_label = "training steps (4.4 steps/s on 2 cores: 4000 steps = 15 min)";
      options.title = std::string(protocol == "new" ? "new session, no board"
                                                    : "same session, unseen backgrounds") +
                      ": " + metric.title;
      learn::WriteTrainingCurvePng(entries,
                                   out / ("ape_scaling_" + protocol + "_" + metric.file + ".png"),
                                   {keys.begin(), keys.end()}, options);
    }
  }
  return 0;
}
