#!/usr/bin/env bash
# The amodal pose beside paper and oriented mode on both scene families (issue 9): every set of
# scripts/synth-families.sh (aisle and staging x ideal, Kinect-like, ZED2-like; generated there
# if missing), scored with ground-truth boxes and ground-truth masks (an ideal segmenter), with
#   paper              --pose paper (the paper's, floor off)
#   oriented           --pose oriented
#   amodal             --pose amodal (the daemon's default), floor removal off: up from a
#                      RANSAC floor fitted on each frame for the pose alone
#   amodal+floor       --pose amodal --floor ransac: the same, and floor removal for forklift,
#                      pallet_truck, stillage
#   amodal+gate        --pose amodal --depth-gate floor: amodal with the depth gate (the
#                      daemon's default: its settings' pose and depth_gate)
#   gate+floor-out     --pose amodal --depth-gate floor-out: the same, and the floor left out
#                      of every box read whole
# at the paper's parameters (ideal: resolution 1; real sensors: 10; height 5 %, ignore_bg).
# The Kinect-like sets also within its 5.5 m range. 3D IoU is the gravity-aligned one (in the
# recording's floor frame), yaw error modulo 180 degrees on that floor.
#
#   scripts/amodal-tables.sh [OUT_DIR]     (default .cache/synth-families; ~15 min on 2 cores)
#   HDF3D_BIN=path/to/hdf3d scripts/amodal-tables.sh   (a binary already built: no release build)
#
# Prints Markdown tables; each run's JSON stays in OUT_DIR/amodal-runs.
set -euo pipefail
. "$(dirname "$0")/families-env.sh" amodal-runs "$@"

jobs=()
for family in aisle staging; do
  for sensor in ideal kinect stereo; do
    res=10
    [ "$sensor" = ideal ] && res=1
    for roi in box mask; do
      for mode in paper oriented amodal amodal+floor amodal+gate gate+floor-out; do
        case "$mode" in
          amodal+floor) args="--pose amodal --floor ransac" ;;
          amodal+gate) args="--pose amodal --depth-gate floor" ;;
          gate+floor-out) args="--pose amodal --depth-gate floor-out" ;;
          *) args="--pose $mode" ;;
        esac
        for range in all near; do
          [ "$range" = near ] && [ "$sensor" != kinect ] && continue
          extra=""
          [ "$range" = near ] && extra="--max-depth 5.5"
          name="$family-$sensor-$roi-$mode-$range"
          # Runs already made are kept (delete OUT_DIR/amodal-runs to redo them).
          [ -f "$runs/$name.json" ] && continue
          jobs+=("$bin eval --dataset $out/$family-$sensor --boxes gt --roi $roi $args \
            --resolution $res --height-pct 5 --ignore-bg true $extra \
            --json $runs/$name.json > $runs/$name.txt")
        done
      done
    done
  done
done
[ "${#jobs[@]}" -eq 0 ] || printf '%s\n' "${jobs[@]}" | xargs -P "${JOBS:-2}" -I{} sh -c '{}'

python3 - "$runs" <<'PY'
import json, os, sys
runs = sys.argv[1]
def load(name):
    with open(os.path.join(runs, name + ".json")) as f:
        r = json.load(f)
    return r.get("filter", r)
def cell(m):
    f = lambda v, d: "-" if v is None else f"{v:.{d}f}"
    return f"{f(m['dist_error_m'], 2)} / {f(m['yaw_error_deg'], 1)} / {f(m['iou_3d'], 2)}"
MODES = ["paper", "oriented", "amodal", "amodal+floor", "amodal+gate", "gate+floor-out"]
SENSORS = [("ideal", "all", "ideal"), ("kinect", "all", "Kinect-like"),
           ("kinect", "near", "Kinect-like, <= 5.5 m"), ("stereo", "all", "ZED2-like")]
for roi, what in [("mask", "ground-truth masks"), ("box", "ground-truth boxes")]:
    print(f"\n**With {what}**: centre error (m) / yaw error (deg) / 3D IoU\n")
    print("| family | sensor | " + " | ".join(MODES) + " |")
    print("|---|---|" + "---|" * len(MODES))
    for family in ["aisle", "staging"]:
        for sensor, rng, label in SENSORS:
            cells = [cell(load(f"{family}-{sensor}-{roi}-{m}-{rng}")["overall"]) for m in MODES]
            print(f"| {family} | {label} | " + " | ".join(cells) + " |")
for family in ["aisle", "staging"]:
    for roi in ["mask", "box"]:
        r = load(f"{family}-ideal-{roi}-amodal+gate-all")
        print(f"\n**{family}, ideal, ground-truth {roi}, amodal+gate, per class**: centre / yaw / 3D IoU\n")
        print("| class | entries | centre err (m) | yaw err (deg) | 3D IoU |")
        print("|---|---|---|---|---|")
        for c, m in r["per_class"].items():
            print(f"| {c} | {m['entries']} | " + " | ".join(cell(m).split(" / ")) + " |")
PY
