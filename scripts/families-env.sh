# Sourced by the table scripts that score the sets of scripts/synth-families.sh
# (`. scripts/families-env.sh RUNS_NAME "$@"`): sets `root` (the repository), `out` (the sets'
# directory: the caller's first argument, default .cache/synth-families; the sets generated
# there if missing), `bin` (HDF3D_BIN, or a release build) and `runs` (OUT/RUNS_NAME, created).
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="${2:-$root/.cache/synth-families}"
if [ ! -f "$out/staging-stereo/classes.json" ]; then
  "$root/scripts/synth-families.sh" "$out" >/dev/null
fi
bin="${HDF3D_BIN:-}"
if [ -z "$bin" ]; then
  cargo build --quiet --release --bin hdf3d --manifest-path "$root/Cargo.toml"
  bin="$root/target/release/hdf3d"
fi
runs="$out/$1"
mkdir -p "$runs"
