#!/usr/bin/env bash
# A user's first hour (issue 16): every --help has examples and the exit
# codes; logs without carriage returns; loud failures (unknown --group-by
# tag, options that need another, a misspelt flag, a wrong file type, missing
# images named); simulate never overwrites a dataset by accident; tcp.json
# says how it was made; `cmake --install` gives a working retrotrack.
# Usage: first_hour_test.sh RETROTRACK BUILD_DIR SOURCE_DIR
set -u
rt="$1"
build_dir="$2"
src="$3"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
passed=0
failed=0
ok() { echo "ok: $1"; passed=$((passed + 1)); }
bad() { echo "FAIL: $1"; failed=$((failed + 1)); }
check() {  # check DESCRIPTION command...: the command succeeds
  local what="$1"; shift
  if "$@"; then ok "$what"; else bad "$what"; fi
}
run() {  # run CODE command...: stdout in $tmp/out, stderr in $tmp/err
  local want="$1"; shift
  "$@" >"$tmp/out" 2>"$tmp/err"
  local got=$?
  if [ "$got" = "$want" ]; then
    ok "'${*:1:3} ...' exits $want"
  else
    bad "'$*' exits $got, expected $want"; head -n 5 "$tmp/err"
  fi
}

# 1. Every --help: an example and the exit codes.
for command in simulate detect calibrate track tcp run targets bench \
  "bench detect" "bench render" "bench tcp" "bench codes" "bench track" \
  "bench calibrate" "bench run"; do
  # shellcheck disable=SC2086
  "$rt" $command --help >"$tmp/help" 2>&1
  if grep -q "^Examples:" "$tmp/help" && grep -q "^  retrotrack $command" "$tmp/help" &&
    grep -q "Exit codes" "$tmp/help"; then
    ok "'retrotrack $command --help' has an example and the exit codes"
  else
    bad "'retrotrack $command --help' lacks Examples or Exit codes"
  fi
done
"$rt" --help >"$tmp/help"
check "'retrotrack --help' lists bench's run" grep -q "calibrate, run" "$tmp/help"

# A small probing run: one position, one repeat, one frame per direction.
ds="$tmp/cell"
run 0 "$rt" simulate "$ds" --frames-per-direction 1 --positions 1 --repeats 1 --quiet
objects=(--object "$src/calib/cube.json" --object "$src/calib/artefact.json")

# 2. Progress into a file: plain lines, no carriage return.
rm "$ds/node2/000003.png"
"$rt" detect "$ds" "${objects[@]}" --network "$ds/network_truth.json" \
  --out "$tmp/det.csv" >"$tmp/out" 2>"$tmp/log"
check "detect with a missing image still exits 0" test $? = 0
check "detect's log to a file has no carriage return" \
  bash -c "! grep -q \$'\\r' '$tmp/log'"
check "detect's log has a plain progress line" grep -q "detect: .* frames" "$tmp/log"
check "detect names the missing image" grep -q "1 image missing (skipped): .*node2/000003.png" "$tmp/log"

# 3. Loud failures.
run 2 "$rt" tcp "$ds/poses_truth.csv" --tool artefact --reference cube \
  --object "$src/calib/cube.json" --group-by posiiton --out "$tmp/g.json"
check "the unknown tag is named, with a suggestion" grep -q "did you mean 'position'" "$tmp/err"
check "and no report is written" test ! -e "$tmp/g.json"
run 2 "$rt" tcp "$ds/poses_truth.csv" --tool artefact --noise-outliers 0.1 --out "$tmp/n.json"
check "--noise-outliers without --noise says what it needs" grep -q "requires --noise" "$tmp/err"
run 2 "$rt" detect "$ds" --out "$tmp/x.csv" --threads 2 --treshold-sigma 4
check "a misspelt flag gets a suggestion" grep -q "did you mean '--threshold-sigma'" "$tmp/err"
run 2 "$rt" bench detcet
check "a misspelt benchmark gets a suggestion" grep -q "did you mean 'detect'" "$tmp/err"
run 1 "$rt" detect "$ds/poses_truth.csv" --out "$tmp/x.csv"
check "a pose log given as a dataset is named as such" grep -q "this is a pose log (CSV)" "$tmp/err"
run 1 "$rt" tcp "$tmp/det.csv" --tool artefact --out "$tmp/x.json"
check "a detections log given as a pose log is named as such" \
  grep -q "this is a detections log (CSV)" "$tmp/err"
run 1 "$rt" track "$ds" --network "$src/calib/cube.json" "${objects[@]}" --out "$tmp/x.csv"
check "an object file given as a network is named as such" \
  grep -q "this is an object file (JSON)" "$tmp/err"

# 4. simulate never overwrites a dataset by accident.
(cd "$ds" && find . -type f -exec sha256sum {} + | sort) >"$tmp/before"
run 1 "$rt" simulate "$ds" --frames-per-direction 1 --positions 1 --repeats 1 --seed 2 --quiet
check "simulate into a dataset without --overwrite says so" grep -q "overwrite" "$tmp/err"
(cd "$ds" && find . -type f -exec sha256sum {} + | sort) >"$tmp/after"
check "and changes nothing" cmp -s "$tmp/before" "$tmp/after"
mkdir -p "$tmp/notes" && echo "mine" >"$tmp/notes/todo.txt"
run 1 "$rt" simulate "$tmp/notes" --overwrite --quiet
check "--overwrite does not clear a folder that is not a dataset" test -s "$tmp/notes/todo.txt"
run 0 "$rt" simulate "$ds" --frames-per-direction 1 --positions 1 --repeats 1 --cameras 3 \
  --overwrite --quiet
check "--overwrite replaces the dataset: no stale camera left" test ! -e "$ds/node4"

# Every command creates its output folders; --quiet prints no summary.
run 0 "$rt" targets --object "$src/calib/cube.json" --out "$tmp/a/b/sheets" --quiet
check "targets creates its output folder" test -s "$tmp/a/b/sheets/cube_dot4_0.svg"
check "and with --quiet prints nothing on stdout" test ! -s "$tmp/out"
run 0 "$rt" tcp "$ds/poses_truth.csv" --tool artefact --reference cube \
  --object "$src/calib/cube.json" --out "$tmp/c/d/tcp.json" --quiet
check "tcp creates its output folder" test -s "$tmp/c/d/tcp.json"
check "and with --quiet prints nothing on stdout" test ! -s "$tmp/out"

# 5. tcp.json says how it was made.
run 0 "$rt" tcp "$ds/poses_truth.csv" --tool artefact --reference cube \
  --object "$src/calib/cube.json" --noise 0.01,0.004 --out "$tmp/tcp.json"
check "tcp.json carries provenance with the command line" /usr/bin/python3 - "$tmp/tcp.json" <<'PY'
import json, sys
p = json.load(open(sys.argv[1]))["provenance"]
command = " ".join(p["command"])
assert command.startswith("retrotrack tcp ") and "--noise 0.01,0.004" in command, command
assert p["version"] and p["time"], p
inputs = {i["path"]: i for i in p["inputs"]}
assert any(k.endswith("poses_truth.csv") for k in inputs), inputs
assert all(len(i["sha256"]) == 64 and i["bytes"] > 0 for i in inputs.values()), inputs
assert p["noise"]["sigma_mm"] == 0.01, p
PY
check "the noise is said on stdout" grep -qi "noise" "$tmp/out"

# 6. cmake --install: a working retrotrack on the PATH.
prefix="$tmp/prefix"
cmake --install "$build_dir" --prefix "$prefix" >"$tmp/install.log" 2>&1
check "cmake --install succeeds" test $? = 0
check "it installs bin/retrotrack" test -x "$prefix/bin/retrotrack"
check "and the object files" test -s "$prefix/share/retrotrack/calib/cube.json"
check "and the formats page" test -s "$prefix/share/doc/retrotrack/FORMATS.md"
check "the installed retrotrack runs" \
  env PATH="$prefix/bin:$PATH" retrotrack simulate "$tmp/inst" --frames-per-direction 1 \
  --positions 1 --repeats 1 --cameras 2 --quiet

echo "$passed passed, $failed failed"
[ "$failed" = 0 ]
