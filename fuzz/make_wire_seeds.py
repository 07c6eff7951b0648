#!/usr/bin/env python3
"""Writes the seed corpus of the `wire_decode` fuzz target: a few `hdf3d.v1.DetectionFrame`
messages (proto/hdf3d/v1/detections.proto), encoded by hand so that no protobuf compiler is
needed. Run from anywhere: `python3 fuzz/make_wire_seeds.py`. `src/wire/tests.rs` checks that
each decodes as named (valid ones round-trip; `bad_*` ones are refused)."""

import pathlib
import struct


def varint(n):
    out = bytearray()
    while True:
        b = n & 0x7F
        n >>= 7
        if n:
            out.append(b | 0x80)
        else:
            out.append(b)
            return bytes(out)


def zigzag(n):
    return (n << 1) ^ (n >> 31)


def key(field, wire_type):
    return varint(field << 3 | wire_type)


def vfield(field, n):
    return key(field, 0) + varint(n) if n else b""


def lfield(field, body):
    return key(field, 2) + varint(len(body)) + body


def packed(field, values):
    return lfield(field, b"".join(varint(v) for v in values))


def detection(class_id, score_e4, box, center, size, yaw, points, flags=0):
    out = (
        vfield(1, class_id)
        + vfield(2, score_e4)
        + packed(3, box)
        + packed(4, [zigzag(c) for c in center])
        + packed(5, size)
        + vfield(6, zigzag(yaw))
        + vfield(7, points)
    )
    if flags:
        out += vfield(8, flags)
    return out


def frame(robot, camera, seq, t, detections, class_names, up=None):
    out = lfield(1, robot.encode()) + lfield(2, camera.encode()) + vfield(3, seq)
    out += key(4, 1) + struct.pack("<Q", t) + key(5, 1) + struct.pack("<Q", t + 5)
    for d in detections:
        out += lfield(6, d)
    for name in class_names:
        out += lfield(7, name.encode())
    if up is not None:
        out += packed(8, [zigzag(c) for c in up])
    return out


PALLET = detection(1, 8765, [10, 20, 30, 40], [-250, 100, 2000], [1200, 144, 800], -785, 96)
LARGEST = detection(
    (1 << 14) - 1, 10000, [(1 << 14) - 1] * 4, [-((1 << 20) - 1)] * 3, [(1 << 21) - 1] * 3, 3142,
    (1 << 14) - 1, 7 | 2 << 3,
)
# An amodal pallet (pose mode 2, width assumed) under a floor pitched 10 degrees.
AMODAL = detection(1, 9000, [10, 20, 30, 40], [-250, 100, 2000], [1200, 144, 800], 300, 96, 4 | 2 << 3)
SEEDS = {
    "empty": b"",
    "no_detections": frame("robot-1", "front", 1, 1_700_000_000_000_000_000, [], []),
    "one_pallet": frame("robot-1", "front", 7, 123, [PALLET], ["forklift", "pallet"]),
    "largest": frame(
        "r", "c", (1 << 64) - 1, 2**63, [LARGEST, PALLET, PALLET], ["x"] * 3, up=[0, -10000, 0]
    ),
    "amodal": frame("robot-1", "front", 8, 124, [AMODAL, PALLET], [], up=[0, -9848, -1736]),
    "bad_flags": frame("r", "c", 2, 3, [detection(0, 1, [0, 0, 1, 1], [0, 0, 1], [1, 1, 1], 0, 2, 3 << 3)], []),
    "bad_up": frame("r", "c", 2, 3, [AMODAL], [], up=[0, -5000, 0]),
    "bad_yaw": frame("r", "c", 2, 3, [detection(0, 1, [0, 0, 1, 1], [0, 0, 1], [1, 1, 1], 4000, 2)], []),
    "bad_box": frame("r", "c", 2, 3, [detection(0, 1, [5, 0, 1, 1], [0, 0, 1], [1, 1, 1], 0, 2)], []),
}

out = pathlib.Path(__file__).resolve().parent / "corpus" / "wire_decode"
out.mkdir(parents=True, exist_ok=True)
for name, data in SEEDS.items():
    (out / name).write_bytes(data)
