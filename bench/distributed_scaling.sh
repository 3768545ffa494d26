#!/usr/bin/env bash
# Data-parallel training on one machine: samples per second of one process against N ranks on
# the loopback address, each run alternating, on the drill's labelled sessions.
#
#   bench/distributed_scaling.sh DEMO_DRILL_FOLDER OUT [STEPS] [ROUNDS]
#
# DEMO_DRILL_FOLDER is a `graspose demo` object folder (labels, labels_2.., session/object.json).
# Each run trains STEPS steps from scratch; the table reads steps/s from train_summary.json.
set -euo pipefail
drill="$1"
out="$2"
steps="${3:-150}"
rounds="${4:-2}"
cli="${GRASPOSE_CLI:-build/apps/graspose/graspose}"
mkdir -p "$out"
inputs=()
for labels in "$drill"/labels "$drill"/labels_*; do inputs+=(--input "$labels"); done
object="$drill/session/object.json"
common=("${inputs[@]}" --object "$object" --steps "$steps" --seed 1 --quiet)

run_one() {  # name batch extra-args...
  local name="$1" batch="$2"
  shift 2
  rm -rf "$out/$name"
  "$cli" train "${common[@]}" --batch-size "$batch" --out "$out/$name" "$@" >/dev/null
}

run_ranks() {  # name world batch threads
  local name="$1" world="$2" batch="$3" threads="$4" port=$((29600 + RANDOM % 1000))
  local pids=()
  for ((rank = world - 1; rank >= 0; rank--)); do
    rm -rf "$out/${name}_r$rank"
    "$cli" train "${common[@]}" --batch-size "$batch" --out "$out/${name}_r$rank" \
      --threads "$threads" --world-size "$world" --rank "$rank" \
      --master "127.0.0.1:$port" >/dev/null &
    pids+=($!)
  done
  for pid in "${pids[@]}"; do wait "$pid"; done
}

rate() {  # summary.json -> steps/s
  /usr/bin/python3 -c "import json,sys; print(round(json.load(open(sys.argv[1]))['steps_per_s'], 3))" "$1"
}

echo "| round | 1 process, batch 32 (1 thread + 2 loader workers) | 2 ranks x batch 16 (1 thread + 2 workers each) | 1 process, batch 32 in 2 parts |" > "$out/table.md"
echo "|---|---|---|---|" >> "$out/table.md"
for ((round = 1; round <= rounds; round++)); do
  run_one single 32
  run_ranks ranks 2 16 1
  run_one parts 32 --config <(echo '{"micro_batches": 2}')
  echo "| $round | $(rate "$out/single/train_summary.json") | $(rate "$out/ranks_r0/train_summary.json") | $(rate "$out/parts/train_summary.json") |" >> "$out/table.md"
done
cat "$out/table.md"
