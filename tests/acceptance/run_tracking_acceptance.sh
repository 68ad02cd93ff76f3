#!/bin/bash
# Acceptance test of tracking (issue 12) on images rendered independently of
# retrotrack's own simulator: render_views.py draws the cube and the artefact
# at random poses tilted up to 45 degrees, with glints, for five cameras of
# mixed sizes and lenses (--rig mixed --cameras 5 --max-tilt-deg 45; written
# from docs/FORMATS.md and the object files only) and writes the true network.
# `retrotrack track` then tracks both objects from the images, and
# score_poses.py scores the pose log against truth.json (the RMS limits on
# the overall figures, the others per object); the same is done from a
# detections log made by `retrotrack detect`.
#
# usage: run_tracking_acceptance.sh RETROTRACK RENDERER SCORER OUT_DIR [--scenes N] [--seed S]
#
# OUT_DIR/dataset is the rendered dataset. It is rendered again only when it
# is missing or when what made it changed: the render options, or the content
# of the renderer or of the object files (recorded in OUT_DIR/render.stamp).
# Outputs: OUT_DIR/poses.csv and score_poses.json, and from detections
# OUT_DIR/det.csv, poses_det.csv and score_poses_det.json.
#
# Fails (exit 1) when a pose log is not written or when, for any object or
# overall, the fraction of rows that are missing or not `ok` exceeds
# $TRACK_MAX_NOT_OK (default 0.01), the translation error RMS exceeds
# $TRACK_MAX_T_RMS_MM (default 0.008 mm), the rotation error RMS exceeds
# $TRACK_MAX_R_RMS_DEG (default 0.007 deg), or the ratio of the RMS error to
# the RMS reported sigma (sigma_t_mm, sigma_r_deg) is outside
# [$TRACK_RATIO_LO, $TRACK_RATIO_HI] (default 0.6, 1.6); exit 2 on a usage
# error; also when the pose log from the detections log is not byte-identical
# to the one from the images.
# The Python interpreter is $RETROTRACK_PYTHON (default /usr/bin/python3),
# which needs numpy and cv2 for the renderer (Debian: python3-numpy
# python3-opencv); the scorer needs only the standard library.
set -u

me=run_tracking_acceptance.sh
# shellcheck source=render_cache.sh
source "$(dirname "${BASH_SOURCE[0]}")/render_cache.sh"
usage() {
  echo "usage: $0 RETROTRACK RENDERER SCORER OUT_DIR [--scenes N] [--seed S]" >&2
  exit 2
}
parse_render_args 20 "$@"
python=${RETROTRACK_PYTHON:-/usr/bin/python3}
max_not_ok=${TRACK_MAX_NOT_OK:-0.01}
max_t_rms=${TRACK_MAX_T_RMS_MM:-0.008}
max_r_rms=${TRACK_MAX_R_RMS_DEG:-0.007}
ratio_lo=${TRACK_RATIO_LO:-0.6}
ratio_hi=${TRACK_RATIO_HI:-1.6}
calib="$(cd "$(dirname "${BASH_SOURCE[0]}")/../../calib" && pwd)"
cube=$calib/cube.json
artefact=$calib/artefact.json

require_inputs "$retrotrack" "$python" "$renderer" "$scorer" "$cube" "$artefact"
if [ -e "$out" ] && [ ! -d "$out" ]; then
  echo "$me: $out exists and is not a folder" >&2
  exit 2
fi
mkdir -p "$out" || exit 2
ds=$out/dataset

# ---------------------------------------------------------------- render
render_args=(--scenes "$scenes" --seed "$seed" --rig mixed --cameras 5 --max-tilt-deg 45)
stamp=$(render_stamp "${render_args[@]}" -- "$renderer" "$cube" "$artefact")
render_cached "$ds" "$stamp" dataset.json truth.json network.json -- \
  "$python" "$renderer" "$ds" "${render_args[@]}" --objects "$calib"

status=0
# score LABEL POSES REPORT
score() {
  local label=$1 poses=$2 report=$3
  echo "== score_poses.py ($label)"
  "$python" "$scorer" "$ds" "$poses" --max-not-ok "$max_not_ok" --max-t-rms "$max_t_rms" \
    --max-r-rms "$max_r_rms" --ratio-range "$ratio_lo" "$ratio_hi" --rms-overall-only \
    > "$report"
  local rc=$?
  if [ $rc -eq 0 ]; then
    echo "   ok ($label)"
  else
    echo "$me: FAIL ($label): score_poses.py exit $rc (report $report)" >&2
    status=1
  fi
}

# track LABEL POSES [track options...]
track() {
  local label=$1 poses=$2
  shift 2
  echo "== retrotrack track ($label)"
  local t0
  t0=$(date +%s)
  if ! "$retrotrack" track "$ds" "$@" --network "$ds/network.json" \
       --object "$cube" --object "$artefact" --relative artefact:cube --quiet \
       --out "$poses"; then
    echo "$me: FAIL ($label): retrotrack track failed" >&2
    status=1
    return 1
  fi
  echo "   track took $(( $(date +%s) - t0 )) s"
  if [ ! -f "$poses" ]; then
    echo "$me: FAIL ($label): retrotrack track wrote no $poses" >&2
    status=1
    return 1
  fi
}

# No stale outputs from an earlier run are scored.
rm -f -- "$out/poses.csv" "$out/score_poses.json" "$out/det.csv" \
         "$out/poses_det.csv" "$out/score_poses_det.json"

# ------------------------------------------------------ track from images
if ! "$retrotrack" track --help > /dev/null 2>&1; then
  echo "$me: FAIL: $retrotrack has no working 'track' subcommand ('track --help' failed)" >&2
  exit 1
fi
if track "from images" "$out/poses.csv"; then
  score "from images" "$out/poses.csv" "$out/score_poses.json"
fi

# -------------------------------------------------- track from detections
echo "== retrotrack detect (for tracking from detections)"
t0=$(date +%s)
if ! "$retrotrack" detect "$ds" --network "$ds/network.json" --object "$cube" \
     --object "$artefact" --out "$out/det.csv" --quiet; then
  echo "$me: FAIL (from detections): retrotrack detect failed" >&2
  status=1
else
  echo "   detect took $(( $(date +%s) - t0 )) s"
  if track "from detections" "$out/poses_det.csv" --detections "$out/det.csv"; then
    score "from detections" "$out/poses_det.csv" "$out/score_poses_det.json"
    # The nodes' logs carry what tracking needs: the same poses, to the digit.
    if cmp -s "$out/poses.csv" "$out/poses_det.csv"; then
      echo "   the pose log from detections equals the one from images"
    else
      echo "$me: FAIL: the pose log from detections differs from the one from images" >&2
      status=1
    fi
  fi
fi
exit $status
