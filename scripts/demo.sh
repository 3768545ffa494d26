#!/usr/bin/env bash
# Sets up a fresh machine (Debian packages + Release build) and runs graspose's main job, one
# demo per pipeline, each resuming when rerun:
#  - rigid (`graspose demo`): for each built-in object (drill, pliers, tool) a simulated capture
#    session, automatic labels from the marker board (`capture`), training the APE pose network
#    with the cpu preset (`train`), and evaluation with overlays on a held-out simulated session
#    with another table, lights and camera path (`eval`), ending with the thesis's Tables 4.1
#    and 4.2; outputs under OUT/rigid (about 30 minutes on 2 cores).
#  - cloth (`graspose cloth demo`): film the simulated hanging cloths, train the edge detectors,
#    score them and unfold each cloth in closed loop, ending with the thesis's Tables 4.3-4.5;
#    outputs under OUT/cloth (about 45 minutes on 2 cores).
#  - nbv (`graspose nbv demo`): render the cube's views, train the pose estimator and the
#    state's autoencoder, train the next-best-view policies with SAC (0 occluders, then 1 and 2
#    from its networks) and evaluate the thesis's Table 5.1 and Fig. 5.7; outputs under
#    OUT/nbv (about 45 minutes on 2 cores; GRASPOSE_NBV_ARGS=--quick for about 15).
# Usage: scripts/demo.sh [rigid|cloth|nbv|all] [OUT]     (default: all, out/demo)
#   GRASPOSE_DEMO_OBJECTS=drill scripts/demo.sh rigid   one object only
#   GRASPOSE_DEMO_ARGS="--frames 120 --steps 200"       any other `graspose demo` options
set -euo pipefail
cd "$(dirname "$0")/.."
pipeline="all"
case "${1:-}" in
  rigid | cloth | nbv | all) pipeline="$1"; shift ;;
esac
out="${1:-out/demo}"
scripts/setup.sh
graspose="${GRASPOSE_BUILD_DIR:-build}/apps/graspose/graspose"
if [[ "$pipeline" == rigid || "$pipeline" == all ]]; then
  objects="${GRASPOSE_DEMO_OBJECTS:-drill,pliers,tool}"
  # shellcheck disable=SC2086
  "$graspose" demo --out "$out/rigid" --objects "$objects" ${GRASPOSE_DEMO_ARGS:-}
  echo "rigid demo: outputs in $out/rigid (demo_report.md, <object>/eval/overlays, <object>/model)"
fi
if [[ "$pipeline" == cloth || "$pipeline" == all ]]; then
  "$graspose" cloth demo --out "$out/cloth"
  echo "cloth demo: outputs in $out/cloth (cloth_demo_report.md, unfold/*/episode_*.png)"
fi
if [[ "$pipeline" == nbv || "$pipeline" == all ]]; then
  # shellcheck disable=SC2086
  "$graspose" nbv demo --out "$out/nbv" ${GRASPOSE_NBV_ARGS:-}
  echo "nbv demo: outputs in $out/nbv (eval/table_5_1.md, eval/fig_5_7.png, train/occ_N/returns.png)"
fi
