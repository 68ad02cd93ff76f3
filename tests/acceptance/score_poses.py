#!/usr/bin/python3
"""Scores a pose log (spec section 7) against a simulated dataset's truth.json
(spec section 5). Written from docs/FORMATS.md only; needs nothing beyond the
Python standard library.

usage: score_poses.py DATASET POSES.csv [--objects a,b] [--max-not-ok F]
                      [--max-t-rms MM] [--max-r-rms DEG] [--ratio-range LO HI]
                      [--check-relative]
       score_poses.py --self-test [DATASET]

DATASET is a dataset folder holding truth.json, or the truth.json itself.
Columns of the pose log are found by their header names: frame, object,
status, x, y, z, rx, ry, rz, qw, qx, qy, qz and, when present, sigma_t_mm and
sigma_r_deg (other columns are ignored).

Per object of truth.json (or of --objects) and overall:
- rows_expected: frames of truth.json's "poses" (x objects, overall);
  rows_present: rows of the log for them; rows_missing; duplicate rows (the
  first one counts); status counts; not_ok_fraction = 1 - (ok rows /
  rows_expected), so a missing row counts as not ok. An `ok` row whose pose
  values are empty or not numbers counts as "bad_values" (and as not ok).
- t_err = |t_est - t_true| (mm) and r_err = the angle of R_true^T R_est (deg,
  R_est from the quaternion qw,qx,qy,qz, normalised) over the ok rows: RMS,
  max and the frame of the max.
- sigma_t_mm and sigma_r_deg: RMS over the ok rows that give them (n_sigma),
  and ratio_t = RMS(t_err) / RMS(sigma_t_mm), ratio_r likewise, both over
  those same rows. For sigma as the spec defines it (square root of the
  covariance's trace) a consistent estimator gives ratios near 1.
- euler_quat_max_deg: the largest angle between R = Rz(rz) Ry(ry) Rx(rx)
  (degrees, XYZ fixed angles, spec section 1) and the quaternion's rotation;
  quat_norm_max_dev: the largest | |q| - 1 |.
Rows whose object is `A@B` are relative poses T_B_A (the tool A in the frame
of the reference B), scored the same way against T_world_B^-1 T_world_A, per
pair present in the log ("relative", "relative_overall"; rows_expected =
frames for each pair that appears). Rows of unknown objects or frames, and
rows out of frame order, are counted ("unexpected_rows", "out_of_order_rows").

Output: one JSON object on stdout, a short summary on stderr.
Thresholds (each given one is checked for every scored object and overall;
for relative pairs too with --check-relative): --max-not-ok F,
--max-t-rms MM, --max-r-rms DEG, --ratio-range LO HI (ratio_t and ratio_r
both within; a log without sigmas fails it); --rms-overall-only checks the
two RMS limits on the overall figures only. Exit 0 when all pass, 1 when one
fails (each failure named on stderr and in "failed") or a file cannot be
used, 2 on a usage error.

--self-test builds pose logs with known errors from DATASET's truth.json (or
from made-up poses without DATASET), scores them and checks the numbers;
exit 0 when every check passes.
"""
import argparse
import csv
import io
import json
import math
import os
import random
import sys
import tempfile

REQUIRED = ["frame", "object", "status", "x", "y", "z", "rx", "ry", "rz",
            "qw", "qx", "qy", "qz"]


class InputError(Exception):
    """A file that cannot be used (exit 1)."""


# --------------------------------------------------------------- rotations

def quat_mul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def quat_conj(q):
    return (q[0], -q[1], -q[2], -q[3])


def quat_normalise(q):
    n = math.sqrt(sum(v * v for v in q))
    return tuple(v / n for v in q)


def quat_rotate(q, p):
    return quat_mul(quat_mul(q, (0.0,) + tuple(p)), quat_conj(q))[1:]


def quat_angle_deg(q):
    """Rotation angle of a unit quaternion (accurate near 0)."""
    v = math.sqrt(q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return math.degrees(2.0 * math.atan2(v, abs(q[0])))


def quat_to_matrix(q):
    w, x, y, z = q
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]


def matmul(A, B):
    return [[sum(A[i][k] * B[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def transpose(A):
    return [[A[j][i] for j in range(3)] for i in range(3)]


def euler_xyz_fixed_to_matrix(rx, ry, rz):
    """R = Rz(rz) Ry(ry) Rx(rx), angles in degrees (spec section 1)."""
    a, b, c = math.radians(rx), math.radians(ry), math.radians(rz)
    Rx = [[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]]
    Ry = [[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]]
    Rz = [[math.cos(c), -math.sin(c), 0], [math.sin(c), math.cos(c), 0], [0, 0, 1]]
    return matmul(Rz, matmul(Ry, Rx))


def matrix_to_euler_xyz_fixed(R):
    """Inverse of euler_xyz_fixed_to_matrix (degrees)."""
    ry = -math.asin(max(-1.0, min(1.0, R[2][0])))
    rx = math.atan2(R[2][1], R[2][2])
    rz = math.atan2(R[1][0], R[0][0])
    return math.degrees(rx), math.degrees(ry), math.degrees(rz)


def matrix_angle_deg(A, B):
    """Angle of A^T B (accurate near 0)."""
    D = matmul(transpose(A), B)
    s = 0.5 * math.sqrt((D[2][1] - D[1][2]) ** 2 + (D[0][2] - D[2][0]) ** 2
                        + (D[1][0] - D[0][1]) ** 2)
    c = 0.5 * (D[0][0] + D[1][1] + D[2][2] - 1.0)
    return math.degrees(math.atan2(s, c))


# A pose: (q, t) with q a unit quaternion (w, x, y, z) and t a 3-tuple (mm).

def pose_inverse(T):
    q, t = T
    qi = quat_conj(q)
    return qi, tuple(-v for v in quat_rotate(qi, t))


def pose_compose(A, B):
    """A * B."""
    qa, ta = A
    qb, tb = B
    rb = quat_rotate(qa, tb)
    return quat_normalise(quat_mul(qa, qb)), tuple(ta[i] + rb[i] for i in range(3))


# ------------------------------------------------------------------ inputs

def load_truth(path):
    if os.path.isdir(path):
        path = os.path.join(path, "truth.json")
    try:
        truth = json.load(open(path))
    except (OSError, ValueError) as e:
        raise InputError("%s: cannot read: %s" % (path, e))
    if truth.get("format") != "retrotrack.truth/1":
        raise InputError("%s: format %r is not retrotrack.truth/1" % (path, truth.get("format")))
    poses = {}
    try:
        for p in truth["poses"]:
            poses[int(p["frame"])] = {
                name: (quat_normalise(tuple(float(v) for v in T["q"])),
                       tuple(float(v) for v in T["t"]))
                for name, T in p["T_world_object"].items()}
    except (KeyError, TypeError, ValueError) as e:
        raise InputError("%s: poses[]: %s" % (path, e))
    objects = list(truth.get("objects", {}).keys())
    for fr in poses.values():
        for name in fr:
            if name not in objects:
                objects.append(name)
    return path, poses, objects


def read_pose_log(path):
    try:
        text = open(path, newline="").read()
    except OSError as e:
        raise InputError("%s: cannot read: %s" % (path, e))
    reader = csv.reader(io.StringIO(text))
    try:
        header = [h.strip() for h in next(reader)]
    except StopIteration:
        raise InputError("%s: empty file (no header)" % path)
    missing = [c for c in REQUIRED if c not in header]
    if missing:
        raise InputError("%s: header lacks column(s) %s" % (path, ", ".join(missing)))
    col = {name: header.index(name) for name in header}
    rows = []
    for lineno, r in enumerate(reader, start=2):
        if not r or all(not v.strip() for v in r):
            continue
        get = lambda name: r[col[name]].strip() if name in col and col[name] < len(r) else ""
        rows.append({"line": lineno, **{name: get(name) for name in
                                        REQUIRED + ["sigma_t_mm", "sigma_r_deg"]}})
    return rows


def parse_pose(row):
    """(q, t, euler) of an ok row, or None when a value is empty or not a number."""
    try:
        t = tuple(float(row[k]) for k in ("x", "y", "z"))
        q = tuple(float(row[k]) for k in ("qw", "qx", "qy", "qz"))
        e = tuple(float(row[k]) for k in ("rx", "ry", "rz"))
    except ValueError:
        return None
    if not all(math.isfinite(v) for v in t + q + e):
        return None
    n = math.sqrt(sum(v * v for v in q))
    if n < 1e-9:
        return None
    return q, t, e, n


def optional_float(s):
    try:
        v = float(s)
    except ValueError:
        return None
    return v if math.isfinite(v) else None


# ----------------------------------------------------------------- scoring

class Stats:
    def __init__(self, frames):
        self.expected = frames
        self.present = 0
        self.duplicates = 0
        self.status = {}
        self.bad_values = 0
        self.ok = 0
        self.t_err = []          # (err, frame)
        self.r_err = []
        self.sig_t_only = []     # (t_err, sigma_t) where sigma_t given
        self.sig_r_only = []     # (r_err, sigma_r) where sigma_r given
        self.euler_max = 0.0
        self.qnorm_max = 0.0

    def merge(self, o):
        self.expected += o.expected
        self.present += o.present
        self.duplicates += o.duplicates
        for k, v in o.status.items():
            self.status[k] = self.status.get(k, 0) + v
        self.bad_values += o.bad_values
        self.ok += o.ok
        self.t_err += o.t_err
        self.r_err += o.r_err
        self.sig_t_only += o.sig_t_only
        self.sig_r_only += o.sig_r_only
        self.euler_max = max(self.euler_max, o.euler_max)
        self.qnorm_max = max(self.qnorm_max, o.qnorm_max)

    def add(self, row, truth_pose, frame):
        self.present += 1
        st = row["status"] or "(empty)"
        self.status[st] = self.status.get(st, 0) + 1
        if st != "ok":
            return
        p = parse_pose(row)
        if p is None:
            self.bad_values += 1
            return
        q, t, e, n = p
        q = tuple(v / n for v in q)
        self.ok += 1
        self.qnorm_max = max(self.qnorm_max, abs(n - 1.0))
        qt, tt = truth_pose
        te = math.sqrt(sum((t[i] - tt[i]) ** 2 for i in range(3)))
        re = quat_angle_deg(quat_mul(quat_conj(qt), q))
        self.t_err.append((te, frame))
        self.r_err.append((re, frame))
        self.euler_max = max(self.euler_max, matrix_angle_deg(
            euler_xyz_fixed_to_matrix(*e), quat_to_matrix(q)))
        st_ = optional_float(row["sigma_t_mm"])
        sr_ = optional_float(row["sigma_r_deg"])
        if st_ is not None:
            self.sig_t_only.append((te, st_))
        if sr_ is not None:
            self.sig_r_only.append((re, sr_))

    def result(self):
        def rms(v):
            return math.sqrt(sum(x * x for x in v) / len(v)) if v else None

        def worst(v):
            return max(v) if v else (None, None)
        ok_rows = self.ok
        tmax, tframe = worst(self.t_err)
        rmax, rframe = worst(self.r_err)
        st_rms = rms([s for _, s in self.sig_t_only])
        sr_rms = rms([s for _, s in self.sig_r_only])
        et_sig = rms([e for e, _ in self.sig_t_only])
        er_sig = rms([e for e, _ in self.sig_r_only])
        return {
            "rows_expected": self.expected,
            "rows_present": self.present,
            "rows_missing": self.expected - self.present,
            "duplicate_rows": self.duplicates,
            "status": dict(sorted(self.status.items())),
            "bad_values": self.bad_values,
            "ok": ok_rows,
            "not_ok_fraction": (1.0 - ok_rows / self.expected) if self.expected else None,
            "t_rms_mm": rms([e for e, _ in self.t_err]),
            "t_max_mm": tmax, "t_max_frame": tframe,
            "r_rms_deg": rms([e for e, _ in self.r_err]),
            "r_max_deg": rmax, "r_max_frame": rframe,
            "n_sigma_t": len(self.sig_t_only), "n_sigma_r": len(self.sig_r_only),
            "sigma_t_rms_mm": st_rms,
            "sigma_r_rms_deg": sr_rms,
            "ratio_t": (et_sig / st_rms) if st_rms else None,
            "ratio_r": (er_sig / sr_rms) if sr_rms else None,
            "euler_quat_max_deg": self.euler_max if ok_rows else None,
            "quat_norm_max_dev": self.qnorm_max if ok_rows else None,
        }


def score(truth_path, poses_path, objects=None):
    tpath, truth, truth_objects = load_truth(truth_path)
    if objects is None:
        objects = truth_objects
    unknown = [o for o in objects if o not in truth_objects]
    if unknown:
        raise ValueError("--objects: %s not in %s (it has %s)"
                         % (", ".join(unknown), tpath, ", ".join(truth_objects)))
    rows = read_pose_log(poses_path)
    frames = sorted(truth)
    per = {o: Stats(len(frames)) for o in objects}
    rel = {}
    seen = set()
    unexpected = []
    out_of_order = 0
    last_frame = None
    for row in rows:
        try:
            frame = int(row["frame"])
        except ValueError:
            unexpected.append("line %d: frame %r" % (row["line"], row["frame"]))
            continue
        if last_frame is not None and frame < last_frame:
            out_of_order += 1
        last_frame = frame
        name = row["object"]
        if "@" in name:
            a, _, b = name.partition("@")
            if a not in truth_objects or b not in truth_objects:
                unexpected.append("line %d: relative pose %r of an object not in truth"
                                  % (row["line"], name))
                continue
            if a not in objects or b not in objects:
                continue
            stats = rel.setdefault(name, Stats(len(frames)))
        elif name in per:
            stats = per[name]
        elif name in truth_objects:
            continue                       # not asked for (--objects)
        else:
            unexpected.append("line %d: object %r not in truth" % (row["line"], name))
            continue
        if frame not in truth:
            unexpected.append("line %d: frame %d not in truth" % (row["line"], frame))
            continue
        if (frame, name) in seen:
            stats.duplicates += 1
            continue
        seen.add((frame, name))
        if "@" in name:
            a, _, b = name.partition("@")
            if a not in truth[frame] or b not in truth[frame]:
                unexpected.append("line %d: frame %d has no truth pose of %s" % (row["line"], frame, name))
                continue
            tp = pose_compose(pose_inverse(truth[frame][b]), truth[frame][a])
        else:
            if name not in truth[frame]:
                unexpected.append("line %d: frame %d has no truth pose of %s" % (row["line"], frame, name))
                continue
            tp = truth[frame][name]
        stats.add(row, tp, frame)

    overall = Stats(0)
    for s in per.values():
        overall.merge(s)
    rel_overall = Stats(0)
    for s in rel.values():
        rel_overall.merge(s)
    report = {
        "truth": tpath, "poses": poses_path, "frames": len(frames),
        "objects": {o: s.result() for o, s in per.items()},
        "overall": overall.result(),
        "relative": {o: s.result() for o, s in sorted(rel.items())},
        "relative_overall": rel_overall.result() if rel else None,
        "unexpected_rows": len(unexpected),
        "unexpected_examples": unexpected[:10],
        "out_of_order_rows": out_of_order,
    }
    return report


def apply_thresholds(report, a):
    """Appends report["checks"] and report["failed"]; returns the failures."""
    groups = [("object %s" % o, r) for o, r in report["objects"].items()]
    groups.append(("overall", report["overall"]))
    if a.check_relative:
        groups += [("relative %s" % o, r) for o, r in report["relative"].items()]
        if report["relative_overall"] is not None:
            groups.append(("relative overall", report["relative_overall"]))
    checks = []

    def check(label, what, value, ok, limit):
        checks.append({"group": label, "what": what, "value": value, "limit": limit, "ok": ok})

    for label, r in groups:
        if a.max_not_ok is not None:
            v = r["not_ok_fraction"]
            check(label, "not_ok_fraction", v, v is not None and v <= a.max_not_ok, a.max_not_ok)
        rms_here = not a.rms_overall_only or label == "overall"
        if a.max_t_rms is not None and rms_here:
            v = r["t_rms_mm"]
            check(label, "t_rms_mm", v, v is not None and v <= a.max_t_rms, a.max_t_rms)
        if a.max_r_rms is not None and rms_here:
            v = r["r_rms_deg"]
            check(label, "r_rms_deg", v, v is not None and v <= a.max_r_rms, a.max_r_rms)
        if a.ratio_range is not None:
            lo, hi = a.ratio_range
            for what in ("ratio_t", "ratio_r"):
                v = r[what]
                check(label, what, v, v is not None and lo <= v <= hi, [lo, hi])
    report["checks"] = checks
    failed = []
    for c in checks:
        if not c["ok"]:
            if c["value"] is None:
                why = "not available (no ok rows%s)" % (" with sigmas" if c["what"].startswith("ratio") else "")
            else:
                why = "%.6g" % c["value"]
            lim = ("in [%g, %g]" % tuple(c["limit"]) if isinstance(c["limit"], list)
                   else "<= %g" % c["limit"])
            failed.append("%s: %s %s, want %s" % (c["group"], c["what"], why, lim))
    report["failed"] = failed
    return failed


def fmt(v, spec):
    return "-" if v is None else spec % v


def summary(report, relative_only=False):
    lines = ["score_poses.py: %s vs %s, %d frames" % (report["poses"], report["truth"], report["frames"])]
    items = list(report["objects"].items()) + [("overall", report["overall"])]
    if relative_only:
        # The log's world is not the truth's (a calibrated network): only the
        # relative poses can be compared.
        items = []
    items += [("rel " + k, v) for k, v in report["relative"].items()]
    if report["relative_overall"] is not None:
        items.append(("rel overall", report["relative_overall"]))
    lines.append("  %-18s %5s %5s %5s %7s %9s %9s %9s %9s %9s %9s %6s %6s %8s"
                 % ("object", "exp", "rows", "ok", "not_ok", "t_rms_mm", "t_max_mm", "r_rms_deg",
                    "r_max_deg", "sig_t_mm", "sig_r_deg", "rat_t", "rat_r", "eul_deg"))
    for name, r in items:
        lines.append("  %-18s %5d %5d %5d %7s %9s %9s %9s %9s %9s %9s %6s %6s %8s" % (
            name, r["rows_expected"], r["rows_present"], r["ok"],
            fmt(r["not_ok_fraction"], "%.4f"), fmt(r["t_rms_mm"], "%.5f"), fmt(r["t_max_mm"], "%.5f"),
            fmt(r["r_rms_deg"], "%.5f"), fmt(r["r_max_deg"], "%.5f"),
            fmt(r["sigma_t_rms_mm"], "%.5f"), fmt(r["sigma_r_rms_deg"], "%.5f"),
            fmt(r["ratio_t"], "%.3f"), fmt(r["ratio_r"], "%.3f"), fmt(r["euler_quat_max_deg"], "%.2g")))
        other = {k: v for k, v in r["status"].items() if k != "ok"}
        if other or r["bad_values"] or r["duplicate_rows"]:
            lines.append("  %-18s statuses %s, bad values %d, duplicates %d"
                         % ("", other, r["bad_values"], r["duplicate_rows"]))
    if report["unexpected_rows"]:
        lines.append("  %d unexpected rows, e.g. %s" % (report["unexpected_rows"],
                                                       "; ".join(report["unexpected_examples"][:3])))
    if report["out_of_order_rows"]:
        lines.append("  %d rows out of frame order" % report["out_of_order_rows"])
    return "\n".join(lines)


# --------------------------------------------------------------- self-test

def random_unit_vector(rnd):
    while True:
        v = [rnd.gauss(0, 1) for _ in range(3)]
        n = math.sqrt(sum(x * x for x in v))
        if n > 1e-6:
            return [x / n for x in v]


def rotvec_quat(axis, angle_deg):
    h = math.radians(angle_deg) / 2
    return (math.cos(h),) + tuple(math.sin(h) * a for a in axis)


def perturb(T, dt_mm, dr_deg, rnd):
    """T with a translation error of exactly dt_mm and a rotation error of
    exactly dr_deg, in random directions."""
    q, t = T
    d = random_unit_vector(rnd)
    dq = rotvec_quat(random_unit_vector(rnd), dr_deg)
    return quat_normalise(quat_mul(q, dq)), tuple(t[i] + dt_mm * d[i] for i in range(3))


def pose_row(frame, obj, T, sigma=None, status="ok", euler_offset=(0.0, 0.0, 0.0)):
    if status != "ok":
        return [frame, "%.3f" % (0.5 * frame), obj, status] + [""] * 10 + [0, 0, ""] + \
            ["scene=%d" % frame] + (["", ""] if sigma is not None else [])
    q, t = T
    if q[0] < 0:
        q = tuple(-v for v in q)
    e = matrix_to_euler_xyz_fixed(quat_to_matrix(q))
    e = [e[i] + euler_offset[i] for i in range(3)]
    row = [frame, "%.3f" % (0.5 * frame), obj, "ok"] + ["%.6f" % v for v in t] + \
        ["%.9f" % v for v in e] + ["%.12f" % v for v in q] + [20, 5, "0.031", "scene=%d" % frame]
    if sigma is not None:
        row += ["%.7f" % sigma[0], "%.7f" % sigma[1]]
    return row


def make_truth(rnd, n_frames):
    """A made-up truth.json: two objects at random poses."""
    poses = []
    for f in range(n_frames):
        T = {}
        for name in ("cube", "artefact"):
            q = quat_normalise(tuple(rnd.gauss(0, 1) for _ in range(4)))
            T[name] = {"q": list(q), "t": [rnd.uniform(-300, 300) for _ in range(3)]}
        poses.append({"frame": f, "T_world_object": T})
    return {"format": "retrotrack.truth/1", "network": {}, "objects": {"cube": {}, "artefact": {}},
            "poses": poses}


def self_test(dataset):
    rnd = random.Random(12)
    tmp = tempfile.mkdtemp(prefix="score_poses_selftest_")
    if dataset:
        tpath = dataset
        _, truth, objects = load_truth(dataset)
    else:
        tpath = os.path.join(tmp, "truth.json")
        json.dump(make_truth(rnd, 20), open(tpath, "w"))
        _, truth, objects = load_truth(tpath)
    frames = sorted(truth)
    if len(frames) < 4 or len(objects) < 2:
        print("score_poses.py --self-test: needs a truth with >= 4 frames and 2 objects", file=sys.stderr)
        return 1
    a_obj, b_obj = objects[0], objects[1]
    failures = []
    results = []

    def expect(what, got, want, tol):
        ok = got is not None and abs(got - want) <= tol
        results.append("%-58s got %-12s want %.6g +- %.2g  %s"
                       % (what, "None" if got is None else "%.6g" % got, want, tol,
                          "ok" if ok else "FAIL"))
        if not ok:
            failures.append(what)

    def expect_eq(what, got, want):
        ok = got == want
        results.append("%-58s got %-12s want %s  %s" % (what, got, want, "ok" if ok else "FAIL"))
        if not ok:
            failures.append(what)

    header = ["frame", "time", "object", "status", "x", "y", "z", "rx", "ry", "rz",
              "qw", "qx", "qy", "qz", "targets", "cameras", "rms_px", "tags",
              "sigma_t_mm", "sigma_r_deg"]

    def write(name, rows, head=header, shuffle_columns=False):
        path = os.path.join(tmp, name)
        cols = list(range(len(head)))
        if shuffle_columns:
            rnd.shuffle(cols)
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow([head[i] for i in cols])
            for r in rows:
                w.writerow([r[i] if i < len(r) else "" for i in cols])
        return path

    def run(argv):
        out, err = io.StringIO(), io.StringIO()
        so, se = sys.stdout, sys.stderr
        sys.stdout, sys.stderr = out, err
        try:
            rc = main(["score_poses.py"] + argv)
        except SystemExit as e:
            rc = e.code
        finally:
            sys.stdout, sys.stderr = so, se
        rep = json.loads(out.getvalue()) if out.getvalue().strip() else None
        return rc, rep, err.getvalue()

    # 1. Exact poses, columns in shuffled order: zero errors, Euler consistent.
    rows = []
    for f in frames:
        for o in objects:
            rows.append(pose_row(f, o, truth[f][o], sigma=(0.004, 0.003)))
    p = write("exact.csv", rows, shuffle_columns=True)
    rc, rep, _ = run([tpath, p, "--max-not-ok", "0", "--max-t-rms", "1e-5", "--max-r-rms", "1e-6"])
    expect_eq("exact: exit code", rc, 0)
    expect("exact: overall t_rms_mm", rep["overall"]["t_rms_mm"], 0.0, 1e-5)
    expect("exact: overall r_rms_deg", rep["overall"]["r_rms_deg"], 0.0, 1e-6)
    expect("exact: euler_quat_max_deg", rep["overall"]["euler_quat_max_deg"], 0.0, 1e-6)
    expect_eq("exact: rows_missing", rep["overall"]["rows_missing"], 0)

    # 2. Known errors: object a dt = 0.006 mm, dr = 0.005 deg on every row;
    # object b dt alternating 0.003 / 0.009 (RMS sqrt(45e-6)), dr 0.004;
    # sigmas so that ratio_t = 1.25 and ratio_r = 0.8 for a. b: one row
    # missing, one `lost`, one `too_few_targets`. Relative rows b@a with
    # dt 0.010, dr 0.002 from the truth relative pose; one Euler angle of
    # object a's last frame off by 0.05 deg.
    rows = []
    bt = []
    for i, f in enumerate(frames):
        eo = (0.0, 0.0, 0.05) if f == frames[-1] else (0.0, 0.0, 0.0)
        rows.append(pose_row(f, a_obj, perturb(truth[f][a_obj], 0.006, 0.005, rnd),
                             sigma=(0.006 / 1.25, 0.005 / 0.8), euler_offset=eo))
        if i == 1:
            pass                                   # missing row
        elif i == 2:
            rows.append(pose_row(f, b_obj, None, sigma=(0, 0), status="lost"))
        elif i == 3:
            rows.append(pose_row(f, b_obj, None, sigma=(0, 0), status="too_few_targets"))
        else:
            dt = 0.003 if len(bt) % 2 == 0 else 0.009
            bt.append(dt)
            rows.append(pose_row(f, b_obj, perturb(truth[f][b_obj], dt, 0.004, rnd),
                                 sigma=(0.005, 0.004)))
        T_rel = pose_compose(pose_inverse(truth[f][a_obj]), truth[f][b_obj])
        rows.append(pose_row(f, "%s@%s" % (b_obj, a_obj), perturb(T_rel, 0.010, 0.002, rnd),
                             sigma=(0.010, 0.002)))
    # independent check of the relative truth: T_world_a * T_a_b == T_world_b
    f0 = frames[0]
    back = pose_compose(truth[f0][a_obj], pose_compose(pose_inverse(truth[f0][a_obj]), truth[f0][b_obj]))
    expect("relative truth composes back (mm)",
           math.sqrt(sum((back[1][i] - truth[f0][b_obj][1][i]) ** 2 for i in range(3))), 0.0, 1e-9)
    p = write("known.csv", rows)
    n = len(frames)
    rc, rep, err = run([tpath, p, "--max-not-ok", "0.5", "--max-t-rms", "0.01",
                        "--max-r-rms", "0.01", "--ratio-range", "0.5", "2.0"])
    A, B, R = rep["objects"][a_obj], rep["objects"][b_obj], rep["relative"]["%s@%s" % (b_obj, a_obj)]
    b_rms = math.sqrt(sum(x * x for x in bt) / len(bt))
    expect_eq("known: exit code (all thresholds pass)", rc, 0)
    expect("known: %s t_rms_mm" % a_obj, A["t_rms_mm"], 0.006, 2e-6)
    expect("known: %s t_max_mm" % a_obj, A["t_max_mm"], 0.006, 2e-6)
    expect("known: %s r_rms_deg" % a_obj, A["r_rms_deg"], 0.005, 1e-7)
    expect("known: %s ratio_t" % a_obj, A["ratio_t"], 1.25, 1e-3)
    expect("known: %s ratio_r" % a_obj, A["ratio_r"], 0.8, 1e-4)
    expect("known: %s sigma_t_rms_mm" % a_obj, A["sigma_t_rms_mm"], 0.0048, 1e-6)
    expect("known: %s euler_quat_max_deg" % a_obj, A["euler_quat_max_deg"], 0.05, 1e-6)
    expect("known: %s t_rms_mm" % b_obj, B["t_rms_mm"], b_rms, 2e-6)
    expect("known: %s t_max_mm" % b_obj, B["t_max_mm"], 0.009, 2e-6)
    expect("known: %s r_max_deg" % b_obj, B["r_max_deg"], 0.004, 1e-7)
    expect_eq("known: %s rows_expected" % b_obj, B["rows_expected"], n)
    expect_eq("known: %s rows_present" % b_obj, B["rows_present"], n - 1)
    expect_eq("known: %s rows_missing" % b_obj, B["rows_missing"], 1)
    expect_eq("known: %s status" % b_obj, B["status"],
              {"lost": 1, "ok": n - 3, "too_few_targets": 1})
    expect("known: %s not_ok_fraction" % b_obj, B["not_ok_fraction"], 3.0 / n, 1e-12)
    expect("known: overall not_ok_fraction", rep["overall"]["not_ok_fraction"], 3.0 / (2 * n), 1e-12)
    expect("known: overall euler_quat_max_deg", rep["overall"]["euler_quat_max_deg"], 0.05, 1e-6)
    expect("known: relative t_rms_mm", R["t_rms_mm"], 0.010, 2e-6)
    expect("known: relative r_rms_deg", R["r_rms_deg"], 0.002, 1e-7)
    expect("known: relative ratio_t", R["ratio_t"], 1.0, 1e-3)
    expect("known: relative euler_quat_max_deg", R["euler_quat_max_deg"], 0.0, 1e-6)
    expect_eq("known: relative rows_expected", R["rows_expected"], n)

    # 3. Thresholds that fail, one each: exit 1 and the failure named.
    for argv, needle in ((["--max-not-ok", "0.1"], "object %s: not_ok_fraction" % b_obj),
                         (["--max-t-rms", "0.005"], "object %s: t_rms_mm" % a_obj),
                         (["--max-r-rms", "0.0045"], "object %s: r_rms_deg" % a_obj),
                         (["--ratio-range", "0.9", "1.1"], "object %s: ratio_t" % a_obj),
                         (["--check-relative", "--max-t-rms", "0.0095"], "relative %s@%s: t_rms_mm"
                          % (b_obj, a_obj))):
        rc, rep, err = run([tpath, p] + argv)
        expect_eq("fails %s: exit code" % " ".join(argv), rc, 1)
        expect_eq("fails %s: names '%s'" % (" ".join(argv), needle),
                  any(needle in x for x in rep["failed"]) and needle in err, True)
    rc, rep, err = run([tpath, p, "--objects", a_obj, "--max-not-ok", "0", "--max-t-rms", "0.0061"])
    expect_eq("--objects %s: exit code" % a_obj, rc, 0)
    expect_eq("--objects %s: objects scored" % a_obj, list(rep["objects"]), [a_obj])

    # 4. No sigma columns: the ratio check fails, the rest is scored.
    head = header[:18]
    p2 = write("nosigma.csv", [r[:18] for r in rows], head=head)
    rc, rep, err = run([tpath, p2, "--ratio-range", "0.5", "2"])
    expect_eq("no sigmas: exit code with --ratio-range", rc, 1)
    expect("no sigmas: %s t_rms_mm" % a_obj, rep["objects"][a_obj]["t_rms_mm"], 0.006, 2e-6)

    # 5. Usage and input errors.
    rc, _, _ = run([tpath, p, "--objects", "nosuch"])
    expect_eq("usage: unknown --objects: exit code", rc, 2)
    rc, _, _ = run([tpath, p, "--max-t-rms"])
    expect_eq("usage: missing value: exit code", rc, 2)
    rc, _, _ = run([tpath, os.path.join(tmp, "does_not_exist.csv")])
    expect_eq("usage: missing pose log: exit code", rc, 2)
    p3 = write("badheader.csv", [r[:18] for r in rows], head=[h if h != "qw" else "q0" for h in head])
    rc, _, err = run([tpath, p3])
    expect_eq("input: header without qw: exit code", rc, 1)
    expect_eq("input: header without qw: named", "qw" in err, True)

    print("\n".join(results))
    print("score_poses.py --self-test (%s, %d frames, objects %s, %s): %d checks, %d failed%s"
          % ("truth " + tpath if dataset else "made-up truth", n, a_obj, b_obj, len(results),
             len(failures), "" if not failures else ": " + "; ".join(failures)))
    for fn in os.listdir(tmp):
        os.remove(os.path.join(tmp, fn))
    os.rmdir(tmp)
    return 0 if not failures else 1


# -------------------------------------------------------------------- main

def main(argv):
    ap = argparse.ArgumentParser(description="Score a pose log against truth.json.")
    ap.add_argument("dataset", nargs="?", help="dataset folder with truth.json, or truth.json")
    ap.add_argument("poses", nargs="?", help="pose log (CSV, spec section 7)")
    ap.add_argument("--objects", help="comma-separated objects to score (default: all in truth)")
    ap.add_argument("--max-not-ok", type=float, metavar="F")
    ap.add_argument("--max-t-rms", type=float, metavar="MM")
    ap.add_argument("--max-r-rms", type=float, metavar="DEG")
    ap.add_argument("--ratio-range", type=float, nargs=2, metavar=("LO", "HI"))
    ap.add_argument("--rms-overall-only", action="store_true",
                    help="check --max-t-rms and --max-r-rms on the overall figures only "
                         "(objects of different sizes are tracked to different accuracies)")
    ap.add_argument("--relative-only", action="store_true",
                    help="print the relative (A@B) rows only: for a log in another world "
                         "than the truth's (a calibrated network's)")
    ap.add_argument("--check-relative", action="store_true",
                    help="apply the thresholds to relative (A@B) rows too")
    ap.add_argument("--self-test", action="store_true",
                    help="check the scorer on pose logs with known errors")
    a = ap.parse_args(argv[1:])
    if a.self_test:
        if a.poses is not None:
            ap.error("--self-test takes at most a DATASET")
        if a.dataset is not None and not os.path.exists(a.dataset):
            ap.error("%s not found" % a.dataset)
        return self_test(a.dataset)
    if a.dataset is None or a.poses is None:
        ap.error("DATASET and POSES.csv are required")
    for path in (a.dataset, a.poses):
        if not os.path.exists(path):
            ap.error("%s not found" % path)
    if a.ratio_range is not None and a.ratio_range[0] > a.ratio_range[1]:
        ap.error("--ratio-range LO HI needs LO <= HI")
    objects = None
    if a.objects is not None:
        objects = [o.strip() for o in a.objects.split(",") if o.strip()]
        if not objects:
            ap.error("--objects is empty")
    try:
        report = score(a.dataset, a.poses, objects)
    except InputError as e:
        print("score_poses.py: %s" % e, file=sys.stderr)
        return 1
    except ValueError as e:
        ap.error(str(e))
    failed = apply_thresholds(report, a)
    print(json.dumps(report))
    print(summary(report, a.relative_only), file=sys.stderr)
    for f in failed:
        print("score_poses.py: FAIL: %s" % f, file=sys.stderr)
    if not failed and report["checks"]:
        print("score_poses.py: all %d checks pass" % len(report["checks"]), file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
