#!/usr/bin/env python3
"""Prints the CDR byte strings that src/ros2/msgs.rs's `bytes_match_rosbags` test compares with,
serialised by Python rosbags (an implementation we did not write):

    .cache/test-deps/venv/bin/python scripts/ros2_fixtures.py
"""
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests", "py"))
from ros2_msgs import typestore  # noqa: E402

ts = typestore()
Time = ts.types["builtin_interfaces/msg/Time"]
Header = ts.types["std_msgs/msg/Header"]
header = Header(stamp=Time(sec=12, nanosec=34), frame_id="cam")

Image = ts.types["sensor_msgs/msg/Image"]
img = Image(header=header, height=1, width=2, encoding="rgb8", is_bigendian=0, step=6,
            data=np.array([1, 2, 3, 4, 5, 6], dtype=np.uint8))
print("image", ts.serialize_cdr(img, Image.__msgtype__).hex())

CameraInfo = ts.types["sensor_msgs/msg/CameraInfo"]
RegionOfInterest = ts.types["sensor_msgs/msg/RegionOfInterest"]
info = CameraInfo(
    header=header, height=480, width=640, distortion_model="plumb_bob",
    d=np.array([0.1, 0, 0, 0, 0], dtype=np.float64),
    k=np.array([600, 0, 320, 0, 601, 240, 0, 0, 1], dtype=np.float64),
    r=np.eye(3).flatten(), p=np.zeros(12), binning_x=0, binning_y=0,
    roi=RegionOfInterest(x_offset=0, y_offset=0, height=0, width=0, do_rectify=True))
print("info", ts.serialize_cdr(info, CameraInfo.__msgtype__).hex())

g = ts.types
pose = g["geometry_msgs/msg/Pose"](
    position=g["geometry_msgs/msg/Point"](x=1.0, y=2.0, z=3.0),
    orientation=g["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))
det = g["vision_msgs/msg/Detection3D"](
    header=header,
    results=[g["vision_msgs/msg/ObjectHypothesisWithPose"](
        hypothesis=g["vision_msgs/msg/ObjectHypothesis"](class_id="pallet", score=0.5),
        pose=g["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)))],
    bbox=g["vision_msgs/msg/BoundingBox3D"](
        center=pose, size=g["geometry_msgs/msg/Vector3"](x=1.2, y=0.8, z=0.144)),
    id="7")
arr = g["vision_msgs/msg/Detection3DArray"](header=header, detections=[det])
print("detections", ts.serialize_cdr(arr, "vision_msgs/msg/Detection3DArray").hex())
