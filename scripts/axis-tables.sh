#!/usr/bin/env bash
# The length-axis table of docs/pose-notes.md ("A track holds its length axis"): every set of
# scripts/synth-families.sh (aisle and staging x ideal, Kinect-like, ZED2-like; generated there
# if missing), scored with ground-truth masks (an ideal segmenter) and ground-truth boxes, the
# daemon's pose and depth gate (`--pose amodal --depth-gate floor`) and its tracker (`--tracks`),
# with `--hold-length-axis false` and `true`, at the paper's parameters (ideal: resolution 1;
# real sensors: 10; height 5 %, ignore_bg). The pose figures are those of the boxes the daemon
# publishes (turned ones included).
#
#   scripts/axis-tables.sh [OUT_DIR]     (default .cache/synth-families; ~2 min once generated)
#   HDF3D_BIN=path/to/hdf3d scripts/axis-tables.sh   (a binary already built: no release build)
#
# Prints a Markdown table; each run's JSON stays in OUT_DIR/axis-runs.
set -euo pipefail
. "$(dirname "$0")/families-env.sh" axis-runs "$@"

jobs=()
for family in aisle staging; do
  for sensor in ideal kinect stereo; do
    res=10
    [ "$sensor" = ideal ] && res=1
    for roi in mask box; do
      for hold in false true; do
        name="$family-$sensor-$roi-$hold"
        # Runs already made are kept (delete OUT_DIR/axis-runs to redo them).
        [ -f "$runs/$name.json" ] && continue
        jobs+=("$bin eval --dataset $out/$family-$sensor --boxes gt --roi $roi --pose amodal \
          --depth-gate floor --resolution $res --height-pct 5 --ignore-bg true --tracks \
          --hold-length-axis $hold --json $runs/$name.json > $runs/$name.txt")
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
    return r.get("filter", r)["overall"], r["tracks"]
def pair(a, b, d):
    f = lambda v: "-" if v is None else f"{v:.{d}f}"
    return f"{f(a)} -> {f(b)}"
SENSORS = [("ideal", "ideal"), ("kinect", "Kinect-like"), ("stereo", "ZED2-like")]
for roi, what in [("mask", "ground-truth masks"), ("box", "ground-truth boxes")]:
    print(f"\n**With {what}**, hold_length_axis off -> on\n")
    print("| family | sensor | centre err (m) | yaw err (deg) | 3D IoU | IDF1 | id switches / 100 |")
    print("|---|---|---|---|---|---|---|")
    for family in ["aisle", "staging"]:
        for sensor, label in SENSORS:
            (a, ta), (b, tb) = (load(f"{family}-{sensor}-{roi}-{h}") for h in ["false", "true"])
            cells = [pair(a["dist_error_m"], b["dist_error_m"], 3),
                     pair(a["yaw_error_deg"], b["yaw_error_deg"], 1),
                     pair(a["iou_3d"], b["iou_3d"], 3),
                     pair(ta["idf1"], tb["idf1"], 3),
                     pair(ta["id_switches_per_100"], tb["id_switches_per_100"], 2)]
            print(f"| {family} | {label} | " + " | ".join(cells) + " |")
PY
