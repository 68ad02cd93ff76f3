"""The plate of render_views.py's plate scenario (--scenario plate, issue 17):
an object with four tag36h11 AprilTag tiles and eight uncoded dots, its
cameras and its poses. The model and its numbers are documented in
render_views.py's docstring; this file holds the code (numpy and cv2,
nothing of retrotrack). The tag cells come from OpenCV's aruco dictionary,
not from the project or libapriltag.

Tile geometry (the project's convention, docs/TARGETS.md and
modules/codes/apriltag_tile.h as documentation): tag coordinates put
libapriltag's detection corners (the outer edge of tag36h11's black border)
at (+-1, +-1), corner k at (-1, 1), (1, 1), (1, -1), (-1, -1); dot k (the
tile's k-th target) at 1.6 x corner k. The tag image (libapriltag's
apriltag_to_image) is 10 x 10 cells, its row r, column c at tag coordinates
x = -b + (2b / n)(c + 0.5), y = -b + (2b / n)(r + 0.5), n = 10, b = 1.25:
the white ring 1.0..1.25, the black ring 0.75..1.0, 6 x 6 data cells. On
the plate (z = 0, reflective side +z, x right and y up seen from +z) a tile
centred at (cx, cy) puts tag coordinate (x, y) at (cx, cy) + (x, -y) * L / 2
for a tag of border length L mm.
"""
import math

import cv2
import numpy as np

TAG_BORDER_MM = 40.0            # the black border's outer edge: tag coordinates +-1 = +-20 mm
DOT_SCALE = 1.6                 # dot k at 1.6 x corner k (tag36h11)
FILM_HALF = 1.25                # the film is cut at the white border's edge
TAG_CELLS = 10                  # cells across tag36h11's image, white border included
DOT_DIAMETER_MM = 6.0           # tile dots and uncoded dots
CORNERS = ((-1.0, 1.0), (1.0, 1.0), (1.0, -1.0), (-1.0, -1.0))
PLATE_HALF_MM = 110.0           # the plate: 220 x 220 mm
PLATE_THICKNESS_MM = 6.0        # its body box: z in [-6, 0]
# Tiles 2 x 2, centres 55 mm from the plate's axes: a tile's dots at +-32 mm
# around its centre, its film +-25 mm.
TILES = ((3, -55.0, 55.0), (17, 55.0, 55.0), (42, -55.0, -55.0), (99, 55.0, -55.0))
# Uncoded dots: the centre, the edges, between the tiles and two corners;
# every one at least 15 mm (centre to centre) from a tile's dot square.
UNCODED = ((2.0, 3.0), (-4.0, 98.0), (98.0, 6.0), (3.0, -100.0), (-100.0, -4.0),
           (1.0, 52.0), (100.0, -98.0), (-98.0, 100.0))
INK_FRACTION = (0.08, 0.12)     # black cells: this fraction of the white film (one draw)
DISTANCE_MM = (2500.0, 3500.0)  # camera distance from the volume centre (default)
MAX_TILT_DEG = 45.0             # plate normal from the direction to the cameras' centroid
ARC_DEG = 60.0                  # the cameras' azimuths span this arc (one side of the cell)
ELEVATION_DEG = (5.0, 45.0)     # mixed elevations: one camera per equal slice, shuffled
HALF_MM = (250.0, 250.0, 150.0)  # the plate's origin uniform in +-this
CUBE_SIDE_MM = (270.0, 330.0)   # the cube beside the plate, this far from its origin


def tag36h11_cells(tag_id):
    """10 x 10 cells of tag36h11 `tag_id` (True = white) in libapriltag's
    printed orientation, from OpenCV's aruco dictionary: OpenCV's marker
    (6 x 6 data bits inside a one-cell black border) is libapriltag's
    image rotated by 180 degrees, so it is turned back here, and the white
    outer ring added."""
    d = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
    if hasattr(cv2.aruco, "generateImageMarker"):
        m = cv2.aruco.generateImageMarker(d, tag_id, 8, borderBits=1)
    else:
        m = cv2.aruco.drawMarker(d, tag_id, 8, borderBits=1)
    cells = np.ones((TAG_CELLS, TAG_CELLS), bool)
    cells[1:9, 1:9] = m > 127
    return np.rot90(cells, 2).copy()


def plate_object():
    """The plate's object file (spec section 2) as a dict."""
    hb = 0.5 * TAG_BORDER_MM
    targets, tiles = [], []

    def disc(name, x, y):
        return {"name": name, "xyz": [round(x, 6), round(y, 6), 0.0],
                "diameter": DOT_DIAMETER_MM, "shape": "disc", "normal": [0, 0, 1]}

    for tag_id, cx, cy in TILES:
        names = []
        for k, (kx, ky) in enumerate(CORNERS):
            names.append("P%d.%d" % (tag_id, k + 1))
            targets.append(disc(names[-1], cx + DOT_SCALE * kx * hb, cy - DOT_SCALE * ky * hb))
        tiles.append({"code": "apriltag36h11:%d" % tag_id, "targets": names})
    for i, (x, y) in enumerate(UNCODED):
        targets.append(disc("U%d" % (i + 1), x, y))
    return {
        "format": "retrotrack.object/1", "name": "plate",
        "description": "render_views.py --scenario plate: 220 x 220 mm plate, four 40 mm "
                       "tag36h11 tiles (film cut at the white border, dots at 1.6 x the "
                       "corners), eight uncoded 6 mm dots",
        "targets": targets, "tiles": tiles,
        "body": {"box_min": [-PLATE_HALF_MM, -PLATE_HALF_MM, -PLATE_THICKNESS_MM],
                 "box_max": [PLATE_HALF_MM, PLATE_HALF_MM, 0.0]},
    }


def tag_patches(obj):
    """The AprilTags an object file carries (tiles apriltag36h11:N), each
    derived from its four dots as a printed sheet puts them: centre, tag x
    and y axes (object frame, mm per tag unit), the film's normal and the
    cells. Dot 1 - dot 0 is 2 * 1.6 along tag x, dot 0 - dot 3 along tag y."""
    by_name = {t["name"]: t for t in obj["targets"]}
    out = []
    for tile in obj.get("tiles", []):
        family, _, sid = tile["code"].partition(":")
        if family != "apriltag36h11":
            continue
        d = [np.array(by_name[n]["xyz"], float) for n in tile["targets"]]
        normal = np.array(by_name[tile["targets"][0]].get("normal", [0, 0, 1]), float)
        out.append({"code": tile["code"], "targets": list(tile["targets"]),
                    "centre": 0.25 * (d[0] + d[1] + d[2] + d[3]),
                    "x_axis": (d[1] - d[0]) / (2 * DOT_SCALE),
                    "y_axis": (d[0] - d[3]) / (2 * DOT_SCALE),
                    "normal": normal / np.linalg.norm(normal),
                    "cells": tag36h11_cells(int(sid))})
    return out


def tag_point(tag, x, y):
    """Object-frame point of tag coordinates (x, y) (arrays broadcast)."""
    x = np.asarray(x, float)[..., None]
    y = np.asarray(y, float)[..., None]
    return tag["centre"] + x * tag["x_axis"] + y * tag["y_axis"]


def cell_values(tag, tx, ty, ink):
    """Film brightness (1 white film, `ink` black cells, 0 off the film) at
    tag coordinates (tx, ty)."""
    b = FILM_HALF
    on = (np.abs(tx) < b) & (np.abs(ty) < b)
    cell = 2 * b / TAG_CELLS
    col = np.clip(((tx + b) / cell).astype(int), 0, TAG_CELLS - 1)
    row = np.clip(((ty + b) / cell).astype(int), 0, TAG_CELLS - 1)
    white = tag["cells"][row, col]
    return np.where(on, np.where(white, 1.0, ink), 0.0).astype(np.float32)


def camera_pose(rng, idx, n_cams, elevation_slot, distance_mm):
    """Camera idx of the plate rig: azimuth in an arc of ARC_DEG on the +x
    side of the volume (evenly spaced, +-5 degrees jitter), elevation in its
    slot of ELEVATION_DEG, distance uniform in distance_mm, looking at the
    volume centre (20 mm jitter), roll +-3 degrees: (R_cw, t_cw, C)."""
    frac = 0.5 if n_cams == 1 else idx / (n_cams - 1.0)
    az = math.radians(ARC_DEG * (frac - 0.5) + rng.uniform(-5, 5))
    lo, hi = ELEVATION_DEG
    el = math.radians(lo + (hi - lo) * (elevation_slot + rng.uniform(0, 1)) / n_cams)
    rad = rng.uniform(*distance_mm)
    C = rad * np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    z = rng.normal(0, 20, 3) - C
    z /= np.linalg.norm(z)
    x = np.cross(z, [0, 0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    roll = math.radians(rng.uniform(-3, 3))
    x, y = math.cos(roll) * x + math.sin(roll) * y, -math.sin(roll) * x + math.cos(roll) * y
    R_cw = np.vstack([x, y, z])
    return R_cw, -R_cw @ C, C


def perpendicular(n):
    a = np.array([1.0, 0, 0]) if abs(n[0]) < 0.9 else np.array([0, 1.0, 0])
    e1 = np.cross(n, a)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)


def plate_rotation(rng, towards, max_tilt_deg):
    """The plate's z axis uniform over the cone of half-angle max_tilt_deg
    around `towards` (cos(tilt) uniform in [cos T, 1], azimuth uniform), and
    a uniform roll about it. Returns (R, tilt_deg)."""
    d = towards / np.linalg.norm(towards)
    e1, e2 = perpendicular(d)
    tilt = math.acos(rng.uniform(math.cos(math.radians(max_tilt_deg)), 1.0))
    phi = rng.uniform(0, 2 * math.pi)
    n = math.cos(tilt) * d + math.sin(tilt) * (math.cos(phi) * e1 + math.sin(phi) * e2)
    n /= np.linalg.norm(n)
    a, b = perpendicular(n)
    roll = rng.uniform(0, 2 * math.pi)
    x = math.cos(roll) * a + math.sin(roll) * b
    y = np.cross(n, x)
    return np.column_stack([x, y, n]), math.degrees(tilt)


def pose_drawer(centroid, max_tilt_deg, random_rotation, plate_index, cube_index):
    """draw_poses(rng) for render_views.sample_scene: the plate's origin
    uniform in +-HALF_MM, its rotation by plate_rotation towards the
    cameras' centroid; the cube beside it: CUBE_SIDE_MM away along the
    horizontal perpendicular to the direction to the centroid (either
    side), +-50 mm in height, at a uniform random rotation (cube_index None:
    no cube)."""
    half = np.array(HALF_MM)

    def draw(rng):
        # The cube's draws are made even without it (the same stream).
        t_plate = rng.uniform(-half, half)
        R_plate, _ = plate_rotation(rng, centroid - t_plate, max_tilt_deg)
        to_c = centroid - t_plate
        side = np.cross([0, 0, 1.0], to_c)
        side /= np.linalg.norm(side)
        t_cube = (t_plate + rng.choice([-1.0, 1.0]) * rng.uniform(*CUBE_SIDE_MM) * side
                  + np.array([0, 0, rng.uniform(-50, 50)]))
        poses = [None] * (1 if cube_index is None else 2)
        poses[plate_index] = (R_plate, t_plate)
        R_cube = random_rotation(rng)
        if cube_index is not None:
            poses[cube_index] = (R_cube, t_cube)
        return poses
    return draw


def tile_views(tags, R, t, cams, project, hidden, W_H):
    """Per camera and tile: the tag's size in pixels (the mean side of its
    projected +-1 square), its tilt (the film's normal against the ray from
    the tile's centre to the camera), range, whether the film's corners are
    in front and inside the image, and how many of its 4 corners and centre
    are hidden by a body; corners_uv: the +-1 square's corners k = 0..3
    (tag coordinates CORNERS[k]) projected, pixels (spec section 1)."""
    rows = []
    for c in cams:
        W, H = W_H(c)
        for tag in tags:
            sq = np.array([tag_point(tag, x, y) for x, y in CORNERS]) @ R.T + t
            film = np.array([tag_point(tag, FILM_HALF * x, FILM_HALF * y)
                             for x, y in CORNERS]) @ R.T + t
            centre = R @ tag["centre"] + t
            n = R @ tag["normal"]
            ray = c["C"] - centre
            rng_mm = float(np.linalg.norm(ray))
            tilt = math.degrees(math.acos(np.clip(n @ ray / rng_mm, -1, 1)))
            zc = (film @ c["R"].T + c["t"])[:, 2]
            uv = project(c, sq)
            size = float(np.mean(np.linalg.norm(uv - np.roll(uv, 1, axis=0), axis=1)))
            fuv = project(c, film)
            inside = bool((zc > 0).all() and (fuv[:, 0] >= -0.5).all()
                          and (fuv[:, 0] <= W - 0.5).all() and (fuv[:, 1] >= -0.5).all()
                          and (fuv[:, 1] <= H - 0.5).all())
            n_hidden = int(hidden(c, np.vstack([film, centre[None]])).sum())
            rows.append({"camera": c["id"], "code": tag["code"], "targets": tag["targets"],
                         "size_px": round(size, 3), "tilt_deg": round(tilt, 3),
                         "range_mm": round(rng_mm, 2), "facing": tilt < 90.0,
                         "in_image": inside, "hidden_points": n_hidden,
                         "corners_uv": [[round(float(x), 4) for x in q] for q in uv]})
    return rows
