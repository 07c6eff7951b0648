#!/usr/bin/env bash
# What the tests with independent clients need, installed once and cached under
# .cache/test-deps (idempotent: a second run checks and returns in about a second):
#   - Debian's `chromium` (apt-get; the dashboard test drives it through the DevTools protocol),
#   - Node.js with the npm packages of tests/js/package-lock.json (the Foxglove WebSocket
#     client and schemas, protobufjs, puppeteer-core) in .cache/test-deps/node,
#   - a Python venv with tests/py/requirements.txt (the MCAP reader) in .cache/test-deps/venv.
# `make test` runs it first; the Rust integration tests find everything in those places.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cache="$root/.cache/test-deps"
mkdir -p "$cache"

as_root() {
  if [ "$(id -u)" = 0 ]; then "$@"; elif command -v sudo >/dev/null; then sudo "$@"; else
    echo "test-deps: need root (or sudo) for: $*" >&2
    return 1
  fi
}

missing=()
command -v chromium >/dev/null || missing+=(chromium)
command -v node >/dev/null || missing+=(nodejs)
command -v npm >/dev/null || missing+=(npm)
python3 -c 'import venv, ensurepip' 2>/dev/null || missing+=(python3-venv)
if [ "${#missing[@]}" -gt 0 ]; then
  echo "test-deps: apt-get install ${missing[*]}" >&2
  as_root apt-get update -qq >&2
  DEBIAN_FRONTEND=noninteractive as_root apt-get install -y -qq --no-install-recommends \
    "${missing[@]}" >&2
fi

stamp_of() { cat "$@" | sha256sum | cut -d' ' -f1; }

node_dir="$cache/node"
want="$(stamp_of "$root/tests/js/package.json" "$root/tests/js/package-lock.json")"
if [ "$(cat "$node_dir/.stamp" 2>/dev/null || true)" != "$want" ]; then
  echo "test-deps: npm ci (tests/js) into .cache/test-deps/node" >&2
  rm -rf "$node_dir"
  mkdir -p "$node_dir"
  cp "$root/tests/js/package.json" "$root/tests/js/package-lock.json" "$node_dir/"
  (cd "$node_dir" && PUPPETEER_SKIP_DOWNLOAD=1 npm ci --no-audit --no-fund --loglevel=error >&2)
  echo "$want" >"$node_dir/.stamp"
fi

venv="$cache/venv"
want="$(stamp_of "$root/tests/py/requirements.txt")"
if [ "$(cat "$venv/.stamp" 2>/dev/null || true)" != "$want" ]; then
  echo "test-deps: pip install tests/py/requirements.txt into .cache/test-deps/venv" >&2
  rm -rf "$venv"
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet --disable-pip-version-check -r "$root/tests/py/requirements.txt" >&2
  echo "$want" >"$venv/.stamp"
fi
