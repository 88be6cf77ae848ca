#!/usr/bin/env python3
"""How often a category's objects are one segment of their own (docs/detection.md, Paper).

Usage: sheet_segments.py TOUR LABELS... [--category paper]
TOUR is a `segcat synth` folder (categories/, instances/, depth/), each LABELS a `segcat segment`
or `detect` output folder of it. Counts the object-frames with at least 300 ground-truth pixels,
half of them with depth, and of those the ones whose best-overlapping segment has IoU > 0.5 with
the object; prints the count and the mean best IoU per LABELS folder.
"""
import argparse
import glob
import json
import os

import cv2
import numpy as np

parser = argparse.ArgumentParser()
parser.add_argument("tour")
parser.add_argument("labels", nargs="+")
parser.add_argument("--category", default="paper")
args = parser.parse_args()

scene = json.load(open(os.path.join(args.tour, "scene.json")))
category_id = next(o["category_id"] for o in scene["objects"] if o["category"] == args.category)
frames = sorted(os.path.basename(f) for f in glob.glob(os.path.join(args.tour, "categories", "*.png")))
for labels_dir in args.labels:
    ious = []
    for name in frames:
        read = lambda sub, d=args.tour: cv2.imread(os.path.join(d, sub, name), cv2.IMREAD_UNCHANGED)
        categories, instances, depth = read("categories"), read("instances"), read("depth")
        labels = read("labels", labels_dir)
        for instance in np.unique(instances[categories == category_id]):
            mask = (instances == instance) & (categories == category_id)
            if mask.sum() < 300 or (depth[mask] > 0).mean() < 0.5:
                continue
            ids, counts = np.unique(labels[mask], return_counts=True)
            segment = labels == ids[np.argmax(counts)]
            ious.append((segment & mask).sum() / (segment | mask).sum())
    ious = np.array(ious)
    print(f"{labels_dir}: {len(ious)} {args.category}-frames, {int((ious > 0.5).sum())} with a "
          f"segment of IoU > 0.5, mean best IoU {ious.mean():.3f}")
