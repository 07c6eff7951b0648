#!/usr/bin/env bash
# The tracking table of the README ("Tracks"): both scene families, the three sensor models,
# 3 scenes x 60 images at 640 x 480 with up to 3 movers a scene, scored with `hdf3d eval
# --tracks` on ground-truth boxes. Writes .cache/tracks/FAMILY-SENSOR/ and their eval JSON.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet --bin hdf3d
bin=target/release/hdf3d
out=.cache/tracks
mkdir -p "$out"
for family in aisle staging; do
    for sensor in ideal kinect stereo; do
        set_dir="$out/$family-$sensor"
        [ -d "$set_dir" ] || "$bin" synth --out "$set_dir" --family "$family" --sensor "$sensor" \
            --scenes 3 --images 60 --movers 3 --seed 21
        "$bin" eval --dataset "$set_dir" --boxes gt --pose amodal --tracks \
            --json "$out/$family-$sensor.json" | sed -n '/^Tracks:/,$p' | tail -1 |
            sed "s/^Overall/$family $sensor/"
    done
done
