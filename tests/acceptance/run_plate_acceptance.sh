#!/bin/bash
# Acceptance test of AprilTag tiles at the cell's distances (issue 17) on
# images rendered independently of retrotrack's own simulator:
# render_views.py --scenario plate draws a 220 mm plate of four 40 mm
# tag36h11 tiles and eight uncoded dots beside the cube, seen by five 5 MP
# cameras at 2.5-3.5 m with the plate tilted up to 45 degrees (tags of
# about 30 to 50 px); `retrotrack detect --object plate --object cube
# --network` names the targets and score_plate.py scores the log.
#
# usage: run_plate_acceptance.sh RETROTRACK RENDERER SCORER OUT_DIR [--scenes N] [--seed S]
#
# Fails (exit 1) on any wrong name, or when the plate's named fraction of
# its visible targets (noise-free peak >= 10 DN) is below $PLATE_MIN_FRACTION
# or the cube's below $CUBE_MIN_FRACTION (defaults 0.0). The Python
# interpreter is $RETROTRACK_PYTHON (default /usr/bin/python3), with numpy
# and cv2 (Debian: python3-numpy python3-opencv).
set -u

me=run_plate_acceptance.sh
# shellcheck source=render_cache.sh
source "$(dirname "${BASH_SOURCE[0]}")/render_cache.sh"
usage() {
  echo "usage: $0 RETROTRACK RENDERER SCORER OUT_DIR [--scenes N] [--seed S]" >&2
  exit 2
}
parse_render_args 12 "$@"
python=${RETROTRACK_PYTHON:-/usr/bin/python3}
plate_min=${PLATE_MIN_FRACTION:-0.0}
cube_min=${CUBE_MIN_FRACTION:-0.0}
calib="$(cd "$(dirname "${BASH_SOURCE[0]}")/../../calib" && pwd)"

require_inputs "$retrotrack" "$python" "$renderer" "$scorer" "$calib/cube.json" \
  "$(dirname "$renderer")/plate_scene.py"

# Start from a fresh dataset, but only ever delete something that looks like
# one (or an empty folder).
fresh_dataset_dir "$out"

echo "== render_views.py $out --scenario plate --scenes $scenes --seed $seed"
start=$(date +%s)
"$python" "$renderer" "$out" --scenario plate --scenes "$scenes" --seed "$seed" \
  --objects "$calib" || {
  echo "$me: rendering failed" >&2
  exit 1
}
echo "   render took $(( $(date +%s) - start )) s"

echo "== retrotrack detect --object plate --object cube --network"
t0=$(date +%s)
if ! "$retrotrack" detect "$out" --object "$out/plate.json" --object "$calib/cube.json" \
     --network "$out/network.json" --out "$out/detections.csv" \
     --rejected "$out/rejected.csv" --quiet; then
  echo "$me: retrotrack detect failed" >&2
  exit 1
fi
echo "   detect took $(( $(date +%s) - t0 )) s"

echo "== score_plate.py"
if ! report=$("$python" "$scorer" "$out" "$out/detections.csv" \
              --rejected "$out/rejected.csv" --json); then
  echo "$me: scoring failed" >&2
  exit 1
fi
echo "$report"
verdict=$(echo "$report" | tail -n 1 | "$python" -c '
import json, sys
r = json.loads(sys.stdin.read())
plate_min, cube_min = float(sys.argv[1]), float(sys.argv[2])
c = r["counts"]
bad = []
wrong = sum(r["wrong"].values())
if wrong > 0:
    bad.append("%d wrong names" % wrong)
plate_named = c["tile"]["named"] + c["uncoded"]["named"]
plate_visible = c["tile"]["visible"] + c["uncoded"]["visible"]
if plate_visible == 0 or plate_named / plate_visible < plate_min:
    bad.append("plate named %d of %d visible < %.3f" % (plate_named, plate_visible, plate_min))
cube = c["cube"]
if cube["visible"] == 0 or cube["named"] / cube["visible"] < cube_min:
    bad.append("cube named %d of %d visible < %.3f" % (cube["named"], cube["visible"], cube_min))
print("; ".join(bad))' "$plate_min" "$cube_min")
if [ -n "$verdict" ]; then
  echo "$me: FAIL: $verdict" >&2
  exit 1
fi
echo "   ok"
