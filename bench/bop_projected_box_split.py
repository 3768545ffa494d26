#!/usr/bin/python3
"""A copy of a BOP split whose scene_gt_info boxes are the projected 3D box's bounds.

    /usr/bin/python3 bench/bop_projected_box_split.py SPLIT OUT [SHIFT [SEED]]

sim-capture's ground truth (like BOP's) boxes the silhouette, while `capture` labels, and so
the learned detector and the crops the pose networks train on, box the projected 3D box.
`graspose eval --ground-truth-boxes` on OUT scores the pose networks with the boxes they were
trained around. Images and masks are linked, not copied. Needs numpy.

SHIFT (default 0) moves every box's centre by SHIFT x the crop side (1.3 x the box's longer
side) in a random direction (numpy seed SEED, default 1), keeping its size: how a model's
errors grow with a detector's box error, with `eval --ground-truth-boxes` on OUT.
"""
import itertools
import json
import math
import os
import shutil
import sys

import numpy as np


def main(split, out, shift=0.0, seed=1):
    rng = np.random.default_rng(seed)
    if os.path.exists(out):
        sys.exit(f"{out} exists; choose a new folder")
    shutil.copytree(split, out, symlinks=True,
                    ignore=lambda d, names: [n for n in names if n in ("rgb", "mask", "mask_visib")])
    models = json.load(open(os.path.join(split, "models", "models_info.json")))
    for scene in sorted(os.listdir(split)):
        source = os.path.join(split, scene)
        if not os.path.exists(os.path.join(source, "scene_gt_info.json")):
            continue
        for folder in ("rgb", "mask", "mask_visib"):
            if os.path.isdir(os.path.join(source, folder)):
                os.symlink(os.path.abspath(os.path.join(source, folder)),
                           os.path.join(out, scene, folder))
        gt = json.load(open(os.path.join(source, "scene_gt.json")))
        info = json.load(open(os.path.join(source, "scene_gt_info.json")))
        cameras = json.load(open(os.path.join(source, "scene_camera.json")))
        for frame, instances in info.items():
            K = np.array(cameras[frame]["cam_K"]).reshape(3, 3)
            width = cameras[frame].get("width", 640)
            height = cameras[frame].get("height", 480)
            for k, entry in enumerate(instances):
                g = gt[frame][k]
                m = models[str(g["obj_id"])]
                corners = np.array([[m["min_x"] + a * m["size_x"], m["min_y"] + b * m["size_y"],
                                     m["min_z"] + c * m["size_z"]]
                                    for a, b, c in itertools.product([0, 1], repeat=3)])
                X = (np.array(g["cam_R_m2c"]).reshape(3, 3) @ corners.T).T + np.array(g["cam_t_m2c"])
                uv = (K @ X.T).T
                uv = uv[:, :2] / uv[:, 2:]
                # capture's convention: the projected corners' pixels, bounded.
                x0 = max(0.0, uv[:, 0].min())
                y0 = max(0.0, uv[:, 1].min())
                x1 = min(float(width), uv[:, 0].max() + 1.0)
                y1 = min(float(height), uv[:, 1].max() + 1.0)
                if shift > 0.0:
                    side = 1.3 * max(x1 - x0, y1 - y0)
                    angle = rng.uniform(0.0, 2.0 * math.pi)
                    dx, dy = shift * side * math.cos(angle), shift * side * math.sin(angle)
                    x0, x1, y0, y1 = x0 + dx, x1 + dx, y0 + dy, y1 + dy
                box = [int(round(x0)), int(round(y0)), int(round(x1 - x0)), int(round(y1 - y0))]
                entry["bbox_obj"] = box
                entry["bbox_visib"] = box
        json.dump(info, open(os.path.join(out, scene, "scene_gt_info.json"), "w"))


if __name__ == "__main__":
    if len(sys.argv) not in (3, 4, 5):
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2], float(sys.argv[3]) if len(sys.argv) > 3 else 0.0,
         int(sys.argv[4]) if len(sys.argv) > 4 else 1)
