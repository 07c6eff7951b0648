#!/usr/bin/env bash
# The perception core (filter + paper pose) against the NumPy reference on the same crops, in
# one run: scripts/bench_vs_numpy.py on each dataset given, or on three generated recordings
# (ideal, Kinect-like, ZED2-like; 2 scenes x 10 images at 640 x 480, seed 7) by default.
#
#   scripts/bench-vs-numpy.sh [DATASET ...]      (about a minute)
#
# Paper mode r = 1, h = 5 %, ignore_bg. Needs Python 3 with numpy and pillow (installed here if
# missing). The ratio is the speed goal of issue 8 (>= 30x).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cargo build --quiet --release --bin hdf3d --manifest-path "$root/Cargo.toml"
bin="$root/target/release/hdf3d"
python3 -c "import numpy, PIL" 2>/dev/null || python3 -m pip install --quiet numpy pillow >&2
if [ "$#" -eq 0 ]; then
  out="$root/.cache/bench-vs-numpy"
  mkdir -p "$out"
  for sensor in ideal kinect stereo; do
    if [ ! -f "$out/$sensor/classes.json" ]; then
      "$bin" synth --out "$out/$sensor" --scenes 2 --images 10 --seed 7 --sensor "$sensor" >&2
    fi
    set -- "$@" "$out/$sensor"
  done
fi
# One core, as the goal is stated.
exec taskset -c 0 python3 "$root/scripts/bench_vs_numpy.py" "$bin" "$@"
