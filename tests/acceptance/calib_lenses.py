"""Cameras of render_views.py's calibration scenario (--scenario calibration,
--hard-lenses): the lens table, the distortion draws, the extra rational and
thin-prism terms of the hard lenses, sized by how well OpenCV's 5-coefficient
model fits them, and each camera's distance, the least at which it sees the
whole volume. The model and its numbers are documented in render_views.py's
docstring; this file only holds the code (numpy and cv2, nothing of
retrotrack)."""
import math

import cv2
import numpy as np

# Lenses of the calibration rig, camera i gets CALIB_RIG[i % 5]: sensor size
# (px), focal length range (px) and d1 = fx k1 r_c^3, the radial displacement
# at the pinhole corner radius r_c (px; < 0 barrel, > 0 pincushion).
CALIB_RIG = [
    {"size": (4096, 3000), "fx": (3050, 3300), "d1": (-120, -60)},
    {"size": (2448, 2048), "fx": (3600, 3900), "d1": (15, 40)},
    {"size": (4096, 3000), "fx": (3300, 3600), "d1": (-80, -40)},
    {"size": (2448, 2048), "fx": (3600, 3900), "d1": (-60, -25)},
    {"size": (4096, 3000), "fx": (3600, 3900), "d1": (20, 50)},
]
CALIB_HALF = np.array([600.0, 600.0, 350.0])  # the cube's origins: 1.2 x 1.2 x 0.7 m
CALIB_MARGIN = 30.0      # px: the volume's points at least this far inside every image
CALIB_EL = (18.0, 35.0)  # elevation, degrees
CALIB_PP = (15.0, 60.0)  # |principal point offset| from the image centre, px, per axis
CALIB_D2_REL = 0.3       # |d2| = |fx k2 r_c^5| up to this x |d1|
CALIB_D3 = (3.0, 15.0)   # |d3| = |fx k3 r_c^7|, px
CALIB_P = 1.0e-3         # |p1|, |p2| up to this
MIN_SLOPE = 0.25         # radial d r_d / d r >= this up to 1.5 x the corner radius
# Hard lenses: camera i's 5-coefficient fit misses the true lens by
# HARD_FIT_RMS_PX[i % 5] px RMS over the image (0.006 to 0.12, log-spaced).
HARD_FIT_RMS_PX = [0.006, 0.0127, 0.0268, 0.0567, 0.12]
FIT_GRID_STEP = 64       # px between the grid points of the 5-coefficient fit
CRIT = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-14)


def image_corners(W, H):
    return np.array([[-0.5, -0.5], [W - 0.5, -0.5], [-0.5, H - 0.5], [W - 0.5, H - 0.5]])


def undistort(K, dist, uv):
    return cv2.undistortPointsIter(np.ascontiguousarray(uv, np.float64).reshape(-1, 1, 2),
                                   K, dist, None, None, CRIT).reshape(-1, 2)


def project_normalised(K, dist, xn):
    X = np.c_[xn, np.ones(len(xn))]
    pts, _ = cv2.projectPoints(X, np.zeros(3), np.zeros(3), K, dist)
    return pts.reshape(-1, 2)


def corner_radius(K, dist, W, H):
    """Largest undistorted radius of the image corners, or None when a corner
    does not undistort (round trip beyond 1e-6 px)."""
    corners = image_corners(W, H)
    xn = undistort(K, dist, corners)
    if np.abs(project_normalised(K, dist, xn) - corners).max() > 1e-6:
        return None
    return float(np.hypot(xn[:, 0], xn[:, 1]).max())


def radially_monotonic(K, dist, r_max):
    """d r_d / d r >= MIN_SLOPE (in fx units) along 16 directions up to r_max."""
    r = np.linspace(0.0, r_max, 300)
    for a in np.linspace(0, 2 * math.pi, 16, endpoint=False):
        uv = project_normalised(K, dist, np.c_[r * math.cos(a), r * math.sin(a)])
        step = np.diff(uv, axis=0) @ np.array([math.cos(a), math.sin(a)])
        if (step / (K[0, 0] * np.diff(r))).min() < MIN_SLOPE:
            return False
    return True


def valid_lens(K, dist, W, H):
    """The field's corner radius when the lens is usable (corners undistort,
    radially monotonic up to 1.5 x that radius), else None."""
    rc = corner_radius(K, dist, W, H)
    if rc is None or not radially_monotonic(K, dist, 1.5 * rc):
        return None
    return rc


def fit_five(K, dist, W, H):
    """How well OpenCV's 5-coefficient model reproduces the lens (K, dist):
    a grid over the image (FIT_GRID_STEP px) undistorted through the true
    lens, then fx, fy, cx, cy, k1, k2, p1, p2, k3 fitted (Gauss-Newton, from
    the true values) so that the normalised points project onto the grid.
    Returns (RMS, max) of the pixel residuals."""
    us = np.linspace(-0.5, W - 0.5, int(round(W / FIT_GRID_STEP)) + 1)
    vs = np.linspace(-0.5, H - 0.5, int(round(H / FIT_GRID_STEP)) + 1)
    uv = np.stack(np.meshgrid(us, vs), axis=-1).reshape(-1, 2)
    xn = undistort(K, dist, uv)
    X = np.c_[xn, np.ones(len(xn))]
    p = np.r_[K[0, 0], K[1, 1], K[0, 2], K[1, 2], np.asarray(dist, float)[:5]]
    for _ in range(50):
        Kp = np.array([[p[0], 0, p[2]], [0, p[1], p[3]], [0, 0, 1.0]])
        proj, J = cv2.projectPoints(X, np.zeros(3), np.zeros(3), Kp, p[4:9])
        r = (proj.reshape(-1, 2) - uv).ravel()
        J = J[:, 6:15]  # d/d fx fy cx cy k1 k2 p1 p2 k3 (after rvec, tvec)
        scale = np.linalg.norm(J, axis=0)
        delta = np.linalg.lstsq(J / scale, -r, rcond=None)[0] / scale
        p += delta
        if np.all(np.abs(delta) <= 1e-12 * np.maximum(np.abs(p), 1e-3)):
            break
    Kp = np.array([[p[0], 0, p[2]], [0, p[1], p[3]], [0, 0, 1.0]])
    res = np.linalg.norm(project_normalised(Kp, p[4:9], xn) - uv, axis=1)
    return float(np.sqrt(np.mean(res ** 2))), float(res.max())


def draw_lens(rng, lens):
    """K, [k1, k2, p1, p2, k3] and the field's corner radius of a lens of the
    table (redrawn until valid_lens)."""
    W, H = lens["size"]
    while True:
        fx = rng.uniform(*lens["fx"])
        fy = fx * (1 + rng.uniform(-1e-3, 1e-3))
        off = rng.uniform(*CALIB_PP, 2) * rng.choice([-1.0, 1.0], 2)
        cx, cy = (W - 1) / 2 + off[0], (H - 1) / 2 + off[1]
        r_c = math.hypot(max(cx + 0.5, W - 0.5 - cx) / fx, max(cy + 0.5, H - 0.5 - cy) / fy)
        d1 = rng.uniform(*lens["d1"])
        d2 = rng.uniform(-CALIB_D2_REL, CALIB_D2_REL) * abs(d1)
        d3 = rng.uniform(*CALIB_D3) * rng.choice([-1.0, 1.0])
        p1, p2 = rng.uniform(-CALIB_P, CALIB_P, 2)
        dist = np.array([d1 / (fx * r_c ** 3), d2 / (fx * r_c ** 5), p1, p2, d3 / (fx * r_c ** 7)])
        K = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1.0]])
        rc = valid_lens(K, dist, W, H)
        if rc is not None:
            return K, dist, max(r_c, rc)


def hard_terms(u, lam, K, r_c):
    """[k4, k5, k6, s1, s2, s3, s4] whose displacements at the pinhole corner
    radius r_c are lam * u (px): fx k4 r_c^3, fx k5 r_c^5, fx k6 r_c^7,
    fx s1 r_c^2, fx s2 r_c^4, fy s3 r_c^2, fy s4 r_c^4."""
    fx, fy = K[0, 0], K[1, 1]
    den = [fx * r_c ** 3, fx * r_c ** 5, fx * r_c ** 7,
           fx * r_c ** 2, fx * r_c ** 4, fy * r_c ** 2, fy * r_c ** 4]
    return lam * np.asarray(u) / np.array(den)


def make_hard(rng, K, dist5, W, H, r_c, target_px):
    """The lens (K, dist5) with rational and thin-prism terms (12 coefficients)
    whose 5-coefficient fit misses it by target_px px RMS: the seven terms'
    corner displacements drawn in [-1, 1] px, then scaled together (log-space
    bisection) until fit_five gives target_px within 0.5%. Returns (dist12,
    fit RMS, fit max, field corner radius)."""
    while True:
        u = rng.uniform(-1.0, 1.0, 7)

        def lens(lam):
            return np.r_[dist5, hard_terms(u, lam, K, r_c)]

        lo, hi = 0.0, 1.0
        while fit_five(K, lens(hi), W, H)[0] < target_px and hi < 1e4:
            lo, hi = hi, 2 * hi
        for _ in range(60):
            mid = math.sqrt(lo * hi) if lo > 0 else 0.5 * hi
            rms = fit_five(K, lens(mid), W, H)[0]
            if abs(rms / target_px - 1) < 5e-3:
                break
            lo, hi = (mid, hi) if rms < target_px else (lo, mid)
        dist = lens(mid)
        rc = valid_lens(K, dist, W, H)
        if rc is not None:
            rms, mx = fit_five(K, dist, W, H)
            return dist, rms, mx, rc


def volume_points():
    """The volume's corners, edge and face centres and centre (27 points)."""
    g = np.array([[i, j, k] for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)], float)
    return g * CALIB_HALF


def sees_volume(K, dist, W, H, r_field, R, t):
    """Every volume point in front, within the field and CALIB_MARGIN px inside."""
    P = volume_points()
    Pc = P @ R.T + t
    if (Pc[:, 2] <= 0).any():
        return False
    xn = Pc[:, :2] / Pc[:, 2:]
    if (np.hypot(xn[:, 0], xn[:, 1]) >= r_field).any():
        return False
    uv = project_normalised(K, dist, xn)
    m = CALIB_MARGIN
    return bool(((uv[:, 0] >= m) & (uv[:, 0] <= W - m) & (uv[:, 1] >= m)
                 & (uv[:, 1] <= H - m)).all())


def place(rng, idx, n_cams, K, dist, W, H, r_field):
    """(R_cw, t_cw, C, D): azimuth 360 i / n +- 10 degrees, elevation in
    CALIB_EL, looking at a point N(0, 20 mm) from the volume centre, roll
    +-5 degrees, at the least distance D (1 mm steps) from that point at which
    the camera sees the whole volume (sees_volume)."""
    az = 2 * math.pi * idx / n_cams + math.radians(rng.uniform(-10, 10))
    el = math.radians(rng.uniform(*CALIB_EL))
    look = rng.normal(0, 20, 3)
    roll = math.radians(rng.uniform(-5, 5))
    ray = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    z = -ray
    x = np.cross(z, [0, 0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    x, y = math.cos(roll) * x + math.sin(roll) * y, -math.sin(roll) * x + math.cos(roll) * y
    R = np.vstack([x, y, z])

    def pose(D):
        C = look + D * ray
        return R, -R @ C, C

    lo, hi = 500.0, 20000.0
    if not sees_volume(K, dist, W, H, r_field, *pose(hi)[:2]):
        raise RuntimeError("camera %d cannot see the volume from %g mm" % (idx + 1, hi))
    while hi - lo > 1.0:
        mid = 0.5 * (lo + hi)
        if sees_volume(K, dist, W, H, r_field, *pose(mid)[:2]):
            hi = mid
        else:
            lo = mid
    D = math.ceil(hi)
    return pose(D) + (float(D),)
