#!/usr/bin/env bash
# Runs a fixed simulated session through sim-capture, capture, eval-labels, augment and a short
# train with fixed seeds and thread counts (and a short turntable session), and prints one checksum line per output file, so
# that two builds (before and after a refactoring) can be compared with `diff`:
#
#   bench/structure_equivalence.sh build/apps/graspose/graspose /tmp/eq_new > new.txt
#   diff old.txt new.txt          # empty: the same outputs
#
# Timing fields (time_*_s, elapsed_s, steps_per_s, frames_per_s, versions) are removed from
# JSON files before hashing (and created_utc); every other byte counts, but for Adam's state.
# See docs/BENCHMARKS.md ("Structure").
set -euo pipefail
graspose="$(realpath "$1")"
out="${2:-/tmp/graspose_equivalence}"
rm -rf "$out"
mkdir -p "$out"
cd "$out"
q=(--quiet)
"$graspose" sim-capture --object drill --frames 48 --width 320 --height 240 --seed 3 --out sim "${q[@]}" > /dev/null
"$graspose" capture --input sim/frames --camera sim/camera.yml --board sim/board.json \
  --object sim/object.json --out labels --threads 2 "${q[@]}" > /dev/null
"$graspose" eval-labels --labels labels --ground-truth sim --out eval "${q[@]}" > /dev/null
"$graspose" augment --input labels/train --out augmented/train --variants 2 --seed 5 --threads 2 "${q[@]}" > /dev/null
"$graspose" sim-capture --object pliers --mode turntable --frames 6 --width 160 --height 120 \
  --seed 9 --out turntable "${q[@]}" > /dev/null
"$graspose" train --input labels --object sim/object.json --out model --steps 30 --batch-size 8 \
  --seed 7 --threads 1 "${q[@]}" > /dev/null
# Strip what depends on the clock or the build, then hash everything.
strip='walk(if type == "object" then with_entries(select(.key | test("^(time_.*|.*_time_s|created_utc|elapsed_s|run_elapsed_s|steps_per_s|run_frames_per_s|frames_per_s|version|graspose_version|time_s)$") | not)) else . end)'
find . -type f | LC_ALL=C sort | while read -r file; do
  case "$file" in
    *.json) jq -S "$strip" "$file" | sha256sum | sed "s|-|$file|" ;;
    *.jsonl) jq -S -c "$strip" "$file" | sha256sum | sed "s|-|$file|" ;;
    # libtorch names Adam's per-parameter state by the tensors' addresses: not comparable.
    */optimizer.pt) echo "(optimizer state, not compared) $file" ;;
    *) sha256sum "$file" ;;
  esac
done
