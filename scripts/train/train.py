#!/usr/bin/env python3
"""Trains YOLO11n-seg from scratch on the synthetic set and exports ONNX (scripts/train-detector.sh).

Reads its settings from the environment the shell script sets. Resumes when the run's
weights/last.pt exists; `HDF3D_EXPORT_ONLY=1` only exports. The export is written to
`$HDF3D_TRAIN_DIR/hdf3d-yolo11n-seg.onnx`: fixed input `images [1,3,S,S]`, opset 17 (ONNX Runtime
1.32 runs opsets up to 23), `names` in the metadata in `detector::names` order.
"""
import os
import shutil
import sys

import torch
from ultralytics import YOLO

train_dir = os.environ["HDF3D_TRAIN_DIR"]
imgsz = int(os.environ["HDF3D_IMGSZ"])
epochs = int(os.environ["HDF3D_EPOCHS"])
batch = int(os.environ["HDF3D_BATCH"])
device = os.environ["HDF3D_DEVICE"]
workers = int(os.environ["HDF3D_WORKERS"])
run_name = os.environ["HDF3D_RUN_NAME"]
data = os.environ["HDF3D_DATA"]
export_only = os.environ.get("HDF3D_EXPORT_ONLY") == "1"

project = os.path.join(train_dir, "runs")
weights = os.path.join(project, run_name, "weights")
last = os.path.join(weights, "last.pt")
best = os.path.join(weights, "best.pt")

torch.manual_seed(0)
if not export_only:
    if os.path.exists(last):
        print(f"resuming {last}", flush=True)
        YOLO(last).train(resume=True)
    else:
        model = YOLO("yolo11n-seg.yaml")  # architecture only: no weights are fetched
        model.train(
            data=data,
            imgsz=imgsz,
            epochs=epochs,
            batch=batch,
            device=device,
            workers=workers,
            project=project,
            name=run_name,
            exist_ok=True,
            pretrained=False,
            seed=0,
            deterministic=True,
            patience=1000,
            save=True,  # last.pt and best.pt every epoch
            plots=False,
            amp=False,
            cache=False,
            verbose=True,
        )

src = best if os.path.exists(best) else last
if not os.path.exists(src):
    sys.exit(f"no checkpoint in {weights}")
out = YOLO(src).export(format="onnx", imgsz=imgsz, opset=17, dynamic=False, simplify=True)
dest = os.path.join(train_dir, "hdf3d-yolo11n-seg.onnx")
shutil.copyfile(out, dest)
print(f"exported {src} -> {dest}", flush=True)
