#!/usr/bin/env bash
# The README's screenshot, made here: docs/dashboard.png, the fleet dashboard in headless
# Chromium (tests/js/dashboard_check.js, the browser test's own driver) with two cameras of the
# demo recording on one daemon, after a refused settings change. The Foxglove app cannot run on
# a machine without internet, so there is no screenshot of it (README says so).
#
#   scripts/screenshots.sh          # needs scripts/test-deps.sh (it runs it)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
scripts/test-deps.sh
cargo build --quiet
bin="$root/target/debug/hdf3d"

demo="$root/.cache/demo"
if [ ! -f "$demo/classes.json" ]; then
  tmp="$root/.cache/demo.tmp"
  rm -rf "$tmp"
  mkdir -p "$root/.cache"
  "$bin" synth --out "$tmp" --scenes 1 --images 40 --seed 7 --sensor kinect >&2
  mv "$tmp" "$demo"
fi

free_port() { python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
endpoint="tcp/127.0.0.1:$(free_port)"
work="$(mktemp -d)"
pids=""
cleanup() {
  for pid in $pids; do kill -TERM "$pid" 2>/dev/null || true; done
  for pid in $pids; do wait "$pid" 2>/dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT INT TERM

cat >"$work/hdf3d.toml" <<TOML
state_file = "$work/state.json"
[zenoh]
listen = ["$endpoint"]
[[cameras]]
robot = "robot-1"
camera = "front"
source = { type = "recorded", dataset = "$demo", loop = true, rate_hz = 10 }
[[cameras]]
robot = "robot-2"
camera = "front"
source = { type = "recorded", dataset = "$demo", scene = 1, loop = true, rate_hz = 10 }
TOML
RUST_LOG=warn "$bin" run --config "$work/hdf3d.toml" &
pids="$!"
for _ in $(seq 1 40); do
  "$bin" status robot-2/front --connect "$endpoint" --timeout 0.5 >/dev/null 2>&1 && break
done
RUST_LOG=warn "$bin" dashboard --listen 127.0.0.1:0 --connect "$endpoint" >"$work/dash.out" &
pids="$! $pids"
for _ in $(seq 1 50); do
  grep -q "dashboard on" "$work/dash.out" 2>/dev/null && break
  sleep 0.1
done
url="$(sed -n 's/^dashboard on //p' "$work/dash.out" | head -1)"
sleep 2 # a few status rounds, so fps and latency are filled in
mkdir -p docs
NODE_PATH="$root/.cache/test-deps/node/node_modules" node tests/js/dashboard_check.js \
  "$url" "$(command -v chromium)" 2 robot-1/front "classes.pallet.resolution=-1" \
  "classes.pallet.resolution=1" "$root/docs/dashboard.png" >/dev/null
echo "wrote docs/dashboard.png" >&2
