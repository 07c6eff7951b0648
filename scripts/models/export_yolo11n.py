#!/usr/bin/env python3
"""Exports a YOLO11n-architecture detect model with RANDOM weights to ONNX, for shape and speed tests.

The model is Ultralytics' own `yolo11n.yaml` (80 classes, as the stock YOLO11n), built untrained
with a fixed seed, exported by Ultralytics' ONNX exporter with a dynamic input size so that one
file serves both the 640 and the 320 benchmarks (`images [1,3,H,W]` -> `output0 [1,84,N]`,
N = 8400 at 640, 2100 at 320). Its detections are meaningless: random weights.

Made with (torch from PyPI installed with --no-deps; CPU only):
    python3 -m venv /tmp/ulvenv
    /tmp/ulvenv/bin/pip install --no-deps torch==2.15.0 torchvision==0.29.2 ultralytics==8.4.190
    /tmp/ulvenv/bin/pip install filelock typing-extensions sympy networkx jinja2 fsspec numpy \
        matplotlib opencv-python-headless pillow pyyaml requests scipy psutil polars \
        ultralytics-thop onnx onnxslim onnxruntime==1.32.0
    /tmp/ulvenv/bin/python scripts/models/export_yolo11n.py
"""
import os
import shutil
import sys
import tempfile

import torch
from ultralytics import YOLO

root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
dest = os.path.join(root, "models", "yolo11n-random-dyn.onnx")

torch.manual_seed(0)
with tempfile.TemporaryDirectory() as tmp:
    os.chdir(tmp)
    model = YOLO("yolo11n.yaml")
    path = model.export(format="onnx", imgsz=640, dynamic=True, simplify=True, opset=17, batch=1)
    shutil.copy(path, dest)
print(dest, os.path.getsize(dest), file=sys.stderr)
