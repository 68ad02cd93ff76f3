#!/bin/bash
# Acceptance test of target naming on images rendered independently of
# retrotrack's own simulator: render_views.py draws the cube and the artefact
# at random poses for a ring of cameras (written from docs/FORMATS.md
# and the object files only), `retrotrack detect --object ...` names the
# targets, with and without the network's intrinsics, and score_detections.py
# scores both logs.
#
# usage: run_naming_acceptance.sh RETROTRACK RENDERER SCORER OUT_DIR [--scenes N] [--seed S]
#
# Fails (exit 1) when any blob is named wrongly (either run), or when with the
# network the named fraction of the visible targets (noise-free peak >= 10 DN)
# is below $NAMING_MIN_FRACTION (default 0.0), or without it below
# $NAMING_MIN_FRACTION_NO_NETWORK (default 0.0).
# The Python interpreter is $RETROTRACK_PYTHON (default /usr/bin/python3),
# which needs numpy and cv2 (Debian: python3-numpy python3-opencv).
set -u

me=run_naming_acceptance.sh
# shellcheck source=render_cache.sh
source "$(dirname "${BASH_SOURCE[0]}")/render_cache.sh"
usage() {
  echo "usage: $0 RETROTRACK RENDERER SCORER OUT_DIR [--scenes N] [--seed S]" >&2
  exit 2
}
parse_render_args 20 "$@"
python=${RETROTRACK_PYTHON:-/usr/bin/python3}
min_fraction=${NAMING_MIN_FRACTION:-0.0}
min_fraction_nonet=${NAMING_MIN_FRACTION_NO_NETWORK:-0.0}
min_peak=10
calib="$(cd "$(dirname "${BASH_SOURCE[0]}")/../../calib" && pwd)"

require_inputs "$retrotrack" "$python" "$renderer" "$scorer" "$calib/cube.json" \
  "$calib/artefact.json"

# Start from a fresh dataset, but only ever delete something that looks like
# one (or an empty folder).
fresh_dataset_dir "$out"

echo "== render_views.py $out --scenes $scenes --seed $seed"
start=$(date +%s)
"$python" "$renderer" "$out" --scenes "$scenes" --seed "$seed" --objects "$calib" || {
  echo "run_naming_acceptance.sh: rendering failed" >&2
  exit 1
}
echo "   render took $(( $(date +%s) - start )) s"

status=0
# run_case LABEL DETECTIONS MIN_FRACTION [detect options...]
run_case() {
  local label=$1 dets=$2 minf=$3
  shift 3
  echo "== retrotrack detect ($label)"
  local t0
  t0=$(date +%s)
  if ! "$retrotrack" detect "$out" "$@" --object "$calib/cube.json" \
       --object "$calib/artefact.json" --out "$dets" --quiet; then
    echo "run_naming_acceptance.sh: retrotrack detect ($label) failed" >&2
    status=1
    return
  fi
  echo "   detect took $(( $(date +%s) - t0 )) s"
  echo "== score_detections.py ($label, --min-peak-dn $min_peak)"
  local report
  if ! report=$("$python" "$scorer" "$out" "$dets" --min-peak-dn "$min_peak" --json --examples 10); then
    echo "run_naming_acceptance.sh: scoring ($label) failed" >&2
    status=1
    return
  fi
  echo "$report"
  local verdict
  verdict=$(echo "$report" | tail -n 1 | "$python" -c '
import json, sys
r = json.loads(sys.stdin.read())
minf = float(sys.argv[1])
bad = []
if r["named_wrong"] > 0:
    bad.append("%d wrong names" % r["named_wrong"])
if r["named_fraction"] < minf:
    bad.append("named %.4f of visible < %.4f" % (r["named_fraction"], minf))
print("; ".join(bad))' "$minf")
  if [ -n "$verdict" ]; then
    echo "run_naming_acceptance.sh: FAIL ($label): $verdict" >&2
    status=1
  else
    echo "   ok ($label)"
  fi
}

run_case "with network" "$out/detections.csv" "$min_fraction" --network "$out/network.json"
run_case "without network" "$out/detections_no_network.csv" "$min_fraction_nonet"
exit $status
