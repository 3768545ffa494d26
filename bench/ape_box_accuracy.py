#!/usr/bin/python3
"""How far `graspose predict` boxes are from the object's true 2D box on a BOP split.

    /usr/bin/python3 bench/ape_box_accuracy.py SPLIT predictions.jsonl

SPLIT holds 000000/scene_gt.json, scene_camera.json, scene_gt_info.json and
../models/models_info.json (a sim-capture ground_truth/ folder). The true box is the one
`capture` labels and the detector learns: the bounds of the projected 3D box (from the pose
and models_info's box). Prints the mean and median IoU, the IoU against the silhouette box
(scene_gt_info bbox_obj), the box side ratio (predicted / true, p10 and p90) and the centre
error (px). Needs numpy (Debian's python3-numpy, which /usr/bin/python3 has).
"""
import itertools
import json
import os
import statistics
import sys

import numpy as np


def iou(a, b):
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = ix * iy
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0


def box_corners(info):
    return np.array([[info["min_x"] + a * info["size_x"], info["min_y"] + b * info["size_y"],
                      info["min_z"] + c * info["size_z"]]
                     for a, b, c in itertools.product([0, 1], repeat=3)])


def main(split, predictions):
    scene = os.path.join(split, "000000")
    gt = json.load(open(os.path.join(scene, "scene_gt.json")))
    info = json.load(open(os.path.join(scene, "scene_gt_info.json")))
    cameras = json.load(open(os.path.join(scene, "scene_camera.json")))
    models = json.load(open(os.path.join(split, "models", "models_info.json")))
    ious, silhouette_ious, ratios, centre_errors = [], [], [], []
    for line in open(predictions):
        p = json.loads(line)
        if not p.get("found", False):
            continue
        frame = str(p["frame"])
        g = gt[frame][0]
        R = np.array(g["cam_R_m2c"]).reshape(3, 3)
        t = np.array(g["cam_t_m2c"])
        K = np.array(cameras[frame]["cam_K"]).reshape(3, 3)
        X = (R @ box_corners(models[str(g["obj_id"])]).T).T + t
        uv = (K @ X.T).T
        uv = uv[:, :2] / uv[:, 2:]
        # capture's convention: the projected corners' pixels, bounded.
        true = [uv[:, 0].min(), uv[:, 1].min(), uv[:, 0].max() + 1.0, uv[:, 1].max() + 1.0]
        x, y, w, h = info[frame][0]["bbox_obj"]
        box = p["box"]
        ious.append(iou(box, true))
        silhouette_ious.append(iou(box, [x, y, x + w, y + h]))
        ratios.append(max(box[2] - box[0], box[3] - box[1]) /
                      max(true[2] - true[0], true[3] - true[1]))
        centre_errors.append(np.hypot((box[0] + box[2] - true[0] - true[2]) / 2,
                                      (box[1] + box[3] - true[1] - true[3]) / 2))
    print(f"{len(ious)} boxes: IoU with the projected 3D box mean {statistics.mean(ious):.2f} "
          f"median {statistics.median(ious):.2f}; with the silhouette box "
          f"{statistics.mean(silhouette_ious):.2f}; side ratio median "
          f"{statistics.median(ratios):.2f} (p10 {np.percentile(ratios, 10):.2f}, p90 "
          f"{np.percentile(ratios, 90):.2f}); centre error median "
          f"{statistics.median(centre_errors):.1f} px (p90 {np.percentile(centre_errors, 90):.1f})")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
