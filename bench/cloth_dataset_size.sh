#!/usr/bin/env bash
# Accuracy of the edge detectors against the size of the training set (thesis Fig. 4.13):
# trains on the first N frames' worth of a dataset (spread over its rounds; --max-frames) with
# shortened runs, the same validation rounds for every N, then tables and plots the best
# validation accuracies. Needs a build with -DGRASPOSE_BUILD_BENCH=ON (for cloth_size_plot).
#
#   bench/cloth_dataset_size.sh build out/cloth/training /tmp/cloth_size "90 360 1440"
# See docs/BENCHMARKS.md ("Cloth edges").
set -euo pipefail
build="$(realpath "$1")"
data="$2"
out="$3"
sizes="${4:-90 360 1440}"
mkdir -p "$out"
cat > "$out/size_config.json" <<'JSON'
{"local": {"steps": 1500, "eval_every": 250, "checkpoint_every": 250},
 "global": {"steps": 600, "eval_every": 150, "checkpoint_every": 150}}
JSON
runs=()
for n in $sizes; do
  "$build/apps/graspose/graspose" cloth train --data "$data" --config "$out/size_config.json" \
    --max-frames "$n" --out "$out/frames_$n" --quiet --threads "${THREADS:-1}" > /dev/null
  runs+=("$out/frames_$n")
done
"$build/bench/cloth_size_plot" "$out/accuracy_vs_frames.png" "${runs[@]}"
