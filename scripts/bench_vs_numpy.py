#!/usr/bin/env python3
"""The perception core against the NumPy reference, side by side, on the same crops.

For every ground-truth box `hdf3d eval --boxes gt` scores in a BOP recording (the same
selection: `px_count_visib > 0` and a non-empty `bbox_visib`, clipped to the image), this times
the NumPy reference of `shared/docs/hdf-reference.md` (`scripts/hdf_reference.py`'s filter, and
the paper pose written with NumPy) from the raw frame: the box's crop cut out and converted to
metres as the reference does (`raw * depth_scale / 1000`, float64; the reference works in
metres), filtered and posed. It checks that it keeps the same number of pixels as ours
(`eval --per-instance`). Our time is `eval --timing`'s
`filter_pose_us_per_box`, measured around the perception core in the same run of this script.

    scripts/bench-vs-numpy.sh [DATASET ...]    (the wrapper builds hdf3d and makes datasets)
    python3 scripts/bench_vs_numpy.py HDF3D_BIN DATASET [DATASET ...]

Prints one line per dataset and the ratio (NumPy time / our time per box).
"""

import csv
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from PIL import Image

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from hdf_reference import hdf_reference  # noqa: E402

PARAMS = {"r": 1.0, "p": 5.0, "ignore_bg": True}


def paper_pose(mask, crop_m, x1, y1, k):
    """The paper's pose (reference page, "3D pose"): axis-aligned box of the kept points and
    the yaw from Point I (smallest X, first in row-major order) to Point II (smallest Z)."""
    vs, us = np.nonzero(mask)  # row-major order
    if vs.size == 0:
        return None
    z = crop_m[vs, us]
    u = us + x1
    v = vs + y1
    x = (u - k["cx"]) * z / k["fx"]
    y = (v - k["cy"]) * z / k["fy"]
    pts = np.stack([x, y, z])
    lo, hi = pts.min(axis=1), pts.max(axis=1)
    i1, i2 = int(np.argmin(x)), int(np.argmin(z))
    yaw = np.arctan2(z[i2] - z[i1], x[i2] - x[i1])
    return (lo + hi) / 2, hi - lo, yaw, int(vs.size)


def crops(dataset):
    """(scene, im, gt_idx, raw frame, box, depth scale, intrinsics) for every scored box."""
    split = os.path.join(dataset, "test")
    for scene in sorted(os.listdir(split)):
        sdir = os.path.join(split, scene)
        cams = json.load(open(os.path.join(sdir, "scene_camera.json")))
        info = json.load(open(os.path.join(sdir, "scene_gt_info.json")))
        for im in sorted(info, key=int):
            cam = cams[im]
            kk = cam["cam_K"]
            k = {"fx": kk[0], "fy": kk[4], "cx": kk[2], "cy": kk[5]}
            path = os.path.join(sdir, "depth", f"{int(im):06d}.png")
            raw = np.array(Image.open(path))
            h, w = raw.shape
            for gt_idx, e in enumerate(info[im]):
                bx, by, bw, bh = e["bbox_visib"]
                if e["px_count_visib"] <= 0 or bw <= 0 or bh <= 0:
                    continue
                x1, y1 = max(bx, 0), max(by, 0)
                x2, y2 = min(bx + bw - 1, w - 1), min(by + bh - 1, h - 1)
                if x2 < x1 or y2 < y1:
                    continue
                yield int(scene), int(im), gt_idx, raw, (x1, y1, x2, y2), cam["depth_scale"], k


def ours(binary, dataset, tmp):
    out_json = os.path.join(tmp, "eval.json")
    out_csv = os.path.join(tmp, "instances.csv")
    subprocess.run(
        [binary, "eval", "--dataset", dataset, "--boxes", "gt", "--resolution", "1",
         "--height-pct", "5", "--ignore-bg", "true", "--timing", "--json", out_json,
         "--per-instance", out_csv],
        check=True, stdout=subprocess.DEVNULL,
    )
    timing = json.load(open(out_json))["timing"]
    kept = {}
    with open(out_csv) as f:
        for row in csv.DictReader(f):
            kept[(int(row["scene_id"]), int(row["im_id"]), int(row["gt_idx"]))] = int(row["kept_px"])
    return timing, kept


def main():
    binary, datasets = sys.argv[1], sys.argv[2:]
    ratios = []
    for dataset in datasets:
        with tempfile.TemporaryDirectory() as tmp:
            timing, kept = ours(binary, dataset, tmp)
        total, boxes, pixels, mismatched = 0.0, 0, 0, 0
        for scene, im, gt_idx, raw, (x1, y1, x2, y2), scale, k in crops(dataset):
            t0 = time.perf_counter()
            crop = raw[y1 : y2 + 1, x1 : x2 + 1].astype(np.float64) * scale / 1000.0
            d = hdf_reference(crop, PARAMS["r"], PARAMS["p"], PARAMS["ignore_bg"])
            pose = paper_pose(d["mask"], crop, x1, y1, k)
            total += time.perf_counter() - t0
            boxes += 1
            pixels += crop.size
            n = 0 if pose is None else pose[3]
            if kept.get((scene, im, gt_idx)) != n:
                mismatched += 1
        numpy_us = total / max(boxes, 1) * 1e6
        ratio = numpy_us / timing["filter_pose_us_per_box"]
        ratios.append(ratio)
        print(
            f"{os.path.basename(dataset.rstrip('/'))}: {boxes} boxes ({timing['boxes']} in eval), "
            f"{pixels / max(boxes, 1):.0f} px a box; NumPy {numpy_us:.1f} us, "
            f"hdf3d {timing['filter_pose_us_per_box']:.2f} us a box: {ratio:.1f}x; "
            f"kept-pixel counts differing: {mismatched}"
        )
        if boxes != timing["boxes"] or mismatched:
            sys.exit(f"{dataset}: not the same boxes or not the same kept pixels")
    print(f"ratio (NumPy / hdf3d), filter + paper pose: min {min(ratios):.1f}x")


if __name__ == "__main__":
    main()
