#!/usr/bin/env python3
"""Independent reference for the HDF filter in paper mode, and the fixture it writes.

Implements shared/docs/hdf-reference.md step by step with NumPy (np.histogram, np.round,
np.argmax), on random depth crops, and writes tests/data/hdf_reference.json, which
src/hdf/tests.rs compares with the Rust filter mask for mask.

    pip install numpy
    python3 scripts/hdf_reference.py            # writes tests/data/hdf_reference.json

Each case holds the crop as raw 16-bit depth (`raw`, null = NaN, negative values allowed) with a
`depth_scale` (metres = raw * depth_scale / 1000, the order DepthImage::fill_from_raw_u16 uses),
the parameters, and the expected result: the kind of decision, the bin count, the chosen
region's bins, the bounds as IEEE-754 bit patterns (exact) and the kept mask ("0"/"1" per
pixel, row-major). The generator is seeded, so the file is reproducible.
"""

import json
import math
import os
import struct
import sys

import numpy as np

SEED = 20251212
CASES = 220


def bits(x):
    """The IEEE-754 bit pattern of a double, as an integer (exact in JSON)."""
    return struct.unpack("<Q", struct.pack("<d", float(x)))[0]


def hdf_reference(crop, r, p, ignore_bg):
    """The reference page, literally. `crop` is a float64 array in metres."""
    # 1. Valid values.
    valid = np.isfinite(crop) & (crop > 0)
    V = crop[valid]
    if V.size == 0:
        return {"kind": "empty", "mask": np.zeros(crop.shape, dtype=bool)}
    # 2. Bin count: round half to even of max(V) * r (np.round rounds half to even).
    n = max(1, int(np.round(V.max() * r)))
    # 3. NumPy histogram over [min, max] (np.histogram widens min == max by 0.5 itself).
    hist, edges = np.histogram(V, bins=n)
    # 4. Threshold.
    top = int(np.argmax(hist))
    min_height = hist[top] * p / 100
    mean = V.size / n
    threshold = max(mean, min_height)
    # 5. Peaks.
    peaks = [k for k in range(n) if hist[k] > threshold]
    if not peaks:
        return {
            "kind": "keep_all",
            "bins": n,
            "mask": valid.copy(),
        }
    # 6. Regions grown with min_height.
    regions = []
    for k in peaks:
        left = k
        while left > 0 and hist[left] > min_height:
            left -= 1
        right = k
        while right < n - 1 and hist[right] > min_height:
            right += 1
        count = int(hist[left : right + 1].sum())
        regions.append((left, right, count, k))
    # 7. Stable sort by count, largest first; the same (left, right) is the same region.
    regions.sort(key=lambda t: -t[2])
    seen = set()
    unique = []
    for reg in regions:
        if (reg[0], reg[1]) not in seen:
            seen.add((reg[0], reg[1]))
            unique.append(reg)
    # 8. Dominant region.
    chosen = unique[0]
    if ignore_bg:
        for reg in unique:
            if reg[1] != n - 1:
                chosen = reg
                break
    left, right, count, _ = chosen
    # 9. Bounds.
    lower = edges[left]
    upper = edges[right]
    # 10. Mask.
    with np.errstate(invalid="ignore"):
        mask = valid & (crop >= lower) & (crop <= upper)
    return {
        "kind": "region",
        "bins": n,
        "regions": len(unique),
        "left": int(left),
        "right": int(right),
        "count": count,
        "lower_bits": bits(lower),
        "upper_bits": bits(upper),
        "mask": mask,
    }


def random_crop(rng):
    """A crop of raw depth: an object cluster, background, floor, invalid pixels."""
    h = int(rng.integers(1, 25))
    w = int(rng.integers(1, 25))
    kind = rng.choice(["mixture", "mixture", "mixture", "constant", "two", "floor", "sparse"])
    rows = np.arange(h)[:, None] * np.ones((1, w))
    if kind == "constant":
        raw = np.full((h, w), float(rng.integers(300, 9000)))
    elif kind == "two":
        a, b = rng.integers(300, 9000, size=2)
        raw = np.where(rng.random((h, w)) < rng.random(), a, b).astype(float)
    elif kind == "floor":
        # Depth growing towards the top rows, like a floor seen from a robot.
        near = rng.uniform(500, 3000)
        raw = near + (h - 1 - rows) * rng.uniform(5, 200)
    else:
        k = int(rng.integers(1, 4))
        centres = rng.uniform(400, 12000, size=k)
        spreads = rng.uniform(0, 300, size=k)
        label = rng.integers(0, k, size=(h, w))
        raw = centres[label] + rng.normal(0, 1, size=(h, w)) * spreads[label]
        if rng.random() < 0.4:
            # An object occupying a rectangle in front of the rest.
            y0, x0 = int(rng.integers(0, h)), int(rng.integers(0, w))
            raw[y0:, x0:] = rng.uniform(500, 4000) + rng.normal(0, 10, size=raw[y0:, x0:].shape)
    raw = np.clip(np.round(raw), 1, 65535)
    if kind == "sparse":
        raw = np.where(rng.random((h, w)) < 0.9, 0, raw)
    # Invalid pixels: zeros, and now and then a negative value or a NaN.
    raw = np.where(rng.random((h, w)) < rng.uniform(0, 0.3), 0, raw)
    if rng.random() < 0.1:
        raw = np.where(rng.random((h, w)) < 0.1, -7, raw)
    if rng.random() < 0.1:
        raw = np.where(rng.random((h, w)) < 0.1, np.nan, raw)
    if rng.random() < 0.05:
        raw[:] = 0
    return raw


def main():
    rng = np.random.default_rng(SEED)
    cases = []
    for i in range(CASES):
        raw = random_crop(rng)
        depth_scale = float(rng.choice([1.0, 1.0, 1.0, 0.1, 0.25]))
        # Metres as the Rust frame source computes them: raw * depth_scale / 1000.
        crop = raw * depth_scale / 1000.0
        r = float(rng.choice([1, 10, 100]))
        p = float(rng.choice([5, 10]))
        ignore_bg = bool(rng.random() < 0.5)
        res = hdf_reference(crop, r, p, ignore_bg)
        mask = res.pop("mask")
        case = {
            "id": i,
            "width": int(raw.shape[1]),
            "height": int(raw.shape[0]),
            "depth_scale": depth_scale,
            "raw": [None if math.isnan(v) else int(v) for v in raw.ravel()],
            "resolution": r,
            "max_height_percentage": p,
            "ignore_bg": ignore_bg,
            "expected": res,
            "mask": "".join("1" if m else "0" for m in mask.ravel()),
        }
        cases.append(case)
    kinds = {}
    for c in cases:
        kinds[c["expected"]["kind"]] = kinds.get(c["expected"]["kind"], 0) + 1
    out = {
        "made_by": "scripts/hdf_reference.py (numpy %s, seed %d)" % (np.__version__, SEED),
        "cases": cases,
    }
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    path = os.path.join(root, "tests", "data", "hdf_reference.json")
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        json.dump(out, f, separators=(",", ":"))
        f.write("\n")
    print("wrote %s: %d cases %s" % (path, len(cases), kinds), file=sys.stderr)


if __name__ == "__main__":
    main()
