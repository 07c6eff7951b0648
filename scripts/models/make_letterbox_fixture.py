#!/usr/bin/env python3
"""Writes tests/fixtures/letterbox_cv2.json: Ultralytics' own LetterBox (cv2.resize INTER_LINEAR,
grey 114 padding) on small seeded random images, the reference src/detector/letterbox.rs is
checked against. Needs ultralytics + opencv (see scripts/models/export_yolo11n.py for the venv):
    /tmp/ulvenv/bin/python scripts/models/make_letterbox_fixture.py
"""
import json
import os

import cv2
import numpy as np
import ultralytics
from ultralytics.data.augment import LetterBox

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
rng = np.random.default_rng(4)
cases = []
# (src w, h) -> (dst w, h): downscale, upscale, odd ratios, wide and tall, 2x exact halving.
for (sw, sh), (dw, dh) in [((50, 31), (32, 32)), ((13, 7), (32, 32)), ((37, 61), (32, 64)),
                           ((64, 48), (32, 32)), ((40, 40), (32, 32)), ((23, 29), (48, 32))]:
    img = rng.integers(0, 256, size=(sh, sw, 3), dtype=np.uint8)
    out = LetterBox(new_shape=(dh, dw), auto=False, scaleup=True, center=True)(image=img)
    assert out.shape == (dh, dw, 3), out.shape
    cases.append({"src_w": sw, "src_h": sh, "dst_w": dw, "dst_h": dh,
                  "src": img.reshape(-1).tolist(), "out": out.reshape(-1).tolist()})
path = os.path.join(ROOT, "tests", "fixtures", "letterbox_cv2.json")
with open(path, "w") as f:
    json.dump({"made_by": "scripts/models/make_letterbox_fixture.py",
               "ultralytics": ultralytics.__version__, "opencv": cv2.__version__, "cases": cases}, f,
              separators=(",", ":"))
print(path, os.path.getsize(path))
