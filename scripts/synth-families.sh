#!/usr/bin/env bash
# The pose figures on both scene families of `hdf3d synth` (issue 9): for each family (aisle,
# staging) and sensor (ideal, Kinect-like, ZED2-like), a set of 200 images (10 scenes x 20
# images, seed 101, 640 x 480; the aisle sets are byte for byte those of scripts/synth-tables.sh),
# evaluated with ground-truth boxes and with ground-truth masks (an ideal segmenter), each with
# `--pose paper` and `--pose oriented`, at the paper's parameters (ideal: resolution 1; real
# sensors: resolution 10; height 5 %, ignore_bg true). The Kinect-like sets are also scored on
# the labels within its 5.5 m range.
#
#   scripts/synth-families.sh [OUT_DIR]     (default .cache/synth-families; about 10 minutes)
#
# Prints Markdown: centre error, yaw error (mod 180), 3D IoU and mask IoU, overall and per class;
# the recordings and each run's JSON stay in OUT_DIR (OUT_DIR/FAMILY-SENSOR, OUT_DIR/runs).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
out="${1:-$root/.cache/synth-families}"
mkdir -p "$out/runs"
cargo build --quiet --release --bin hdf3d --manifest-path "$root/Cargo.toml"
bin="$root/target/release/hdf3d"

families="aisle staging"
sensors="ideal kinect stereo"
for family in $families; do
  for sensor in $sensors; do
    if [ ! -f "$out/$family-$sensor/classes.json" ]; then
      "$bin" synth --family "$family" --out "$out/$family-$sensor" --scenes 10 --images 20 \
        --seed 101 --sensor "$sensor" >&2
    fi
  done
done

resolution() { if [ "$1" = ideal ]; then echo 1; else echo 10; fi; }
for family in $families; do
  for sensor in $sensors; do
    res=$(resolution "$sensor")
    for roi in box mask; do
      for pose in paper oriented; do
        name="$family-$sensor-$roi-$pose"
        "$bin" eval --dataset "$out/$family-$sensor" --boxes gt --roi "$roi" --pose "$pose" \
          --resolution "$res" --height-pct 5 --ignore-bg true --json "$out/runs/$name.json" \
          > "$out/runs/$name.txt"
        if [ "$sensor" = kinect ]; then
          "$bin" eval --dataset "$out/$family-$sensor" --boxes gt --roi "$roi" --pose "$pose" \
            --resolution "$res" --height-pct 5 --ignore-bg true --max-depth 5.5 \
            --json "$out/runs/$name-range.json" > "$out/runs/$name-range.txt"
        fi
      done
    done
  done
done

python3 - "$out/runs" <<'PY'
import json, os, sys
runs = sys.argv[1]
CLASSES = ["forklift", "pallet", "pallet_truck", "small_load_carrier", "stillage"]
def load(name):
    with open(os.path.join(runs, name + ".json")) as f:
        r = json.load(f)
    # `--roi mask` writes the detector report, with the filter's metrics under "filter".
    return r.get("filter", r)
def fmt(v, d=2):
    return "-" if v is None else f"{v:.{d}f}"
def row(m):
    return (f"{m['entries']} | {fmt(m['dist_error_m'])} | {fmt(m['yaw_error_deg'], 1)} | "
            f"{fmt(m['iou_3d'])} | {fmt(m['mean_iou'])} | {fmt(m['precision50'])}")
SENSORS = [("ideal", "ideal", ""), ("kinect", "Kinect-like, every label", ""),
           ("kinect", "Kinect-like, labels within 5.5 m", "-range"), ("stereo", "ZED2-like", "")]
print("\n**Overall, ground-truth boxes and masks** (10 scenes x 20 images a set, seed 101)\n")
print("| family | sensor | filter reads | pose | entries | centre err (m) | yaw err (deg) | 3D IoU | mask IoU | prec@50 |")
print("|---|---|---|---|---|---|---|---|---|---|")
for family in ["aisle", "staging"]:
    for sensor, label, suffix in SENSORS:
        for roi, what in [("box", "gt box"), ("mask", "gt mask")]:
            for pose in ["paper", "oriented"]:
                m = load(f"{family}-{sensor}-{roi}-{pose}{suffix}")["overall"]
                print(f"| {family} | {label} | {what} | {pose} | {row(m)} |")
for family in ["aisle", "staging"]:
    for roi, pose in [("box", "paper"), ("mask", "oriented")]:
        r = load(f"{family}-ideal-{roi}-{pose}")
        print(f"\n**{family}, ideal depth, ground-truth {roi}, --pose {pose}, per class**\n")
        print("| class | entries | centre err (m) | yaw err (deg) | 3D IoU | mask IoU | prec@50 |")
        print("|---|---|---|---|---|---|---|")
        for c in CLASSES:
            m = r["per_class"].get(c)
            if m is not None:
                print(f"| {c} | {row(m)} |")
        print(f"| Overall | {row(r['overall'])} |")
PY
