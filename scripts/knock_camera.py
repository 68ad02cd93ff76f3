#!/usr/bin/python3
"""Knocks one camera of a network file (spec section 3): its centre moved by
DT_MM and its orientation turned by DR_DEG about its centre, in random
directions drawn from --seed. For simulating a recalibration:

  retrotrack simulate A --scenario calibration --seed 1
  scripts/knock_camera.py A/network_truth.json node3 1.5 0.02 knocked.json
  retrotrack simulate B --scenario calibration --seed 2 --network knocked.json
"""
import argparse
import json
import sys

import numpy as np


def quat_to_matrix(q):
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def matrix_to_quat(R):
    # Shepperd's method, scalar first, scalar part non-negative.
    t = np.trace(R)
    if t > 0:
        s = 2 * np.sqrt(1 + t)
        q = [s / 4, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s,
             (R[1, 0] - R[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2 * np.sqrt(1 + R[i, i] - R[j, j] - R[k, k])
        q = [0.0] * 4
        q[0] = (R[k, j] - R[j, k]) / s
        q[1 + i] = s / 4
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + k] = (R[k, i] + R[i, k]) / s
    q = np.array(q)
    return (q if q[0] >= 0 else -q) / np.linalg.norm(q)


def rotation(axis, angle):
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]],
                  [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("network")
    parser.add_argument("camera")
    parser.add_argument("dt_mm", type=float)
    parser.add_argument("dr_deg", type=float)
    parser.add_argument("out")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    with open(args.network) as f:
        network = json.load(f)
    cameras = [c for c in network["cameras"] if c["id"] == args.camera]
    if not cameras:
        sys.exit(f"knock_camera.py: {args.network}: no camera '{args.camera}'")
    camera = cameras[0]
    rng = np.random.default_rng(args.seed)
    direction = rng.normal(size=3)
    direction /= np.linalg.norm(direction)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    T = camera["T_camera_world"]
    R_cw = quat_to_matrix(T["q"])
    centre = -R_cw.T @ np.array(T["t"])
    R_wc = rotation(axis, np.radians(args.dr_deg)) @ R_cw.T
    centre = centre + args.dt_mm * direction
    R_cw = R_wc.T
    camera["T_camera_world"] = {"q": list(matrix_to_quat(R_cw)),
                                "t": list(-R_cw @ centre)}
    with open(args.out, "w") as f:
        json.dump(network, f, indent=2)
    print(f"{args.out}: {args.camera} moved {args.dt_mm} mm along "
          f"{np.round(direction, 4).tolist()}, turned {args.dr_deg} deg about "
          f"{np.round(axis, 4).tolist()}")


if __name__ == "__main__":
    main()
