#!/usr/bin/env bash
# The work one iteration of a `filter` benchmark row takes, counted rather than timed: wall
# times on a shared 2-core machine move by up to 2x between runs, instruction counts do not.
# Each row runs once under callgrind (`--bench --test`), less a run of the bench's
# `baseline one pass 200x150` row (criterion's own work for a row, and the bench's scene, which
# is rendered either way; the pass itself is some 0.05 M instructions).
#
#   scripts/bench-work.sh [BENCH_BINARY] [ROW_REGEX ...]      (about a minute a row)
#
# BENCH_BINARY defaults to the `filter` bench built from this tree (an older build copied
# elsewhere compares two versions); the rows default to the paper pose and the daemon's amodal
# pose, box and mask reads, on the 10-box frame. Prints instructions, conditional branches and
# their simulated mispredictions. Needs valgrind (installed here with apt-get if missing).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
command -v valgrind >/dev/null || apt-get install -y -qq valgrind >&2
if [ "$#" -ge 1 ] && [ -x "$1" ]; then
  bin="$1"
  shift
else
  bin="$(cargo bench --manifest-path "$root/Cargo.toml" --bench filter --no-run \
    --message-format json 2>/dev/null |
    python3 -c 'import json, sys
for line in sys.stdin:
    m = json.loads(line)
    if m.get("reason") == "compiler-artifact" and m.get("executable") and m["target"]["name"] == "filter":
        print(m["executable"])' | tail -n 1)"
fi
if ! [ -x "$bin" ]; then
  echo "bench-work: no filter bench binary (did \`cargo bench --bench filter --no-run\` build?)" >&2
  exit 1
fi
if [ "$#" -eq 0 ]; then
  set -- 'filter\+pose 640x480 10 boxes r1_p5_bg_paper$' \
    'filter\+pose 640x480 10 boxes r1_p5_bg_amodal_gate$' \
    'filter\+pose 640x480 10 boxes masked r1_p5_bg_paper$' \
    'filter\+pose 640x480 10 boxes masked r1_p5_bg_amodal_gate$'
fi
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
# Instructions, conditional branches, their mispredictions: the totals of one run.
totals() {
  valgrind --tool=callgrind --branch-sim=yes --callgrind-out-file="$out/cg" "$bin" --bench \
    --test "$1" >"$out/log" 2>&1
  if [ "$(grep -c '^Testing ' "$out/log")" != 1 ]; then
    echo "bench-work: '$1' names $(grep -c '^Testing ' "$out/log") rows of the filter bench, not one" >&2
    return 1
  fi
  local t
  t="$(callgrind_annotate "$out/cg" 2>/dev/null | grep -m1 'PROGRAM TOTALS' | tr -d ',' |
    awk '{print $1, $3, $5}')"
  if ! [[ "$t" =~ ^[0-9]+\ [0-9]+\ [0-9]+$ ]]; then
    echo "bench-work: no totals for '$1' (is it a row of the filter bench?)" >&2
    return 1
  fi
  echo "$t"
}
printf '%-60s %12s %10s %10s\n' row instructions branches mispredicted
base="$(totals 'baseline one pass 200x150$')"
read -r i0 b0 m0 <<<"$base"
for row in "$@"; do
  t="$(totals "$row")"
  read -r i b m <<<"$t"
  printf '%-60s %12d %10d %10d\n' "$row" $((i - i0)) $((b - b0)) $((m - m0))
done
