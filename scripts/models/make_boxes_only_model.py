#!/usr/bin/env python3
"""Makes tests/fixtures/boxes-only.onnx: a YOLO-shaped model with too few output channels.

    python3 -m pip install onnx numpy && python3 scripts/models/make_boxes_only_model.py

Input `images [1,3,64,64]`; one output `output0 [1,4,8]`: the four box channels and no class
channel (a YOLO detect output needs 4 + nc rows with nc >= 1). No `names` metadata. The detector
must report the channel count, not missing metadata (issue 14, item 7).
"""
import os

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

table = np.zeros((1, 4, 8), np.float32)
graph = helper.make_graph(
    [helper.make_node("Identity", ["table"], ["output0"])],
    "boxes_only",
    [helper.make_tensor_value_info("images", TensorProto.FLOAT, [1, 3, 64, 64])],
    [helper.make_tensor_value_info("output0", TensorProto.FLOAT, [1, 4, 8])],
    [numpy_helper.from_array(table, "table")],
)
model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)], producer_name="hdf3d")
model.ir_version = 8
onnx.checker.check_model(model)
path = os.path.join(ROOT, "tests", "fixtures", "boxes-only.onnx")
onnx.save(model, path)
print(path, os.path.getsize(path))
