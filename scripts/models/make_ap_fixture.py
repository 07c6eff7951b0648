#!/usr/bin/env python3
"""Writes tests/fixtures/coco_ap50.json: seeded random ground-truth and detected boxes in 3
classes over 25 images, with the box AP@50 per class that pycocotools' COCOeval computes
(iouThrs=[0.5], maxDets=[100], area range "all"). src/eval/ap.rs is checked against it.
    pip install pycocotools numpy && python3 scripts/models/make_ap_fixture.py
"""
import contextlib
import io
import json
import os

import numpy as np
from pycocotools.coco import COCO
from pycocotools.cocoeval import COCOeval

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
rng = np.random.default_rng(50)
NC = 3
images, gts, dets = [], [], []
for img in range(1, 26):
    images.append({"id": img, "width": 640, "height": 480})
    for _ in range(rng.integers(0, 6)):
        c = int(rng.integers(0, NC))
        x, y = rng.uniform(0, 500), rng.uniform(0, 350)
        w, h = rng.uniform(10, 140), rng.uniform(10, 130)
        gts.append({"id": len(gts) + 1, "image_id": img, "category_id": c, "bbox": [x, y, w, h],
                    "area": w * h, "iscrowd": 0})
        # 0-2 noisy detections of it (some shifted enough to miss), scores rounded to force ties.
        for _ in range(rng.integers(0, 3)):
            j = rng.uniform(-0.25, 0.25, 4) * [w, h, w, h]
            dets.append({"image_id": img, "category_id": c, "score": round(float(rng.uniform(0.3, 1.0)), 1),
                         "bbox": [x + j[0], y + j[1], max(w + j[2], 1.0), max(h + j[3], 1.0)]})
    for _ in range(rng.integers(0, 3)):  # false positives
        dets.append({"image_id": img, "category_id": int(rng.integers(0, NC)),
                     "score": round(float(rng.uniform(0.0, 0.9)), 1),
                     "bbox": [rng.uniform(0, 500), rng.uniform(0, 350), rng.uniform(10, 140), rng.uniform(10, 130)]})
gt = COCO()
gt.dataset = {"images": images, "annotations": gts, "categories": [{"id": c} for c in range(NC)]}
with contextlib.redirect_stdout(io.StringIO()):
    gt.createIndex()
    dt = gt.loadRes(dets)
    ev = COCOeval(gt, dt, "bbox")
    ev.params.iouThrs = np.array([0.5])
    ev.params.maxDets = [100]
    ev.evaluate()
    ev.accumulate()
ap = []
for k in range(NC):
    p = ev.eval["precision"][0, :, k, 0, 0]
    ap.append(float(np.mean(p[p > -1])) if (p > -1).any() else None)
path = os.path.join(ROOT, "tests", "fixtures", "coco_ap50.json")
with open(path, "w") as f:
    json.dump({"made_by": "scripts/models/make_ap_fixture.py", "num_classes": NC, "images": [i["id"] for i in images],
               "ground_truth": [{"image_id": g["image_id"], "class": g["category_id"], "bbox": g["bbox"]} for g in gts],
               "detections": [{"image_id": d["image_id"], "class": d["category_id"], "score": d["score"], "bbox": d["bbox"]} for d in dets],
               "ap50": ap}, f)
print(path, ap)
