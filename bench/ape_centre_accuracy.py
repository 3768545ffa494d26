#!/usr/bin/python3
"""How far a BOP results CSV's object origins are from the truth, in the image and in depth.

    /usr/bin/python3 bench/ape_centre_accuracy.py results_ape.csv SPLIT

SPLIT holds NNNNNN/scene_gt.json and scene_camera.json (a sim-capture ground_truth/ folder).
For every image with a prediction: the distance (px) between the projections of the predicted
and the true object origin (t), and the depth error |Tz - Tz_true| / Tz_true (%). Prints the
median and the 90th percentile of each. Standard library only.
"""
import csv
import json
import os
import statistics
import sys


def project(K, t):
    return K[0] * t[0] / t[2] + K[2], K[4] * t[1] / t[2] + K[5]


def percentile(values, fraction):
    ordered = sorted(values)
    return ordered[int(fraction * (len(ordered) - 1))]


def main(results_path, split):
    predicted = {}
    for row in csv.DictReader(open(results_path, newline="")):
        predicted[(int(row["scene_id"]), int(row["im_id"]))] = [float(v) for v in row["t"].split()]
    pixels, depths = [], []
    for scene in sorted(os.listdir(split)):
        folder = os.path.join(split, scene)
        if not os.path.isfile(os.path.join(folder, "scene_gt.json")):
            continue
        truth = json.load(open(os.path.join(folder, "scene_gt.json")))
        cameras = json.load(open(os.path.join(folder, "scene_camera.json")))
        for image, instances in truth.items():
            key = (int(scene), int(image))
            if key not in predicted or not instances:
                continue
            K = cameras[image]["cam_K"]
            t_true, t = instances[0]["cam_t_m2c"], predicted[key]
            (u0, v0), (u, v) = project(K, t_true), project(K, t)
            pixels.append(((u - u0) ** 2 + (v - v0) ** 2) ** 0.5)
            depths.append(100.0 * abs(t[2] - t_true[2]) / t_true[2])
    if not pixels:
        sys.exit(f"{results_path}: no prediction matches an image of {split}")
    print(f"{results_path}: n {len(pixels)}, origin in the image: median "
          f"{statistics.median(pixels):.1f} px, p90 {percentile(pixels, 0.9):.1f} px; depth: "
          f"median {statistics.median(depths):.1f}%, p90 {percentile(depths, 0.9):.1f}%")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
