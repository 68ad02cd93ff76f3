#!/usr/bin/python3
"""Scores an estimated camera network against the true one (calibration
acceptance, issue 13). Written from docs/FORMATS.md (section 3, distortion
lists of 5, 8, 12 or 14 in OpenCV's order) with numpy and cv2 only; nothing
of retrotrack's code.

usage: score_network.py TRUE ESTIMATE [--points 300] [--seed 1]
                        [--centre X Y Z] [--half X Y Z] [--min-cameras 2]
                        [--max-rms-mm R] [--max-abs-scale-ppm S]
                        [--max-distance-rms-mm D] [--max-shape-rms-mm A]
                        [--json OUT]
       score_network.py TRUE --self-test

Points drawn uniformly in the box centre +- half (world of the true network;
default the calibration volume of render_views.py, 1.2 x 1.2 x 0.7 m around
the origin) are kept when at least --min-cameras true cameras see them (in
front, inside the image, and the lens's projection there undistorts back to
the point); until --points are kept (fixed seed). Each is projected through
the true network (cv2.projectPoints), undistorted through the estimated
camera of the same id (cv2.undistortPointsIter, its full distortion) and
triangulated from every camera that sees it (linear DLT, then Gauss-Newton
on the normalised-image residuals). The triangulated points are aligned to
the true ones:
- rigid (Kabsch, no scale): RMS of the residuals, mm ("rms_mm");
- similarity (the best scale): its scale as how much longer lengths come out
  in the estimate, ppm ("scale_ppm"; a network scaled by 1 + k gives
  k * 1e6), and the RMS after it, mm ("shape_rms_mm");
- the RMS over all point pairs of the distance error, mm ("distance_rms_mm").
Per camera also the centre's distance from the true one after the rigid
alignment and the intrinsics' differences.

Exit 0 when every threshold given holds, 1 with a message per failed one (or
on bad input, naming the file and field), 2 on a usage error.
--self-test checks the scorer on TRUE: against itself (0 mm, 0 ppm), against
a copy in another world frame (0 mm), against a copy scaled by 25 ppm (25
ppm, 0 mm shape) and against a copy with one focal length 1 px off (not 0).
"""
import argparse
import json
import math
import sys

import cv2
import numpy as np

CRIT = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-15)
DEFAULT_HALF = (600.0, 600.0, 350.0)


class InputError(Exception):
    pass


def quat_to_matrix(q):
    w, x, y, z = np.asarray(q, float) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def camera_from_json(j, where):
    def num(key):
        v = j.get(key)
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
            raise InputError("%s: %s must be a number" % (where, key))
        return float(v)

    if j.get("model", "opencv") != "opencv":
        raise InputError("%s: model %r is not opencv" % (where, j.get("model")))
    size = j.get("image_size")
    if not (isinstance(size, list) and len(size) == 2 and all(isinstance(v, int) and v > 0 for v in size)):
        raise InputError("%s: image_size must be [width, height]" % where)
    dist = j.get("distortion")
    if not (isinstance(dist, list) and len(dist) in (5, 8, 12, 14)
            and all(isinstance(v, (int, float)) and math.isfinite(v) for v in dist)):
        raise InputError("%s: distortion must be a list of 5, 8, 12 or 14 numbers" % where)
    T = j.get("T_camera_world")
    try:
        q, t = np.array(T["q"], float), np.array(T["t"], float)
        assert q.shape == (4,) and t.shape == (3,) and np.linalg.norm(q) > 0.5
    except (TypeError, KeyError, AssertionError, ValueError):
        raise InputError("%s: T_camera_world must be {\"q\": [w, x, y, z], \"t\": [x, y, z]}" % where)
    K = np.array([[num("fx"), 0, num("cx")], [0, num("fy"), num("cy")], [0, 0, 1.0]])
    R = quat_to_matrix(q)
    return {"id": j["id"], "W": size[0], "H": size[1], "K": K, "dist": np.array(dist, float),
            "R": R, "t": t, "rvec": cv2.Rodrigues(R)[0].ravel()}


def read_network(path):
    try:
        with open(path) as f:
            j = json.load(f)
    except (OSError, ValueError) as e:
        raise InputError("%s: cannot read: %s" % (path, e))
    if not isinstance(j, dict) or j.get("format") != "retrotrack.network/1":
        raise InputError("%s: format is not retrotrack.network/1" % path)
    cams = j.get("cameras")
    if not isinstance(cams, list) or not cams:
        raise InputError("%s: cameras must be a non-empty list" % path)
    out = {}
    for i, c in enumerate(cams):
        if not isinstance(c, dict) or not isinstance(c.get("id"), str):
            raise InputError("%s: cameras[%d].id missing" % (path, i))
        if c["id"] in out:
            raise InputError("%s: camera %r listed twice" % (path, c["id"]))
        out[c["id"]] = camera_from_json(c, "%s: camera %r" % (path, c["id"]))
    return out


def project(c, X):
    uv, _ = cv2.projectPoints(np.ascontiguousarray(X, np.float64).reshape(-1, 1, 3),
                              c["rvec"], c["t"], c["K"], c["dist"])
    return uv.reshape(-1, 2)


def undistort(c, uv):
    return cv2.undistortPointsIter(np.ascontiguousarray(uv, np.float64).reshape(-1, 1, 2),
                                   c["K"], c["dist"], None, None, CRIT).reshape(-1, 2)


def visible(c, X):
    """Which points c sees: in front, inside the image, and its lens's
    projection there undistorts back to the point (no fold-over)."""
    Xc = X @ c["R"].T + c["t"]
    front = Xc[:, 2] > 1e-9
    xn = Xc[:, :2] / np.where(front, Xc[:, 2], 1.0)[:, None]
    uv = project(c, X)
    inside = ((uv[:, 0] >= -0.5) & (uv[:, 0] <= c["W"] - 0.5)
              & (uv[:, 1] >= -0.5) & (uv[:, 1] <= c["H"] - 0.5))
    ok = front & inside
    if ok.any():
        back = undistort(c, uv[ok])
        good = np.linalg.norm(back - xn[ok], axis=1) < 1e-7
        idx = np.flatnonzero(ok)
        ok[idx[~good]] = False
    return ok, uv


def sample_points(truth, ids, n, seed, centre, half, min_cameras, max_batches=200):
    """n points of the box seen by >= min_cameras true cameras, with their
    images: (X [n, 3], seen [n, cams], uv [cams, n, 2])."""
    rng = np.random.default_rng(seed)
    Xs, seen, uvs = [], [], []
    kept = 0
    for _ in range(max_batches):
        X = centre + half * rng.uniform(-1.0, 1.0, (n, 3))
        vis, uv = zip(*(visible(truth[i], X) for i in ids))
        vis = np.array(vis).T
        keep = vis.sum(axis=1) >= min_cameras
        Xs.append(X[keep])
        seen.append(vis[keep])
        uvs.append(np.array(uv)[:, keep])
        kept += int(keep.sum())
        if kept >= n:
            break
    X = np.concatenate(Xs)[:n]
    if len(X) < min(n, 10):
        raise InputError("only %d points of the volume are seen by %d cameras" % (len(X), min_cameras))
    return X, np.concatenate(seen)[:n], np.concatenate(uvs, axis=1)[:, :n]


def triangulate(cams, xn, seen):
    """Points from normalised image points xn [cams, n, 2] of the cameras
    that see them: DLT, then Gauss-Newton on the normalised residuals."""
    P = [np.c_[c["R"], c["t"]] for c in cams]
    out = np.empty((seen.shape[0], 3))
    for k in range(seen.shape[0]):
        cs = np.flatnonzero(seen[k])
        A = np.vstack([np.vstack([xn[c, k, 0] * P[c][2] - P[c][0], xn[c, k, 1] * P[c][2] - P[c][1]])
                       for c in cs])
        h = np.linalg.svd(A)[2][-1]
        X = h[:3] / h[3]
        for _ in range(10):
            J, r = [], []
            for c in cs:
                R, t = cams[c]["R"], cams[c]["t"]
                Xc = R @ X + t
                r.extend([Xc[0] / Xc[2] - xn[c, k, 0], Xc[1] / Xc[2] - xn[c, k, 1]])
                J.append((R[0] - Xc[0] / Xc[2] * R[2]) / Xc[2])
                J.append((R[1] - Xc[1] / Xc[2] * R[2]) / Xc[2])
            step = np.linalg.lstsq(np.array(J), -np.array(r), rcond=None)[0]
            X = X + step
            if np.linalg.norm(step) < 1e-12:
                break
        out[k] = X
    return out


def align(a, b):
    """Kabsch: R, t with b ~ R a + t; and the best similarity scale s."""
    ma, mb = a.mean(axis=0), b.mean(axis=0)
    U, _, Vt = np.linalg.svd((a - ma).T @ (b - mb))
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
    R = Vt.T @ D @ U.T
    ra = (a - ma) @ R.T
    s = float(np.sum(ra * (b - mb)) / np.sum(ra * ra))
    return R, mb - R @ ma, s, ra, b - mb


def score(truth, est, est_path, opts):
    ids = list(truth)
    for i in ids:
        if i not in est:
            raise InputError("%s: camera %r of the true network is missing" % (est_path, i))
    X, seen, uv = sample_points(truth, ids, opts.points, opts.seed, np.array(opts.centre),
                                np.array(opts.half), opts.min_cameras)
    ecams = [est[i] for i in ids]
    xn = np.array([undistort(c, uv[k]) for k, c in enumerate(ecams)])
    Y = triangulate(ecams, xn, seen)
    R, t, s, ra, bc = align(Y, X)
    rms = float(np.sqrt(np.mean(np.sum((ra - bc) ** 2, axis=1))))
    shape = float(np.sqrt(np.mean(np.sum((s * ra - bc) ** 2, axis=1))))
    dy = np.linalg.norm(Y[:, None] - Y[None], axis=2)
    dx = np.linalg.norm(X[:, None] - X[None], axis=2)
    iu = np.triu_indices(len(X), 1)
    dist_rms = float(np.sqrt(np.mean((dy - dx)[iu] ** 2)))
    per_cam = []
    for i in ids:
        tc, ec = truth[i], est[i]
        Ct, Ce = -tc["R"].T @ tc["t"], -ec["R"].T @ ec["t"]
        dK = ec["K"] - tc["K"]
        per_cam.append({"id": i, "points": int(seen[:, ids.index(i)].sum()),
                        "centre_mm": float(np.linalg.norm(R @ Ce + t - Ct)),
                        "dfx": float(dK[0, 0]), "dfy": float(dK[1, 1]), "dcx": float(dK[0, 2]),
                        "dcy": float(dK[1, 2]), "distortion": [len(tc["dist"]), len(ec["dist"])]})
    return {"points": len(X), "rms_mm": rms, "scale_ppm": (1.0 / s - 1.0) * 1e6,
            "shape_rms_mm": shape, "distance_rms_mm": dist_rms,
            "mean_cameras_per_point": float(seen.sum(axis=1).mean()), "cameras": per_cam}


def print_report(r, cameras=True, out=sys.stdout):
    out.write("%d points over the volume (%.1f cameras each): %.4f mm RMS after a rigid alignment, "
              "scale %+.1f ppm, %.4f mm RMS after a similarity alignment, distances %.4f mm RMS\n"
              % (r["points"], r["mean_cameras_per_point"], r["rms_mm"], r["scale_ppm"],
                 r["shape_rms_mm"], r["distance_rms_mm"]))
    for c in r["cameras"] if cameras else []:
        out.write("  %-8s %4d points, centre %.4f mm off, dfx %+.3f dfy %+.3f dcx %+.3f dcy %+.3f px, "
                  "distortion %d (true %d)\n" % (c["id"], c["points"], c["centre_mm"], c["dfx"],
                                                 c["dfy"], c["dcx"], c["dcy"], c["distortion"][1],
                                                 c["distortion"][0]))


def check_thresholds(r, opts):
    fails = []
    for key, limit, label in (("rms_mm", opts.max_rms_mm, "RMS after a rigid alignment"),
                              ("shape_rms_mm", opts.max_shape_rms_mm, "RMS after a similarity alignment"),
                              ("distance_rms_mm", opts.max_distance_rms_mm, "distance RMS")):
        if limit is not None and not r[key] <= limit:
            fails.append("%s %.4f mm > %.4f mm" % (label, r[key], limit))
    if opts.max_abs_scale_ppm is not None and not abs(r["scale_ppm"]) <= opts.max_abs_scale_ppm:
        fails.append("|scale| %.1f ppm > %.1f ppm" % (abs(r["scale_ppm"]), opts.max_abs_scale_ppm))
    return fails


def transformed(net, R_new_old, t_new_old, scale=1.0):
    """The network in another world frame X_new = scale * (R X_old + t)."""
    out = {}
    for i, c in net.items():
        d = dict(c)
        d["R"] = c["R"] @ R_new_old.T
        d["t"] = scale * (c["t"] - d["R"] @ t_new_old)
        d["rvec"] = cv2.Rodrigues(d["R"])[0].ravel()
        out[i] = d
    return out


def self_test(truth, opts):
    """Checks on the scorer itself (module docstring); returns failures."""
    fails = []
    padded = {i: dict(c, dist=np.r_[c["dist"], np.zeros(14 - len(c["dist"]))])
              for i, c in truth.items()}
    cases = [("itself", truth, 0.0, lambda r: r["rms_mm"] < 1e-6 and abs(r["scale_ppm"]) < 1e-3
              and r["distance_rms_mm"] < 1e-6),
             ("itself, 14 coefficients", padded, 0.0, lambda r: r["rms_mm"] < 1e-6)]
    Rw = cv2.Rodrigues(np.array([0.3, -0.2, 1.1]))[0]
    tw = np.array([250.0, -1200.0, 40.0])
    cases.append(("another world frame", transformed(truth, Rw, tw), 0.0,
                  lambda r: r["rms_mm"] < 1e-6 and abs(r["scale_ppm"]) < 1e-3))
    cases.append(("scaled by 25 ppm", transformed(truth, Rw, tw, 1 + 25e-6), 25.0,
                  lambda r: abs(r["scale_ppm"] - 25.0) < 0.01 and r["shape_rms_mm"] < 1e-6
                  and r["rms_mm"] > 1e-4))
    first = next(iter(truth))
    off = dict(truth)
    off[first] = dict(truth[first], K=truth[first]["K"] + np.diag([1.0, 0.0, 0.0]))
    cases.append(("%s's fx 1 px off" % first, off, None, lambda r: r["rms_mm"] > 1e-4))
    for name, est, _, ok in cases:
        r = score(truth, est, "(self-test %s)" % name, opts)
        sys.stdout.write("self-test, truth against %s: " % name)
        print_report(r, cameras=False)
        if not ok(r):
            fails.append("self-test against %s: rms %.3g mm, scale %.4f ppm, shape %.3g mm"
                         % (name, r["rms_mm"], r["scale_ppm"], r["shape_rms_mm"]))
    return fails


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("truth", help="the true network (spec section 3)")
    ap.add_argument("estimate", nargs="?", help="the estimated network")
    ap.add_argument("--points", type=int, default=300)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--centre", type=float, nargs=3, default=(0.0, 0.0, 0.0))
    ap.add_argument("--half", type=float, nargs=3, default=DEFAULT_HALF)
    ap.add_argument("--min-cameras", type=int, default=2)
    ap.add_argument("--max-rms-mm", type=float)
    ap.add_argument("--max-abs-scale-ppm", type=float)
    ap.add_argument("--max-distance-rms-mm", type=float)
    ap.add_argument("--max-shape-rms-mm", type=float)
    ap.add_argument("--json", help="also write the figures to this file")
    ap.add_argument("--self-test", action="store_true")
    opts = ap.parse_args(argv[1:])
    if (opts.estimate is None) != opts.self_test:
        ap.error("give ESTIMATE, or --self-test without it")
    if opts.points < 10 or opts.min_cameras < 2 or min(opts.half) <= 0:
        ap.error("--points must be >= 10, --min-cameras >= 2, --half positive")
    try:
        truth = read_network(opts.truth)
        if opts.self_test:
            fails = self_test(truth, opts)
        else:
            r = score(truth, read_network(opts.estimate), opts.estimate, opts)
            print_report(r)
            if opts.json:
                with open(opts.json, "w") as f:
                    json.dump(r, f, indent=1)
            fails = check_thresholds(r, opts)
    except InputError as e:
        sys.stderr.write("score_network.py: %s\n" % e)
        return 1
    for f in fails:
        sys.stderr.write("score_network.py: FAIL: %s\n" % f)
    return 1 if fails else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
