#!/usr/bin/python3
"""Independent renderer for the naming, tracking, calibration and probing
acceptance tests.

Renders views of the cube and the artefact (object files with a "body" box) at
random poses, seen by a ring of cameras, and writes a dataset (spec section 4),
its network file (section 3) and truth.json (section 5). Written from
docs/FORMATS.md and the object files only: it shares no code and no
model with `retrotrack simulate`, so a detector tuned to that simulator's
quirks does not pass here for free.

usage: render_views.py OUT_DIR [--scenes N] [--cameras 4] [--seed S]
                       [--objects DIR] [--jobs J] [--rig ring|mixed]
                       [--max-tilt-deg T] [--min-cameras M]
                       [--scenario objects|calibration|probing|plate] [--hard-lenses]
                       [--target-error-mm E] [--positions P] [--repeats R]
                       [--frames-per-direction F] [--distance-mm LO HI] [--no-cube]
                       [--flash-ref-mm D]

Without the options from --rig on (the defaults: --rig ring, uniform random
rotations, every camera, --scenario objects) the output for a seed is the
same as before they existed, image for image and byte for byte; the options
only add to it.

Model (all numbers drawn per camera unless said otherwise):
- Camera: 2448 x 2048 px, fx ~ 3000-3400 px, OpenCV distortion k1 in
  [-0.11, -0.06], small k2, p1, p2, resampled until the corner displacement is
  20-40 px. Cameras on a ring around the working volume (azimuths evenly
  spaced with jitter), 1.55-1.8 m from its centre, 18-32 degrees elevation,
  looking at the centre (20 mm jitter, small roll). World: origin at the volume
  centre, z up.
- Scene (= frame): the cube and the artefact at uniform random rotations,
  origins uniform in 600 x 600 x 400 mm, at least 260 mm apart; resampled until
  in every camera each object's body centre projects into the image and each
  object has at least one listed target.
- Target image: the rim (disc: the circle of its diameter in its plane;
  sphere: its silhouette circle from the camera centre) is projected with
  cv2.projectPoints as a 96-gon and filled with 8 x 8 supersampling per pixel
  (area coverage), then blurred with a Gaussian PSF (sigma 0.5-1.0 px).
  Where a body box hides part of a target, every sub-sample's ray is tested.
- Brightness (flash at the camera): peak_1500 (150-250 DN at 1.5 m, face-on,
  image centre) * (1500 mm / range)^2 * film(angle) * vignetting, with
  film(a) = cos(a)^1.5 for discs (1 at 0, 0.81 at 30, 0.52 at 50, 0.35 at 60,
  0.07 at 80, 0 at 90 degrees) and 1 for spheres; vignetting cos^4 of the field
  angle (about 0.65 in the corners). Close targets saturate.
- Background 10-20 DN, a linear gradient of up to +-3 DN, times the
  vignetting. Noise: shot noise (gain 3-6 e-/DN, Gaussian approximation) plus
  Gaussian read noise 1-2 DN; rounded and clipped to 8 bits.
- Distractors per image: 2-4 round glints (Gaussian blobs, FWHM 3-12 px,
  60-300 DN, one of them near an object; none within a target's diameter + 10
  px of a target), 1-2 thin streaks (1-2 px, 80-600 px long, 40-200 DN), 3-6
  hot pixels (80-255 DN).
- Occlusion: a target is hidden when the segment from the camera centre to it
  crosses an object's body box; a disc ignores its own object's box (it sits on
  a face), a sphere does not.

Opt-in models (for the tracking acceptance test, issue 12):
- --rig mixed: camera i has lens MIXED_RIG[i % 5] (--cameras 5: one of each),
  azimuths as for the ring, 18-35 degrees elevation, roll +-5 degrees:
    sensor (px)   fx (px)     distance (mm)  d1 (px)
    2448 x 2048   3100-3400   1550-1800      -70 .. -30
    2048 x 1536   2050-2300   1300-1500      -120 .. -50
    3072 x 2048   4300-4700   2050-2300      +10 .. +40  (pincushion)
    1920 x 1200   1350-1500   1150-1300      -150 .. -60
    2592 x 1944   3000-3300   1600-1850      -90 .. -40
  (the image's shorter half-side covers about 500 mm at the volume centre for
  each). fy = fx (1 +- 1e-3); principal point 15-60 px off the image centre
  in each axis (random sign). Distortion [k1, k2, p1, p2, k3] (written to the
  network in that, OpenCV's, order), drawn as pixel displacements at the
  pinhole corner radius r_c (normalised, farthest corner): d1 = fx k1 r_c^3 in
  the table's range, d2 = fx k2 r_c^5 up to +-0.3 |d1|, d3 = fx k3 r_c^7 3-15
  px with random sign; p1, p2 in +-1.5e-3. Resampled until the image corners
  undistort (cv2.undistortPointsIter, reprojecting within 1e-6 px) and the
  radial map stays monotonic, d r_d / d r >= 0.25, up to 1.5 x the largest
  undistorted corner radius; that radius (not the pinhole one) is r_corner,
  the field limit (1.2 x) for rendering and listing targets. The largest
  corner displacement comes out at about 10-40 px (3072 x 2048) to 100-190 px
  (1920 x 1200); the vignetting (cos^4 of the field angle, as for the ring)
  is about 0.33-0.36 in the corners of the 1920 x 1200 camera, 0.7 in the
  3072 x 2048 one.
  The rule that each object's body centre projects into every image (and each
  object has a listed target in every image) is kept: with five mixed cameras
  about 70% of the drawn scenes pass it, so sampling takes milliseconds and
  there was no need to relax it; --min-cameras M relaxes it to "at least M
  cameras" per object, should a rig need it.
- --max-tilt-deg T: each object's rotation is Rz(yaw) * R_tilt instead of a
  uniform random rotation: yaw uniform in [0, 360), R_tilt a rotation by the
  tilt angle about a horizontal axis of uniform direction, with cos(tilt)
  uniform in [cos T, 1], so the object's z axis is uniform over the spherical
  cap of half-angle T around world up (mean tilt about 30 degrees for T = 45).
- truth.json's "render" then also carries "rig", "max_tilt_deg" and
  "min_cameras" for the options given.

Opt-in models (for the calibration acceptance test, issue 13; the cameras'
code is in calib_lenses.py):
- --scenario calibration: the cube alone (cube.json of --objects), its origin
  uniform in 1200 x 1200 x 700 mm around the world origin, its rotation as for
  --max-tilt-deg 50 (any yaw; --max-tilt-deg overrides), --scenes frames,
  each resampled until the cube is in view (body centre 30 px inside, a
  listed target) of at least 2 cameras (--min-cameras overrides). The true
  network goes to network_truth.json, not network.json (a calibration is given
  no network); truth.json as always. Five cameras by default (--cameras),
  camera i has lens CALIB_RIG[i % 5]:
    sensor (px)   fx (px)     d1 (px)
    4096 x 3000   3050-3300   -120 .. -60  (barrel)
    2448 x 2048   3600-3900   +15 .. +40   (pincushion)
    4096 x 3000   3300-3600   -80 .. -40   (barrel)
    2448 x 2048   3600-3900   -60 .. -25   (barrel)
    4096 x 3000   3600-3900   +20 .. +50   (pincushion)
  fy = fx (1 +- 1e-3); principal point 15-60 px off the image centre in each
  axis (random sign); [k1, k2, p1, p2, k3] drawn as for --rig mixed (d1 from
  the table, |d2| up to 0.3 |d1|, |d3| 3-15 px) with p1, p2 in +-1e-3, and
  resampled until valid the same way (corners undistort, d r_d / d r >= 0.25
  along 16 directions up to 1.5 x the corner radius). Azimuth 360 i / n +- 10
  degrees, elevation 18-35 degrees, looking at a point N(0, 20 mm) from the
  volume centre, roll +-5 degrees, at the least distance (1 mm steps) from
  which the camera sees the whole volume: its 27 corner, edge, face and
  centre points project at least 30 px inside the image (so every cube
  position passes the view rule unless hidden). That puts the cameras 1.6-3.0
  m away (seed 1: 1666, 2937, 2030, 2956, 2079 mm; the cameras looking along
  a volume side come closer than those looking along a diagonal) and the
  6 mm discs at 5.9-10.4 px (medians 7.3 and 8.0) in the 2448 x 2048
  cameras, 7.3-19.1 px (medians 9.7-11.9) in the 4096 x 3000 ones (f *
  diameter / depth, listed discs; seed 1, 60 frames; printed per camera). The
  flash is set for the distance: the brightness model's peak_1500 is the peak
  at the camera's distance D instead of 1.5 m (peak * (D / range)^2); glints,
  streaks, hot pixels, noise and vignetting as above.
- --hard-lenses (with --scenario calibration): each lens also gets rational
  and thin-prism terms, distortion [k1, k2, p1, p2, k3, k4, k5, k6, s1, s2, s3,
  s4] (12 coefficients, cv2.projectPoints' order): the seven extra terms'
  displacements at the pinhole corner radius r_c (fx k4 r_c^3, fx k5 r_c^5,
  fx k6 r_c^7, fx s1 r_c^2, fx s2 r_c^4, fy s3 r_c^2, fy s4 r_c^4) drawn in
  [-1, 1] px (their own random stream, [seed, 12]: the cameras' other draws
  stay those of the plain scenario) and scaled together until OpenCV's
  5-coefficient model misses the true lens by HARD_FIT_RMS_PX[i % 5] = 0.006,
  0.0127, 0.0268, 0.0567, 0.12 px RMS (within 0.5%): a grid every 64 px over
  the image undistorted through the true lens, fx, fy, cx, cy, k1, k2, p1,
  p2, k3 fitted to it by Gauss-Newton (pose fixed; a bundle adjustment could
  absorb a little more through the camera's rotation). The figures are
  printed per camera (the largest residual, in a corner, is 3-6 x the RMS).
  The camera distances are solved with the hard lens, so they (and the
  scenes) may differ from the plain scenario's.
- --target-error-mm E: every target is rendered at its object file's xyz plus
  N(0, E) per axis (random stream [seed, 20], rounded to 1e-6 mm), so the
  object that is rendered is not exactly the object in the file; the true
  (moved) objects are written as OUT_DIR/object_truth_NAME.json and are the
  objects of truth.json.
- truth.json's "render" then also carries "scenario", "hard_lenses",
  "target_error_mm", and per camera "peak_ref_mm" (D) and "fit5_rms_px",
  "fit5_max_px" (the 5-coefficient fit above; about 1e-13 for plain lenses).

Opt-in model (for the acceptance test of `retrotrack run`, issue 14; the
motion's code is in probing_motion.py):
- --scenario probing: the TCP protocol of Xue, Martin, Southon and Yu seen by
  the calibration scenario's rig, camera for camera: for a seed, --cameras
  and --hard-lenses the cameras, lenses and network (network_truth.json)
  are those --scenario calibration renders, so a network calibrated from
  that render applies here. The cube (the object with features.sphere, the
  ruby sphere: centre [0, 0, 95] mm, radius 3 mm in calib/cube.json) stands
  still on a tripod at --positions positions (default 2): position 1 within
  100 mm of the volume's vertical axis, its origin at z = -120 mm, the others
  300-350 mm from the axis on the side away from the robot (azimuth -90 to
  +90 degrees), z = -200 mm; z +-30 mm, any yaw, levelled to N(0, 0.5
  degrees) per horizontal axis. The robot's base is at (-750, 0, -600) mm.
  The artefact (features.tcp, the nominal spike tip) is on the flange (its
  body's y = max face); its TRUE tip is the nominal plus a vector of uniform
  direction and length 2-5 mm (drawn first from the main stream after the
  cameras, rounded to 1e-6 mm), and the contact is made with the true tip:
  |T_cube^-1 T_artefact tcp_true - sphere| = 3 mm in every frame (a point
  tip on the sphere). Per position the tip touches the sphere from eight of
  nine contact normals (cube frame): direction 1 from the top, 2..9 around
  at 40 degrees elevation, 45 degrees apart; the side direction whose
  horizontal part points most directly away from the robot is left out.
  Per direction the spike axis (from the body box's centre to the true tip)
  is tilted 15-40 degrees from the inward normal at a uniform azimuth, and
  the tool rolled about it by -60..60 degrees from "flange up and towards
  the robot", so the contact normals sweep a cone in the tool frame and the
  tool's orientation varies. A direction's draw is made again (up to 500
  times) when the separating-axis test does not find the tool's body 5 mm
  clear of the cube's body, when the tool's body comes within 5 mm of a
  sphere target of the cube, when the spike (body centre to tip) passes
  within 5 mm of the cube's body, or when either object is seen well (6
  listed targets within 75 degrees of face-on) by fewer than --min-cameras
  cameras (default: all but one), each body hiding what it hides. With
  calib/'s objects no draw was made again for seeds 1-20 (2 positions):
  the spike keeps the bodies 55 mm or more apart, and per image the cube
  has a median of 15 such targets (fewer than 6 in 0.8% of the images), the
  artefact 16 (3.2%). The program (positions, directions, orientations) is
  drawn for all positions first; then --repeats repeats (default 2) of the
  eight directions, each with --frames-per-direction frames (default 2) at
  3 Hz with the robot still: per repeat the tip lands N(0, 0.010 mm)
  tangentially off and the tool turns N(0, 0.003 degrees) per axis
  (repeatability), per frame N(0, 0.001 mm) and N(0, 0.0003 degrees) more
  (vibration); the cube does not move during a position. 4 s between
  directions, 60 s between positions. Frames are tagged {"position": P,
  "repeat": R, "direction": D} (spec section 4), frame order position,
  repeat, direction. truth.json's "tcp" is the true tip and its artefact
  object carries it as features.tcp; "render" adds "scenario",
  "hard_lenses", "min_cameras", "tcp_nominal", "tcp_offset_mm" and per
  position the cube's pose, the left-out direction, the tilts and how many
  draws were made again. --scenes does not apply (frames: positions x
  repeats x 8 x frames per direction); --max-tilt-deg and --rig neither.

Opt-in model (AprilTag tiles at a cell's distances, issue 17; the plate's
code is in plate_scene.py):
- --scenario plate: a plate (OUT_DIR/plate.json, written by this script)
  beside the cube (cube.json of --objects), seen by five cameras (--cameras)
  of the default ring's lens draw (2448 x 2048, fx 3000-3400 px, the same
  distortion) placed on one side of the volume: azimuths evenly over a
  60 degree arc (+-5 degrees jitter), elevations 5-45 degrees, one camera
  per equal slice (8 degrees for five) in a shuffled order, distance
  uniform in 2500-3500 mm from the volume centre (--distance-mm LO HI),
  looking at the centre (20 mm jitter), roll +-3 degrees. The flash is set
  for the distance (peak_1500 is the peak at the camera's distance, as for
  the calibration scenario: 150-250 DN face-on at the volume centre);
  --flash-ref-mm D makes it the peak at D mm instead (1500: the objects
  scenario's flash, at 2.5-3.5 m 2.8-5.4 times dimmer).
- The plate: 220 x 220 mm, its body box z in [-6, 0], targets on z = 0
  facing +z. Four tag36h11 tiles 2 x 2, ids 3, 17 (top row, x = -55 and
  +55 mm, y = +55), 42, 99 (y = -55), in the project's tile geometry
  (docs/TARGETS.md): tag coordinates +-1 at the black border's outer edge,
  a 40 mm tag (+-1 = +-20 mm), dot k (P<id>.<k+1>) at 1.6 x corner k,
  corners (-1, 1), (1, 1), (1, -1), (-1, -1), tag (x, y) at (cx, cy) +
  (x, -y) * 20 mm (y down as printed). The film is cut at the white border
  (+-1.25, +-25 mm): white cells and the white ring are film, black cells
  ink on the film at 8-12% of its brightness (one draw per render), the
  plate outside the film dark (the background, like every body here).
  Cells from OpenCV's aruco DICT_APRILTAG_36h11 marker turned by 180
  degrees (libapriltag's apriltag_to_image orientation; all 587 ids
  compared with libapriltag). Eight uncoded dots U1..U8 at (2, 3), (-4,
  98), (98, 6), (3, -100), (-100, -4), (1, 52), (100, -98), (-98, 100) mm.
  Every dot 6 mm. The film is rendered like a disc: each of 8 x 8
  sub-samples per pixel meets the film's plane through the lens, is looked
  up in the cells and tested against the other bodies, blurred by the PSF,
  scaled by film(angle), range and vignetting at the tag's centre; glints
  keep clear of it.
- Per frame: the plate's origin uniform in +-(250, 250, 150) mm, its normal
  uniform over the cone of half-angle 45 degrees (--max-tilt-deg) around
  the direction from its origin to the cameras' centroid, a uniform roll
  about it; the cube 270-330 mm beside it (the horizontal perpendicular to
  that direction, either side), +-50 mm in height, at a uniform random
  rotation; resampled until both are in view of every camera (--min-cameras)
  as in the other scenarios. --no-cube leaves the cube out.
- OUT_DIR/plate_tiles.json: per image and tile the tag's size in pixels (the
  mean side of its projected +-1 square), its tilt (the film's normal
  against the ray from the tile's centre to the camera), range, whether
  the film is in front and inside the image and how many of its 4 corners
  and centre a body hides, and the projected corners of its +-1 square (in
  corner order). truth.json's "render" adds "scenario",
  "max_tilt_deg", "distance_mm", "ink_fraction", "plate_tilt_deg" (per
  frame, from the centroid's direction), "cameras_centroid" and per camera
  "peak_ref_mm". Scored by score_plate.py (naming by tag size and tilt);
  plate_tags.py reads the tags with libapriltag alone.

Truth rows (image_point_columns): camera, frame, target, u, v, diameter_px
(f * diameter / depth), centroid_du, centroid_dv (noise-free intensity centroid
of the target's own image minus (u, v)), peak_dn (noise-free peak above the
background, before clipping to 8 bits), view_angle_deg (disc normal vs the ray
to the camera, 0 for spheres), range_mm, visible_fraction (share of the
target's image area not hidden and inside the image). A row is written for
every target in front of the camera, facing it (angle < 90 degrees), whose
centre is not hidden and projects at least 3 px inside the image border; no
photometric cut is made here (the scorer's --min-peak-dn does that).
"""
import argparse
import json
import math
import multiprocessing
import os
import sys
import time

import cv2
import numpy as np

import calib_lenses
import plate_scene
import probing_motion

W, H = 2448, 2048
SS = 8            # sub-samples per pixel and axis
NRIM = 96         # polygon vertices of a target's rim
BORDER = 3.0      # listed targets' centres at least this far inside the image

COLUMNS = ["camera", "frame", "target", "u", "v", "diameter_px", "centroid_du",
           "centroid_dv", "peak_dn", "view_angle_deg", "range_mm", "visible_fraction"]


def film(angle_deg):
    """Retro-reflective film's entrance-angle falloff (documented above)."""
    c = np.cos(np.radians(np.clip(angle_deg, 0.0, 90.0)))
    return np.power(np.maximum(c, 0.0), 1.5)


# ----------------------------------------------------------------- geometry

def random_rotation(rng):
    q = rng.standard_normal(4)
    q /= np.linalg.norm(q)
    return quat_to_matrix(q)


def tilted_rotation(rng, max_tilt_deg):
    """Rz(yaw) * a tilt of the z axis away from world up: yaw uniform in
    [0, 360) degrees, the tilted z axis uniform over the spherical cap of
    half-angle max_tilt_deg around world up (cos(tilt) uniform in
    [cos(max), 1], tilt direction uniform)."""
    yaw = rng.uniform(0, 2 * math.pi)
    phi = rng.uniform(0, 2 * math.pi)
    tilt = math.acos(rng.uniform(math.cos(math.radians(max_tilt_deg)), 1.0))
    axis = np.array([math.cos(phi), math.sin(phi), 0.0])
    R_tilt = cv2.Rodrigues(tilt * axis)[0]
    cz, sz = math.cos(yaw), math.sin(yaw)
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1.0]])
    return Rz @ R_tilt


def quat_to_matrix(q):
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def matrix_to_quat(R):
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = [0.0] * 4
        q[0] = (R[k, j] - R[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + k] = (R[k, i] + R[i, k]) / s
    q = np.array(q)
    if q[0] < 0:
        q = -q
    return q / np.linalg.norm(q)


def transform_json(R, t):
    return {"q": [float(v) for v in matrix_to_quat(R)], "t": [float(v) for v in t]}


def segments_hit_box(origin, points, bmin, bmax):
    """For segments origin -> points[i] (box frame), does any cross the box?"""
    d = points - origin
    d = np.where(np.abs(d) < 1e-12, 1e-12, d)
    t1 = (bmin - origin) / d
    t2 = (bmax - origin) / d
    tmin = np.max(np.minimum(t1, t2), axis=-1)
    tmax = np.min(np.maximum(t1, t2), axis=-1)
    return (tmin < tmax - 1e-9) & (tmax > 1e-6) & (tmin < 1.0 - 1e-6)


def perpendicular_basis(n):
    n = n / np.linalg.norm(n)
    a = np.array([1.0, 0, 0]) if abs(n[0]) < 0.9 else np.array([0, 1.0, 0])
    e1 = np.cross(n, a)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)


# ------------------------------------------------------------------ cameras

# Lenses of the mixed rig (--rig mixed), camera i gets MIXED_RIG[i % 5]:
# sensor size (px), focal length range (px), distance from the volume centre
# (mm), and the radial distortion as pixel displacements at the pinhole corner
# radius r_c: d1 = fx k1 r_c^3 (range, signed), |d2| = |fx k2 r_c^5| up to
# d2_rel * |d1|, |d3| = |fx k3 r_c^7| in d3 (px), signs of d2, d3 random.
MIXED_RIG = [
    {"size": (2448, 2048), "fx": (3100, 3400), "rad": (1550, 1800), "d1": (-70, -30)},
    {"size": (2048, 1536), "fx": (2050, 2300), "rad": (1300, 1500), "d1": (-120, -50)},
    {"size": (3072, 2048), "fx": (4300, 4700), "rad": (2050, 2300), "d1": (10, 40)},
    {"size": (1920, 1200), "fx": (1350, 1500), "rad": (1150, 1300), "d1": (-150, -60)},
    {"size": (2592, 1944), "fx": (3000, 3300), "rad": (1600, 1850), "d1": (-90, -40)},
]
MIXED_D2_REL = 0.3
MIXED_D3 = (3.0, 15.0)
MIXED_PP = (15.0, 60.0)      # |principal point offset| from the image centre, px, per axis
MIXED_EL = (18.0, 35.0)      # elevation range, degrees
MIXED_MIN_SLOPE = 0.25       # d r_d / d r >= this up to 1.5 x the undistorted corner radius


def ring_pose(rng, idx, n_cams, el_range, rad_range, roll_deg):
    """Camera on the ring looking at the volume centre: (R_cw, t_cw, C)."""
    az = 2 * math.pi * idx / n_cams + math.radians(rng.uniform(-10, 10))
    el = math.radians(rng.uniform(*el_range))
    rad = rng.uniform(*rad_range)
    C = rad * np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    look = rng.normal(0, 20, 3)
    z = look - C
    z /= np.linalg.norm(z)
    x = np.cross(z, [0, 0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    roll = math.radians(rng.uniform(-roll_deg, roll_deg))
    x, y = math.cos(roll) * x + math.sin(roll) * y, -math.sin(roll) * x + math.cos(roll) * y
    R_cw = np.vstack([x, y, z])
    t_cw = -R_cw @ C
    return R_cw, t_cw, C


def camera_dict(rng, idx, W, H, K, dist, pose, r_corner):
    R_cw, t_cw, C = pose
    return {
        "id": "node%d" % (idx + 1), "W": W, "H": H, "K": K, "dist": dist, "R": R_cw, "t": t_cw, "C": C,
        "rvec": cv2.Rodrigues(R_cw)[0].ravel(), "r_corner": r_corner,
        "psf": rng.uniform(0.5, 1.0), "peak_1500": rng.uniform(150, 250),
        "gain": rng.uniform(3, 6), "read_noise": rng.uniform(1, 2),
        "bg": rng.uniform(10, 20), "bg_grad": rng.uniform(-3, 3, 2),
        "seed": int(rng.integers(1 << 31)),
    }


def make_camera(rng, idx, n_cams, pose_fn=None):
    """A camera of the default ring (identical 2448 x 2048 cameras), or with
    the same lens draw placed by pose_fn(rng) when given (--scenario plate)."""
    while True:
        k1 = rng.uniform(-0.11, -0.06)
        k2 = rng.uniform(-0.02, 0.08)
        p1, p2 = rng.uniform(-4e-4, 4e-4, 2)
        fx = rng.uniform(3000, 3400)
        fy = fx * (1 + rng.uniform(-5e-4, 5e-4))
        cx = (W - 1) / 2 + rng.uniform(-15, 15)
        cy = (H - 1) / 2 + rng.uniform(-15, 15)
        dist = np.array([k1, k2, p1, p2, 0.0])
        K = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1.0]])
        corners = np.array([[-0.5, -0.5], [W - 0.5, -0.5], [-0.5, H - 0.5], [W - 0.5, H - 0.5]])
        xn = np.c_[(corners[:, 0] - cx) / fx, (corners[:, 1] - cy) / fy, np.ones(4)]
        proj, _ = cv2.projectPoints(xn, np.zeros(3), np.zeros(3), K, dist)
        disp = np.linalg.norm(proj.reshape(-1, 2) - corners, axis=1).max()
        if 20.0 <= disp <= 40.0:
            break
    if pose_fn is None:
        pose = ring_pose(rng, idx, n_cams, (18, 32), (1550, 1800), 3)
    else:
        pose = pose_fn(rng)
    r_corner = math.hypot(max(cx + 0.5, W - 0.5 - cx) / fx, max(cy + 0.5, H - 0.5 - cy) / fy)
    return camera_dict(rng, idx, W, H, K, dist, pose, r_corner)


def make_mixed_camera(rng, idx, n_cams):
    """A camera of the mixed rig: lens MIXED_RIG[idx % 5] (documented above)."""
    lens = MIXED_RIG[idx % len(MIXED_RIG)]
    Wc, Hc = lens["size"]
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-14)
    while True:
        fx = rng.uniform(*lens["fx"])
        fy = fx * (1 + rng.uniform(-1e-3, 1e-3))
        off = rng.uniform(*MIXED_PP, 2) * rng.choice([-1.0, 1.0], 2)
        cx = (Wc - 1) / 2 + off[0]
        cy = (Hc - 1) / 2 + off[1]
        r_c = math.hypot(max(cx + 0.5, Wc - 0.5 - cx) / fx, max(cy + 0.5, Hc - 0.5 - cy) / fy)
        d1 = rng.uniform(*lens["d1"])
        d2 = rng.uniform(-MIXED_D2_REL, MIXED_D2_REL) * abs(d1)
        d3 = rng.uniform(*MIXED_D3) * rng.choice([-1.0, 1.0])
        k1, k2, k3 = d1 / (fx * r_c ** 3), d2 / (fx * r_c ** 5), d3 / (fx * r_c ** 7)
        p1, p2 = rng.uniform(-1.5e-3, 1.5e-3, 2)
        dist = np.array([k1, k2, p1, p2, k3])
        K = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1.0]])
        # Undistorted radius of the image corners (the field the image covers).
        corners = np.array([[-0.5, -0.5], [Wc - 0.5, -0.5], [-0.5, Hc - 0.5], [Wc - 0.5, Hc - 0.5]])
        xn = cv2.undistortPointsIter(corners.reshape(-1, 1, 2), K, dist, None, None, crit).reshape(-1, 2)
        back, _ = cv2.projectPoints(np.c_[xn, np.ones(4)], np.zeros(3), np.zeros(3), K, dist)
        if np.abs(back.reshape(-1, 2) - corners).max() > 1e-6:
            continue
        r_corner = max(r_c, float(np.hypot(xn[:, 0], xn[:, 1]).max()))
        r = np.linspace(0.0, 1.5 * r_corner, 200)
        slope = 1 + 3 * k1 * r ** 2 + 5 * k2 * r ** 4 + 7 * k3 * r ** 6
        if slope.min() >= MIXED_MIN_SLOPE:
            break
    pose = ring_pose(rng, idx, n_cams, MIXED_EL, lens["rad"], 5)
    return camera_dict(rng, idx, Wc, Hc, K, dist, pose, r_corner)


def make_calibration_camera(rng, idx, n_cams, hard_rng=None):
    """A camera of the calibration rig: lens calib_lenses.CALIB_RIG[idx % 5],
    with the hard lens's extra terms drawn from hard_rng when given, at the
    least distance that sees the whole volume (documented above)."""
    lens = calib_lenses.CALIB_RIG[idx % len(calib_lenses.CALIB_RIG)]
    Wc, Hc = lens["size"]
    K, dist, r_corner = calib_lenses.draw_lens(rng, lens)
    if hard_rng is not None:
        target = calib_lenses.HARD_FIT_RMS_PX[idx % len(calib_lenses.HARD_FIT_RMS_PX)]
        r_c = math.hypot(max(K[0, 2] + 0.5, Wc - 0.5 - K[0, 2]) / K[0, 0],
                         max(K[1, 2] + 0.5, Hc - 0.5 - K[1, 2]) / K[1, 1])
        dist, rms, mx, rc = calib_lenses.make_hard(hard_rng, K, dist, Wc, Hc, r_c, target)
        r_corner = max(r_c, rc)
        fit = (rms, mx)
    else:
        fit = calib_lenses.fit_five(K, dist, Wc, Hc)
    R, t, C, D = calib_lenses.place(rng, idx, n_cams, K, dist, Wc, Hc, 1.2 * r_corner)
    c = camera_dict(rng, idx, Wc, Hc, K, dist, (R, t, C), r_corner)
    c["peak_ref_mm"] = D
    c["fit5_rms_px"], c["fit5_max_px"] = fit
    return c


def perturb_targets(objs, sigma_mm, rng):
    """Every target of every object moved by N(0, sigma_mm) per axis (rounded
    to 1e-6 mm); the objects' json then holds the moved (true) targets."""
    for o in objs.objs:
        xyz = np.round(o["xyz"] + rng.normal(0.0, sigma_mm, o["xyz"].shape), 6)
        o["xyz"] = xyz
        o["json"] = json.loads(json.dumps(o["json"]))
        for tj, p in zip(o["json"]["targets"], xyz):
            tj["xyz"] = [float(v) for v in p]


def camera_json(c):
    K = c["K"]
    return {"id": c["id"], "image_size": [c["W"], c["H"]], "model": "opencv",
            "fx": float(K[0, 0]), "fy": float(K[1, 1]), "cx": float(K[0, 2]), "cy": float(K[1, 2]),
            "distortion": [float(v) for v in c["dist"]],
            "T_camera_world": transform_json(c["R"], c["t"])}


def project(c, Pw):
    pts, _ = cv2.projectPoints(np.ascontiguousarray(Pw, dtype=np.float64).reshape(-1, 1, 3),
                               c["rvec"], c["t"], c["K"], c["dist"])
    return pts.reshape(-1, 2)


def vignetting(c, u, v):
    K = c["K"]
    r2 = ((u - K[0, 2]) / K[0, 0]) ** 2 + ((v - K[1, 2]) / K[1, 1]) ** 2
    return 1.0 / (1.0 + r2) ** 2      # cos^4 of the field angle


# ------------------------------------------------------------------- scenes

class Objects:
    def __init__(self, files):
        self.objs = []
        for f in files:
            o = json.load(open(f)) if isinstance(f, str) else f
            body = o.get("body")
            tg = o["targets"]
            self.objs.append({
                "json": o, "name": o["name"],
                "names": ["%s/%s" % (o["name"], t["name"]) for t in tg],
                "xyz": np.array([t["xyz"] for t in tg], float),
                "normal": np.array([t.get("normal", [0, 0, 1]) for t in tg], float),
                "sphere": np.array([t["shape"] == "sphere" for t in tg]),
                "diam": np.array([t["diameter"] for t in tg], float),
                "bmin": np.array(body["box_min"], float) if body else None,
                "bmax": np.array(body["box_max"], float) if body else None,
                "tags": plate_scene.tag_patches(o),
            })


def world_targets(objs, poses):
    """Per object: world positions, normals (unit), plus body boxes with poses."""
    out = []
    for o, (R, t) in zip(objs.objs, poses):
        n = o["normal"] / np.linalg.norm(o["normal"], axis=1, keepdims=True)
        out.append({"P": o["xyz"] @ R.T + t, "n": n @ R.T, "R": R, "t": t})
    return out


def hidden_mask(objs, wt, C, X, own):
    """Segments C -> X[i] (world) hidden by a body; bodies in `own` skipped."""
    hid = np.zeros(len(X), bool)
    for k, o in enumerate(objs.objs):
        if o["bmin"] is None:
            continue
        R, t = wt[k]["R"], wt[k]["t"]
        Cb = R.T @ (C - t)
        Xb = (X - t) @ R
        h = segments_hit_box(Cb, Xb, o["bmin"], o["bmax"])
        if own is not None:
            h &= own != k
        hid |= h
    return hid


def geometry(objs, wt, c):
    """Per target of every object: camera-frame data and visibility flags."""
    rows = []
    for k, o in enumerate(objs.objs):
        P, n = wt[k]["P"], wt[k]["n"]
        Pc = P @ c["R"].T + c["t"]
        z = Pc[:, 2]
        to_cam = c["C"] - P
        rng_mm = np.linalg.norm(to_cam, axis=1)
        cosang = np.sum(n * to_cam, axis=1) / rng_mm
        angle = np.where(o["sphere"], 0.0, np.degrees(np.arccos(np.clip(cosang, -1, 1))))
        own = np.where(o["sphere"], -1, k)
        hid = hidden_mask(objs, wt, c["C"], P, own)
        uv = project(c, P)
        with np.errstate(divide="ignore", invalid="ignore"):
            rn = np.hypot(Pc[:, 0] / z, Pc[:, 1] / z)
        for i in range(len(P)):
            rows.append({"obj": k, "i": i, "name": o["names"][i], "P": P[i], "n": n[i],
                         "z": z[i], "range": rng_mm[i], "angle": angle[i], "hidden": hid[i],
                         "uv": uv[i], "rn": rn[i], "sphere": bool(o["sphere"][i]),
                         "diam": o["diam"][i]})
    return rows


def listed(c, g):
    W, H = c["W"], c["H"]
    u, v = g["uv"]
    return (g["z"] > 0 and g["rn"] < 1.2 * c["r_corner"] and g["angle"] < 90.0
            and not g["hidden"]
            and BORDER - 0.5 <= u <= W - 0.5 - BORDER and BORDER - 0.5 <= v <= H - 0.5 - BORDER)


def sample_scene(rng, objs, cams, max_tries=2000, rotation=random_rotation, min_cams=None,
                 half=(300.0, 300.0, 200.0), draw_poses=None):
    """Object poses, origins uniform in +-half (mm), or drawn by
    draw_poses(rng) when given; each object in view of every camera
    (min_cams None) or of at least min_cams cameras: its body centre
    projects 30 px inside the image and it has a listed target there."""
    hi = np.array(half, float)
    lo = -hi
    need = len(cams) if min_cams is None else min(min_cams, len(cams))
    for _ in range(max_tries):
        if draw_poses is not None:
            poses = draw_poses(rng)
        else:
            t = [rng.uniform(lo, hi) for _ in objs.objs]
            if any(np.linalg.norm(t[a] - t[b]) < 260.0
                   for a in range(len(t)) for b in range(a + 1, len(t))):
                continue
            poses = [(rotation(rng), ti) for ti in t]
        wt = world_targets(objs, poses)
        seen = np.zeros(len(objs.objs), int)
        for ci, c in enumerate(cams):
            inside = np.ones(len(objs.objs), bool)
            for k, o in enumerate(objs.objs):
                R, tk = poses[k]
                centre = R @ (0.5 * (o["bmin"] + o["bmax"])) + tk if o["bmin"] is not None else tk
                uv = project(c, centre[None])[0]
                zc = (c["R"] @ centre + c["t"])[2]
                if not (zc > 0 and 30 <= uv[0] <= c["W"] - 30 and 30 <= uv[1] <= c["H"] - 30):
                    inside[k] = False
                    if need == len(cams):
                        break
            if need == len(cams) and not inside.all():
                break
            if inside.any():
                g = geometry(objs, wt, c)
                for k in range(len(objs.objs)):
                    if inside[k] and any(listed(c, r) for r in g if r["obj"] == k):
                        seen[k] += 1
                    elif need == len(cams):
                        break
            if need == len(cams) and seen.min() <= ci:
                break
            if (seen + (len(cams) - 1 - ci)).min() < need:
                break       # cannot reach `need` any more
        if seen.min() >= need:
            return poses
    raise RuntimeError("could not place the objects in view of %s camera(s)"
                       % ("every" if need == len(cams) else "%d" % need))


# ---------------------------------------------------------------- rendering

def rim_points(c, g):
    """3D rim (world) of a target as seen from camera c, NRIM points."""
    a = np.linspace(0, 2 * math.pi, NRIM, endpoint=False)
    r = 0.5 * g["diam"]
    if g["sphere"]:
        v = c["C"] - g["P"]
        d = np.linalg.norm(v)
        v /= d
        centre = g["P"] + (r * r / d) * v
        rr = r * math.sqrt(max(d * d - r * r, 0.0)) / d
        e1, e2 = perpendicular_basis(v)
    else:
        centre, rr = g["P"], r
        e1, e2 = perpendicular_basis(g["n"])
    return centre + rr * (np.outer(np.cos(a), e1) + np.outer(np.sin(a), e2))


def sample_points_on_target(c, g, us, vs):
    """World points where the rays through pixel positions (us, vs) meet the target."""
    pts = np.stack([us, vs], axis=-1).reshape(-1, 1, 2).astype(np.float64)
    xn = cv2.undistortPointsIter(pts, c["K"], c["dist"], None, None,
                                 (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 20, 1e-10))
    xn = xn.reshape(-1, 2)
    d = np.c_[xn, np.ones(len(xn))] @ c["R"]        # camera -> world directions
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    C = c["C"]
    if g["sphere"]:
        oc = C - g["P"]
        b = d @ oc
        disc = np.maximum(b * b - (oc @ oc - (0.5 * g["diam"]) ** 2), 0.0)
        tt = -b - np.sqrt(disc)
    else:
        tt = ((g["P"] - C) @ g["n"]) / (d @ g["n"])
    return C + tt[:, None] * d


def render_target(c, g, objs, wt):
    """Noise-free image of one target (before brightness): coverage blurred by
    the PSF, on a patch. Returns (x0, y0, patch, unoccluded_area) or None."""
    W, H = c["W"], c["H"]
    rim = rim_points(c, g)
    poly = project(c, rim)
    margin = 3.5 * c["psf"] + 2
    x0 = int(math.floor(poly[:, 0].min() - margin))
    x1 = int(math.ceil(poly[:, 0].max() + margin))
    y0 = int(math.floor(poly[:, 1].min() - margin))
    y1 = int(math.ceil(poly[:, 1].max() + margin))
    if x1 < 0 or y1 < 0 or x0 >= W or y0 >= H or (x1 - x0) > 400 or (y1 - y0) > 400:
        return None
    w, h = x1 - x0 + 1, y1 - y0 + 1
    sub = (np.arange(SS) + 0.5) / SS - 0.5
    us = (np.arange(x0, x1 + 1)[:, None] + sub[None, :]).ravel()
    vs = (np.arange(y0, y1 + 1)[:, None] + sub[None, :]).ravel()
    ref = poly.mean(axis=0)
    th_v = np.arctan2(poly[:, 1] - ref[1], poly[:, 0] - ref[0])
    rho_v = np.hypot(poly[:, 1] - ref[1], poly[:, 0] - ref[0])
    order = np.argsort(th_v)
    du = us[None, :] - ref[0]
    dv = vs[:, None] - ref[1]
    th = np.arctan2(dv, du)
    rho = np.hypot(dv, du)
    inside = rho <= np.interp(th, th_v[order], rho_v[order], period=2 * math.pi)
    full_area = inside.sum()
    if full_area == 0:
        return None
    # Partial occlusion: test the rim; if it disagrees, every sub-sample.
    own = -1 if g["sphere"] else g["obj"]
    rim_hid = hidden_mask(objs, wt, c["C"], rim, np.full(NRIM, own))
    if rim_hid.all() and g["hidden"]:
        return None
    if rim_hid.any() or g["hidden"]:
        iy, ix = np.nonzero(inside)
        X = sample_points_on_target(c, g, us[ix], vs[iy])
        hid = hidden_mask(objs, wt, c["C"], X, np.full(len(X), own))
        inside[iy[hid], ix[hid]] = False
    cov = inside.reshape(h, SS, w, SS).mean(axis=(1, 3)).astype(np.float32)
    patch = cv2.GaussianBlur(cov, (0, 0), c["psf"], borderType=cv2.BORDER_CONSTANT)
    return x0, y0, patch, full_area / float(SS * SS)


def render_tag(c, k, tag, objs, wt, ink):
    """Noise-free image of one AprilTag's film (plate_scene.tag_patches) of
    object k, before brightness: white film 1, black cells `ink`, off the
    film 0, 8 x 8 sub-samples per pixel, each sub-sample's ray meeting the
    film's plane and tested against the other bodies, blurred by the PSF.
    Returns (x0, y0, patch, u, v, angle, range, radius_px) or None; (u, v)
    is the film centre's projection, radius_px the farthest film corner's
    distance from it."""
    W, H = c["W"], c["H"]
    R, t = wt[k]["R"], wt[k]["t"]
    centre = R @ tag["centre"] + t
    xa, ya, n = R @ tag["x_axis"], R @ tag["y_axis"], R @ tag["normal"]
    ray = c["C"] - centre
    rng_mm = float(np.linalg.norm(ray))
    angle = math.degrees(math.acos(float(np.clip(n @ ray / rng_mm, -1, 1))))
    if angle >= 90.0:
        return None
    b = plate_scene.FILM_HALF
    film = np.array([centre + b * (x * xa + y * ya) for x, y in plate_scene.CORNERS])
    zc = (film @ c["R"].T + c["t"])[:, 2]
    pc = c["R"] @ centre + c["t"]
    if (zc <= 1.0).any() or math.hypot(pc[0] / pc[2], pc[1] / pc[2]) >= 1.2 * c["r_corner"]:
        return None
    poly = project(c, film)
    u, v = project(c, centre[None])[0]
    margin = 3.5 * c["psf"] + 2
    x0 = int(math.floor(poly[:, 0].min() - margin))
    x1 = int(math.ceil(poly[:, 0].max() + margin))
    y0 = int(math.floor(poly[:, 1].min() - margin))
    y1 = int(math.ceil(poly[:, 1].max() + margin))
    if x1 < 0 or y1 < 0 or x0 >= W or y0 >= H or (x1 - x0) > 600 or (y1 - y0) > 600:
        return None
    w, h = x1 - x0 + 1, y1 - y0 + 1
    sub = (np.arange(SS) + 0.5) / SS - 0.5
    us = (np.arange(x0, x1 + 1)[:, None] + sub[None, :]).ravel()
    vs = (np.arange(y0, y1 + 1)[:, None] + sub[None, :]).ravel()
    uu, vv = np.meshgrid(us, vs)
    pts = np.stack([uu.ravel(), vv.ravel()], axis=-1).reshape(-1, 1, 2)
    xn = cv2.undistortPointsIter(pts, c["K"], c["dist"], None, None,
                                 (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 20, 1e-10))
    d = np.c_[xn.reshape(-1, 2), np.ones(len(pts))] @ c["R"]     # camera -> world directions
    X = c["C"] + (((centre - c["C"]) @ n) / (d @ n))[:, None] * d
    p = X - centre
    val = plate_scene.cell_values(tag, (p @ xa) / (xa @ xa), (p @ ya) / (ya @ ya), ink)
    on = np.nonzero(val > 0)[0]
    if len(on) == 0:
        return None
    hid = hidden_mask(objs, wt, c["C"], X[on], np.full(len(on), k))
    val[on[hid]] = 0.0
    cov = val.reshape(h, SS, w, SS).mean(axis=(1, 3)).astype(np.float32)
    patch = cv2.GaussianBlur(cov, (0, 0), c["psf"], borderType=cv2.BORDER_CONSTANT)
    radius = float(np.hypot(poly[:, 0] - u, poly[:, 1] - v).max())
    return x0, y0, patch, float(u), float(v), angle, rng_mm, radius


def add_patch(img, x0, y0, patch):
    H, W = img.shape[:2]
    h, w = patch.shape
    ax0, ay0 = max(x0, 0), max(y0, 0)
    ax1, ay1 = min(x0 + w, W), min(y0 + h, H)
    if ax1 <= ax0 or ay1 <= ay0:
        return 0.0
    part = patch[ay0 - y0:ay1 - y0, ax0 - x0:ax1 - x0]
    img[ay0:ay1, ax0:ax1] += part
    return float(part.sum())


def gaussian_blob(img, u, v, sigma, amp):
    r = int(math.ceil(4 * sigma))
    x0, y0 = int(round(u)) - r, int(round(v)) - r
    xs = np.arange(x0, x0 + 2 * r + 1) - u
    ys = np.arange(y0, y0 + 2 * r + 1) - v
    p = amp * np.exp(-0.5 * (ys[:, None] ** 2 + xs[None, :] ** 2) / sigma ** 2)
    add_patch(img, x0, y0, p.astype(np.float32))


def render_view(frame, ci):
    """Render one image; returns (path, truth rows, stats)."""
    objs, cams, scenes, out = G["objs"], G["cams"], G["scenes"], G["out"]
    c = cams[ci]
    W, H = c["W"], c["H"]
    rng = np.random.default_rng([c["seed"], frame])
    wt = world_targets(objs, scenes[frame])
    geo = geometry(objs, wt, c)
    K = c["K"]
    uu = np.arange(W, dtype=np.float32)[None, :]
    vv = np.arange(H, dtype=np.float32)[:, None]
    vig = vignetting(c, uu, vv).astype(np.float32)
    img = ((c["bg"] + c["bg_grad"][0] * (uu / W - 0.5) + c["bg_grad"][1] * (vv / H - 0.5))
           * vig).astype(np.float32)
    signal = np.zeros((H, W), np.float32)
    rows = []
    centres = []
    n_partial = 0
    for g in geo:
        if not (g["z"] > 1.0 and g["rn"] < 1.2 * c["r_corner"] and g["angle"] < 90.0):
            continue
        r = render_target(c, g, objs, wt)
        if r is None:
            continue
        x0, y0, patch, full_area = r
        u, v = g["uv"]
        amp = (c["peak_1500"] * (c.get("peak_ref_mm", 1500.0) / g["range"]) ** 2
               * float(film(g["angle"]))
               * float(vignetting(c, u, v)))
        patch = patch * np.float32(amp)
        in_image = add_patch(signal, x0, y0, patch)
        total = float(patch.sum())
        centres.append((u, v, float(K[0, 0]) * g["diam"] / g["z"]))
        if total <= 0:
            continue
        vis_frac = in_image / (amp * full_area)
        if vis_frac < 0.999:
            n_partial += 1
        if not listed(c, g):
            continue
        ys, xs = np.mgrid[y0:y0 + patch.shape[0], x0:x0 + patch.shape[1]]
        cu = float((patch * xs).sum() / total)
        cv = float((patch * ys).sum() / total)
        f = 0.5 * (K[0, 0] + K[1, 1])
        rows.append([c["id"], frame, g["name"], round(float(u), 6), round(float(v), 6),
                     round(f * g["diam"] / g["z"], 3), round(cu - u, 6), round(cv - v, 6),
                     round(float(patch.max()), 2), round(float(g["angle"]), 3),
                     round(float(g["range"]), 2), round(min(1.0, vis_frac), 4)])
    # AprilTag films (objects with apriltag36h11 tiles only), as bright as
    # the discs' film at their angle and range; glints keep clear of them.
    for k, o in enumerate(objs.objs):
        for tag in o["tags"]:
            r = render_tag(c, k, tag, objs, wt, G["ink"])
            if r is None:
                continue
            x0, y0, patch, u, v, angle, rng_mm, radius = r
            amp = (c["peak_1500"] * (c.get("peak_ref_mm", 1500.0) / rng_mm) ** 2
                   * float(film(angle)) * float(vignetting(c, u, v)))
            add_patch(signal, x0, y0, patch * np.float32(amp))
            centres.append((u, v, radius))
    # Distractors.
    sig = c["psf"]
    obj_boxes = []
    for k in range(len(objs.objs)):
        pts = [g["uv"] for g in geo if g["obj"] == k and g["z"] > 0]
        if pts:
            pts = np.array(pts)
            obj_boxes.append((pts.min(axis=0) - 40, pts.max(axis=0) + 40))

    def clear_of_targets(u, v, extra):
        return all(math.hypot(u - a, v - b) > d + 10 + extra for a, b, d in centres)

    n_glints = int(rng.integers(2, 5))
    for gi in range(n_glints):
        fwhm = rng.uniform(3, 12)
        s = math.hypot(fwhm / 2.355, sig)
        for _ in range(50):
            if gi == 0 and obj_boxes:
                lo, hi = obj_boxes[int(rng.integers(len(obj_boxes)))]
                u, v = rng.uniform(lo, hi)
            else:
                u, v = rng.uniform(10, W - 10), rng.uniform(10, H - 10)
            if 5 <= u <= W - 6 and 5 <= v <= H - 6 and clear_of_targets(u, v, 2 * s):
                gaussian_blob(signal, u, v, s, rng.uniform(60, 300) * float(vignetting(c, u, v)))
                break
    for _ in range(int(rng.integers(1, 3))):
        for _ in range(50):
            u, v = rng.uniform(0, W), rng.uniform(0, H)
            ang = rng.uniform(0, math.pi)
            length = rng.uniform(80, 600)
            u2, v2 = u + length * math.cos(ang), v + length * math.sin(ang)
            # keep streaks off the targets
            tt = np.linspace(0, 1, 64)
            if all(clear_of_targets(u + t * (u2 - u), v + t * (v2 - v), 4) for t in tt):
                break
        x0, y0 = int(min(u, u2)) - 10, int(min(v, v2)) - 10
        pw, ph = int(abs(u2 - u)) + 21, int(abs(v2 - v)) + 21
        p = np.zeros((ph, pw), np.float32)
        sh = 4
        cv2.line(p, (int(round((u - x0) * 16)), int(round((v - y0) * 16))),
                 (int(round((u2 - x0) * 16)), int(round((v2 - y0) * 16))),
                 float(rng.uniform(40, 200)), int(rng.integers(1, 3)), cv2.LINE_AA, sh)
        p = cv2.GaussianBlur(p, (0, 0), sig, borderType=cv2.BORDER_CONSTANT)
        add_patch(signal, x0, y0, p)
    img += signal
    var = np.float32(c["read_noise"] ** 2) + img / np.float32(c["gain"])
    img += np.sqrt(var) * rng.standard_normal((H, W), dtype=np.float32)
    for _ in range(int(rng.integers(3, 7))):
        img[int(rng.integers(H)), int(rng.integers(W))] += rng.uniform(80, 255)
    img8 = np.clip(np.rint(img), 0, 255).astype(np.uint8)
    path = os.path.join(out, c["id"], "%06d.png" % frame)
    cv2.imwrite(path, img8, [cv2.IMWRITE_PNG_COMPRESSION, 1])
    return rows, n_partial


G = {}
TARGET_ERROR_SEED = 20       # --target-error-mm: rng [seed, this]
HARD_LENS_SEED = 12          # --hard-lenses: the extra terms' rng [seed, this]
CALIB_MAX_TILT_DEG = 50.0    # --scenario calibration defaults
CALIB_MIN_CAMERAS = 2
PROBE_MIN_TARGETS = 6        # --scenario probing: an object seen well by a camera:
PROBE_MAX_ANGLE_DEG = 75.0   # this many listed targets within this angle of face-on


def print_calibration_summary(cams, rows):
    """Per camera: lens, distance, the 5-coefficient fit of the true lens and
    the listed discs' image diameters."""
    for c in cams:
        d = [r[5] for r in rows if r[0] == c["id"] and r[9] > 0]
        q = np.percentile(d, [0, 50, 100]) if d else [float("nan")] * 3
        print("  %s %dx%d fx %.1f cx %+.1f cy %+.1f at %.0f mm, %d coefficients (k1 %+.4f), "
              "5-coefficient fit of the true lens %.4f px RMS (max %.4f); discs %.1f / %.1f / "
              "%.1f px (min / median / max)"
              % (c["id"], c["W"], c["H"], c["K"][0, 0], c["K"][0, 2] - (c["W"] - 1) / 2,
                 c["K"][1, 2] - (c["H"] - 1) / 2, c["peak_ref_mm"], len(c["dist"]), c["dist"][0],
                 c["fit5_rms_px"], c["fit5_max_px"], q[0], q[1], q[2]))


def seen_well_counter(objs, cams, min_cameras):
    """seen_ok(poses) for probing_motion: every object has PROBE_MIN_TARGETS
    listed targets within PROBE_MAX_ANGLE_DEG of face-on in at least
    min_cameras cameras (the bodies hiding what they hide)."""
    def seen_ok(poses):
        wt = world_targets(objs, poses)
        seen = np.zeros(len(objs.objs), int)
        for c in cams:
            n = np.zeros(len(objs.objs), int)
            for g in geometry(objs, wt, c):
                if g["angle"] < PROBE_MAX_ANGLE_DEG and listed(c, g):
                    n[g["obj"]] += 1
            seen += n >= PROBE_MIN_TARGETS
        return bool((seen >= min_cameras).all())
    return seen_ok


def probing_scenes(rng, objs, cams, a):
    """Frames of --scenario probing (probing_motion.py): (scenes, dataset
    frames, truth "tcp", truth "render" additions). The artefact's json in
    objs then carries the true tip as features.tcp."""
    _, tool = probing_motion.find_roles(objs)
    o = objs.objs[tool]
    nominal = np.array(o["json"]["features"]["tcp"]["xyz"], float)
    offset = probing_motion.unit(rng.standard_normal(3)) * rng.uniform(*probing_motion.TCP_OFFSET_MM)
    tcp_true = np.round(nominal + offset, 6)
    min_cams = len(cams) - 1 if a.min_cameras is None else a.min_cameras
    m = probing_motion.make_probing(rng, objs, a.positions, a.repeats, a.frames_per_direction,
                                    tcp_true, seen_well_counter(objs, cams, max(1, min_cams)))
    o["json"] = json.loads(json.dumps(o["json"]))
    o["json"]["features"]["tcp"]["xyz"] = [float(v) for v in tcp_true]
    frames = [{"frame": f["frame"], "time": f["time"], "tags": f["tags"]} for f in m.frames]
    render = {"scenario": "probing", "hard_lenses": a.hard_lenses, "min_cameras": min_cams,
              "tcp_nominal": [float(v) for v in nominal],
              "tcp_offset_mm": round(float(np.linalg.norm(tcp_true - nominal)), 6),
              "positions": [{"position": q["position"],
                             "T_world_reference": transform_json(*q["T_world_reference"]),
                             "left_out_direction": q["left_out_direction"],
                             "tilt_deg": q["tilt_deg"], "redraws": q["redraws"]}
                            for q in m.positions]}
    tcp = {"tool": o["name"], "xyz": [float(v) for v in tcp_true]}
    return [f["poses"] for f in m.frames], frames, tcp, render


def plate_render(a, objs, cams, scenes, centroid, distance):
    """truth.json's "render" additions of --scenario plate; writes the
    plate's object file (OUT_DIR/plate.json) and the tiles' views
    (OUT_DIR/plate_tiles.json)."""
    PLATE = G["plate"]            # the plate's index in the objects (after the cube)
    o = objs.objs[PLATE]
    nominal = plate_scene.plate_object()
    json.dump(nominal, open(os.path.join(a.out, "plate.json"), "w"), indent=1)
    tilts = []
    for poses in scenes:
        R, t = poses[PLATE]
        d = centroid - t
        tilts.append(round(math.degrees(math.acos(float(np.clip(
            R[:, 2] @ d / np.linalg.norm(d), -1, 1)))), 3))
    rows = []
    for f, poses in enumerate(scenes):
        wt = world_targets(objs, poses)
        R, t = poses[PLATE]
        hidden = (lambda wt_: lambda c, X: hidden_mask(objs, wt_, c["C"], X,
                                                       np.full(len(X), PLATE)))(wt)
        for r in plate_scene.tile_views(o["tags"], R, t, cams, project, hidden,
                                        lambda c: (c["W"], c["H"])):
            r["frame"] = f
            rows.append(r)
    cols = ["camera", "frame", "code", "targets", "size_px", "tilt_deg", "range_mm",
            "facing", "in_image", "hidden_points", "corners_uv"]
    json.dump({"format": "render_views.plate_tiles/1",
               "object": o["name"], "tag_border_mm": plate_scene.TAG_BORDER_MM,
               "about": "per image and tile: size_px = mean side of the projected tag "
                        "(+-1 square, the black border's outer edge), tilt_deg = film "
                        "normal vs the ray from the tile centre to the camera, in_image = "
                        "the film's corners in front and inside the image, hidden_points = "
                        "of the film's 4 corners and centre, how many a body hides, "
                        "corners_uv = the +-1 square's corners k (tag coordinates (-1, 1), "
                        "(1, 1), (1, -1), (-1, -1)) projected",
               "columns": cols, "rows": [[r[k] for k in cols] for r in rows]},
              open(os.path.join(a.out, "plate_tiles.json"), "w"))
    return {"scenario": "plate", "max_tilt_deg": max_tilt_of(a), "distance_mm": list(distance),
            "ink_fraction": G["ink"], "plate_tilt_deg": tilts,
            "cameras_centroid": [float(v) for v in centroid]}


def max_tilt_of(a):
    return plate_scene.MAX_TILT_DEG if a.max_tilt_deg is None else a.max_tilt_deg


def print_plate_summary(out, objs, cams, scenes):
    """The tags' sizes and tilts over the images where a tile is in view."""
    pt = json.load(open(os.path.join(out, "plate_tiles.json")))
    cols = pt["columns"]
    rows = [dict(zip(cols, r)) for r in pt["rows"]]
    seen = [r for r in rows if r["facing"] and r["in_image"] and r["hidden_points"] == 0]
    if not seen:
        print("  plate: no tile in view")
        return
    size = np.percentile([r["size_px"] for r in seen], [0, 50, 100])
    tilt = np.percentile([r["tilt_deg"] for r in seen], [0, 50, 100])
    print("  plate: %d of %d tile views in view and unhidden; tag %.1f / %.1f / %.1f px, "
          "tilt %.1f / %.1f / %.1f deg (min / median / max); cameras at %s mm"
          % (len(seen), len(rows), size[0], size[1], size[2], tilt[0], tilt[1], tilt[2],
             ", ".join("%.0f" % np.linalg.norm(c["C"]) for c in cams)))


def _job(args):
    return args, render_view(*args)


def main(argv):
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out")
    ap.add_argument("--scenes", type=int, default=None,
                    help="number of frames (default 20; not for --scenario probing)")
    ap.add_argument("--cameras", type=int, default=None,
                    help="number of cameras (default 4; 5 for --scenario calibration, probing "
                         "and plate)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--objects", default=os.path.normpath(os.path.join(here, "..", "..", "calib")),
                    help="folder with cube.json and artefact.json")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--rig", choices=("ring", "mixed"), default=None,
                    help="ring: identical 2448 x 2048 cameras (default); "
                         "mixed: five sensor sizes and lenses, see the module docstring")
    ap.add_argument("--max-tilt-deg", type=float, default=None,
                    help="objects at Rz(yaw) * a tilt of at most this many degrees "
                         "(default: uniform random rotations); --scenario plate: the plate's "
                         "normal within this of the direction to the cameras' centroid "
                         "(default 45)")
    ap.add_argument("--min-cameras", type=int, default=None,
                    help="each object in view of at least this many cameras "
                         "(default: every camera; 2 for --scenario calibration; all but one, "
                         "seen well, for --scenario probing)")
    ap.add_argument("--scenario", choices=("objects", "calibration", "probing", "plate"),
                    default="objects",
                    help="objects: the cube and the artefact (default); calibration: the "
                         "cube alone through the calibration volume; probing: the TCP "
                         "protocol seen by the calibration rig; plate: a plate of four "
                         "AprilTag tiles beside the cube, cameras at 2.5-3.5 m; see the "
                         "module docstring")
    ap.add_argument("--flash-ref-mm", type=float, default=None,
                    help="plate: each camera's peak_1500 is the face-on peak at this range "
                         "(default: at the camera's own distance; 1500 gives the objects "
                         "scenario's flash, 3-5x dimmer at 2.5-3.5 m)")
    ap.add_argument("--no-cube", action="store_true",
                    help="plate: the plate alone, without the cube")
    ap.add_argument("--distance-mm", type=float, nargs=2, default=None, metavar=("LO", "HI"),
                    help="plate: the cameras' distance from the volume centre, uniform in "
                         "[LO, HI] mm (default 2500 3500)")
    ap.add_argument("--hard-lenses", action="store_true",
                    help="calibration, probing: lenses with rational and thin-prism terms "
                         "(12 coefficients)")
    ap.add_argument("--target-error-mm", type=float, default=None,
                    help="render every target moved from its object file by N(0, this) "
                         "per axis; the true objects go to object_truth_NAME.json")
    ap.add_argument("--positions", type=int, default=None,
                    help="probing: tripod positions of the cube (default 2)")
    ap.add_argument("--repeats", type=int, default=None,
                    help="probing: repeats of the directions per position (default 2)")
    ap.add_argument("--frames-per-direction", type=int, default=None,
                    help="probing: frames per direction and repeat (default 2)")
    a = ap.parse_args(argv[1:])
    calibration = a.scenario == "calibration"
    probing = a.scenario == "probing"
    plate = a.scenario == "plate"
    calib_rig = calibration or probing
    if calib_rig and a.rig is not None:
        ap.error("--rig does not apply to --scenario %s (the calibration rig)" % a.scenario)
    if plate and a.rig is not None:
        ap.error("--rig does not apply to --scenario plate (its own rig)")
    if a.distance_mm is not None and not plate:
        ap.error("--distance-mm needs --scenario plate")
    if a.no_cube and not plate:
        ap.error("--no-cube needs --scenario plate")
    if a.flash_ref_mm is not None and not (plate and a.flash_ref_mm > 0):
        ap.error("--flash-ref-mm needs --scenario plate and a positive range")
    if a.distance_mm is not None and not 0 < a.distance_mm[0] <= a.distance_mm[1]:
        ap.error("--distance-mm needs 0 < LO <= HI")
    if a.hard_lenses and not calib_rig:
        ap.error("--hard-lenses needs --scenario calibration or probing")
    if a.target_error_mm is not None and not a.target_error_mm >= 0.0:
        ap.error("--target-error-mm must be zero or positive")
    probing_opts = ("positions", "repeats", "frames_per_direction")
    if probing:
        if a.scenes is not None:
            ap.error("--scenes does not apply to --scenario probing (--positions, --repeats, "
                     "--frames-per-direction)")
        if a.max_tilt_deg is not None:
            ap.error("--max-tilt-deg does not apply to --scenario probing")
        for k, default in zip(probing_opts, (2, 2, 2)):
            if getattr(a, k) is None:
                setattr(a, k, default)
            elif getattr(a, k) < 1:
                ap.error("--%s must be positive" % k.replace("_", "-"))
    else:
        for k in probing_opts:
            if getattr(a, k) is not None:
                ap.error("--%s needs --scenario probing" % k.replace("_", "-"))
        if a.scenes is None:
            a.scenes = 20
    if a.cameras is None:
        a.cameras = 5 if calib_rig or plate else 4
    if a.rig is None:
        a.rig = "ring"
    if a.cameras < 1 or (not probing and a.scenes < 1):
        ap.error("--scenes and --cameras must be positive")
    if a.max_tilt_deg is not None and not 0.0 <= a.max_tilt_deg <= 180.0:
        ap.error("--max-tilt-deg must be in [0, 180]")
    if plate and a.max_tilt_deg is not None and not a.max_tilt_deg < 90.0:
        ap.error("--max-tilt-deg must be below 90 for --scenario plate")
    if a.min_cameras is not None and not 1 <= a.min_cameras <= a.cameras:
        ap.error("--min-cameras must be in [1, --cameras]")
    t0 = time.time()
    files = [] if a.no_cube else [os.path.join(a.objects, "cube.json")]
    if plate:
        files.append(plate_scene.plate_object())
    elif not calibration:
        files.append(os.path.join(a.objects, "artefact.json"))
    objs = Objects(files)
    if a.target_error_mm is not None:
        perturb_targets(objs, a.target_error_mm, np.random.default_rng([a.seed, TARGET_ERROR_SEED]))
    rng = np.random.default_rng(a.seed)
    scene_opts = {}
    max_tilt, min_cams = a.max_tilt_deg, a.min_cameras
    G["ink"] = None
    if plate:
        # Cameras on one side of the volume, elevations one per slice in a
        # shuffled order, the flash set for each camera's distance.
        distance = tuple(a.distance_mm) if a.distance_mm else plate_scene.DISTANCE_MM
        slots = rng.permutation(a.cameras)

        def plate_pose(i):
            return lambda r: plate_scene.camera_pose(r, i, a.cameras, int(slots[i]), distance)
        cams = [make_camera(rng, i, a.cameras, plate_pose(i)) for i in range(a.cameras)]
        for c in cams:
            c["peak_ref_mm"] = (float(np.linalg.norm(c["C"])) if a.flash_ref_mm is None
                                else a.flash_ref_mm)
        G["ink"] = float(rng.uniform(*plate_scene.INK_FRACTION))
        max_tilt = plate_scene.MAX_TILT_DEG if max_tilt is None else max_tilt
        centroid = np.mean([c["C"] for c in cams], axis=0)
        G["plate"] = len(objs.objs) - 1
        scene_opts["draw_poses"] = plate_scene.pose_drawer(
            centroid, max_tilt, random_rotation, plate_index=G["plate"],
            cube_index=None if a.no_cube else 0)
    elif calib_rig:
        # The probing scenario draws its cameras exactly as the calibration
        # scenario does (the same streams, in the same order): the same rig.
        hard_rng = np.random.default_rng([a.seed, HARD_LENS_SEED]) if a.hard_lenses else None
        cams = [make_calibration_camera(rng, i, a.cameras, hard_rng) for i in range(a.cameras)]
    else:
        maker = make_mixed_camera if a.rig == "mixed" else make_camera
        cams = [maker(rng, i, a.cameras) for i in range(a.cameras)]
    if calibration:
        max_tilt = CALIB_MAX_TILT_DEG if max_tilt is None else max_tilt
        min_cams = min(CALIB_MIN_CAMERAS, a.cameras) if min_cams is None else min_cams
        scene_opts["half"] = calib_lenses.CALIB_HALF
    if max_tilt is not None and not plate:
        scene_opts["rotation"] = lambda r: tilted_rotation(r, max_tilt)
    if min_cams is not None:
        scene_opts["min_cams"] = min_cams
    if probing:
        scenes, frames, tcp, probing_render = probing_scenes(rng, objs, cams, a)
        a.scenes = len(scenes)
    else:
        scenes = [sample_scene(rng, objs, cams, **scene_opts) for _ in range(a.scenes)]
        frames = [{"frame": f, "time": round(0.5 * f, 3), "tags": {"scene": f}}
                  for f in range(a.scenes)]
    os.makedirs(a.out, exist_ok=True)
    for c in cams:
        os.makedirs(os.path.join(a.out, c["id"]), exist_ok=True)
    G.update(objs=objs, cams=cams, scenes=scenes, out=a.out)

    jobs = [(f, ci) for f in range(a.scenes) for ci in range(len(cams))]
    results = {}
    if a.jobs > 1:
        ctx = multiprocessing.get_context("fork")
        with ctx.Pool(a.jobs) as pool:
            for key, res in pool.imap_unordered(_job, jobs, chunksize=2):
                results[key] = res
    else:
        for key in jobs:
            results[key] = render_view(*key)
    rows, partial = [], 0
    for key in jobs:
        rows.extend(results[key][0])
        partial += results[key][1]

    network = {"format": "retrotrack.network/1",
               "world": "centre of the working volume, z up (render_views.py)",
               "cameras": [camera_json(c) for c in cams]}
    # A calibration is given no network, nor is a probing run (it is given
    # the network calibrated from the calibration run): the true one is
    # network_truth.json.
    network_file = "network_truth.json" if calib_rig else "network.json"
    json.dump(network, open(os.path.join(a.out, network_file), "w"), indent=1)
    dataset = {"format": "retrotrack.dataset/1", "cameras": [c["id"] for c in cams],
               "images": "{camera}/{frame:06d}.png", "frames": frames}
    json.dump(dataset, open(os.path.join(a.out, "dataset.json"), "w"), indent=1)
    art = next((o["json"] for o in objs.objs if "tcp" in o["json"].get("features", {})), None)
    truth = {
        "format": "retrotrack.truth/1",
        "generator": "tests/acceptance/render_views.py (independent of retrotrack simulate)",
        "network": network,
        "objects": {o["name"]: o["json"] for o in objs.objs},
        "poses": [{"frame": f, "T_world_object": {o["name"]: transform_json(*scenes[f][k])
                                                  for k, o in enumerate(objs.objs)}}
                  for f in range(a.scenes)],
        "render": {
            "film": "cos(view_angle)^1.5 for discs, 1 for spheres",
            "supersampling": SS, "rim_vertices": NRIM, "border_px": BORDER,
            "cameras": {c["id"]: {k: float(c[k]) for k in
                                  ("psf", "peak_1500", "gain", "read_noise", "bg")}
                        for c in cams},
            "seed": a.seed},
        "image_point_columns": COLUMNS,
        "image_points": rows,
    }
    # Keys only for the opt-in models, so the default truth stays as it was.
    if a.rig != "ring":
        truth["render"]["rig"] = a.rig
    if max_tilt is not None:
        truth["render"]["max_tilt_deg"] = max_tilt
    if min_cams is not None:
        truth["render"]["min_cameras"] = min_cams
    if calibration:
        truth["render"]["scenario"] = "calibration"
        truth["render"]["hard_lenses"] = a.hard_lenses
    if probing:
        truth["render"].update(probing_render)
    if plate:
        truth["render"].update(plate_render(a, objs, cams, scenes, centroid, distance))
        for c in cams:
            truth["render"]["cameras"][c["id"]]["peak_ref_mm"] = float(c["peak_ref_mm"])
    if calib_rig:
        for c in cams:
            truth["render"]["cameras"][c["id"]].update(
                {k: float(c[k]) for k in ("peak_ref_mm", "fit5_rms_px", "fit5_max_px")})
    if a.target_error_mm is not None:
        truth["render"]["target_error_mm"] = a.target_error_mm
        for o in objs.objs:
            json.dump(o["json"], open(os.path.join(a.out, "object_truth_%s.json" % o["name"]), "w"),
                      indent=1)
    if probing:
        truth["tcp"] = tcp
    elif art is not None:
        truth["tcp"] = {"tool": art["name"], "xyz": art["features"]["tcp"]["xyz"]}
    json.dump(truth, open(os.path.join(a.out, "truth.json"), "w"))
    if calib_rig:
        print_calibration_summary(cams, rows)
    if plate:
        print_plate_summary(a.out, objs, cams, scenes)
    print("render_views.py: wrote %s: %d frames x %d cameras, %d listed target images "
          "(%d rendered partly hidden or cut), %.1f s"
          % (a.out, a.scenes, len(cams), len(rows), partial, time.time() - t0))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
