#!/usr/bin/python3
"""Independent acceptance checker for simulated retrotrack datasets.

Written only from the format contract (docs/FORMATS.md, sections 1, 3,
4 and 5); it shares no code with retrotrack and uses only the Python standard
library, numpy and OpenCV (cv2).

Usage: check_dataset.py DATASET_DIR [--max-frames N] [--json]

Checks
  1. dataset.json / truth.json parse and carry the right "format" keys; every
     dataset camera is in the truth network; network cameras use model
     "opencv".
  2. Every existing image is single-channel, 8- or 16-bit, of its camera's
     image_size [width, height].  Images of the sampled frames (--max-frames)
     are fully decoded with cv2.imread(IMREAD_UNCHANGED); images of the other
     frames are checked from the PNG header (other formats: full decode).
  3. Every truth image_points row is recomputed with cv2.projectPoints from the
     truth network, objects and poses; max |difference| must be <= 1e-3 px,
     and every point must be in front of the camera and inside the image.
  4. A plain OpenCV blob detector (background + MAD noise, threshold,
     connected components, grey-weighted centroid) must find at least 95 % of
     the isolated truth targets of the sampled frames within 0.12 px.

Exit status: 0 all requirements hold, 1 some requirement failed (listed),
2 usage error.
"""

import argparse
import json
import math
import os
import struct
import sys
import time

import numpy as np

cv2 = None  # imported in main() so that usage errors do not need OpenCV

FORMAT_DATASET = "retrotrack.dataset/1"
FORMAT_TRUTH = "retrotrack.truth/1"
FORMAT_NETWORK = "retrotrack.network/1"
FORMAT_OBJECT = "retrotrack.object/1"

PROJECTION_TOL_PX = 1e-3
FOUND_TOL_PX = 0.12
FOUND_FRACTION_REQUIRED = 0.95
ISOLATION_FACTOR = 2.5      # neighbour closer than 2.5 * mean diameter + 4 px
ISOLATION_OFFSET_PX = 4.0
BORDER_MARGIN_PX = 3.0      # disc edge (centre +- d/2) at least 3 px inside
BOX_GROW_PX = 2


class DatasetError(Exception):
    """A problem that stops the check (the dataset cannot be read at all)."""


# --------------------------------------------------------------------------
# small helpers

def load_json(path):
    try:
        with open(path, "r", encoding="utf-8") as f:
            return json.load(f)
    except FileNotFoundError:
        raise DatasetError("%s: file not found" % path)
    except (OSError, ValueError) as e:
        raise DatasetError("%s: cannot parse JSON: %s" % (path, e))


def quat_to_matrix(q):
    """Unit Hamilton quaternion [w, x, y, z] (scalar first) -> 3x3 rotation."""
    w, x, y, z = (float(c) for c in q)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not n > 0.0:
        raise ValueError("zero quaternion")
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ], dtype=np.float64), n


def parse_transform(obj, where, warnings):
    """{"q": [w,x,y,z], "t": [x,y,z]} -> (R, t) with p_a = R p_b + t."""
    if not isinstance(obj, dict) or "q" not in obj or "t" not in obj:
        raise DatasetError("%s: transform needs keys \"q\" and \"t\"" % where)
    q, t = obj["q"], obj["t"]
    if len(q) != 4 or len(t) != 3:
        raise DatasetError("%s: \"q\" needs 4 values and \"t\" 3" % where)
    try:
        R, n = quat_to_matrix(q)
    except (TypeError, ValueError) as e:
        raise DatasetError("%s: bad quaternion: %s" % (where, e))
    if abs(n - 1.0) > 1e-6:
        warnings.append("%s: quaternion norm %.9f is not 1 (normalised)" % (where, n))
    return R, np.array([float(c) for c in t], dtype=np.float64)


def format_image_path(pattern, camera, frame):
    try:
        return pattern.format(camera=camera, frame=frame)
    except (KeyError, IndexError, ValueError) as e:
        raise DatasetError("dataset.json: key \"images\" pattern %r cannot be "
                           "formatted with {camera} and {frame}: %s" % (pattern, e))


def png_header(path):
    """Return (width, height, bit_depth, color_type) of a PNG, None if not a PNG."""
    with open(path, "rb") as f:
        head = f.read(33)
    if len(head) < 33 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        return None
    width, height, bit_depth, color_type = struct.unpack(">IIBB", head[16:26])
    return width, height, bit_depth, color_type


def percentile(values, p):
    if len(values) == 0:
        return None
    return float(np.percentile(np.asarray(values), p))


def fmt(x, spec=".4f"):
    return "n/a" if x is None else format(x, spec)


# --------------------------------------------------------------------------
# the checker

class Checker:
    def __init__(self, ds_dir, max_frames, quiet):
        self.dir = ds_dir
        self.max_frames = max_frames
        self.quiet = quiet
        self.failures = []
        self.warnings = []
        self.result = {}

    def log(self, msg=""):
        if not self.quiet:
            print(msg)

    def fail(self, msg):
        self.failures.append(msg)
        self.log("FAIL: " + msg)

    # ---------------------------------------------------------------- 1
    def check_structure(self):
        ds_path = os.path.join(self.dir, "dataset.json")
        tr_path = os.path.join(self.dir, "truth.json")
        ds = load_json(ds_path)
        tr = load_json(tr_path)
        if not isinstance(ds, dict) or ds.get("format") != FORMAT_DATASET:
            raise DatasetError("%s: key \"format\" is %r, expected %r" % (
                ds_path, ds.get("format") if isinstance(ds, dict) else None, FORMAT_DATASET))
        if not isinstance(tr, dict) or tr.get("format") != FORMAT_TRUTH:
            raise DatasetError("%s: key \"format\" is %r, expected %r" % (
                tr_path, tr.get("format") if isinstance(tr, dict) else None, FORMAT_TRUTH))
        for key in ("cameras", "images", "frames"):
            if key not in ds:
                raise DatasetError("%s: missing key \"%s\"" % (ds_path, key))
        for key in ("network", "objects", "poses", "image_points"):
            if key not in tr:
                raise DatasetError("%s: missing key \"%s\"" % (tr_path, key))

        net = tr["network"]
        if not isinstance(net, dict) or "cameras" not in net:
            raise DatasetError("%s: key \"network\" has no \"cameras\"" % tr_path)
        if "format" not in net:
            self.warnings.append("truth.json: network has no \"format\" key")
        elif net["format"] != FORMAT_NETWORK:
            self.fail("truth.json: network key \"format\" is %r, expected %r"
                      % (net["format"], FORMAT_NETWORK))

        # cameras of the network
        self.cams = {}
        for i, c in enumerate(net["cameras"]):
            where = "truth.json: network.cameras[%d]" % i
            cid = c.get("id")
            if cid is None:
                raise DatasetError(where + ": no \"id\"")
            if cid in self.cams:
                self.fail(where + ": duplicate camera id %r" % cid)
            if c.get("model") != "opencv":
                self.fail("%s (%s): key \"model\" is %r, expected \"opencv\""
                          % (where, cid, c.get("model")))
                continue
            try:
                w, h = (int(v) for v in c["image_size"])
                fx, fy, cx, cy = (float(c[k]) for k in ("fx", "fy", "cx", "cy"))
                dist = [float(v) for v in c["distortion"]]
            except (KeyError, TypeError, ValueError) as e:
                raise DatasetError("%s (%s): bad or missing camera key: %s" % (where, cid, e))
            if len(dist) != 5:
                self.fail("%s (%s): \"distortion\" has %d values, expected 5 "
                          "[k1,k2,p1,p2,k3]" % (where, cid, len(dist)))
                dist = (dist + [0.0] * 5)[:5]
            R, t = parse_transform(c.get("T_camera_world"), where + ".T_camera_world",
                                   self.warnings)
            K = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1]], dtype=np.float64)
            self.cams[cid] = dict(size=(w, h), K=K, dist=np.array(dist, np.float64), R=R, t=t)

        self.ds_cameras = list(ds["cameras"])
        for cid in self.ds_cameras:
            if cid not in self.cams:
                self.fail("dataset.json: camera %r is not in the truth network "
                          "(or has no usable opencv model)" % cid)
        self.pattern = ds["images"]
        if not isinstance(self.pattern, str):
            raise DatasetError("dataset.json: key \"images\" is not a string")

        self.frames = []
        seen = set()
        for i, fr in enumerate(ds["frames"]):
            try:
                f = int(fr["frame"])
            except (KeyError, TypeError, ValueError):
                raise DatasetError("dataset.json: frames[%d] has no integer \"frame\"" % i)
            if f in seen:
                self.fail("dataset.json: frame %d listed twice" % f)
            seen.add(f)
            self.frames.append(f)

        # objects
        self.objects = {}
        for oname, o in tr["objects"].items():
            if not isinstance(o, dict) or "targets" not in o:
                raise DatasetError("truth.json: objects[%r] has no \"targets\"" % oname)
            if "format" not in o:
                self.warnings.append("truth.json: objects[%r] has no \"format\" key" % oname)
            elif o["format"] != FORMAT_OBJECT:
                self.fail("truth.json: objects[%r] key \"format\" is %r, expected %r"
                          % (oname, o["format"], FORMAT_OBJECT))
            targets = {}
            for j, tg in enumerate(o["targets"]):
                try:
                    name = tg["name"]
                    xyz = np.array([float(v) for v in tg["xyz"]], np.float64)
                except (KeyError, TypeError, ValueError):
                    raise DatasetError("truth.json: objects[%r].targets[%d] needs "
                                       "\"name\" and \"xyz\"" % (oname, j))
                if xyz.shape != (3,):
                    raise DatasetError("truth.json: objects[%r].targets[%d].xyz "
                                       "needs 3 values" % (oname, j))
                if name in targets:
                    self.fail("truth.json: objects[%r]: duplicate target %r" % (oname, name))
                normal = None
                if tg.get("shape", "disc") == "disc" and "normal" in tg:
                    normal = np.array([float(v) for v in tg["normal"]], np.float64)
                targets[name] = dict(xyz=xyz, normal=normal)
            self.objects[oname] = targets

        # poses
        self.poses = {}
        for i, p in enumerate(tr["poses"]):
            try:
                f = int(p["frame"])
                tw = p["T_world_object"]
            except (KeyError, TypeError, ValueError):
                raise DatasetError("truth.json: poses[%d] needs \"frame\" and "
                                   "\"T_world_object\"" % i)
            if f in self.poses:
                self.fail("truth.json: poses: frame %d listed twice" % f)
            self.poses[f] = {
                oname: parse_transform(T, "truth.json: poses[%d].T_world_object[%r]"
                                       % (i, oname), self.warnings)
                for oname, T in tw.items()}
        missing = [f for f in self.frames if f not in self.poses]
        if missing:
            self.warnings.append("truth.json: %d dataset frames have no pose entry "
                                 "(first: %d)" % (len(missing), missing[0]))
        self.image_points_raw = tr["image_points"]
        self.log("dataset: %d cameras (%s), %d frames, %d objects (%s), %d image_points rows"
                 % (len(self.ds_cameras), ", ".join(self.ds_cameras), len(self.frames),
                    len(self.objects), ", ".join(self.objects),
                    len(self.image_points_raw)))

    # ---------------------------------------------------------------- 3
    def split_name(self, full):
        """'object/target' -> (object, target); the object is a truth object."""
        pos = full.find("/")
        while pos >= 0:
            o, t = full[:pos], full[pos + 1:]
            if o in self.objects:
                return o, t
            pos = full.find("/", pos + 1)
        return None, None

    def check_projection(self):
        self.log("")
        self.log("== truth image_points re-projection ==")
        rows = self.image_points_raw
        bad_rows = []
        keep = []     # (index, camera, frame, object, target, u, v, d)
        for i, r in enumerate(rows):
            try:
                cam, frame, full = r[0], int(r[1]), r[2]
                u, v, d = float(r[3]), float(r[4]), float(r[5])
            except (IndexError, TypeError, ValueError):
                bad_rows.append("row %d: malformed %r" % (i, r))
                continue
            if cam not in self.cams:
                bad_rows.append("row %d: camera %r is not a usable network camera" % (i, cam))
                continue
            obj, tgt = self.split_name(full) if isinstance(full, str) else (None, None)
            if obj is None:
                bad_rows.append("row %d: %r does not start with a truth object name" % (i, full))
                continue
            if tgt not in self.objects[obj]:
                bad_rows.append("row %d: object %r has no target %r" % (i, obj, tgt))
                continue
            if frame not in self.poses or obj not in self.poses[frame]:
                bad_rows.append("row %d: no truth pose of %r for frame %d" % (i, obj, frame))
                continue
            keep.append((i, cam, frame, obj, tgt, u, v, d))
        if bad_rows:
            self.fail("%d image_points rows cannot be evaluated, e.g. %s"
                      % (len(bad_rows), "; ".join(bad_rows[:3])))
        frame_set = set(self.frames)
        not_in_ds = sum(1 for k in keep if k[2] not in frame_set)
        if not_in_ds:
            self.warnings.append("%d image_points rows are for frames not listed in "
                                 "dataset.json" % not_in_ds)
        keys = [(k[1], k[2], k[3] + "/" + k[4]) for k in keep]
        ndup = len(keys) - len(set(keys))
        if ndup:
            self.fail("%d image_points rows are duplicates (same camera, frame, target)" % ndup)

        n = len(keep)
        self.result["rows"] = len(rows)
        if n == 0:
            self.fail("no image_points row could be evaluated")
            self.result["max_projection_error_px"] = None
            self.points = {}
            return

        # camera-frame coordinates of every row, grouped by camera
        cam_of = np.array([k[1] for k in keep], dtype=object)
        uv_truth = np.array([(k[5], k[6]) for k in keep], np.float64)
        p_cam = np.empty((n, 3), np.float64)
        n_cam = np.full((n, 3), np.nan)
        for j, (_, cam, frame, obj, tgt, _, _, _) in enumerate(keep):
            Rwo, two = self.poses[frame][obj]
            c = self.cams[cam]
            tg = self.objects[obj][tgt]
            pw = Rwo @ tg["xyz"] + two
            p_cam[j] = c["R"] @ pw + c["t"]
            if tg["normal"] is not None:
                n_cam[j] = c["R"] @ (Rwo @ tg["normal"])

        uv_proj = np.full((n, 2), np.nan)
        for cam in self.cams:
            sel = np.nonzero(cam_of == cam)[0]
            if len(sel) == 0:
                continue
            c = self.cams[cam]
            pts, _ = cv2.projectPoints(p_cam[sel].reshape(-1, 1, 3), np.zeros(3), np.zeros(3),
                                       c["K"], c["dist"])
            uv_proj[sel] = pts.reshape(-1, 2)

        in_front = p_cam[:, 2] > 0
        err = np.abs(uv_proj - uv_truth).max(axis=1)
        err[~in_front] = np.inf
        sizes = np.array([self.cams[k[1]]["size"] for k in keep], np.float64)
        inside = ((uv_truth[:, 0] >= -0.5) & (uv_truth[:, 0] <= sizes[:, 0] - 0.5) &
                  (uv_truth[:, 1] >= -0.5) & (uv_truth[:, 1] <= sizes[:, 1] - 0.5))
        facing_away = np.einsum("ij,ij->i", n_cam, -p_cam) <= 0  # NaN -> False

        max_err = float(err.max())
        self.result["max_projection_error_px"] = max_err if math.isfinite(max_err) else None
        finite = err[np.isfinite(err)]
        self.log("rows evaluated: %d of %d" % (n, len(rows)))
        self.log("projection |difference| (max over u,v): max %.3g px, mean %.3g px, "
                 "rows over %.0e px: %d"
                 % (float(finite.max()) if len(finite) else float("nan"),
                    float(finite.mean()) if len(finite) else float("nan"),
                    PROJECTION_TOL_PX, int((err > PROJECTION_TOL_PX).sum())))
        worst = np.argsort(-np.where(np.isfinite(err), err, 1e300))[:3]
        for j in worst:
            if err[j] > PROJECTION_TOL_PX:
                k = keep[j]
                self.log("  row %d %s frame %d %s/%s: truth (%.4f, %.4f) recomputed "
                         "(%.4f, %.4f) z=%.1f" % (k[0], k[1], k[2], k[3], k[4], k[5], k[6],
                                                  uv_proj[j, 0], uv_proj[j, 1], p_cam[j, 2]))
        if not (max_err <= PROJECTION_TOL_PX):
            self.fail("truth image_points: max projection error %.3g px > %.0e px"
                      % (max_err, PROJECTION_TOL_PX))
        if (~in_front).any():
            j = int(np.nonzero(~in_front)[0][0])
            self.fail("%d image_points rows are behind the camera (e.g. row %d)"
                      % (int((~in_front).sum()), keep[j][0]))
        if (~inside).any():
            j = int(np.nonzero(~inside)[0][0])
            k = keep[j]
            self.fail("%d image_points rows lie outside the image (e.g. row %d: %s frame %d "
                      "(%.2f, %.2f))" % (int((~inside).sum()), k[0], k[1], k[2], k[5], k[6]))
        if facing_away.any():
            self.warnings.append("%d image_points rows are discs whose normal faces away "
                                 "from the camera" % int(facing_away.sum()))
        dpos = np.array([k[7] for k in keep])
        if (dpos <= 0).any():
            self.fail("%d image_points rows have diameter_px <= 0" % int((dpos <= 0).sum()))

        # truth points per image, for the detector check
        self.points = {}
        for j, k in enumerate(keep):
            self.points.setdefault((k[1], k[2]), []).append((k[5], k[6], k[7], k[3] + "/" + k[4]))

    # ---------------------------------------------------------------- 2 + 4
    def sampled_frames(self):
        frames = self.frames
        if self.max_frames is None or self.max_frames >= len(frames):
            return list(frames)
        idx = np.unique(np.round(np.linspace(0, len(frames) - 1, self.max_frames)).astype(int))
        return [frames[i] for i in idx]

    def check_images(self):
        self.log("")
        self.log("== images ==")
        sampled = set(self.sampled_frames())
        decoded = header_only = missing = 0
        bad = []
        self.det_state = dict(images=0, blobs=0, unmatched_blobs=0, isolated=0, found=0,
                              no_detection=0, errs=[], per_cam={}, misses=[], seconds=0.0)
        truth_without_image = 0
        for f in self.frames:
            for cam in self.ds_cameras:
                if cam not in self.cams:
                    continue
                rel = format_image_path(self.pattern, cam, f)
                path = os.path.join(self.dir, rel)
                if not os.path.isfile(path):
                    missing += 1
                    if (cam, f) in getattr(self, "points", {}):
                        truth_without_image += 1
                    continue
                w, h = self.cams[cam]["size"]
                if f not in sampled:
                    hdr = None
                    try:
                        hdr = png_header(path)
                    except OSError as e:
                        bad.append("%s: cannot read: %s" % (rel, e))
                        continue
                    if hdr is not None:
                        header_only += 1
                        pw, ph, depth, ctype = hdr
                        if ctype != 0:
                            bad.append("%s: PNG colour type %d, not single-channel grey"
                                       % (rel, ctype))
                        elif depth not in (8, 16):
                            bad.append("%s: PNG bit depth %d, not 8 or 16" % (rel, depth))
                        elif (pw, ph) != (w, h):
                            bad.append("%s: size %dx%d, camera %s image_size is %dx%d"
                                       % (rel, pw, ph, cam, w, h))
                        continue
                img = cv2.imread(path, cv2.IMREAD_UNCHANGED)
                decoded += 1
                if img is None:
                    bad.append("%s: unreadable by cv2.imread" % rel)
                elif img.ndim != 2:
                    bad.append("%s: not single-channel (shape %s)" % (rel, img.shape))
                elif img.dtype not in (np.uint8, np.uint16):
                    bad.append("%s: pixel type %s, not 8- or 16-bit" % (rel, img.dtype))
                elif (img.shape[1], img.shape[0]) != (w, h):
                    bad.append("%s: size %dx%d, camera %s image_size is %dx%d"
                               % (rel, img.shape[1], img.shape[0], cam, w, h))
                elif f in sampled:
                    self.detect_and_match(cam, f, img)
                del img
        n_checked = decoded + header_only
        self.result["images_checked"] = n_checked
        self.result["bad_images"] = len(bad)
        self.log("images checked: %d (%d decoded, %d by PNG header), missing (allowed): %d, "
                 "bad: %d" % (n_checked, decoded, header_only, missing, len(bad)))
        for b in bad[:10]:
            self.log("  bad image: " + b)
        if truth_without_image:
            self.warnings.append("%d images with truth image_points do not exist"
                                 % truth_without_image)
        if bad:
            self.fail("%d bad images, e.g. %s" % (len(bad), bad[0]))
        if n_checked == 0:
            self.fail("no image file of the dataset exists")

    @staticmethod
    def background(img):
        """Coarse median background (64 px blocks, 3x3 median of blocks) and MAD sigma."""
        a = img[::2, ::2].astype(np.float32)
        b = 32
        hs, ws = a.shape
        ny, nx = -(-hs // b), -(-ws // b)
        pad = np.pad(a, ((0, ny * b - hs), (0, nx * b - ws)), mode="symmetric")
        blocks = pad.reshape(ny, b, nx, b).transpose(0, 2, 1, 3).reshape(ny, nx, b * b)
        grid = np.median(blocks, axis=2)
        g = np.pad(grid, 1, mode="edge")
        stack = np.stack([g[dy:dy + ny, dx:dx + nx] for dy in range(3) for dx in range(3)])
        grid = np.median(stack, axis=0).astype(np.float32)
        H, W = img.shape
        # the grid covers (ny*64) x (nx*64) >= H x W full-resolution pixels
        full = cv2.resize(grid, (nx * 2 * b, ny * 2 * b), interpolation=cv2.INTER_LINEAR)
        full = np.ascontiguousarray(full[:H, :W])
        res = a - full[::2, ::2]
        med = float(np.median(res))
        sigma = 1.4826 * float(np.median(np.abs(res - med)))
        return full, sigma

    def detect(self, img):
        bg, sigma = self.background(img)
        res = img.astype(np.float32) - bg
        min_dn = 5.0 if img.dtype == np.uint8 else 5.0 * 16.0
        thr = max(6.0 * sigma, min_dn)
        mask = (res > thr).astype(np.uint8)
        n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        H, W = img.shape
        out = np.empty((max(n - 1, 0), 2))
        m = 0
        for lab in range(1, n):
            x, y, w, h, _area = stats[lab]
            x0, y0 = max(x - BOX_GROW_PX, 0), max(y - BOX_GROW_PX, 0)
            x1, y1 = min(x + w + BOX_GROW_PX, W), min(y + h + BOX_GROW_PX, H)
            roi = res[y0:y1, x0:x1].astype(np.float64)
            lab_roi = labels[y0:y1, x0:x1]
            # pixels of other blobs (a nearby glint or hot pixel) do not count
            roi[(lab_roi != lab) & (lab_roi != 0)] = 0.0
            s = roi.sum()
            if not s > 0:
                roi = np.maximum(roi, 0)
                s = roi.sum()
                if not s > 0:
                    continue
            cols = np.arange(x0, x1, dtype=np.float64)
            rows = np.arange(y0, y1, dtype=np.float64)
            out[m, 0] = (roi.sum(axis=0) @ cols) / s
            out[m, 1] = (roi.sum(axis=1) @ rows) / s
            m += 1
        return out[:m], sigma, thr

    def detect_and_match(self, cam, f, img):
        """Run the reference detector on one image and match it to the truth."""
        st = self.det_state
        t0 = time.time()
        pts = self.points.get((cam, f), [])
        det, _sigma, _thr = self.detect(img)
        st["images"] += 1
        st["blobs"] += len(det)
        W, H = self.cams[cam]["size"]
        if pts:
            P = np.array([(p[0], p[1]) for p in pts])
            D = np.array([p[2] for p in pts])
            dd = np.sqrt(((P[:, None, :] - P[None, :, :]) ** 2).sum(axis=2))
            lim = ISOLATION_FACTOR * (D[:, None] + D[None, :]) / 2 + ISOLATION_OFFSET_PX
            close = dd <= lim
            np.fill_diagonal(close, False)
            margin = BORDER_MARGIN_PX + D / 2
            inner = ((P[:, 0] + 0.5 >= margin) & (W - 0.5 - P[:, 0] >= margin) &
                     (P[:, 1] + 0.5 >= margin) & (H - 0.5 - P[:, 1] >= margin))
            iso = inner & ~close.any(axis=1)
        else:
            P = np.empty((0, 2)); D = np.empty(0); iso = np.empty(0, bool)
        # every blob against every truth point: blobs near none are distractors
        if len(det) and len(P):
            dm = np.sqrt(((P[:, None, :] - det[None, :, :]) ** 2).sum(axis=2))
            gate_any = np.maximum(2.0, 0.6 * D)[:, None]
            st["unmatched_blobs"] += int((~(dm <= gate_any).any(axis=0)).sum())
        else:
            dm = np.empty((len(P), len(det)))
            st["unmatched_blobs"] += len(det)
        c = st["per_cam"].setdefault(cam, [0, 0])
        for i in np.nonzero(iso)[0]:
            st["isolated"] += 1
            c[0] += 1
            e = float(dm[i].min()) if dm.shape[1] else float("inf")
            if e <= max(1.0, 0.5 * D[i]):
                st["errs"].append(e)
            else:
                st["no_detection"] += 1
            if e <= FOUND_TOL_PX:
                st["found"] += 1
                c[1] += 1
            else:
                st["misses"].append((e, cam, f, pts[i][3], P[i, 0], P[i, 1], D[i]))
        st["seconds"] += time.time() - t0

    def check_detection(self):
        self.log("")
        st = self.det_state
        self.log("== OpenCV reference detector on %d of %d frames ==" % (
            len(self.sampled_frames()), len(self.frames)))
        errs = np.array(st["errs"])
        n_iso, n_found, n_nodet = st["isolated"], st["found"], st["no_detection"]
        n_blobs, unmatched_blobs, per_cam, misses = (st["blobs"], st["unmatched_blobs"],
                                                     st["per_cam"], st["misses"])
        dt = st["seconds"]
        errs = np.array(errs)
        frac = n_found / n_iso if n_iso else None
        rms = float(np.sqrt(np.mean(errs ** 2))) if len(errs) else None
        self.result.update({
            "detector_images": st["images"],
            "isolated": n_iso,
            "found_within_0.12": n_found,
            "found_fraction": frac,
            "rms_px": rms,
            "p50_px": percentile(errs, 50),
            "p95_px": percentile(errs, 95),
            "p99_px": percentile(errs, 99),
            "isolated_without_detection": n_nodet,
            "blobs": n_blobs,
            "unmatched_blobs": unmatched_blobs,
        })
        self.log("images: %d (%.1f s), blobs detected: %d, blobs matching no truth point "
                 "(glints, hot pixels, ...): %d" % (st["images"], dt, n_blobs,
                                                     unmatched_blobs))
        self.log("isolated truth targets: %d, found within %.2f px: %d (%s), "
                 "no detection within max(1 px, d/2): %d"
                 % (n_iso, FOUND_TOL_PX, n_found,
                    "n/a" if frac is None else "%.2f %%" % (100 * frac), n_nodet))
        self.log("error of matched isolated targets: rms %s px, p50 %s, p95 %s, p99 %s, max %s"
                 % (fmt(rms), fmt(self.result["p50_px"]), fmt(self.result["p95_px"]),
                    fmt(self.result["p99_px"]),
                    fmt(float(errs.max()) if len(errs) else None)))
        for cam in sorted(per_cam):
            ni, nf = per_cam[cam]
            self.log("  %-12s isolated %6d found %6d (%s)" % (
                cam, ni, nf, "n/a" if ni == 0 else "%.2f %%" % (100.0 * nf / ni)))
        misses.sort(key=lambda m: -m[0] if math.isfinite(m[0]) else -1e300)
        for m in misses[:5]:
            self.log("  missed: %s frame %d %s at (%.3f, %.3f) d=%.1f px, nearest blob %s px"
                     % (m[1], m[2], m[3], m[4], m[5], m[6], fmt(m[0], ".3f")))
        if n_iso == 0:
            self.fail("detector check: no isolated truth target in the checked images")
        elif frac < FOUND_FRACTION_REQUIRED:
            self.fail("detector check: %.2f %% of %d isolated targets found within %.2f px "
                      "(need %.0f %%)" % (100 * frac, n_iso, FOUND_TOL_PX,
                                          100 * FOUND_FRACTION_REQUIRED))

    def run(self):
        try:
            self.check_structure()
            self.check_projection()
            self.check_images()
            self.check_detection()
        except DatasetError as e:
            self.fail(str(e))
        for k in ("rows", "max_projection_error_px", "images_checked", "bad_images",
                  "isolated", "found_within_0.12", "found_fraction", "rms_px"):
            self.result.setdefault(k, None)
        self.log("")
        for w in self.warnings[:20]:
            self.log("warning: " + w)
        if self.failures:
            self.log("RESULT: FAIL (%d requirement(s) failed)" % len(self.failures))
            for f in self.failures:
                self.log("  - " + f)
        else:
            self.log("RESULT: PASS")
        self.result["passed"] = not self.failures
        self.result["failures"] = self.failures
        self.result["warnings"] = self.warnings
        return 0 if not self.failures else 1


def main(argv):
    global cv2
    ap = argparse.ArgumentParser(description="Independent acceptance check of a simulated "
                                 "retrotrack dataset (spec: docs/FORMATS.md).")
    ap.add_argument("dataset", metavar="DATASET_DIR")
    ap.add_argument("--max-frames", type=int, default=None, metavar="N",
                    help="run the detector (and fully decode images) on at most N frames, "
                         "evenly spread over the dataset; default all")
    ap.add_argument("--json", action="store_true",
                    help="print one JSON object with the results as the last line")
    ap.add_argument("--quiet", action="store_true", help="no readable summary")
    args = ap.parse_args(argv)   # exits 2 on usage errors
    if args.max_frames is not None and args.max_frames < 1:
        ap.error("--max-frames must be at least 1")
    if not os.path.isdir(args.dataset):
        ap.error("%s is not a directory" % args.dataset)
    try:
        import cv2 as _cv2
    except ImportError as e:
        print("check_dataset.py: cannot import cv2 (python3-opencv): %s" % e, file=sys.stderr)
        return 2
    cv2 = _cv2
    checker = Checker(args.dataset, args.max_frames, args.quiet)
    rc = checker.run()
    if args.json:
        sys.stdout.flush()
        print(json.dumps(checker.result, allow_nan=False,
                         default=lambda o: o.item() if hasattr(o, "item") else str(o)))
    return rc


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
