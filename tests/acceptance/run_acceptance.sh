#!/bin/bash
# Acceptance test driver: simulate a small TCP dataset with retrotrack, then
# check it with the independent Python/OpenCV checker (check_dataset.py).
#
# usage: run_acceptance.sh RETROTRACK CHECKER OUT_DIR [checker options...]
# The Python interpreter is $RETROTRACK_PYTHON (default /usr/bin/python3),
# which needs numpy and cv2 (Debian: python3-numpy python3-opencv).
set -u

if [ $# -lt 3 ]; then
  echo "usage: $0 RETROTRACK CHECKER OUT_DIR [checker options...]" >&2
  exit 2
fi
retrotrack=$1
checker=$2
out=$3
shift 3
python=${RETROTRACK_PYTHON:-/usr/bin/python3}

if [ ! -x "$retrotrack" ]; then
  echo "run_acceptance.sh: retrotrack binary $retrotrack is not executable" >&2
  exit 2
fi
if [ ! -f "$checker" ]; then
  echo "run_acceptance.sh: checker $checker not found" >&2
  exit 2
fi
if [ ! -x "$python" ]; then
  echo "run_acceptance.sh: Python interpreter $python not found" >&2
  exit 2
fi

# Start from a fresh dataset, but only ever delete something that looks like
# one (or an empty folder).
if [ -e "$out" ]; then
  if [ -f "$out/dataset.json" ] || [ -z "$(ls -A "$out" 2>/dev/null)" ]; then
    rm -rf -- "$out"
  else
    echo "run_acceptance.sh: $out exists and is not a dataset; not overwriting it" >&2
    exit 2
  fi
fi

echo "== retrotrack simulate -> $out"
start=$(date +%s)
"$retrotrack" simulate "$out" --scenario tcp --seed 7 --frames-per-direction 1 \
  --repeats 1 --positions 1 --quiet
rc=$?
if [ $rc -ne 0 ]; then
  echo "run_acceptance.sh: retrotrack simulate failed with exit status $rc" >&2
  exit 1
fi
echo "   simulate took $(( $(date +%s) - start )) s"

echo "== check_dataset.py $out $*"
"$python" "$checker" "$out" --json "$@"
rc=$?
if [ $rc -ne 0 ]; then
  echo "run_acceptance.sh: dataset check failed with exit status $rc" >&2
  exit 1
fi
exit 0
