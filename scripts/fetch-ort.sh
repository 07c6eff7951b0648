#!/usr/bin/env bash
# Fetches the ONNX Runtime shared library from the Python `onnxruntime` wheel (PyPI), since the
# `ort` crate's own binary download is off (air-gapped build farms, and this project's CI).
# Prints the path of the library. Idempotent: a library already in place is reused.
set -euo pipefail
version="${ORT_VERSION:-1.32.0}"
root="$(cd "$(dirname "$0")/.." && pwd)"
dest="$root/.cache/onnxruntime-$version"
lib="$(ls "$dest"/libonnxruntime.so.* 2>/dev/null | head -n 1 || true)"
if [ -z "$lib" ]; then
  tmp="$(mktemp -d)"
  trap 'rm -rf "$tmp"' EXIT
  python3 -m pip download --quiet --no-deps --only-binary=:all: -d "$tmp" "onnxruntime==$version" >&2
  mkdir -p "$dest"
  python3 - "$tmp" "$dest" <<'PY'
import glob, os, sys, zipfile
tmp, dest = sys.argv[1], sys.argv[2]
wheel = glob.glob(os.path.join(tmp, "onnxruntime-*.whl"))[0]
with zipfile.ZipFile(wheel) as z:
    for name in z.namelist():
        base = os.path.basename(name)
        if name.startswith("onnxruntime/capi/") and base.startswith("libonnxruntime.so"):
            with z.open(name) as src, open(os.path.join(dest, base), "wb") as out:
                out.write(src.read())
PY
  lib="$(ls "$dest"/libonnxruntime.so.* | head -n 1)"
fi
echo "$lib"
