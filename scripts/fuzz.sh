#!/usr/bin/env bash
# Runs every fuzz target of fuzz/ (or the ones named) for SECONDS each (default 30) and prints
# how many inputs each ran without a failure:
#
#   scripts/fuzz.sh [SECONDS] [TARGET...]
#
# Needs the nightly toolchain; installs cargo-fuzz when it is missing. Each target starts from
# its committed seeds (fuzz/corpus/TARGET, read only); what it discovers goes to a temporary
# directory, removed at the end, so the repository's corpus stays small. A failing input is
# saved under fuzz/artifacts/TARGET/ and the script exits 1. Every target runs with a 2 GiB RSS
# limit and a 10 s limit per input. FUZZ_SANITIZER=address builds with AddressSanitizer (the
# default, none, is enough for the panics, aborts and memory growth the targets look for: the
# code under test is safe Rust).
set -euo pipefail
cd "$(dirname "$0")/.."

seconds="${1:-30}"
shift || true
sanitizer="${FUZZ_SANITIZER:-none}"

if ! cargo +nightly --version >/dev/null 2>&1; then
    echo "fuzz.sh: needs the nightly toolchain (rustup toolchain install nightly)" >&2
    exit 2
fi
if ! cargo fuzz --version >/dev/null 2>&1; then
    cargo install cargo-fuzz --locked
fi

if [ "$#" -gt 0 ]; then
    targets=("$@")
else
    mapfile -t targets < <(cargo +nightly fuzz list)
fi

# Longest input per target, bytes: a few times the largest seed.
max_len() {
    case "$1" in
        wire_decode) echo 1024 ;;
        png_*) echo 16384 ;;
        daemon_config) echo 16384 ;;
        *) echo 4096 ;;
    esac
}

if [ "$#" -gt 0 ]; then
    for target in "${targets[@]}"; do
        cargo +nightly fuzz build -s "$sanitizer" "$target"
    done
else
    cargo +nightly fuzz build -s "$sanitizer"
fi

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
# The BOP targets' scratch copies of the fixture go here too.
export HDF3D_FUZZ_SCRATCH="$work"

status=0
printf '%-18s %12s %8s  %s\n' target executions seconds result
for target in "${targets[@]}"; do
    mkdir -p "$work/corpus-$target"
    log="$work/$target.log"
    if cargo +nightly fuzz run -s "$sanitizer" "$target" "$work/corpus-$target" \
        "fuzz/corpus/$target" -- -max_total_time="$seconds" -rss_limit_mb=2048 \
        -timeout=10 -max_len="$(max_len "$target")" -print_final_stats=1 >"$log" 2>&1; then
        result=ok
    else
        result="FAILED: see fuzz/artifacts/$target/"
        status=1
        tail -n 40 "$log" >&2
    fi
    execs="$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)"
    printf '%-18s %12s %8s  %s\n' "$target" "${execs:-?}" "$seconds" "$result"
done
exit "$status"
