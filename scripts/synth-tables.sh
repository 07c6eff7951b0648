#!/usr/bin/env bash
# The paper's Tables 2, 3, 5 and 7 on generated recordings: an ideal, a Kinect-like and a
# ZED2-like set of 200 images each (10 scenes x 20 images, seed 101), evaluated with
# ground-truth boxes and the paper's parameters for each (ideal: resolution 1; real sensors:
# resolution 10; height 5 %, ignore_bg true), beside the paper's numbers, plus our options.
#
#   scripts/synth-tables.sh [OUT_DIR]      (default .cache/synth-tables; about 3 minutes)
#
# Prints Markdown; the recordings, JSON and per-instance CSVs stay in OUT_DIR.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
out="${1:-$root/.cache/synth-tables}"
mkdir -p "$out"
cargo build --quiet --release --bin hdf3d --manifest-path "$root/Cargo.toml"
bin="$root/target/release/hdf3d"

for sensor in ideal kinect stereo; do
  if [ ! -f "$out/$sensor/classes.json" ]; then
    "$bin" synth --out "$out/$sensor" --scenes 10 --images 20 --seed 101 --sensor "$sensor" >&2
  fi
done

# name dataset resolution [extra eval flags...]
eval_one() {
  local name=$1 sensor=$2 res=$3
  shift 3
  "$bin" eval --dataset "$out/$sensor" --boxes gt --resolution "$res" --height-pct 5 \
    --ignore-bg true --json "$out/$name.json" "$@" > "$out/$name.txt"
}
eval_one ideal ideal 1 --per-instance "$out/ideal.csv"
big="forklift,pallet_truck,stillage"
all="forklift,pallet,pallet_truck,small_load_carrier,stillage"
eval_one ideal-floor ideal 1 --floor extrinsics --floor-classes "$all"
eval_one ideal-oriented ideal 1 --pose oriented
eval_one ideal-mask ideal 1 --roi mask
eval_one ideal-floor-big ideal 1 --floor ransac --floor-classes "$big"
eval_one ideal-window ideal 1 --height-window pallet=0.2
eval_one ideal-both ideal 1 --floor ransac --floor-classes "$big" --height-window pallet=0.2
eval_one kinect kinect 10 --per-instance "$out/kinect.csv"
eval_one kinect-range kinect 10 --max-depth 5.5
eval_one kinect-range-floor kinect 10 --max-depth 5.5 --floor extrinsics --floor-classes "$all"
eval_one kinect-range-floor-big kinect 10 --max-depth 5.5 --floor ransac --floor-classes "$big"
eval_one kinect-range-window kinect 10 --max-depth 5.5 --height-window pallet=0.2
eval_one kinect-range-both kinect 10 --max-depth 5.5 --floor ransac --floor-classes "$big" \
  --height-window pallet=0.2
eval_one stereo stereo 10 --per-instance "$out/stereo.csv"
eval_one stereo-floor stereo 10 --floor extrinsics --floor-classes "$all"
eval_one stereo-floor-big stereo 10 --floor ransac --floor-classes "$big"
eval_one stereo-window stereo 10 --height-window pallet=0.2
eval_one stereo-both stereo 10 --floor ransac --floor-classes "$big" --height-window pallet=0.2
"$bin" sweep --dataset "$out/ideal" --json "$out/sweep-ideal.json" > "$out/sweep-ideal.txt"

python3 - "$out" <<'PY'
import json, os, sys
out = sys.argv[1]
CLASSES = ["forklift", "pallet", "pallet_truck", "small_load_carrier", "stillage"]
# The paper's Tables 3 (Isaac Sim), 5 (ZED2) and 7 (Azure Kinect):
# entries, distance error (m), mean IoU, mAP@50, FP.
PAPER = {
    "ideal": {"forklift": (120, .13, .95, .96, 3), "pallet": (64, .20, .84, .95, 1),
              "pallet_truck": (72, .16, .87, .90, 4), "small_load_carrier": (94, .09, .93, .99, 0),
              "stillage": (90, .12, .94, .98, 2), "Overall": (440, .14, .90, .95, 10)},
    "stereo": {"forklift": (10, .26, .73, .60, 3), "pallet": (87, .04, .72, .70, 25),
               "pallet_truck": (10, .55, .84, .30, 6), "small_load_carrier": (18, .02, .85, .89, 1),
               "stillage": (6, .02, .90, .83, 0), "Overall": (131, .09, .76, .67, 35)},
    "kinect": {"forklift": (4, .37, .87, .75, 0), "pallet": (50, .11, .76, .54, 17),
               "pallet_truck": (8, .48, .76, .13, 3), "small_load_carrier": (11, .06, .87, .91, 0),
               "stillage": (6, .24, .86, .83, 0), "Overall": (79, .16, .80, .63, 20)},
}
def load(name):
    with open(os.path.join(out, name + ".json")) as f:
        r = json.load(f)
    # `--roi mask` writes the detector report, with the filter's metrics under "filter".
    return r.get("filter", r)
def fmt(v, d=2):
    return "-" if v is None else f"{v:.{d}f}"
def table(title, name, paper):
    r = load(name)
    print(f"\n**{title}** (`{name}`; paper's numbers in brackets)\n")
    print("| class | entries | dist. error (m) | mean IoU | prec@50 | FP | empty | yaw err (deg) | 3D IoU |")
    print("|---|---|---|---|---|---|---|---|---|")
    rows = [(c, r["per_class"].get(c)) for c in CLASSES] + [("Overall", r["overall"])]
    for c, m in rows:
        if m is None:
            continue
        p = paper.get(c) if paper else None
        b = (lambda i, d=2: f" [{p[i]:.{d}f}]" if p else "")
        bi = (lambda i: f" [{p[i]}]" if p else "")
        print(f"| {c} | {m['entries']}{bi(0)} | {fmt(m['dist_error_m'])}{b(1)} | "
              f"{fmt(m['mean_iou'])}{b(2)} | {fmt(m['precision50'])}{b(3)} | {m['fp']}{bi(4)} | "
              f"{m['empty_masks']} | {fmt(m['yaw_error_deg'], 1)} | {fmt(m['iou_3d'])} |")
def overall(title, names):
    print(f"\n**{title}**\n")
    print("| run | entries | dist. error (m) | mean IoU | prec@50 | FP | yaw err (deg) | 3D IoU |")
    print("|---|---|---|---|---|---|---|---|")
    for label, name in names:
        m = load(name)["overall"]
        print(f"| {label} | {m['entries']} | {fmt(m['dist_error_m'])} | {fmt(m['mean_iou'])} | "
              f"{fmt(m['precision50'])} | {m['fp']} | {fmt(m['yaw_error_deg'], 1)} | {fmt(m['iou_3d'])} |")
table("Ideal depth, resolution 1 (beside Table 3, Isaac Sim)", "ideal", PAPER["ideal"])
table("ZED2-like stereo, resolution 10 (beside Table 5, ZED2)", "stereo", PAPER["stereo"])
table("Kinect-like ToF, resolution 10, every label (beside Table 7, Azure Kinect)", "kinect", PAPER["kinect"])
table("Kinect-like ToF, resolution 10, labels within the 5.5 m range", "kinect-range", PAPER["kinect"])
overall("Our options against paper mode (overall rows)", [
    ("ideal, paper mode", "ideal"),
    ("ideal, --pose oriented", "ideal-oriented"),
    ("ideal, --floor extrinsics for every class", "ideal-floor"),
    ("ideal, --floor ransac for forklift, pallet_truck, stillage", "ideal-floor-big"),
    ("ideal, --height-window pallet=0.2", "ideal-window"),
    ("ideal, both (floor for the three, window for pallets)", "ideal-both"),
    ("ideal, --roi mask (ground-truth mask: an ideal segmenter)", "ideal-mask"),
    ("stereo, paper mode", "stereo"),
    ("stereo, --floor extrinsics for every class", "stereo-floor"),
    ("stereo, --floor ransac for forklift, pallet_truck, stillage", "stereo-floor-big"),
    ("stereo, --height-window pallet=0.2", "stereo-window"),
    ("stereo, both", "stereo-both"),
    ("kinect <= 5.5 m, paper mode", "kinect-range"),
    ("kinect <= 5.5 m, --floor extrinsics for every class", "kinect-range-floor"),
    ("kinect <= 5.5 m, --floor ransac for forklift, pallet_truck, stillage", "kinect-range-floor-big"),
    ("kinect <= 5.5 m, --height-window pallet=0.2", "kinect-range-window"),
    ("kinect <= 5.5 m, both", "kinect-range-both"),
])
s = load("sweep-ideal")
print("\n**Sensitivity grid on the ideal set** (beside Table 2)\n")
print("| resolution | height % | ignore_bg | mean IoU | prec@50 | FP |")
print("|---|---|---|---|---|---|")
for g in s["grid"]:
    m = g["overall"]
    print(f"| {g['resolution']:g} | {g['max_height_percentage']:g} | {g['ignore_bg']} | "
          f"{fmt(m['mean_iou'])} | {fmt(m['precision50'])} | {m['fp']} |")
PY
