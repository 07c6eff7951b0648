#!/usr/bin/env python3
"""Writes tests/data/bop_small: a tiny BOP recording whose eval/sweep numbers can be derived by
hand (tests/eval_cli.rs derives them). Standard library only (PNGs written with zlib).

    python3 scripts/make_bop_fixture.py

Camera: 64 x 48 pixels, fx = fy = 64, cx = 31.5, cy = 23.5, depth in millimetres (scale 1).
Every pixel not covered by an object is a wall at 8000 mm. Objects are fronto-parallel patches:

  scene 1, image 0
    A  pallet (obj 1)    x 10..21, y 20..27 at 2000 mm (96 px); bbox_visib [9, 19, 14, 10]
                         (44 wall pixels). GT centre 0.4 m behind the kept patch's centre.
    B  stillage (obj 2)  x 44..51, y 30..34 at 3000 mm (40 px); bbox_visib [41, 27, 14, 10]
                         (100 wall pixels: without ignore_bg the wall wins and the kept mask is
                         empty). Yawed 30 degrees; GT centre 0.3 m behind the patch's centre.
  scene 1, image 1
    C  pallet (obj 3)    front x 36..47, y 14..18 at 2500 mm (60 px) and top x 38..47,
                         y 11..13 at 2900 mm (30 px); bbox_visib [35, 10, 14, 10] (50 wall px).
                         Its model box is the kept box's size, 0.2 m further back.
    E  stillage (obj 2)  not visible (px_count_visib 0): skipped.
  scene 2, image 0
    D  pallet (obj 1)    as A, at 3000 mm; GT centre 0.4 m behind.
"""

import json
import math
import os
import struct
import zlib

W, H = 64, 48
FX = FY = 64.0
CX, CY = 31.5, 23.5
WALL_MM = 8000

ROOT = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "tests", "data", "bop_small")


def png(path, width, height, rows, color_type, bit_depth):
    """rows: list of bytes, one per row, already in PNG sample layout."""
    raw = b"".join(b"\x00" + r for r in rows)

    def chunk(tag, data):
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    ihdr = struct.pack(">IIBBBBB", width, height, bit_depth, color_type, 0, 0, 0)
    data = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "wb") as f:
        f.write(data)


def write_json(path, value):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        json.dump(value, f, indent=1, sort_keys=True)
        f.write("\n")


def centre_of(patches):
    """The axis-aligned box centre of the back-projected pixels of (x0, x1, y0, y1, z_mm) patches,
    in mm: what the paper-mode pose computes when it keeps exactly these pixels."""
    pts = []
    for x0, x1, y0, y1, z in patches:
        for v in (y0, y1):
            for u in (x0, x1):
                zm = z / 1000.0
                pts.append(((u - CX) * zm / FX, (v - CY) * zm / FY, zm))
    lo = [min(p[a] for p in pts) for a in range(3)]
    hi = [max(p[a] for p in pts) for a in range(3)]
    return [(lo[a] + hi[a]) / 2 * 1000.0 for a in range(3)], [(hi[a] - lo[a]) * 1000.0 for a in range(3)]


IDENTITY = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
C30, S30 = math.cos(math.radians(30)), math.sin(math.radians(30))
# Rotation about camera Y that turns the model's X axis to (cos 30, 0, sin 30).
YAW30 = [C30, 0.0, -S30, 0.0, 1.0, 0.0, S30, 0.0, C30]


def instance(obj_id, patches, bbox_visib, r, dz_mm):
    """An instance whose GT centre is its kept box's centre moved dz_mm along camera Z."""
    centre, _ = centre_of(patches)
    return {
        "obj_id": obj_id,
        "patches": patches,
        "bbox_visib": bbox_visib,
        "R": r,
        "t": [centre[0], centre[1], centre[2] + dz_mm],
    }


A = instance(1, [(10, 21, 20, 27, 2000)], [9, 19, 14, 10], IDENTITY, 400.0)
B = instance(2, [(44, 51, 30, 34, 3000)], [41, 27, 14, 10], YAW30, 300.0)
C = instance(3, [(36, 47, 14, 18, 2500), (38, 47, 11, 13, 2900)], [35, 10, 14, 10], IDENTITY, 200.0)
D = instance(1, [(10, 21, 20, 27, 3000)], [9, 19, 14, 10], IDENTITY, 400.0)
E = {"obj_id": 2, "patches": [], "bbox_visib": [-1, -1, 0, 0], "R": IDENTITY, "t": [0.0, 0.0, 5000.0]}

SCENES = {1: {0: [A, B], 1: [C, E]}, 2: {0: [D]}}
COLOURS = [(200, 120, 40), (40, 160, 200), (120, 200, 60), (220, 220, 220)]


def write_frame(scene_dir, im_id, instances):
    depth = [[WALL_MM] * W for _ in range(H)]
    rgb = [[(90, 90, 100)] * W for _ in range(H)]
    masks = []
    for k, inst in enumerate(instances):
        m = [[0] * W for _ in range(H)]
        for x0, x1, y0, y1, z in inst["patches"]:
            for v in range(y0, y1 + 1):
                for u in range(x0, x1 + 1):
                    depth[v][u] = z
                    rgb[v][u] = COLOURS[k % len(COLOURS)]
                    m[v][u] = 255
        masks.append(m)
    name = "%06d.png" % im_id
    png(os.path.join(scene_dir, "rgb", name), W, H, [bytes(c for px in row for c in px) for row in rgb], 2, 8)
    png(os.path.join(scene_dir, "depth", name), W, H, [b"".join(struct.pack(">H", d) for d in row) for row in depth], 0, 16)
    gt, info = [], []
    for k, (inst, m) in enumerate(zip(instances, masks)):
        png(os.path.join(scene_dir, "mask_visib", "%06d_%06d.png" % (im_id, k)), W, H, [bytes(row) for row in m], 0, 8)
        count = sum(1 for row in m for x in row if x)
        bbox_obj = inst["bbox_visib"]
        if inst["patches"]:
            us = [u for v in range(H) for u in range(W) if m[v][u]]
            vs = [v for v in range(H) for u in range(W) if m[v][u]]
            bbox_obj = [min(us), min(vs), max(us) - min(us) + 1, max(vs) - min(vs) + 1]
        gt.append({"cam_R_m2c": inst["R"], "cam_t_m2c": inst["t"], "obj_id": inst["obj_id"]})
        info.append(
            {
                "bbox_obj": bbox_obj,
                "bbox_visib": inst["bbox_visib"],
                "px_count_all": count,
                "px_count_valid": count,
                "px_count_visib": count,
                "visib_fract": 1.0 if count else 0.0,
            }
        )
    return gt, info


def main():
    write_json(os.path.join(ROOT, "classes.json"), {"1": "pallet", "2": "stillage", "3": "pallet"})
    write_json(
        os.path.join(ROOT, "camera.json"),
        {"cx": CX, "cy": CY, "depth_scale": 1.0, "fx": FX, "fy": FY, "height": H, "width": W},
    )
    _, c_size = centre_of(C["patches"])
    models = {
        "1": {"size": [1200.0, 144.0, 800.0]},
        "2": {"size": [800.0, 600.0, 800.0]},
        # C's model box: exactly the size of its kept points' box.
        "3": {"size": c_size},
    }
    models_info = {}
    for k, m in models.items():
        sx, sy, sz = m["size"]
        models_info[k] = {
            "diameter": math.sqrt(sx * sx + sy * sy + sz * sz),
            "min_x": -sx / 2, "min_y": -sy / 2, "min_z": -sz / 2,
            "size_x": sx, "size_y": sy, "size_z": sz,
        }
    write_json(os.path.join(ROOT, "models_info.json"), models_info)
    for scene_id, images in SCENES.items():
        scene_dir = os.path.join(ROOT, "test", "%06d" % scene_id)
        cams, gts, infos = {}, {}, {}
        for im_id, instances in images.items():
            cams[str(im_id)] = {"cam_K": [FX, 0.0, CX, 0.0, FY, CY, 0.0, 0.0, 1.0], "depth_scale": 1.0}
            gts[str(im_id)], infos[str(im_id)] = write_frame(scene_dir, im_id, instances)
        write_json(os.path.join(scene_dir, "scene_camera.json"), cams)
        write_json(os.path.join(scene_dir, "scene_gt.json"), gts)
        write_json(os.path.join(scene_dir, "scene_gt_info.json"), infos)
    print("wrote", ROOT)


if __name__ == "__main__":
    main()
