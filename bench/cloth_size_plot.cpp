// Accuracy against dataset size (thesis Fig. 4.13, right): reads the edge_train_summary.json of
// several `graspose cloth train` runs that differ only in --max-frames, prints a Markdown
// table and plots the validation accuracies against the training frames.
//
//   cloth_size_plot OUT.png RUN_DIR...
// Run through bench/cloth_dataset_size.sh.
#include <algorithm>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <vector>

#include "graspose/core/format.h"
#include "graspose/io/json_config.h"
#include "graspose/learn/metrics_log.h"

int main(int argc, char** argv) {
  using namespace graspose;
  if (argc < 3) {
    std::cerr << "usage: cloth_size_plot OUT.png RUN_DIR...\n";
    return 2;
  }
  std::vector<learn::MetricsEntry> entries;
  for (int i = 2; i < argc; ++i) {
    const nlohmann::json s =
        io::ReadJsonFile(std::filesystem::path(argv[i]) / "edge_train_summary.json", "summary");
    learn::MetricsEntry entry;
    entry.step = s.at("train_frames").get<int64_t>();
    entry.values["local, exact labels"] = s.at("local").at("best_val_accuracy_exact");
    entry.values["global, exact labels"] = s.at("global").at("best_val_accuracy_exact");
    entry.values["global + local, exact labels"] = s.at("fused_val_accuracy_exact");
    entry.values["global + local, colour labels"] = s.at("fused_val_accuracy");
    entries.push_back(entry);
  }
  std::sort(entries.begin(), entries.end(),
            [](const auto& a, const auto& b) { return a.step < b.step; });
  std::cout << "| training frames | local | global | global + local | global + local (colour "
               "labels) |\n|---|---|---|---|---|\n";
  for (const learn::MetricsEntry& e : entries) {
    std::cout << "| " << e.step << " | " << core::Percent(e.values.at("local, exact labels"))
              << " | " << core::Percent(e.values.at("global, exact labels")) << " | "
              << core::Percent(e.values.at("global + local, exact labels")) << " | "
              << core::Percent(e.values.at("global + local, colour labels")) << " |\n";
  }
  learn::TrainingCurveOptions options;
  options.title = "cloth edges: validation accuracy against dataset size";
  options.x_label = "training frames";
  learn::WriteTrainingCurvePng(entries, argv[1],
                               {"local, exact labels", "global, exact labels",
                                "global + local, exact labels", "global + local, colour labels"},
                               options);
  return 0;
}
