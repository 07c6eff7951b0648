#!/usr/bin/env bash
# `make demo`: the hdf3d daemon on a demo recording, its detections printed by `hdf3d watch`.
#
# Self-contained on a fresh clone (Rust and Python 3 needed): builds the release binary,
# generates the demo recording with `hdf3d synth` into .cache/demo if it is missing (falling back
# to the committed fixture tests/data/bop_small when synth is not available), starts the daemon
# in the background on it (looping) with the shipped detector models/hdf3d-yolo11n-seg.onnx (its
# masks read by the filter; the ONNX Runtime library is fetched; see models/README.md for how good
# it is), or HDF3D_DEMO_DETECTOR: ground_truth (the recording's own boxes, every score 1.00) or
# another .onnx model; watches the detections for ~12 s, changes a filter parameter remotely
# half-way, prints the camera's status,
# and stops both cleanly. It ends by itself. The daemon runs two cameras (robot-1/front and
# robot-2/front) on the recording, serves the live Foxglove view (HDF3D_DEMO_FOXGLOVE, default
# 127.0.0.1:8765) and publishes images; `hdf3d dashboard` serves the fleet dashboard
# (HDF3D_DEMO_DASHBOARD, default 127.0.0.1:8080). Both addresses are printed; set
# HDF3D_DEMO_SECONDS=300 to have time to open them.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"

seconds="${HDF3D_DEMO_SECONDS:-12}"
export RUST_LOG="${RUST_LOG:-warn,hdf3d=info}"
detector="${HDF3D_DEMO_DETECTOR:-models/hdf3d-yolo11n-seg.onnx}"
foxglove="${HDF3D_DEMO_FOXGLOVE:-127.0.0.1:8765}"
dashboard_addr="${HDF3D_DEMO_DASHBOARD:-127.0.0.1:8080}"

echo "== building hdf3d (release)" >&2
cargo build --release --quiet
bin="$root/target/release/hdf3d"

yolo=""
if [ "$detector" != "ground_truth" ]; then
  ORT_DYLIB_PATH="$(scripts/fetch-ort.sh)"
  export ORT_DYLIB_PATH
  # The YOLO thresholds from the daemon config: NMS at IoU 0.5 merges the shipped model's
  # overlapping duplicates of one forklift.
  yolo='yolo = { confidence = 0.25, iou = 0.5 }'
fi

demo="$root/.cache/demo"
if [ ! -f "$demo/classes.json" ]; then
  echo "== generating the demo recording in .cache/demo" >&2
  tmp="$root/.cache/demo.tmp"
  rm -rf "$tmp"
  mkdir -p "$root/.cache"
  if "$bin" synth --out "$tmp" --scenes 1 --images 40 --seed 7 --sensor kinect >&2; then
    mv "$tmp" "$demo"
  else
    rm -rf "$tmp"
    echo "== hdf3d synth is not available: using the committed fixture tests/data/bop_small" >&2
    demo="$root/tests/data/bop_small"
  fi
fi

port="$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
endpoint="tcp/127.0.0.1:$port"
work="$(mktemp -d)"
daemon=""
watcher=""
dashboard=""
cleanup() {
  for pid in $watcher $dashboard $daemon; do
    kill -TERM "$pid" 2>/dev/null || true
  done
  for pid in $watcher $dashboard $daemon; do
    wait "$pid" 2>/dev/null || true
  done
  rm -rf "$work"
}
trap cleanup EXIT INT TERM

cat >"$work/hdf3d.toml" <<TOML
state_file = "$work/state.json"
[zenoh]
listen = ["$endpoint"]
[images]
publish = true
[[cameras]]
robot = "robot-1"
camera = "front"
detector = "$detector"
$yolo
source = { type = "recorded", dataset = "$demo", loop = true, rate_hz = 10 }
[[cameras]]
robot = "robot-2"
camera = "front"
detector = "$detector"
$yolo
source = { type = "recorded", dataset = "$demo", loop = true, rate_hz = 10 }
TOML
echo "== hdf3d run --config (robot-1/front, robot-2/front on ${demo#"$root"/}, --detector $detector) --foxglove $foxglove" >&2
"$bin" run --config "$work/hdf3d.toml" --foxglove "$foxglove" &
daemon=$!

# Wait for the daemon to answer (at most ~10 s).
for _ in $(seq 1 20); do
  if "$bin" status robot-1/front --connect "$endpoint" --timeout 0.5 >/dev/null 2>&1; then
    break
  fi
  if ! kill -0 "$daemon" 2>/dev/null; then
    echo "the daemon stopped" >&2
    exit 1
  fi
done

echo "== hdf3d dashboard --listen $dashboard_addr --connect $endpoint" >&2
"$bin" dashboard --listen "$dashboard_addr" --connect "$endpoint" >/dev/null &
dashboard=$!
echo "== Foxglove live view: ws://$foxglove (Foxglove app: Open connection > Foxglove WebSocket; layout deploy/foxglove-layout.json)"
echo "== fleet dashboard:    http://$dashboard_addr/"

echo "== hdf3d watch --connect $endpoint (for ${seconds} s)" >&2
"$bin" watch --connect "$endpoint" --duration "$seconds" &
watcher=$!

sleep "$((seconds / 2))"
echo "== hdf3d config set robot-1/front classes.pallet.resolution=10" >&2
"$bin" config set robot-1/front classes.pallet.resolution=10 --connect "$endpoint" >&2

wait "$watcher"
watcher=""
kill -TERM "$dashboard"
wait "$dashboard" || true
dashboard=""
echo "== hdf3d status robot-1/front" >&2
"$bin" status robot-1/front --connect "$endpoint"

echo "== stopping the daemon (SIGTERM)" >&2
kill -TERM "$daemon"
wait "$daemon"
daemon=""
echo "== done" >&2
