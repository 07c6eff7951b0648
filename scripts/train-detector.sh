#!/usr/bin/env bash
# Trains the shipped detector: YOLO11n-seg from `yolo11n-seg.yaml` (no pretrained weights) on a
# domain-randomised synthetic set from `hdf3d synth --randomise --yolo`, then exports it to ONNX
# at the fixed input size. One command; run again to resume (Ultralytics `resume=True` from the
# run's last.pt, written every epoch).
#
#   scripts/train-detector.sh                 # data (once), train, export
#   HDF3D_TRAIN_DIR=/somewhere scripts/train-detector.sh
#   nohup nice -n 19 scripts/train-detector.sh > /work/main/.cache/training/train.log 2>&1 &
#
# Environment (defaults in brackets):
#   HDF3D_TRAIN_DIR   where data, runs and exports go [.cache/training]
#   HDF3D_IMGSZ       training and export input size, pixels [320]
#   HDF3D_EPOCHS      total epochs of the run [30]
#   HDF3D_BATCH       batch size [16]
#   HDF3D_DEVICE      torch device: cpu, 0 (first GPU) [cpu]
#   HDF3D_WORKERS     data loader workers [2]
#   HDF3D_SCENES      scenes per family x sensor [20], HDF3D_IMAGES images per scene [20]
#   HDF3D_EXPORT_ONLY 1: skip training, export the run's best.pt (or last.pt)
#   HDF3D_BIN         an hdf3d binary to generate the data with [build target/release/hdf3d]
#
# Data: for each family (aisle, staging) and sensor (ideal, kinect, stereo) one seed (see
# SEEDS below: 1001-1006, never used for evaluation), SCENES scenes of IMAGES images at
# 640 x 480, the last scene of each to `val`. Held-out evaluation sets use other seeds
# (scripts/eval-detector.sh: 9001, 9002).
#
# Determinism: `seed=0 deterministic=True`, the data a pure function of the seeds; threads and
# data loader order can still make CPU runs differ in the last digits.
set -euo pipefail

root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
train_dir="${HDF3D_TRAIN_DIR:-$root/.cache/training}"
mkdir -p "$train_dir"
train_dir="$(cd "$train_dir" && pwd)"
imgsz="${HDF3D_IMGSZ:-320}"
epochs="${HDF3D_EPOCHS:-30}"
batch="${HDF3D_BATCH:-16}"
device="${HDF3D_DEVICE:-cpu}"
workers="${HDF3D_WORKERS:-2}"
scenes="${HDF3D_SCENES:-20}"
images="${HDF3D_IMAGES:-20}"
venv="$root/.cache/yolo-venv"
data="$train_dir/data"
run_name="yolo11n-seg-${imgsz}"

# 1. The Python environment, once.
if [ ! -x "$venv/bin/python" ] || ! "$venv/bin/python" -c 'import ultralytics, torch' 2>/dev/null; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install -q --upgrade pip
    "$venv/bin/pip" install -q -r "$root/scripts/train/requirements.txt"
fi

# 2. The data, once (a finished set has data/.complete).
if [ ! -f "$data/.complete" ]; then
    bin="${HDF3D_BIN:-}"
    if [ -z "$bin" ]; then
        cargo build --release --quiet
        bin="$root/target/release/hdf3d"
    fi
    rm -rf "$data"
    seed=1001
    for family in aisle staging; do
        for sensor in ideal kinect stereo; do
            "$bin" synth --out "$data" --family "$family" --sensor "$sensor" \
                --scenes "$scenes" --images "$images" --seed "$seed" \
                --randomise --yolo --val-scenes 1
            seed=$((seed + 1))
        done
    done
    touch "$data/.complete"
fi

# 3. Train (or resume), 4. export.
export HDF3D_TRAIN_DIR="$train_dir" HDF3D_IMGSZ="$imgsz" HDF3D_EPOCHS="$epochs" \
    HDF3D_BATCH="$batch" HDF3D_DEVICE="$device" HDF3D_WORKERS="$workers" \
    HDF3D_RUN_NAME="$run_name" HDF3D_DATA="$data/data.yaml"
export YOLO_OFFLINE=1
"$venv/bin/python" "$root/scripts/train/train.py"
