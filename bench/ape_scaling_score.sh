#!/usr/bin/env bash
# Scores a trained APE model folder under both protocols of a `graspose demo` object folder
# and appends one JSON line to the study's results.jsonl (docs/BENCHMARKS.md, "Rigid objects
# IX"); bench/ape_scaling.sh and bench/ape_scaling_reeval.sh call it.
#
#   bench/ape_scaling_score.sh RUN DEMO_FOLDER OBJECT NAME STEPS SESSIONS [EXTRA_JSON]
#
# RUN holds model/ (the TrainApe folder); eval_new/ and eval_same/ are written beside it.
# EXTRA_JSON (an object) is merged into the row. OUT is $SCALING_OUT (default out/rigid/scaling).
set -euo pipefail
run="$1"
demo="$2"
object="$3"
name="$4"
steps="$5"
sessions="$6"
extra="${7:-{\}}"
cli="${GRASPOSE_CLI:-build/apps/graspose/graspose}"
out="${SCALING_OUT:-out/rigid/scaling}"
for protocol in new same; do
  if [ "$protocol" = new ]; then split="$demo/$object/test_session/ground_truth"; else
    split="$demo/$object/same_session/ground_truth"; fi
  "$cli" eval --model "$run/model" --ground-truth "$split" --out "$run/eval_$protocol" \
    --quiet >/dev/null
done
/usr/bin/python3 - "$run" "$object" "$name" "$steps" "$sessions" "$out/results.jsonl" "$extra" <<'PY'
import json, sys
run, obj, name, steps, sessions, results, extra = sys.argv[1:]
summary = json.load(open(f"{run}/model/train_summary.json"))
network = json.load(open(f"{run}/model/model/manifest.json"))["config"]["network"]
row = {"object": obj, "config": name, "steps": int(steps), "sessions": int(sessions),
       "box_depth_weight": network.get("box_depth_weight", 0.0),
       "steps_per_s": summary["steps_per_s"], "train_s": summary["elapsed_s"],
       "stop_reason": summary["stop_reason"], "trained_steps": summary["steps"]}
row.update(json.loads(extra))
for protocol in ("new", "same"):
    overall = json.load(open(f"{run}/eval_{protocol}/eval.json"))["overall"]
    row[protocol] = {k: overall[k] for k in ("rate_5cm5deg", "rate_add", "rate_proj2d",
                                             "mean_position_error_cm",
                                             "mean_orientation_error_deg",
                                             "median_position_error_cm",
                                             "median_orientation_error_deg", "instances")}
open(results, "a").write(json.dumps(row) + "\n")
print(json.dumps(row))
PY
