#!/usr/bin/env bash
# Outputs that never lie (issue 15, item 5), through the real commands:
#   - `track` interrupted by SIGINT exits 130, says what it kept, leaves no
#     poses.csv, and the poses.partial.csv it kept holds whole frames only;
#   - `simulate` interrupted leaves no truth.json, and the truth.partial.json
#     it kept is a whole JSON document;
#   - `detect --out /dev/full` exits 1 with one line naming /dev/full;
#   - `detect` into a file that cannot grow (the disk full, by ulimit -f)
#     exits 1 and leaves neither the log nor a partial one.
set -u
rt="$1"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
failures=0
passed=0
check() {  # check NAME CONDITION-COMMAND...
  local name="$1"; shift
  if "$@"; then echo "ok: $name"; passed=$((passed + 1)); else echo "FAIL: $name"; failures=$((failures + 1)); fi
}
one_line() { [ "$(grep -c . "$1")" = 1 ]; }
interrupt_when() {  # interrupt_when FILE MIN_LINES ERR command...: start, wait, SIGINT
  local file="$1" lines="$2" err="$3"; shift 3
  "$@" 2>"$err" >/dev/null &
  local pid=$!
  for _ in $(seq 1 300); do
    if [ -f "$file" ] && [ "$(wc -l < "$file")" -ge "$lines" ]; then break; fi
    sleep 0.05
  done
  kill -INT "$pid"
  wait "$pid"
}
stopped() {  # stopped NAME FILE MIN_LINES ERR command...: interrupt_when, expect exit 130
  local name="$1" code; shift
  interrupt_when "$@"
  code=$?
  check "$name stopped by SIGINT exits 130 (got $code)" [ "$code" = 130 ]
}

# 64 frames of 4 cameras: tracking them takes seconds, long enough to stop.
"$rt" simulate "$tmp/ds" --frames-per-direction 8 --positions 1 --repeats 1 --cameras 4 \
  --quiet >/dev/null || { echo "FAIL: simulate"; exit 1; }
objects=(--object "$(dirname "$0")/../../calib/cube.json" --object "$(dirname "$0")/../../calib/artefact.json")

# --- track, interrupted once it has written a few frames
stopped track "$tmp/poses.partial.csv" 5 "$tmp/track.err" \
  "$rt" track "$tmp/ds" --network "$tmp/ds/network_truth.json" "${objects[@]}" \
  --out "$tmp/poses.csv" --threads 1
check "track says it was interrupted and what it kept" \
  grep -q "interrupted (SIGINT): stopped; kept $tmp/poses.partial.csv" "$tmp/track.err"
check "no poses.csv that looks complete" [ ! -e "$tmp/poses.csv" ]
rows=$(($(wc -l < "$tmp/poses.partial.csv") - 1))
check "the partial log has rows ($rows) and fewer than all 64 frames" \
  [ "$rows" -gt 0 -a "$rows" -lt 128 ]
check "every row of the partial log is whole (20 fields, ending in a newline)" \
  awk -F, 'NF != 20 { bad = 1 } END { exit bad }' "$tmp/poses.partial.csv"
check "the partial log ends with a newline" [ "$(tail -c 1 "$tmp/poses.partial.csv" | od -An -c | tr -d ' ')" = '\n' ]
check "every frame in the partial log is whole (both objects)" \
  awk -F, 'NR > 1 { n[$1]++ } END { for (f in n) if (n[f] != 2) exit 1 }' "$tmp/poses.partial.csv"

# --- detect and run, interrupted the same way
stopped detect "$tmp/det.partial.csv" 50 "$tmp/detect.err" \
  "$rt" detect "$tmp/ds" "${objects[@]}" --out "$tmp/det.csv" --threads 1
check "no det.csv, and the kept det.partial.csv has whole rows" \
  bash -c "[ ! -e '$tmp/det.csv' ] && awk -F, 'NF != 13 { bad = 1 } END { exit bad }' '$tmp/det.partial.csv'"
check "detect names what it kept" grep -q "kept $tmp/det.partial.csv" "$tmp/detect.err"
rm -f "$tmp"/det*.csv
stopped run "$tmp/run/poses.partial.csv" 5 "$tmp/run.err" \
  "$rt" run "$tmp/ds" --network "$tmp/ds/network_truth.json" "${objects[@]}" \
  --out "$tmp/run" --threads 1
check "run leaves no poses.csv, tcp.json or report.html" \
  bash -c "[ ! -e '$tmp/run/poses.csv' ] && [ ! -e '$tmp/run/tcp.json' ] && [ ! -e '$tmp/run/report.html' ]"

# --- calibrate, interrupted half a second into its work (detection or adjustment)
"$rt" simulate "$tmp/cal" --scenario calibration --frames 24 --cameras 4 --quiet >/dev/null ||
  { echo "FAIL: simulate calibration"; exit 1; }
"$rt" calibrate "$tmp/cal" --object "$(dirname "$0")/../../calib/cube.json" \
  --out "$tmp/net.json" --threads 1 2>"$tmp/cal.err" >/dev/null &
pid=$!
# A command started in the background of a script inherits SIGINT ignored
# until it installs its handler: wait for the handler (SigCgt, bit 2 of
# /proc/PID/status), not for a guessed time, then let it work a moment.
for _ in $(seq 1 600); do
  caught=$(awk '/^SigCgt:/ { print $2 }' "/proc/$pid/status" 2>/dev/null)
  if [ -n "$caught" ] && (( (16#$caught >> 1) & 1 )); then break; fi
  sleep 0.05
done
sleep 0.5
kill -INT "$pid"
wait "$pid"
code=$?
check "calibrate stopped by SIGINT exits 130 (got $code)" [ "$code" = 130 ]
check "calibrate leaves no network file" [ ! -e "$tmp/net.json" -a ! -e "$tmp/net.partial.json" ]
check "calibrate says it was interrupted" grep -q "interrupted (SIGINT)" "$tmp/cal.err"

# --- simulate, interrupted while rendering
stopped simulate "$tmp/ds2/node4/000002.png" 0 "$tmp/sim.err" \
  "$rt" simulate "$tmp/ds2" --frames-per-direction 8 --positions 1 --repeats 1 \
  --cameras 4 --threads 1
check "no truth.json that looks complete" [ ! -e "$tmp/ds2/truth.json" ]
check "the kept truth.partial.json is a whole JSON document" \
  python3 -c "import json,sys; t=json.load(open(sys.argv[1])); sys.exit(0 if len(t['poses']) > 0 else 1)" \
  "$tmp/ds2/truth.partial.json"
check "no image left half-written" [ -z "$(find "$tmp/ds2" -name '*.partial.png')" ]

# --- detect into a full disk
"$rt" detect "$tmp/ds" --out /dev/full --quiet 2>"$tmp/full.err" >/dev/null
code=$?
check "detect --out /dev/full exits 1 (got $code)" [ "$code" = 1 ]
check "with one line naming /dev/full and why" \
  bash -c "one_line() { [ \"\$(grep -c . \"\$1\")\" = 1 ]; }; one_line '$tmp/full.err' && grep -q '^retrotrack detect: /dev/full: cannot write: No space left on device' '$tmp/full.err'"
check "/dev/full is still the device" [ -c /dev/full ]

# A file that cannot grow past 16 kB: the disk full for this log (EFBIG).
(ulimit -f 16; trap '' XFSZ; exec "$rt" detect "$tmp/ds" --out "$tmp/det.csv" --quiet) \
  2>"$tmp/efbig.err" >/dev/null
code=$?
check "detect into a file that cannot grow exits 1 (got $code)" [ "$code" = 1 ]
check "with one line naming the log" one_line "$tmp/efbig.err"
check "  ($(head -c 160 "$tmp/efbig.err"))" grep -q "det.csv: cannot write" "$tmp/efbig.err"
check "and leaves neither det.csv nor det.partial.csv" \
  [ ! -e "$tmp/det.csv" -a ! -e "$tmp/det.partial.csv" ]

echo "$passed passed, $failures failed"
[ "$failures" = 0 ]
