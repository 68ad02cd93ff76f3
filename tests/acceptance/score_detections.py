#!/usr/bin/python3
"""Scores a detections log (spec section 6) against a simulated dataset's
truth.json (spec section 5): targets found, centre errors, names right and
wrong. Written from the spec only.

usage: score_detections.py DATASET DETECTIONS.csv [--json]
"""
import csv
import json
import math
import sys
from collections import defaultdict


def main(argv):
    if len(argv) < 3:
        print(__doc__, file=sys.stderr)
        return 2
    truth = json.load(open(argv[1] + "/truth.json"))
    by_image = defaultdict(list)
    for row in truth["image_points"]:
        by_image[(row[0], int(row[1]))].append(row)
    det = defaultdict(list)
    with open(argv[2]) as f:
        for r in csv.DictReader(f):
            det[(r["camera"], int(r["frame"]))].append(r)
    visible = found = named_right = named_wrong = 0
    errors = []
    wrong_examples = []
    angle_bins = defaultdict(lambda: [0, 0])
    for key, points in by_image.items():
        blobs = det.get(key, [])
        coords = [(float(b["u"]), float(b["v"])) for b in blobs]
        used = set()
        for p in points:
            visible += 1
            angle = p[9] if len(p) > 9 else 0.0
            abin = min(8, int(angle // 10))
            angle_bins[abin][0] += 1
            best, best_d = None, 1e9
            for i, (u, v) in enumerate(coords):
                d = math.hypot(u - p[3], v - p[4])
                if d < best_d:
                    best, best_d = i, d
            if best is None or best_d > max(1.0, 0.25 * p[5]):
                continue
            found += 1
            used.add(best)
            errors.append(best_d)
            name = blobs[best]["name"]
            target = p[2]
            short = target.split("/", 1)[1]
            if name == target or name == short:
                named_right += 1
                angle_bins[abin][1] += 1
        # Any named blob whose name is not the truth target there is wrong.
        truth_at = {}
        for p in points:
            truth_at[p[2]] = (p[3], p[4], p[5])
        for i, b in enumerate(blobs):
            if not b["name"]:
                continue
            t = truth_at.get(b["name"])
            if t is None:
                # Allow unqualified names.
                t = next((v for k, v in truth_at.items() if k.split("/", 1)[1] == b["name"]), None)
            u, v = coords[i]
            if t is None or math.hypot(u - t[0], v - t[1]) > max(1.0, 0.25 * t[2]):
                named_wrong += 1
                if len(wrong_examples) < 5:
                    wrong_examples.append((key, b["name"], u, v))
    rms = math.sqrt(sum(e * e for e in errors) / len(errors)) if errors else 0
    print("images %d, visible targets %d" % (len(by_image), visible))
    print("found %d (%.2f%%), centre rms %.4f px" % (found, 100.0 * found / max(1, visible), rms))
    print("named right %d (%.2f%% of visible, %.2f%% of found), wrong names %d" % (
        named_right, 100.0 * named_right / max(1, visible), 100.0 * named_right / max(1, found),
        named_wrong))
    print("named by viewing angle (deg): " + ", ".join(
        "%d-%d %.1f%% (%d)" % (10 * k, 10 * k + 10, 100.0 * n[1] / max(1, n[0]), n[0])
        for k, n in sorted(angle_bins.items())))
    for w in wrong_examples:
        print("  wrong:", w)
    if "--json" in argv:
        print(json.dumps({"visible": visible, "found": found, "rms_px": rms,
                          "named_right": named_right, "named_wrong": named_wrong,
                          "named_fraction": named_right / max(1, visible)}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
