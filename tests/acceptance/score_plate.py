#!/usr/bin/python3
"""Scores a detections log (spec section 6) of a render_views.py --scenario
plate render (truth.json, spec section 5, and plate_tiles.json): how the
plate's AprilTag tiles are named against tag size and tilt, and the cube's
dot4 targets in the same images. Written from the spec and the renderer's
own files only.

usage: score_plate.py DATASET DETECTIONS.csv [--rejected REJECTED.csv]
                      [--min-peak-dn X] [--plate NAME] [--json]

As score_detections.py: a truth target counts as found when the log's
nearest blob lies within max(1 px, a quarter of its image diameter) of its
projected centre; it is named right when that blob carries its name
(`object/target` or `target`). A named blob is wrong unless a truth target
of that name (any row of the image) lies within the same distance; a wrong
name counts for the object it names. --min-peak-dn X (default 10, the
project's measure) restricts the visible set to rows whose noise-free
peak_dn >= X.

A visible target is then one of: named right; found but named wrong; found
and unnamed ("plate not named" when no target of its object is named right
in that image, "plate named" otherwise); not found: with --rejected (the
file of `retrotrack detect --rejected`: camera, frame, u, v, reason,
area_px, major_px, minor_px, peak), the rejected blob nearest to it whose
ellipse reaches it (centre distance <= major_px / 2 + the target's image
radius) gives the reason (`merged`, ...), else "no blob".

The tile dots' figures are also given by the tag's size in pixels (the mean
side of its projected +-1 square) and its tilt (film normal against the ray
to the camera), from plate_tiles.json, in bins <35, 35-45, 45-55, >=55 px and
0-15, 15-30, 30-45, 45-60, >=60 degrees; a tile view counts as named when
all four of its dots are visible and named right.
"""
import argparse
import csv
import json
import math
import sys
from collections import defaultdict

SIZE_BINS = [(0, 35), (35, 45), (45, 55), (55, 1e9)]
TILT_BINS = [(0, 15), (15, 30), (30, 45), (45, 60), (60, 90)]
OUTCOMES = ("named", "wrong", "unnamed_object_unnamed", "unnamed_object_named",
            "rejected_merged", "rejected_other", "no_blob")


def labels(bins, unit):
    out = []
    for i, (lo, hi) in enumerate(bins):
        if i == len(bins) - 1:
            out.append(">=%g %s" % (lo, unit))
        elif lo == 0 and unit == "px":
            out.append("<%g %s" % (hi, unit))
        else:
            out.append("%g-%g %s" % (lo, hi, unit))
    return out


SIZE_LABELS = labels(SIZE_BINS, "px")
TILT_LABELS = labels(TILT_BINS, "deg")


def bin_label(bins, names, x):
    for (lo, hi), name in zip(bins, names):
        if x < hi or (lo, hi) == bins[-1]:
            return name


def main(argv):
    ap = argparse.ArgumentParser(description="Score a plate render's detections log.")
    ap.add_argument("dataset")
    ap.add_argument("detections")
    ap.add_argument("--rejected", help="rejected blobs (retrotrack detect --rejected)")
    ap.add_argument("--min-peak-dn", type=float, default=10.0,
                    help="visible = truth rows whose peak_dn >= X (default 10)")
    ap.add_argument("--plate", default="plate", help="the plate's object name")
    ap.add_argument("--json", action="store_true", help="also print one JSON line")
    a = ap.parse_args(argv[1:])

    truth = json.load(open(a.dataset + "/truth.json"))
    cols = truth["image_point_columns"]
    col = {k: cols.index(k) for k in cols}
    tiles_file = json.load(open(a.dataset + "/plate_tiles.json"))
    tcols = tiles_file["columns"]
    tile_rows = [dict(zip(tcols, r)) for r in tiles_file["rows"]]
    plate = truth["objects"][a.plate]
    tile_of = {}                  # plate target name -> tile code
    for t in plate.get("tiles", []):
        for n in t["targets"]:
            tile_of["%s/%s" % (a.plate, n)] = t["code"]
    owner = {}
    for oname, o in truth["objects"].items():
        for t in o["targets"]:
            owner["%s/%s" % (oname, t["name"])] = oname
            owner.setdefault(t["name"], oname)
    tile_view = {(r["camera"], int(r["frame"]), r["code"]): r for r in tile_rows}

    by_image = defaultdict(list)
    for row in truth["image_points"]:
        by_image[(row[0], int(row[1]))].append(row)
    det = defaultdict(list)
    with open(a.detections) as f:
        for r in csv.DictReader(f):
            det[(r["camera"], int(r["frame"]))].append(r)
    rej = defaultdict(list)
    if a.rejected:
        with open(a.rejected) as f:
            for r in csv.DictReader(f):
                rej[(r["camera"], int(r["frame"]))].append(r)

    # outcome counts: kind ("tile", "uncoded", or another object's name) -> outcome -> n
    counts = defaultdict(lambda: defaultdict(int))
    wrong = defaultdict(int)
    by_size = defaultdict(lambda: defaultdict(int))
    by_tilt = defaultdict(lambda: defaultdict(int))
    tile_named = defaultdict(lambda: [0, 0])    # (bin kind, label) -> [views, named]
    plate_images = [0, 0]                        # images with a visible plate target, named
    lost_where_named = defaultdict(int)          # plate targets not named where the plate is
    images = set(by_image) | set(det)
    for key in sorted(images):
        points = by_image.get(key, [])
        blobs = det.get(key, [])
        coords = [(float(b["u"]), float(b["v"])) for b in blobs]
        outcome = {}
        for p in points:
            best, best_d = None, 1e9
            for i, (u, v) in enumerate(coords):
                d = math.hypot(u - p[3], v - p[4])
                if d < best_d:
                    best, best_d = i, d
            tol = max(1.0, 0.25 * p[5])
            if best is not None and best_d <= tol:
                name = blobs[best]["name"]
                if not name:
                    outcome[p[2]] = "unnamed"
                elif name == p[2] or name == p[2].split("/", 1)[1]:
                    outcome[p[2]] = "named"
                else:
                    outcome[p[2]] = "wrong"
                continue
            reason = "no_blob"
            near = [(math.hypot(float(r["u"]) - p[3], float(r["v"]) - p[4]), r)
                    for r in rej.get(key, [])]
            near = [(d, r) for d, r in near if d <= 0.5 * float(r["major_px"]) + 0.5 * p[5]]
            if near:
                r = min(near, key=lambda x: x[0])[1]
                reason = "rejected_merged" if r["reason"] == "merged" else "rejected_other"
            outcome[p[2]] = reason
        named_objects = {t.split("/", 1)[0] for t, o in outcome.items() if o == "named"}
        # Wrong names, by the object they name.
        truth_at = {p[2]: (p[3], p[4], p[5]) for p in points}
        for i, b in enumerate(blobs):
            if not b["name"]:
                continue
            t = truth_at.get(b["name"])
            if t is None:
                t = next((v for k, v in truth_at.items() if k.split("/", 1)[1] == b["name"]), None)
            u, v = coords[i]
            if t is None or math.hypot(u - t[0], v - t[1]) > max(1.0, 0.25 * t[2]):
                wrong[owner.get(b["name"], "(unknown)")] += 1
        views = defaultdict(list)
        plate_seen = False
        for p in points:
            if p[col["peak_dn"]] < a.min_peak_dn:
                continue
            o = outcome[p[2]]
            obj = p[2].split("/", 1)[0]
            if o == "unnamed":
                o = "unnamed_object_named" if obj in named_objects else "unnamed_object_unnamed"
            if obj == a.plate:
                plate_seen = True
                if a.plate in named_objects and o != "named":
                    lost_where_named[o] += 1
                kind = "tile" if p[2] in tile_of else "uncoded"
            else:
                kind = obj
            counts[kind][o] += 1
            counts[kind]["visible"] += 1
            if kind == "tile":
                tv = tile_view[(key[0], key[1], tile_of[p[2]])]
                sl = bin_label(SIZE_BINS, SIZE_LABELS, tv["size_px"])
                tl = bin_label(TILT_BINS, TILT_LABELS, tv["tilt_deg"])
                for table, label in ((by_size, sl), (by_tilt, tl)):
                    table[label][o] += 1
                    table[label]["visible"] += 1
                views[tile_of[p[2]]].append(o)
        if plate_seen:
            plate_images[0] += 1
            plate_images[1] += a.plate in named_objects
        for code, outs in views.items():
            if len(outs) != 4:
                continue
            tv = tile_view[(key[0], key[1], code)]
            ok = all(o == "named" for o in outs)
            for k, label in (("size", bin_label(SIZE_BINS, SIZE_LABELS, tv["size_px"])),
                             ("tilt", bin_label(TILT_BINS, TILT_LABELS, tv["tilt_deg"]))):
                tile_named[(k, label)][0] += 1
                tile_named[(k, label)][1] += ok

    def pct(n, d):
        return 100.0 * n / max(1, d)

    print("images %d (visible: peak_dn >= %g)" % (len(images), a.min_peak_dn))
    plate_vis = counts["tile"]["visible"] + counts["uncoded"]["visible"]
    plate_named = counts["tile"]["named"] + counts["uncoded"]["named"]
    print("plate: named %d / visible %d (%.1f%%), wrong names %d"
          % (plate_named, plate_vis, pct(plate_named, plate_vis), wrong.get(a.plate, 0)))
    for kind, label in (("tile", "tile dots"), ("uncoded", "uncoded dots")):
        c = counts[kind]
        v = c["visible"]
        print("  %s: visible %d, named %d (%.1f%%), found named wrong %d, found unnamed %d "
              "(%.1f%%; %d with the plate unnamed in that image, %d with it named), not found: "
              "rejected merged %d (%.1f%%), rejected otherwise %d, no blob %d"
              % (label, v, c["named"], pct(c["named"], v), c["wrong"],
                 c["unnamed_object_unnamed"] + c["unnamed_object_named"],
                 pct(c["unnamed_object_unnamed"] + c["unnamed_object_named"], v),
                 c["unnamed_object_unnamed"], c["unnamed_object_named"],
                 c["rejected_merged"], pct(c["rejected_merged"], v), c["rejected_other"],
                 c["no_blob"]))
    print("  plate named in %d of %d images with a visible plate target; where it is named, "
          "%d of its visible targets are not (%s)"
          % (plate_images[1], plate_images[0], sum(lost_where_named.values()),
             ", ".join("%s %d" % kv for kv in sorted(lost_where_named.items())) or "-"))
    for title, table, names, k in (("tag size", by_size, SIZE_LABELS, "size"),
                                   ("tilt", by_tilt, TILT_LABELS, "tilt")):
        print("  tile dots by %-8s   visible  named  unnamed  merged  other | tile views  "
              "all 4 named" % (title + ":"))
        for label in names:
            c = table.get(label, {})
            v = c.get("visible", 0)
            un = c.get("unnamed_object_unnamed", 0) + c.get("unnamed_object_named", 0)
            other = v - c.get("named", 0) - un - c.get("rejected_merged", 0)
            tv = tile_named.get((k, label), [0, 0])
            print("    %-12s %7d %5.1f%% %7.1f%% %6.1f%% %5.1f%% | %10d %6.1f%%"
                  % (label, v, pct(c.get("named", 0), v), pct(un, v),
                     pct(c.get("rejected_merged", 0), v), pct(other, v), tv[0],
                     pct(tv[1], tv[0])))
    for obj in sorted(k for k in counts if k not in ("tile", "uncoded")):
        c = counts[obj]
        print("%s: named %d / visible %d (%.1f%%), wrong names %d, found unnamed %d, "
              "not found %d" % (obj, c["named"], c["visible"], pct(c["named"], c["visible"]),
                                wrong.get(obj, 0),
                                c["unnamed_object_unnamed"] + c["unnamed_object_named"],
                                c["rejected_merged"] + c["rejected_other"] + c["no_blob"]))
    if wrong.get("(unknown)"):
        print("names of no object: %d" % wrong["(unknown)"])
    if a.json:
        print(json.dumps({
            "min_peak_dn": a.min_peak_dn, "images": len(images),
            "counts": {k: dict(v) for k, v in counts.items()}, "wrong": dict(wrong),
            "plate_images": plate_images[0], "plate_named_images": plate_images[1],
            "lost_where_named": dict(lost_where_named),
            "tile_dots_by_size": {k: dict(v) for k, v in by_size.items()},
            "tile_dots_by_tilt": {k: dict(v) for k, v in by_tilt.items()},
            "tile_views_named": {"%s %s" % k: v for k, v in tile_named.items()}}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
