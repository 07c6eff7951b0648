#!/usr/bin/env python3
"""Makes the tiny YOLO-shaped test models whose outputs are known exactly.

    python3 -m pip install onnx numpy && python3 scripts/models/make_tiny_models.py

Writes models/tiny-detect.onnx and models/tiny-segment.onnx: input `images [1,3,64,64]`, LOCO
`names` metadata (5 classes), 8 anchors. `output0` is a constant table plus one entry that is a
function of the input: anchor 7's `pallet` score is the mean of the whole input tensor (so the
letterbox and normalisation are checked through the real runtime). The segment model has 32 mask
coefficients per anchor and constant prototypes `output1 [1,32,16,16]`:
prototype 0 is +10 on proto columns < 5 and -10 elsewhere, prototype 1 is +10 on proto rows < 8
and -10 elsewhere, the rest 0. tests/detector.rs holds the expected detections, derived by hand
from the ANCHORS table below.
"""
import os

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
NAMES = "{0: 'forklift', 1: 'pallet', 2: 'pallet_truck', 3: 'small_load_carrier', 4: 'stillage'}"
NC, N, NM, SIZE = 5, 8, 32, 64

# (cx, cy, w, h, class, score, mask coefficients {index: value}) in input pixels.
ANCHORS = [
    (20, 30, 10, 8, 0, 0.90, {0: 1.0}),  # forklift, kept; mask = prototype 0
    (21, 30, 10, 8, 0, 0.80, {}),  # forklift, IoU 72/88 = 0.82 with anchor 0: suppressed at 0.7
    (21, 30, 10, 8, 1, 0.85, {1: 1.0}),  # pallet, same place as anchor 1 but other class: kept
    (50, 40, 8, 8, 4, 0.30, {}),  # stillage, above 0.25 (dropped with a 0.5 class threshold)
    (10, 10, 4, 4, 3, 0.20, {}),  # small_load_carrier, below 0.25: dropped
    (60, 60, 20, 20, 2, 0.60, {}),  # pallet_truck, runs off the input: clipped to the image
    (32, 5, 6, 4, 0, 0.95, {}),  # forklift entirely in the top padding of a 4:3 image: dropped
    (40, 20, 6, 6, 1, 0.00, {}),  # pallet, score = mean(images) (added by the graph)
]


def build(segment: bool) -> onnx.ModelProto:
    rows = 4 + NC + (NM if segment else 0)
    table = np.zeros((1, rows, N), np.float32)
    for i, (cx, cy, w, h, cls, score, coeffs) in enumerate(ANCHORS):
        table[0, 0:4, i] = (cx, cy, w, h)
        table[0, 4 + cls, i] = score
        if segment:
            for k, v in coeffs.items():
                table[0, 4 + NC + k, i] = v
    select = np.zeros((1, rows, N), np.float32)
    select[0, 4 + 1, 7] = 1.0

    inits = [numpy_helper.from_array(table, "table"), numpy_helper.from_array(select, "select")]
    nodes = [
        helper.make_node("ReduceMean", ["images"], ["mean"], axes=[0, 1, 2, 3], keepdims=0),
        helper.make_node("Mul", ["mean", "select"], ["scaled"]),
        helper.make_node("Add", ["table", "scaled"], ["output0"]),
    ]
    outputs = [helper.make_tensor_value_info("output0", TensorProto.FLOAT, [1, rows, N])]
    if segment:
        ph = pw = SIZE // 4
        protos = np.zeros((1, NM, ph, pw), np.float32)
        protos[0, 0] = np.where(np.arange(pw)[None, :] < 5, 10.0, -10.0)
        protos[0, 1] = np.where(np.arange(ph)[:, None] < 8, 10.0, -10.0)
        inits.append(numpy_helper.from_array(protos, "protos"))
        nodes.append(helper.make_node("Identity", ["protos"], ["output1"]))
        outputs.append(helper.make_tensor_value_info("output1", TensorProto.FLOAT, [1, NM, ph, pw]))
    graph = helper.make_graph(
        nodes,
        "tiny_yolo_" + ("segment" if segment else "detect"),
        [helper.make_tensor_value_info("images", TensorProto.FLOAT, [1, 3, SIZE, SIZE])],
        outputs,
        inits,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)], producer_name="hdf3d")
    model.ir_version = 8
    helper.set_model_props(model, {"names": NAMES, "task": "segment" if segment else "detect"})
    onnx.checker.check_model(model)
    return model


for segment in (False, True):
    path = os.path.join(ROOT, "models", "tiny-segment.onnx" if segment else "tiny-detect.onnx")
    onnx.save(build(segment), path)
    print(path, os.path.getsize(path))
