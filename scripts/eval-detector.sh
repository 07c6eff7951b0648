#!/usr/bin/env bash
# The shipped detector's figures (models/README.md): box and mask AP@50 and the filter's figures
# with the model's masks, against the same with ground-truth masks, on held-out synthetic sets
# (seeds 9001 / 9002: never used in training, which uses 1001-1006), both families, in the
# plain generator's look and randomised. Ideal depth, so that the figures are the detector's.
#
#   scripts/eval-detector.sh [MODEL.onnx]      # default models/hdf3d-yolo11n-seg.onnx
#
# HDF3D_BIN=path/to/hdf3d uses a binary already built instead of a release build.
#
# Writes .cache/eval-detector/{FAMILY}-{plain,random}/ (the sets, once) and
# .cache/eval-detector/{FAMILY}-{plain,random}-{model,gt}.json, and prints one table.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
model="${1:-models/hdf3d-yolo11n-seg.onnx}"
out="$root/.cache/eval-detector"
mkdir -p "$out"
bin="${HDF3D_BIN:-}"
if [ -z "$bin" ]; then
    cargo build --release --quiet --bin hdf3d
    bin="$root/target/release/hdf3d"
fi
ORT_DYLIB_PATH="$(scripts/fetch-ort.sh)"
export ORT_DYLIB_PATH

rows=()
for spec in aisle:9001 staging:9002; do
    family="${spec%%:*}"
    seed="${spec##*:}"
    for look in plain random; do
        set_dir="$out/$family-$look"
        if [ ! -f "$set_dir/classes.json" ]; then
            flag=()
            [ "$look" = random ] && flag=(--randomise)
            "$bin" synth --out "$set_dir" --family "$family" --scenes 2 --images 20 \
                --seed "$seed" --sensor ideal "${flag[@]}" > /dev/null
        fi
        "$bin" eval --dataset "$set_dir" --boxes model --model "$model" --roi mask \
            --json "$out/$family-$look-model.json" > /dev/null
        "$bin" eval --dataset "$set_dir" --boxes gt --roi mask \
            --json "$out/$family-$look-gt.json" > /dev/null
        rows+=("$family-$look")
    done
done

python3 - "$out" "${rows[@]}" <<'EOF'
import json, sys
out, rows = sys.argv[1], sys.argv[2:]
def f(v, d=3):
    return "-" if v is None else f"{v:.{d}f}"
print("| set | box AP50 | mask AP50 | detections | missed | mean IoU, model / GT masks | dist. error m | 3D IoU |")
print("| --- | --- | --- | --- | --- | --- | --- | --- |")
for r in rows:
    m = json.load(open(f"{out}/{r}-model.json"))
    g = json.load(open(f"{out}/{r}-gt.json"))
    ap = lambda k: (m.get(k) or {}).get("mean")
    mo, go = m["overall"], g["overall"]
    print(f"| {r} | {f(ap('box_ap50'))} | {f(ap('mask_ap50'))} | {m['detections']} | "
          f"{m['missed_instances']} | {f(mo.get('mean_iou'), 2)} / {f(go.get('mean_iou'), 2)} | "
          f"{f(mo.get('dist_error_m'), 2)} / {f(go.get('dist_error_m'), 2)} | "
          f"{f(mo.get('iou_3d'), 2)} / {f(go.get('iou_3d'), 2)} |")
EOF
