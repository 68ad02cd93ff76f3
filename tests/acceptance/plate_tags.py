#!/usr/bin/python3
"""Reads the tags of a render_views.py --scenario plate render with
libapriltag itself (through ctypes; no retrotrack code), to tell the
decoder's share of the losses from the naming's: per tile view in
plate_tiles.json, whether libapriltag finds the tag (tag36h11, at most
--max-hamming corrected bits) at --decimate, its decision margin, and
whether its corners p[k] land on the projected corners of the +-1 square
in the project's order (corner k at tag coordinates (-1, 1), (1, 1),
(1, -1), (-1, -1)): a check of the cells' orientation that does not go
through retrotrack.

usage: plate_tags.py DATASET [--decimate 2] [--max-hamming 1] [--min-margin 30]
                     [--lib libapriltag.so.3] [--detections DET.csv] [--plate NAME]

With --detections (a detections log of the same dataset, spec section 6)
the images are also counted by how many of the plate's tags libapriltag
read there against whether the log names any target of the plate (--plate,
default "plate") in that image.

--decimate, --max-hamming and --min-margin default to the values
modules/codes/apriltag_tile.h documents for the project's decoder
(quad_decimate 2, max_hamming 1, min_decision_margin 30); a tag counts as
read when its margin reaches --min-margin. libapriltag's pixel coordinates
put (0, 0) at the first pixel's corner, spec section 1 at its centre: 0.5 px
is subtracted from its corners.
"""
import argparse
import csv
import ctypes
import json
import os
import sys
from collections import defaultdict

import cv2
import numpy as np

from score_plate import SIZE_BINS, SIZE_LABELS, TILT_BINS, TILT_LABELS, bin_label


class ImageU8(ctypes.Structure):
    _fields_ = [("width", ctypes.c_int32), ("height", ctypes.c_int32),
                ("stride", ctypes.c_int32), ("buf", ctypes.POINTER(ctypes.c_uint8))]


class DetectorHead(ctypes.Structure):
    # The leading fields of struct apriltag_detector (apriltag.h).
    _fields_ = [("nthreads", ctypes.c_int), ("quad_decimate", ctypes.c_float),
                ("quad_sigma", ctypes.c_float), ("refine_edges", ctypes.c_bool),
                ("decode_sharpening", ctypes.c_double), ("debug", ctypes.c_bool)]


class Detection(ctypes.Structure):
    _fields_ = [("family", ctypes.c_void_p), ("id", ctypes.c_int), ("hamming", ctypes.c_int),
                ("decision_margin", ctypes.c_float), ("H", ctypes.c_void_p),
                ("c", ctypes.c_double * 2), ("p", (ctypes.c_double * 2) * 4)]


class ZArray(ctypes.Structure):
    _fields_ = [("el_sz", ctypes.c_size_t), ("size", ctypes.c_int), ("alloc", ctypes.c_int),
                ("data", ctypes.c_void_p)]


class Decoder:
    def __init__(self, lib, decimate, max_hamming):
        self.lib = ctypes.CDLL(lib)
        L = self.lib
        L.apriltag_detector_create.restype = ctypes.POINTER(DetectorHead)
        L.tag36h11_create.restype = ctypes.c_void_p
        L.apriltag_detector_add_family_bits.argtypes = [ctypes.POINTER(DetectorHead),
                                                        ctypes.c_void_p, ctypes.c_int]
        L.apriltag_detector_detect.restype = ctypes.POINTER(ZArray)
        L.apriltag_detector_detect.argtypes = [ctypes.POINTER(DetectorHead),
                                               ctypes.POINTER(ImageU8)]
        L.apriltag_detections_destroy.argtypes = [ctypes.POINTER(ZArray)]
        self.td = L.apriltag_detector_create()
        self.td.contents.quad_decimate = decimate
        self.td.contents.nthreads = 1
        self.fam = L.tag36h11_create()
        L.apriltag_detector_add_family_bits(self.td, self.fam, max_hamming)

    def detect(self, img):
        img = np.ascontiguousarray(img, dtype=np.uint8)
        im = ImageU8(img.shape[1], img.shape[0], img.shape[1],
                     img.ctypes.data_as(ctypes.POINTER(ctypes.c_uint8)))
        za = self.lib.apriltag_detector_detect(self.td, ctypes.byref(im))
        out = []
        z = za.contents
        ptrs = ctypes.cast(z.data, ctypes.POINTER(ctypes.POINTER(Detection)))
        for i in range(z.size):
            d = ptrs[i].contents
            out.append({"id": d.id, "hamming": d.hamming, "margin": float(d.decision_margin),
                        "p": [[d.p[k][0] - 0.5, d.p[k][1] - 0.5] for k in range(4)]})
        self.lib.apriltag_detections_destroy(za)
        return out


def main(argv):
    ap = argparse.ArgumentParser(description="Read a plate render's tags with libapriltag.")
    ap.add_argument("dataset")
    ap.add_argument("--decimate", type=float, default=2.0)
    ap.add_argument("--max-hamming", type=int, default=1)
    ap.add_argument("--min-margin", type=float, default=30.0)
    ap.add_argument("--lib", default="libapriltag.so.3")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--detections", help="detections log: images by tags read and plate named")
    ap.add_argument("--plate", default="plate")
    a = ap.parse_args(argv[1:])
    ds = json.load(open(os.path.join(a.dataset, "dataset.json")))
    pt = json.load(open(os.path.join(a.dataset, "plate_tiles.json")))
    rows = [dict(zip(pt["columns"], r)) for r in pt["rows"]]
    dec = Decoder(a.lib, a.decimate, a.max_hamming)
    by_image = defaultdict(list)
    for r in rows:
        if r["facing"] and r["in_image"] and r["hidden_points"] == 0:
            by_image[(r["camera"], int(r["frame"]))].append(r)
    stats = {"size": defaultdict(lambda: [0, 0, 0, []]), "tilt": defaultdict(lambda: [0, 0, 0, []])}
    views = found = read = 0
    corner_err, rotated, others = [], 0, 0
    read_in_image = {}
    for (cam, frame), tiles in sorted(by_image.items()):
        path = os.path.join(a.dataset, ds["images"].format(camera=cam, frame=frame))
        dets = dec.detect(cv2.imread(path, cv2.IMREAD_UNCHANGED))
        by_id = {d["id"]: d for d in dets}
        ids = {int(t["code"].split(":")[1]) for t in tiles}
        others += sum(1 for d in dets if d["id"] not in ids)
        read_in_image[(cam, frame)] = 0
        for t in tiles:
            views += 1
            d = by_id.get(int(t["code"].split(":")[1]))
            keys = (("size", bin_label(SIZE_BINS, SIZE_LABELS, t["size_px"])),
                    ("tilt", bin_label(TILT_BINS, TILT_LABELS, t["tilt_deg"])))
            for k, label in keys:
                stats[k][label][0] += 1
            if d is None:
                continue
            found += 1
            ok = d["margin"] >= a.min_margin
            read += ok
            read_in_image[(cam, frame)] += ok
            for k, label in keys:
                stats[k][label][1] += 1
                stats[k][label][2] += ok
                stats[k][label][3].append(d["margin"])
            c = np.array(t["corners_uv"])
            p = np.array(d["p"])
            err = [np.abs(np.roll(p, -s, axis=0) - c).max() for s in range(4)]
            corner_err.append(err[0])
            rotated += int(np.argmin(err) != 0)
    print("plate_tags.py: libapriltag tag36h11, decimate %g, max hamming %d, read = margin >= %g"
          % (a.decimate, a.max_hamming, a.min_margin))
    print("tile views %d (facing, in the image, unhidden): found %d (%.1f%%), read %d (%.1f%%); "
          "other tag ids found %d" % (views, found, 100.0 * found / max(1, views), read,
                                      100.0 * read / max(1, views), others))
    if corner_err:
        e = np.array(corner_err)
        print("corners p[k] against the projected corner k: max error median %.3f px, "
              "95%% %.3f px, max %.3f px; %d found with their corners in another order"
              % (np.median(e), np.percentile(e, 95), e.max(), rotated))
    for k, names in (("size", SIZE_LABELS), ("tilt", TILT_LABELS)):
        print("  by tag %-5s  views  found   read  margin (median, 10%%)" % k)
        for label in names:
            v, f, r, m = stats[k].get(label, [0, 0, 0, []])
            ms = ("%5.1f %5.1f" % (np.median(m), np.percentile(m, 10))) if m else "    -     -"
            print("    %-10s %6d %5.1f%% %5.1f%%  %s" % (label, v, 100.0 * f / max(1, v),
                                                      100.0 * r / max(1, v), ms))
    if a.detections:
        named = set()
        prefix = a.plate + "/"
        names = {a.plate + "/" + t["name"] for t in
                 json.load(open(os.path.join(a.dataset, "truth.json")))["objects"][a.plate]["targets"]}
        short = {n.split("/", 1)[1] for n in names}
        with open(a.detections) as f:
            for r in csv.DictReader(f):
                if r["name"].startswith(prefix) or r["name"] in short:
                    named.add((r["camera"], int(r["frame"])))
        table = defaultdict(lambda: [0, 0])
        for key, n in read_in_image.items():
            table[min(n, 2)][key in named] += 1
        print("  images by tags read (margin >= %g): plate not named / named in %s"
              % (a.min_margin, a.detections))
        for n, label in ((0, "0 tags"), (1, "1 tag"), (2, "2-4 tags")):
            print("    %-9s %4d / %4d" % (label, table[n][0], table[n][1]))
    if a.json:
        print(json.dumps({"views": views, "found": found, "read": read,
                          "corner_err_max_px": float(max(corner_err)) if corner_err else None,
                          "rotated": rotated, "other_ids": others}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
