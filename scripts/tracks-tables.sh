#!/usr/bin/env bash
# The tracking tables of the README ("Tracks", "Where the tracks stand") and
# docs/tracks-notes.md: both scene families, the three sensor models, 3 scenes x 60 images at
# 640 x 480 with up to 3 movers a scene, scored with `hdf3d eval --tracks` on ground-truth boxes
# with the daemon's pose and depth gate (`--pose amodal --depth-gate floor`; DEPTH_GATE=off for
# the figures without the gate). Writes .cache/tracks/FAMILY-SENSOR/ (again when the generator
# changed: .synth-stamp) and their eval JSON. HDF3D_BIN=path/to/hdf3d uses a binary already
# built instead of a release build. SEED=N OUT=DIR gives another seed's sets (SEED=22 SCENES=6
# OUT=.cache/tracks2: the second, larger sets docs/tracks-notes.md's association figures pool
# with these). VELOCITY_FIT=false publishes the motion filter's velocity instead of the fitted
# one (`--velocity-fit`, on by default as in the daemon; docs/tracks-notes.md, parts five and
# six).
set -euo pipefail
cd "$(dirname "$0")/.."
bin="${HDF3D_BIN:-}"
if [ -z "$bin" ]; then
    cargo build --release --quiet --bin hdf3d
    bin=target/release/hdf3d
fi
gate="${DEPTH_GATE:-floor}"
velocity_fit="${VELOCITY_FIT:-true}"
suffix=""
[ "$velocity_fit" = false ] && suffix="-nofit"
out="${OUT:-.cache/tracks}"
seed="${SEED:-21}"
scenes="${SCENES:-3}"
mkdir -p "$out"
# A set is written again when its synth command, or the last commit that changed the generator
# (src/synth), differs from the one that wrote it: a set from an older generator (before movers
# were placed in sight of the camera, say) is not scored as this one's.
synth_rev="$(git log -1 --format=%H -- src/synth 2>/dev/null || true)"
for family in aisle staging; do
    for sensor in ideal kinect stereo; do
        set_dir="$out/$family-$sensor"
        args=(--family "$family" --sensor "$sensor" --scenes "$scenes" --images 60 --movers 3
            --seed "$seed")
        stamp="${synth_rev:-unknown} ${args[*]}"
        if [ "$(cat "$set_dir/.synth-stamp" 2>/dev/null)" != "$stamp" ]; then
            rm -rf "$set_dir"
            "$bin" synth --out "$set_dir" "${args[@]}"
            echo "$stamp" >"$set_dir/.synth-stamp"
        fi
        "$bin" eval --dataset "$set_dir" --boxes gt --pose amodal --depth-gate "$gate" --tracks \
            --velocity-fit "$velocity_fit" \
            --json "$out/$family-$sensor-gate-$gate$suffix.json" | sed -n '/^Tracks:/,$p' | tail -1 |
            sed "s/^Overall/$family $sensor/"
    done
done
