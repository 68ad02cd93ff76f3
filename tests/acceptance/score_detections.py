#!/usr/bin/python3
"""Scores a detections log (spec section 6) against a simulated dataset's
truth.json (spec section 5): targets found, centre errors, names right and
wrong. Written from the spec only.

usage: score_detections.py DATASET DETECTIONS.csv [--json] [--min-peak-dn X]
                           [--examples N] [--by-object]

Truth rows are read by the names in truth.json's "image_point_columns" when
it has them (view_angle_deg, peak_dn); without them the view angle is the
tenth value of a row, as `retrotrack simulate` writes it.

A truth target counts as found when a blob lies within max(1 px, a quarter of
its image diameter) of its projected centre. --min-peak-dn X restricts the
"visible" set (the denominator of the rates and the by-angle table) to rows
whose noise-free peak_dn >= X; the rows below X still count when judging
names: a named blob is wrong unless a truth target of that name (any row of
the image, whatever its peak) lies within the same distance of it.

--by-object also prints the figures per object: visible, found, named right
and wrong names (a wrong name counts for the object it names: `object/target`,
or the object whose target has that name; a name of no object counts as
"(unknown)").

retrotrack's simulator also writes "faint_image_points" (same columns): targets
it drew too faint to list as visible. A name on one of those is counted as
"named faint", neither visible nor wrong.
"""
import argparse
import csv
import json
import math
import sys
from collections import defaultdict


def column_index(truth, name, default):
    """Index of a named value in an image_points row, or default."""
    cols = truth.get("image_point_columns")
    if not cols or name not in cols:
        return default
    i = cols.index(name)
    if cols[0] != "camera":
        # Only the extra values are named: they follow the spec's six.
        i += 6
    return i


def main(argv):
    ap = argparse.ArgumentParser(description="Score a detections log against truth.json.")
    ap.add_argument("dataset")
    ap.add_argument("detections")
    ap.add_argument("--json", action="store_true", help="also print one JSON line")
    ap.add_argument("--min-peak-dn", type=float, default=None,
                    help="visible = truth rows whose peak_dn >= X")
    ap.add_argument("--examples", type=int, default=5, help="wrong names to list")
    ap.add_argument("--by-object", action="store_true", help="also print the figures per object")
    a = ap.parse_args(argv[1:])

    truth = json.load(open(a.dataset + "/truth.json"))
    i_angle = column_index(truth, "view_angle_deg", 9)
    i_peak = column_index(truth, "peak_dn", None)
    if a.min_peak_dn is not None and i_peak is None:
        print("score_detections.py: %s/truth.json names no peak_dn column; "
              "--min-peak-dn ignored" % a.dataset, file=sys.stderr)
    by_image = defaultdict(list)
    for row in truth["image_points"]:
        by_image[(row[0], int(row[1]))].append(row)
    faint_by_image = defaultdict(dict)
    for row in truth.get("faint_image_points", []):
        faint_by_image[(row[0], int(row[1]))][row[2]] = (row[3], row[4], row[5])
    det = defaultdict(list)
    with open(a.detections) as f:
        for r in csv.DictReader(f):
            det[(r["camera"], int(r["frame"]))].append(r)

    def is_visible(p):
        if a.min_peak_dn is None or i_peak is None or len(p) <= i_peak:
            return True
        return p[i_peak] >= a.min_peak_dn

    listed = visible = found = named_right = named_wrong = named_faint = 0
    named_right_below = 0
    named_total = 0
    errors = []
    wrong_examples = []
    angle_bins = defaultdict(lambda: [0, 0, 0])   # visible, named right, found
    per_object = defaultdict(lambda: {"visible": 0, "found": 0, "named_right": 0,
                                      "named_wrong": 0})
    owner = {}            # target name (qualified and not) -> object
    for oname, o in truth.get("objects", {}).items():
        for t in o.get("targets", []):
            owner["%s/%s" % (oname, t["name"])] = oname
            owner.setdefault(t["name"], oname)
    for key in sorted(set(by_image) | set(det)):
        points = by_image.get(key, [])
        blobs = det.get(key, [])
        coords = [(float(b["u"]), float(b["v"])) for b in blobs]
        for p in points:
            listed += 1
            vis = is_visible(p)
            obj = per_object[p[2].split("/", 1)[0]]
            if vis:
                visible += 1
                obj["visible"] += 1
                angle = p[i_angle] if len(p) > i_angle else 0.0
                abin = min(8, int(angle // 10))
                angle_bins[abin][0] += 1
            best, best_d = None, 1e9
            for i, (u, v) in enumerate(coords):
                d = math.hypot(u - p[3], v - p[4])
                if d < best_d:
                    best, best_d = i, d
            if best is None or best_d > max(1.0, 0.25 * p[5]):
                continue
            name = blobs[best]["name"]
            target = p[2]
            short = target.split("/", 1)[1]
            right = name == target or name == short
            if not vis:
                named_right_below += right
                continue
            found += 1
            obj["found"] += 1
            angle_bins[abin][2] += 1
            errors.append(best_d)
            if right:
                named_right += 1
                obj["named_right"] += 1
                angle_bins[abin][1] += 1
        # Any named blob whose name is not the truth target there is wrong.
        truth_at = {}
        for p in points:
            truth_at[p[2]] = (p[3], p[4], p[5])
        for i, b in enumerate(blobs):
            if not b["name"]:
                continue
            named_total += 1
            t = truth_at.get(b["name"])
            if t is None:
                # Allow unqualified names.
                t = next((v for k, v in truth_at.items() if k.split("/", 1)[1] == b["name"]), None)
            u, v = coords[i]
            if t is None or math.hypot(u - t[0], v - t[1]) > max(1.0, 0.25 * t[2]):
                faint = faint_by_image[key]
                f = faint.get(b["name"])
                if f is None:
                    f = next((v for k, v in faint.items() if k.split("/", 1)[1] == b["name"]), None)
                if f is not None and math.hypot(u - f[0], v - f[1]) <= max(1.0, 0.25 * f[2]):
                    named_faint += 1
                    continue
                named_wrong += 1
                per_object[owner.get(b["name"], "(unknown)")]["named_wrong"] += 1
                if len(wrong_examples) < a.examples:
                    # the nearest truth target, to tell a swap from a ghost
                    near = min(points, key=lambda p: math.hypot(u - p[3], v - p[4]), default=None)
                    near_s = ("nearest truth %s at %.1f px" % (
                        near[2], math.hypot(u - near[3], v - near[4]))) if near else "no truth"
                    where = ("truth %s at %.1f px" % (b["name"], math.hypot(u - t[0], v - t[1]))
                             if t else "%s not listed in this image" % b["name"])
                    wrong_examples.append((key, b["name"], u, v, where, near_s))
    rms = math.sqrt(sum(e * e for e in errors) / len(errors)) if errors else 0
    print("images %d, visible targets %d" % (len(by_image), visible))
    if a.min_peak_dn is not None and i_peak is not None:
        print("(visible: peak_dn >= %g; %d truth rows in all, %d below; %d of those named right)"
              % (a.min_peak_dn, listed, listed - visible, named_right_below))
    print("found %d (%.2f%%), centre rms %.4f px" % (found, 100.0 * found / max(1, visible), rms))
    print("named right %d (%.2f%% of visible, %.2f%% of found), wrong names %d" % (
        named_right, 100.0 * named_right / max(1, visible), 100.0 * named_right / max(1, found),
        named_wrong))
    if "faint_image_points" in truth:
        print("named faint %d (targets drawn below the visibility threshold: not wrong, "
              "not visible)" % named_faint)
    print("named by viewing angle (deg): " + ", ".join(
        "%d-%d %.1f%% (%d)" % (10 * k, 10 * k + 10, 100.0 * n[1] / max(1, n[0]), n[0])
        for k, n in sorted(angle_bins.items())))
    if a.by_object:
        for oname, n in sorted(per_object.items()):
            print("  %s: visible %d, found %d (%.2f%%), named right %d (%.2f%% of visible), "
                  "wrong names %d" % (oname, n["visible"], n["found"],
                                      100.0 * n["found"] / max(1, n["visible"]),
                                      n["named_right"],
                                      100.0 * n["named_right"] / max(1, n["visible"]),
                                      n["named_wrong"]))
    for w in wrong_examples:
        print("  wrong:", w)
    if a.json:
        print(json.dumps({
            "visible": visible, "found": found, "rms_px": rms,
            "named_right": named_right, "named_wrong": named_wrong,
            "named_faint": named_faint,
            "named_fraction": named_right / max(1, visible),
            "listed": listed, "min_peak_dn": a.min_peak_dn if i_peak is not None else None,
            "named_right_below_min_peak": named_right_below, "named_blobs": named_total,
            "found_fraction": found / max(1, visible),
            **({"by_object": {k: dict(v) for k, v in sorted(per_object.items())}}
               if a.by_object else {}),
            "by_angle": [{"from_deg": 10 * k, "to_deg": 10 * k + 10, "visible": n[0],
                          "found": n[2], "named_right": n[1]}
                         for k, n in sorted(angle_bins.items())],
            "wrong_examples": [{"camera": w[0][0], "frame": w[0][1], "name": w[1],
                                "u": w[2], "v": w[3], "note": w[4] + "; " + w[5]}
                               for w in wrong_examples]}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
