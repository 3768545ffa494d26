#!/usr/bin/env bash
# One point of the accuracy-per-CPU-second study (docs/BENCHMARKS.md, "Rigid objects IX"):
# trains the APE network on a `graspose demo` object folder's labelled sessions for STEPS steps
# with CONFIG (an ApeTrainConfig JSON, "" for the defaults) and scores it under both protocols:
# the held-out board-free session ("new session, no board") and the training sessions'
# held-out views on unseen backgrounds ("same session, unseen backgrounds"). Appends one JSON
# line per run to OUT/results.jsonl (bench/ape_scaling_score.sh). Resumes: a finished run is
# not trained again.
#
#   bench/ape_scaling.sh DEMO_FOLDER OBJECT NAME STEPS [CONFIG] [SESSIONS]
#
# DEMO_FOLDER is `graspose demo --out`'s folder (OBJECT/labels, labels_2.., session/object.json,
# test_session/ground_truth, same_session/ground_truth); SESSIONS (default all) takes the first
# N labelled sessions. OUT is $SCALING_OUT (default out/rigid/scaling).
set -euo pipefail
demo="$1"
object="$2"
name="$3"
steps="$4"
config="${5:-}"
sessions="${6:-0}"
cli="${GRASPOSE_CLI:-build/apps/graspose/graspose}"
out="${SCALING_OUT:-out/rigid/scaling}"
dir="$demo/$object"
run="$out/${object}_${name}_${steps}"
mkdir -p "$out"
inputs=()
n=0
for labels in "$dir"/labels "$dir"/labels_?; do
  [ -d "$labels" ] || continue
  n=$((n + 1))
  if [ "$sessions" -gt 0 ] && [ "$n" -gt "$sessions" ]; then break; fi
  inputs+=(--input "$labels")
done
n=$((${#inputs[@]} / 2))
extra=()
[ -n "$config" ] && extra+=(--config "$config")
"$cli" train "${inputs[@]}" --object "$dir/session/object.json" --out "$run/model" \
  --steps "$steps" --seed 1 --quiet "${extra[@]}" >/dev/null
"$(dirname "$0")/ape_scaling_score.sh" "$run" "$demo" "$object" "$name" "$steps" "$n"
