#!/usr/bin/env bash
# Sets up a fresh machine (Debian packages + Release build) and runs graspose's main job,
# `graspose demo`: for each built-in object (drill, pliers, tool) a simulated capture session,
# automatic labels from the marker board (`capture`), training the APE pose network with the
# cpu preset (`train`), and evaluation with overlays on a held-out simulated session with
# another table, lights and camera path (`eval`), ending with the thesis's Tables 4.1 and 4.2.
# Outputs go under out/demo (or the folder given as the first argument); rerunning resumes.
#   GRASPOSE_DEMO_OBJECTS=drill scripts/demo.sh     one object only
#   GRASPOSE_DEMO_ARGS="--frames 120 --steps 200"   any other `graspose demo` options
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
graspose="${GRASPOSE_BUILD_DIR:-build}/apps/graspose/graspose"
out="${1:-out/demo}"
objects="${GRASPOSE_DEMO_OBJECTS:-drill,pliers,tool}"
# shellcheck disable=SC2086
"$graspose" demo --out "$out" --objects "$objects" ${GRASPOSE_DEMO_ARGS:-}
echo "demo: outputs in $out (demo_report.md, <object>/eval/overlays, <object>/model)"
