#!/usr/bin/env bash
# Scores a trained APE model again with another box_depth_weight (the estimator's blend of the
# depth network's Tz with the depth read off the box and the rotation; training does not use
# it), under both protocols of a `graspose demo` object folder, and appends the row to the
# study's results.jsonl (docs/BENCHMARKS.md, "Rigid objects IX"). The model folder is copied
# (OUT/reeval/...) and only the copy's manifest changes.
#
#   bench/ape_scaling_reeval.sh MODEL_FOLDER DEMO_FOLDER OBJECT NAME STEPS WEIGHT [SESSIONS]
#
# SESSIONS: the labelled sessions the model was trained on (default 6), for the row.
# OUT is $SCALING_OUT (default out/rigid/scaling).
set -euo pipefail
src="$1"
demo="$2"
object="$3"
name="$4"
steps="$5"
weight="$6"
sessions="${7:-6}"
out="${SCALING_OUT:-out/rigid/scaling}"
run="$out/reeval/${object}_${name}_${steps}_w${weight}"
rm -rf "$run"
mkdir -p "$run/model"
cp -r "$src/model" "$run/model/model"
cp "$src/train_summary.json" "$run/model/"
/usr/bin/python3 - "$run/model/model/manifest.json" "$weight" <<'PY'
import json, sys
path, weight = sys.argv[1], float(sys.argv[2])
manifest = json.load(open(path))
manifest["config"]["network"]["box_depth_weight"] = weight
json.dump(manifest, open(path, "w"))
PY
"$(dirname "$0")/ape_scaling_score.sh" "$run" "$demo" "$object" "$name" "$steps" "$sessions" \
  '{"reevaluated": true}'
