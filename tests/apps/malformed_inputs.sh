#!/usr/bin/env bash
# The catalogue of malformed inputs (issue 15): every command of spec section 9
# given small broken files of every format of docs/FORMATS.md (object, network,
# dataset and its images, truth, detections log, pose log, TCP report, network
# check, TUM), and broken options. Each case must end with exactly the exit
# code the spec gives (1 for bad data, 2 for bad usage; never 0, never a
# signal, never a hang) and one line on stderr, no longer than 500 bytes, that
# names the file (its basename at least) and the key, column or line at fault
# (where the file has none, the reason). The output lists every case as ok or
# FAIL with its name, so the list documents the coverage.
#
# Lines of stderr that are not the message, and not counted:
#   - warnings, "retrotrack CMD: warning: ...";
#   - after a usage error, the hint "usage: retrotrack CMD --help";
#   - after images that could not be used (spec section 4: reported by name,
#     skipped, the rest processed), the closing tally "retrotrack CMD: N
#     image(s) could not be used ...; see above".
#
# Cases named "read KIND" go through read_spec_file (tests/apps/read_spec_file.cc):
# the reader of that format with the commands' error handling. The formats no
# command reads (truth, TCP report, network check, TUM) are tested that way,
# and most faults of the others (read_spec_file needs no dataset, network or
# object beside the broken file); every command still gets broken files of
# each format it reads.
#
# Controls come first: the unbroken inputs every case starts from pass (exit
# 0), so that each case fails by its own fault. Every broken input is the
# good one with one change (`variant` stops the test when the text to change
# is not there).
#
# usage: malformed_inputs.sh RETROTRACK READ_SPEC_FILE SOURCE_DIR
set -u
rt="$(realpath "$1")"
reader="$(realpath "$2")"
src="$(realpath "$3")"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
cube="$src/calib/cube.json"
artefact="$src/calib/artefact.json"
q=(--quiet --threads 1)
cases=0
failed=0
failed_names=()

# One case: its inputs are in $tmp, its command is run with a time limit.
run_case() {  # run_case COMMAND...
  (cd "$tmp" && timeout 30 "$@") >"$tmp/stdout" 2>"$tmp/stderr" </dev/null
}

fail() {  # fail NAME WHY
  echo "FAIL $1: $2"
  sed -n '1,4{s/^/       | /;p}' "$tmp/stderr" | cut -c1-300 | LC_ALL=C tr -c '[:print:]\n' '?'
  failed=$((failed + 1))
  failed_names+=("$1")
}

# The lines of stderr that are not the message (see the top).
not_message='^retrotrack [a-z]+: warning: '
not_message+='|^usage: [a-z_ ]+ --help$'
not_message+='|^retrotrack [a-z]+: [0-9]+ image\(s\) could not be used .*; see above$'

# expect NAME CODE FILE WHAT COMMAND...: the command exits CODE with one line
# naming FILE and WHAT (fixed strings). Bash's own tests, not a process per
# check: the catalogue runs some 150 cases.
expect() {
  local name="$1" want="$2" file="$3" what="$4"
  shift 4
  cases=$((cases + 1))
  run_case "$@"
  local got=$?
  local line message=() longest=0
  while IFS= read -r line || [ -n "$line" ]; do
    if ! [[ "$line" =~ $not_message ]]; then
      message+=("$line")
      [ "${#line}" -gt "$longest" ] && longest=${#line}
    fi
  done <"$tmp/stderr"
  if [ "$got" = 124 ]; then
    fail "$name" "hung (killed after 30 s)"
  elif [ "$got" -ge 128 ]; then
    fail "$name" "killed by signal $((got - 128))"
  elif [ "$got" != "$want" ]; then
    fail "$name" "exit $got, expected $want"
  elif [ "${#message[@]}" != 1 ]; then
    fail "$name" "${#message[@]} message lines on stderr, expected 1"
  elif [ "$longest" -gt 500 ]; then
    fail "$name" "a message line of $longest characters"
  elif [[ "${message[0]}" != *"$file"* ]]; then
    fail "$name" "the message does not name the file '$file'"
  elif [[ "${message[0]}" != *"$what"* ]]; then
    fail "$name" "the message does not say '$what'"
  else
    echo "ok   $name"
    echo "       | ${message[0]}"
  fi
}

control() {  # control NAME COMMAND...: the unbroken input passes
  local name="$1"
  shift
  cases=$((cases + 1))
  run_case "$@"
  local got=$?
  if [ "$got" != 0 ]; then fail "$name" "exit $got, expected 0"; else echo "ok   $name"; fi
}

# variant OUT BASE OLD NEW: $tmp/OUT is BASE with its first OLD replaced by
# NEW (literally).
variant() {
  local out="$1" base="$2" old="$3" new="$4"
  if [[ "$base" != *"$old"* ]]; then
    echo "FAIL setup of $out: '$old' is not in its base"
    exit 1
  fi
  [[ "$out" == */* ]] && mkdir -p "$tmp/${out%/*}"
  printf '%s\n' "${base/"$old"/"$new"}" >"$tmp/$out"
}

# repeat N TEXT SEP: TEXT N times joined by SEP, for arrays of absurd length.
repeat() {
  local n="$1" text="$2" sep="$3"
  awk -v n="$n" -v t="$text" -v s="$sep" \
    'BEGIN { for (i = 0; i < n; ++i) printf "%s%s", (i ? s : ""), t }'
}

# A line of 30 MB without a newline after TEXT.
long_line() {  # long_line OUT TEXT
  { printf '%s' "$2"; head -c 30000000 /dev/zero | tr '\0' '7'; } >"$tmp/$1"
}

# ---------------------------------------------------------------------------
# The good inputs: a one-camera network of 306 x 256 pixels, a dataset of
# eight frames simulated through it (with its truth and true poses), a small
# object, a dataset without images, a detections log, a TCP report, a network
# check and a TUM trajectory.
pose='{"q": [0.15788383507882042, 0.3373564179851284, 0.8405457246848371, -0.3933779691074338], "t": [663.7, 84.5, 3470.3]}'
camera='{"id": "node1", "image_size": [306, 256], "model": "opencv", "fx": 435.0, "fy": 435.0, "cx": 152.5, "cy": 127.5, "distortion": [0, 0, 0, 0, 0], "T_camera_world": '"$pose"'}'
network='{"format": "retrotrack.network/1", "world": "simulated cell", "cameras": ['"$camera"']}'
printf '%s\n' "$network" >"$tmp/net.json"
"$rt" simulate "$tmp/sim" --network "$tmp/net.json" --frames-per-direction 1 \
  --positions 1 --repeats 1 "${q[@]}" >/dev/null || {
  echo "FAIL setup: retrotrack simulate"
  exit 1
}
ds="$tmp/sim"
poses_good="$(cat "$ds/poses_truth.csv")"

# A dot4:0 tile as on the cube's top face, and a sphere target.
targets='{"name": "a", "xyz": [-3.0, -15.0, 40.0], "diameter": 6.0, "shape": "disc", "normal": [0, 0, 1]}, {"name": "b", "xyz": [-9.0, 9.0, 40.0], "diameter": 6.0, "shape": "disc", "normal": [0, 0, 1]}, {"name": "c", "xyz": [-15.0, -15.0, 40.0], "diameter": 6.0, "shape": "disc", "normal": [0, 0, 1]}, {"name": "d", "xyz": [-15.0, -3.0, 40.0], "diameter": 6.0, "shape": "disc", "normal": [0, 0, 1]}, {"name": "e", "xyz": [90.0, 0.0, 0.0], "diameter": 9.0, "shape": "sphere"}'
object='{"format": "retrotrack.object/1", "name": "probe", "targets": ['"$targets"'], "tiles": [{"code": "dot4:0", "targets": ["a", "b", "c", "d"]}], "features": {"sphere": {"xyz": [0.0, 0.0, 95.0], "radius": 3.0}}}'
printf '%s\n' "$object" >"$tmp/probe.json"

dataset='{"format": "retrotrack.dataset/1", "cameras": ["node1"], "images": "{camera}/{frame:06d}.png", "frames": [{"frame": 0, "time": 0.0, "tags": {"position": 1}}, {"frame": 1, "time": 0.5, "tags": {"position": 1}}]}'
variant empty_ds/dataset.json "$dataset" "" ""

detections=$'camera,frame,u,v,name,diameter_px,peak,quality\nnode1,0,100.5,80.25,,7.90,180,0.95\nnode1,1,101.5,80.75,,7.80,175,0.96'
printf '%s\n' "$detections" >"$tmp/d.csv"

methods='{"contact": {"tcp": [-41.6, -174.3, -145.9], "sigma": [0.004, 0.004, 0.006]}, "contact_sphere": {"tcp": [-41.6, -174.3, -145.9], "sphere": [0.0, 0.0, 95.0], "sphere_sigma": [0.01, 0.01, 0.01]}}'
tcp_report='{"format": "retrotrack.tcp/1", "tool": "artefact", "reference": "cube", "tcp": [-41.6, -174.3, -145.9], "sigma": [0.004, 0.004, 0.006], "method": "contact", "methods": '"$methods"', "groups": [{"tags": {"position": 1}, "methods": {"contact": {"tcp": [-41.6, -174.3, -145.9]}}}]}'
printf '%s\n' "$tcp_report" >"$tmp/tcp.json"

check='{"format": "retrotrack.check/1", "reference": "net.json", "cameras": [{"id": "node1", "moved": false, "dt_mm": 0.004, "dr_deg": 0.0003, "rms_px_before": 0.031, "rms_px_after": 0.030}, {"id": "node2", "moved": true, "dt_mm": 1.5, "dr_deg": 0.02, "rms_px_before": 2.8, "rms_px_after": 0.03}]}'
printf '%s\n' "$check" >"$tmp/check.json"

truth='{"format": "retrotrack.truth/1", "network": '"$network"', "objects": {"probe": '"$object"'}, "poses": [{"frame": 0, "T_world_object": {"probe": {"q": [1, 0, 0, 0], "t": [900, 0, 500]}}}], "tcp": {"tool": "probe", "xyz": [0, 0, 50]}, "image_points": [["node1", 0, "probe/a", 150.25, 120.5, 8.4]]}'
printf '%s\n' "$truth" >"$tmp/truth.json"

tum=$'# probe: time tx ty tz qx qy qz qw\n0.000000 0.9 0.0 0.5 0.0 0.0 0.0 1.0\n0.333333 0.9 0.001 0.5 0.0 0.0 0.0 1.0'
printf '%s\n' "$tum" >"$tmp/probe.tum"

# A dataset of one frame whose one image is FILE's content.
image_dataset() {  # image_dataset DIR FILE
  mkdir -p "$tmp/$1/node1"
  printf '%s\n' '{"format": "retrotrack.dataset/1", "cameras": ["node1"], "frames": [{"frame": 0, "time": 0.0}]}' >"$tmp/$1/dataset.json"
  cp "$2" "$tmp/$1/node1/000000.png"
}
good_png="$ds/node1/000000.png"

echo "-- controls"
control "detect: the simulated dataset" "$rt" detect "$ds" --out d0.csv --network net.json --object probe.json "${q[@]}"
control "detect: a dataset without images" "$rt" detect empty_ds --out d1.csv "${q[@]}"
control "track: images" "$rt" track "$ds" --network net.json --object probe.json --out p0.csv "${q[@]}"
control "track: a detections log" "$rt" track "$ds" --detections d.csv --network net.json --object "$cube" --out p1.csv "${q[@]}"
control "tcp: the true pose log" "$rt" tcp "$ds/poses_truth.csv" --tool artefact --reference cube --object "$cube" --out tcp0.json --bootstrap 0 --quiet
control "targets: sheets of an object" "$rt" targets --object probe.json --out sheets
control "read object: probe.json" "$reader" object probe.json
control "read network: net.json" "$reader" network net.json
control "read dataset: the simulated one" "$reader" dataset "$ds"
control "read detections: d.csv" "$reader" detections d.csv
control "read poses: the true pose log" "$reader" pose_log "$ds/poses_truth.csv"
control "read truth: truth.json" "$reader" truth truth.json
control "read truth: the simulated one" "$reader" truth "$ds/truth.json"
control "read tcp: tcp.json" "$reader" tcp_report tcp.json
control "read tcp: the report of tcp" "$reader" tcp_report tcp0.json
control "read check: check.json" "$reader" network_check check.json
control "read tum: probe.tum" "$reader" tum probe.tum

echo "-- any JSON file"
printf '' >"$tmp/empty.json"
expect "detect --object: empty file" 1 empty.json "empty" "$rt" detect empty_ds --out out_d.csv --object empty.json "${q[@]}"
variant trunc.json "$object" ', {"name": "e"' ', {"na'
expect "read object: truncated JSON" 1 trunc.json "line 1, column" "$reader" object trunc.json
head -c 300 "$good_png" >"$tmp/garbage.json"
expect "track --object: binary garbage" 1 garbage.json "not valid JSON" "$rt" track empty_ds --network net.json --object garbage.json --out p.csv "${q[@]}"
expect "tcp --object: a CSV where JSON is wanted" 1 d.csv "not valid JSON" "$rt" tcp "$ds/poses_truth.csv" --tool artefact --reference cube --object d.csv --out t.json --quiet
mkdir -p "$tmp/adir.json"
expect "targets --object: a directory" 1 adir.json "directory" "$rt" targets --object adir.json --out sheets2
expect "calibrate --object: no such file" 1 nosuch.json "cannot open" "$rt" calibrate empty_ds --object nosuch.json --out n.json "${q[@]}"
variant deep_ds/dataset.json "$dataset" '"frames": [' '"frames": ['"$(repeat 200000 '[' '')$(repeat 200000 ']' '')"', '
expect "detect: dataset.json nested 200000 deep" 1 deep_ds/dataset.json "nest" "$rt" detect deep_ds --out out_d.csv "${q[@]}"
variant deep.json "$object" '"features": {' '"extra": '"$(repeat 100000 '{"a": ' '')1$(repeat 100000 '}' '')"', "features": {'
expect "read object: an object nested 100000 deep" 1 deep.json "nest" "$reader" object deep.json
truncate -s 300M "$tmp/huge.json"  # sparse: nothing is written
expect "read object: a 300 MB object file" 1 huge.json "MiB" "$reader" object huge.json

echo "-- object (spec section 2)"
variant obj_format.json "$object" 'retrotrack.object/1' 'retrotrack.network/1'
expect "simulate --cube: wrong format" 1 obj_format.json "format" "$rt" simulate s1 --network net.json --cube obj_format.json "${q[@]}"
variant obj_notargets.json "$object" '"targets": [' '"points": ['
expect "read object: missing targets" 1 obj_notargets.json "targets" "$reader" object obj_notargets.json
variant obj_targets_object.json "$object" "\"targets\": [$targets]" '"targets": {"a": 1}'
expect "read object: targets an object" 1 obj_targets_object.json "targets" "$reader" object obj_targets_object.json
variant obj_xyz_string.json "$object" '"xyz": [-3.0, -15.0, 40.0]' '"xyz": [-3.0, "-15", 40.0]'
expect "calibrate --object: a string in xyz" 1 obj_xyz_string.json "targets[0].xyz[1]" "$rt" calibrate empty_ds --object obj_xyz_string.json --out n.json "${q[@]}"
variant obj_xyz_inf.json "$object" '"xyz": [-3.0' '"xyz": [1e400'
expect "read object: xyz 1e400 (beyond a double)" 1 obj_xyz_inf.json "1e400" "$reader" object obj_xyz_inf.json
variant obj_xyz_huge.json "$object" '"xyz": [-3.0' '"xyz": [1e300'
expect "read object: xyz 1e300 (beyond 1e15)" 1 obj_xyz_huge.json "targets[0].xyz[0]" "$reader" object obj_xyz_huge.json
variant obj_xyz_null.json "$object" '"xyz": [-9.0, 9.0, 40.0]' '"xyz": [-9.0, null, 40.0]'
expect "read object: xyz null (NaN as written)" 1 obj_xyz_null.json "targets[1].xyz[1]" "$reader" object obj_xyz_null.json
variant obj_xyz_short.json "$object" '"xyz": [-9.0, 9.0, 40.0]' '"xyz": [-9.0, 9.0]'
expect "read object: xyz of 2 values" 1 obj_xyz_short.json "targets[1].xyz" "$reader" object obj_xyz_short.json
variant obj_diameter.json "$object" '"diameter": 6.0' '"diameter": -6.0'
expect "simulate --artefact: negative diameter" 1 obj_diameter.json "targets[0].diameter" "$rt" simulate s2 --network net.json --artefact obj_diameter.json "${q[@]}"
variant obj_shape.json "$object" '"shape": "sphere"' '"shape": "cube"'
expect "read object: unknown shape" 1 obj_shape.json "targets[4].shape" "$reader" object obj_shape.json
variant obj_normal.json "$object" '"normal": [0, 0, 1]' '"normal": [0, 0, 2]'
expect "read object: normal not unit" 1 obj_normal.json "targets[0].normal" "$reader" object obj_normal.json
variant obj_dup.json "$object" '"name": "b"' '"name": "a"'
expect "run --object: duplicate target names" 1 obj_dup.json "targets[1].name" "$rt" run empty_ds --network net.json --object obj_dup.json --out run1 "${q[@]}"
variant obj_slash.json "$object" '"name": "probe"' '"name": "probe/1"'
expect "read object: a name with '/'" 1 obj_slash.json 'name: name' "$reader" object obj_slash.json
variant obj_tile_missing.json "$object" '["a", "b", "c", "d"]' '["a", "b", "c", "x"]'
expect "read object: tile names a missing target" 1 obj_tile_missing.json "tiles[0].targets[3]" "$reader" object obj_tile_missing.json
variant obj_tile_code.json "$object" '"dot4:0"' '"dot4"'
expect "targets --object: malformed tile code" 1 obj_tile_code.json "tiles[0].code" "$rt" targets --object obj_tile_code.json --out sheets3
variant obj_radius.json "$object" '"radius": 3.0' '"radius": 0'
expect "tcp --object: sphere radius 0" 1 obj_radius.json "features.sphere.radius" "$rt" tcp "$ds/poses_truth.csv" --tool artefact --reference probe --object obj_radius.json --out t.json --quiet
variant obj_key_newline.json "$object" '"features": {"sphere"' '"features": {"line\nbreak": {"xyz": 1}, "sphere"'
expect "detect --object: a key with a line break" 1 obj_key_newline.json 'features.line\nbreak.xyz' "$rt" detect empty_ds --out out_d.csv --object obj_key_newline.json "${q[@]}"
variant obj_utf8.json "$object" '"name": "probe"' '"name": "pr'$'\xff\xfe''obe"'
expect "detect --object: bytes that are not UTF-8" 1 obj_utf8.json '\xFF' "$rt" detect empty_ds --out out_d.csv --object obj_utf8.json "${q[@]}"
variant obj_many.json "$object" '"targets": [' '"targets": ['"$(repeat 99996 0 ',')"', '
expect "track --object: 100001 targets" 1 obj_many.json "100001" "$rt" track empty_ds --network net.json --object obj_many.json --out p.csv "${q[@]}"
variant obj_many_tiles.json "$object" '"tiles": [' '"tiles": ['"$(repeat 100000 0 ',')"', '
expect "read object: 100001 tiles" 1 obj_many_tiles.json "100001" "$reader" object obj_many_tiles.json
variant obj_long_name.json "$object" '"name": "probe"' '"name": "'"$(repeat 100000 x '')"'\n"'
expect "read object: a name of 100000 characters and a line break" 1 obj_long_name.json 'name: name' "$reader" object obj_long_name.json

echo "-- network (spec section 3)"
variant net_width.json "$network" '[306, 256]' '[1000000000, 256]'
expect "simulate --network: image width 10^9" 1 net_width.json "cameras[0].image_size[0]" "$rt" simulate s3 --network net_width.json "${q[@]}"
variant net_pixels.json "$network" '[306, 256]' '[65536, 65536]'
expect "simulate --network: 65536 x 65536 pixels" 1 net_pixels.json "cameras[0].image_size" "$rt" simulate s4 --network net_pixels.json "${q[@]}"
variant net_size_float.json "$network" '[306, 256]' '[306.5, 256]'
expect "read network: a fractional width" 1 net_size_float.json "cameras[0].image_size[0]" "$reader" network net_size_float.json
variant net_size_one.json "$network" '[306, 256]' '[306]'
expect "read network: image_size of one value" 1 net_size_one.json "cameras[0].image_size" "$reader" network net_size_one.json
variant net_fx0.json "$network" '"fx": 435.0' '"fx": 0'
expect "track --network: focal 0" 1 net_fx0.json "cameras[0].fx" "$rt" track empty_ds --network net_fx0.json --object "$cube" --out p.csv "${q[@]}"
variant net_fy_string.json "$network" '"fy": 435.0' '"fy": "435"'
expect "run --network: fy a string" 1 net_fy_string.json "cameras[0].fy" "$rt" run empty_ds --network net_fy_string.json --object "$cube" --object "$artefact" --out run2 "${q[@]}"
variant net_cx_null.json "$network" '"cx": 152.5' '"cx": null'
expect "read network: cx null (NaN)" 1 net_cx_null.json "cameras[0].cx" "$reader" network net_cx_null.json
variant net_dist6.json "$network" '[0, 0, 0, 0, 0]' '[0, 0, 0, 0, 0, 0]'
expect "read network: 6 distortion coefficients" 1 net_dist6.json "cameras[0].distortion" "$reader" network net_dist6.json
variant net_q.json "$network" '"q": [0.15788383507882042' '"q": [0.25'
expect "read network: quaternion not unit" 1 net_q.json "cameras[0].T_camera_world.q" "$reader" network net_q.json
variant net_nopose.json "$network" ', "T_camera_world": ' ', "pose": '
expect "calibrate --network: missing T_camera_world" 1 net_nopose.json "cameras[0].T_camera_world" "$rt" calibrate empty_ds --object "$cube" --network net_nopose.json --out n.json "${q[@]}"
variant net_model.json "$network" '"opencv"' '"fisheye"'
expect "read network: unknown camera model" 1 net_model.json "cameras[0].model" "$reader" network net_model.json
variant net_dup.json "$network" "$camera" "$camera, $camera"
expect "read network: duplicate camera id" 1 net_dup.json "cameras[1].id" "$reader" network net_dup.json
variant net_other.json "$network" '"id": "node1"' '"id": "node9"'
expect "track --network: the dataset's camera is not in it" 1 net_other.json "node1" "$rt" track empty_ds --network net_other.json --object "$cube" --out p.csv "${q[@]}"
variant net_none.json "$network" "$camera" ""
expect "simulate --network: no cameras" 1 net_none.json "cameras" "$rt" simulate s5 --network net_none.json "${q[@]}"
variant net_many.json "$network" "$camera" "$camera, $(repeat 1024 0 ', ')"
expect "read network: 1025 cameras" 1 net_many.json "1025" "$reader" network net_many.json
cp "$tmp/empty_ds/dataset.json" "$tmp/net_is_dataset.json"
expect "detect --network: a dataset file given" 1 net_is_dataset.json "format" "$rt" detect "$ds" --network net_is_dataset.json --out out_d.csv "${q[@]}"

echo "-- dataset (spec section 4)"
mkdir -p "$tmp/no_json"
expect "detect: a folder without dataset.json" 1 no_json/dataset.json "cannot open" "$rt" detect no_json --out out_d.csv "${q[@]}"
mkdir -p "$tmp/dir_json/dataset.json"
expect "track: dataset.json a directory" 1 dir_json/dataset.json "directory" "$rt" track dir_json --network net.json --object "$cube" --out p.csv "${q[@]}"
expect "detect: a CSV given as the dataset" 1 d.csv "not valid JSON" "$rt" detect d.csv --out d2.csv "${q[@]}"
variant ds_nocam/dataset.json "$dataset" '["node1"]' '[]'
expect "calibrate: no cameras" 1 ds_nocam/dataset.json "cameras" "$rt" calibrate ds_nocam --object "$cube" --out n.json "${q[@]}"
variant ds_dupcam/dataset.json "$dataset" '["node1"]' '["node1", "node1"]'
expect "read dataset: duplicate camera" 1 ds_dupcam/dataset.json "cameras[1]" "$reader" dataset ds_dupcam
variant ds_dotdot/dataset.json "$dataset" '["node1"]' '[".."]'
expect "read dataset: camera '..'" 1 ds_dotdot/dataset.json "cameras[0]" "$reader" dataset ds_dotdot/dataset.json
variant ds_order/dataset.json "$dataset" '{"frame": 1' '{"frame": 0'
expect "read dataset: frames not increasing" 1 ds_order/dataset.json "frames[1].frame" "$reader" dataset ds_order
variant ds_negframe/dataset.json "$dataset" '{"frame": 0' '{"frame": -1'
expect "read dataset: negative frame" 1 ds_negframe/dataset.json "frames[0].frame" "$reader" dataset ds_negframe/dataset.json
variant ds_bigframe/dataset.json "$dataset" '{"frame": 1' '{"frame": 3000000000'
expect "read dataset: frame beyond 2^31" 1 ds_bigframe/dataset.json "frames[1].frame" "$reader" dataset ds_bigframe/dataset.json
variant ds_floatframe/dataset.json "$dataset" '{"frame": 1' '{"frame": 1.5'
expect "read dataset: fractional frame" 1 ds_floatframe/dataset.json "frames[1].frame" "$reader" dataset ds_floatframe/dataset.json
variant ds_time/dataset.json "$dataset" '"time": 0.5' '"time": "0.5"'
expect "run: time a string" 1 ds_time/dataset.json "frames[1].time" "$rt" run ds_time --network net.json --object "$cube" --object "$artefact" --out run5 "${q[@]}"
variant ds_inftime/dataset.json "$dataset" '"time": 0.5' '"time": -1e999'
expect "read dataset: time -1e999 (beyond a double)" 1 ds_inftime/dataset.json "-1e999" "$reader" dataset ds_inftime/dataset.json
variant ds_noframes/dataset.json "$dataset" '"frames"' '"frame_list"'
expect "read dataset: missing frames" 1 ds_noframes/dataset.json "frames" "$reader" dataset ds_noframes/dataset.json
variant ds_pattern/dataset.json "$dataset" '{camera}/{frame:06d}.png' '{camera}/image.png'
expect "read dataset: image pattern without {frame}" 1 ds_pattern/dataset.json "images" "$reader" dataset ds_pattern/dataset.json
variant ds_placeholder/dataset.json "$dataset" '{frame:06d}' '{frame:6}'
expect "read dataset: unknown image placeholder" 1 ds_placeholder/dataset.json "images" "$reader" dataset ds_placeholder/dataset.json
variant ds_tag/dataset.json "$dataset" '"tags": {"position": 1}' '"tags": {"position": {"x": 1}}'
expect "read dataset: a tag value an object" 1 ds_tag/dataset.json "frames[0].tags.position" "$reader" dataset ds_tag/dataset.json
variant ds_tagkey/dataset.json "$dataset" '"tags": {"position": 1}' '"tags": {"pos;ition": 1}'
expect "read dataset: a tag key with ';'" 1 ds_tagkey/dataset.json "frames[0].tags" "$reader" dataset ds_tagkey/dataset.json
variant ds_many/dataset.json "$dataset" '"frames": [' '"frames": ['"$(repeat 999999 0 ',')"', '
expect "read dataset: 1000001 frames" 1 ds_many/dataset.json "1000001" "$reader" dataset ds_many/dataset.json
variant ds_manycams/dataset.json "$dataset" '["node1"]' '['"$(awk 'BEGIN { for (i = 0; i < 1025; ++i) printf "%s\"n%d\"", (i ? ", " : ""), i }')"']'
expect "read dataset: 1025 cameras" 1 ds_manycams/dataset.json "1025" "$reader" dataset ds_manycams/dataset.json
expect "read dataset: a folder without dataset.json" 1 no_json/dataset.json "cannot open" "$reader" dataset no_json/dataset.json

echo "-- images (spec section 4)"
head -c 2000 "$good_png" >"$tmp/truncated.png"
image_dataset img_trunc "$tmp/truncated.png"
expect "detect: a truncated PNG" 1 000000.png "000000.png" "$rt" detect img_trunc --out out_d.csv "${q[@]}"
head -c 5000 /dev/urandom >"$tmp/random.png"
image_dataset img_random "$tmp/random.png"
expect "track: random bytes as a PNG" 1 000000.png "000000.png" "$rt" track img_random --network net.json --object "$cube" --out p.csv "${q[@]}"
printf '' >"$tmp/empty.png"
image_dataset img_empty "$tmp/empty.png"
expect "detect: an empty image file" 1 000000.png "000000.png" "$rt" detect img_empty --out out_d.csv "${q[@]}"
image_dataset img_size "$good_png"
variant net_big_camera.json "$network" '[306, 256]' '[612, 512]'
expect "detect --network: an image of another size than its camera" 1 000000.png "306x256" "$rt" detect img_size --network net_big_camera.json --out out_d.csv "${q[@]}"
image_dataset img_dir "$good_png"
rm "$tmp/img_dir/node1/000000.png" && mkdir "$tmp/img_dir/node1/000000.png"
expect "track: a directory where an image is expected" 1 000000.png "000000.png" "$rt" track img_dir --network net.json --object "$cube" --out p.csv "${q[@]}"
printf '\x89\x50\x4e\x47\x0d\x0a\x1a\x0a\x00\x00\x00\x0d\x49\x48\x44\x52\x00\x01\x86\xa0\x00\x01\x86\xa0\x08\x00\x00\x00\x00\x8d\x39\x54\x14\x00\x00\x00\x0b\x49\x44\x41\x54\x78\x9c\x63\x60\x80\x00\x00\x00\x08\x00\x01\xb7\x58\x73\x95\x00\x00\x00\x00\x49\x45\x4e\x44\xae\x42\x60\x82' >"$tmp/bomb.png"
image_dataset img_bomb "$tmp/bomb.png"
expect "detect: a PNG claiming 100000 x 100000" 1 000000.png "100000x100000" "$rt" detect img_bomb --out out_d.csv "${q[@]}"
printf '\x89\x50\x4e\x47\x0d\x0a\x1a\x0a\x00\x00\x00\x0d\x49\x48\x44\x52\x00\x00\x00\x02\x00\x00\x00\x02\x08\x02\x00\x00\x00\xfd\xd4\x9a\x73\x00\x00\x00\x13\x49\x44\x41\x54\x78\x9c\x63\x10\x50\x30\x00\x22\x06\x87\x80\x04\x20\x02\x00\x0d\xfe\x02\xa1\x22\x35\x9b\x73\x00\x00\x00\x00\x49\x45\x4e\x44\xae\x42\x60\x82' >"$tmp/rgb.png"
image_dataset img_rgb "$tmp/rgb.png"
expect "track: an RGB image" 1 000000.png "single-channel" "$rt" track img_rgb --network net.json --object "$cube" --out p.csv "${q[@]}"

echo "-- detections log (spec section 6)"
printf '' >"$tmp/d_empty.csv"
expect "track --detections: empty file" 1 d_empty.csv "line 1" "$rt" track "$ds" --detections d_empty.csv --network net.json --object "$cube" --out p.csv "${q[@]}"
variant d_nou.csv "$detections" 'camera,frame,u,v' 'camera,frame,x,v'
expect "read detections: missing column u" 1 d_nou.csv "column u" "$reader" detections d_nou.csv
variant d_short.csv "$detections" ',180,0.95' ',180'
expect "track --detections: a row with too few fields" 1 d_short.csv "line 2" "$rt" track "$ds" --detections d_short.csv --network net.json --object "$cube" --out p.csv "${q[@]}"
variant d_text.csv "$detections" '100.5' '100.5px'
expect "read detections: a non-number in u" 1 d_text.csv "column u" "$reader" detections d_text.csv
variant d_nan.csv "$detections" '80.25' 'nan'
expect "read detections: v NaN" 1 d_nan.csv "column v" "$reader" detections d_nan.csv
variant d_huge.csv "$detections" '100.5' '1e400'
expect "read detections: u 1e400" 1 d_huge.csv "column u" "$reader" detections d_huge.csv
variant d_1e300.csv "$detections" '100.5' '1e300'
expect "read detections: u 1e300 (beyond 1e15)" 1 d_1e300.csv "column u" "$reader" detections d_1e300.csv
variant d_negframe.csv "$detections" 'node1,1,' 'node1,-1,'
expect "read detections: negative frame" 1 d_negframe.csv "column frame" "$reader" detections d_negframe.csv
variant d_bigframe.csv "$detections" 'node1,1,' 'node1,99999999999,'
expect "read detections: frame beyond 2^31" 1 d_bigframe.csv "column frame" "$reader" detections d_bigframe.csv
variant d_nocamera.csv "$detections" 'node1,1,' ',1,'
expect "read detections: empty camera" 1 d_nocamera.csv "column camera" "$reader" detections d_nocamera.csv
variant d_quality.csv "$detections" '0.95' '0.9x5'
expect "read detections: a non-number in quality" 1 d_quality.csv "column quality" "$reader" detections d_quality.csv
variant d_dupcol.csv "$detections" 'name,diameter_px' 'u,diameter_px'
expect "read detections: a duplicate column" 1 d_dupcol.csv "column u" "$reader" detections d_dupcol.csv
long_line d_long.csv $'camera,frame,u,v,name,diameter_px,peak,quality\nnode1,0,'
expect "track --detections: a line of 30 MB" 1 d_long.csv "line 2" "$rt" track "$ds" --detections d_long.csv --network net.json --object "$cube" --out p.csv "${q[@]}"
long_line d_longhead.csv 'camera,frame,'
expect "read detections: a header of 30 MB" 1 d_longhead.csv "line 1" "$reader" detections d_longhead.csv
{  # a bash string cannot hold a NUL byte: printf writes it
  printf '%s\n' "${detections%$'\n'*}"  # the header and the first row
  printf 'node1,1,101\000.5,80.75,,7.80,175,0.96\n'
} >"$tmp/d_nul.csv"
expect "read detections: a NUL byte in a row" 1 d_nul.csv "line 3: holds a NUL byte" "$reader" detections d_nul.csv
expect "track --detections: a JSON file given" 1 probe.json "starts with '{': this is an object file (JSON)" "$rt" track "$ds" --detections probe.json --network net.json --object "$cube" --out p.csv "${q[@]}"
mkdir -p "$tmp/d_dir.csv"
expect "track --detections: a directory" 1 d_dir.csv "directory" "$rt" track "$ds" --detections d_dir.csv --network net.json --object "$cube" --out p.csv "${q[@]}"

echo "-- pose log (spec section 7)"
tcp_args=(--tool artefact --reference cube --object "$cube" --out t.json --bootstrap 0 --quiet)
expect "tcp: no such pose log" 1 p_none.csv "cannot open" "$rt" tcp p_none.csv "${tcp_args[@]}"
printf '' >"$tmp/p_empty.csv"
expect "tcp: empty pose log" 1 p_empty.csv "line 1" "$rt" tcp p_empty.csv "${tcp_args[@]}"
variant p_nostatus.csv "$poses_good" ',status,' ',state,'
expect "read poses: missing column status" 1 p_nostatus.csv "column status" "$reader" pose_log p_nostatus.csv
variant p_short.csv "$poses_good" ',13,1,,' ',13,1,'
expect "read poses: a row with too few fields" 1 p_short.csv "line 2" "$reader" pose_log p_short.csv
variant p_text.csv "$poses_good" '1023.4418' '1023.4418mm'
expect "read poses: a non-number in x" 1 p_text.csv "column x" "$reader" pose_log p_text.csv
variant p_inf.csv "$poses_good" '0,0.000000,artefact' '0,inf,artefact'
expect "read poses: time infinite" 1 p_inf.csv "column time" "$reader" pose_log p_inf.csv
variant p_q.csv "$poses_good" '0.882949208' '0.782949208'
expect "tcp: quaternion not unit" 1 p_q.csv "column qw" "$rt" tcp p_q.csv "${tcp_args[@]}"
variant p_euler.csv "$poses_good" '15.118299' '25.118299'
expect "read poses: Euler angles and quaternion disagree" 1 p_euler.csv "column rx" "$reader" pose_log p_euler.csv
variant p_negframe.csv "$poses_good" $'\n0,0.000000,artefact' $'\n-1,0.000000,artefact'
expect "read poses: negative frame" 1 p_negframe.csv "column frame" "$reader" pose_log p_negframe.csv
variant p_tags.csv "$poses_good" 'position=1;repeat=1;direction=1' 'position;repeat=1;direction=1'
expect "read poses: a malformed tags field" 1 p_tags.csv "column tags" "$reader" pose_log p_tags.csv
variant p_count.csv "$poses_good" ',13,1,,' ',99999999999,1,,'
expect "read poses: an absurd target count" 1 p_count.csv "column targets" "$reader" pose_log p_count.csv
variant p_nostatus_value.csv "$poses_good" 'artefact,ok,' 'artefact,,'
expect "read poses: empty status" 1 p_nostatus_value.csv "column status" "$reader" pose_log p_nostatus_value.csv
long_line p_long.csv "$(head -n 1 "$ds/poses_truth.csv")"$'\n0,'
expect "tcp: a line of 30 MB" 1 p_long.csv "line 2" "$rt" tcp p_long.csv "${tcp_args[@]}"
expect "tcp: a JSON file given as the pose log" 1 tcp.json "this is a TCP report (JSON)" "$rt" tcp tcp.json "${tcp_args[@]}"
expect "tcp: a tool the log does not have" 1 poses_truth.csv "'probe'" "$rt" tcp "$ds/poses_truth.csv" --tool probe --out t.json --quiet

echo "-- truth (spec section 5)"
variant truth_trunc.json "$truth" '"image_points": [' '"image_po'
expect "read truth: truncated" 1 truth_trunc.json "not valid JSON" "$reader" truth truth_trunc.json
variant truth_fx.json "$truth" '"fx": 435.0' '"fx": -435.0'
expect "read truth: its network's focal negative" 1 truth_fx.json "network: cameras[0].fx" "$reader" truth truth_fx.json
variant truth_object.json "$truth" '"T_world_object": {"probe"' '"T_world_object": {"ghost"'
expect "read truth: a pose of an object it lacks" 1 truth_object.json "poses[0].T_world_object.ghost" "$reader" truth truth_object.json
variant truth_row.json "$truth" '["node1", 0, "probe/a", 150.25, 120.5, 8.4]' '["node1", 0, "probe/a", 150.25]'
expect "read truth: an image point of 4 values" 1 truth_row.json "image_points[0]" "$reader" truth truth_row.json
variant truth_rowframe.json "$truth" '["node1", 0,' '["node1", -3,'
expect "read truth: an image point's frame negative" 1 truth_rowframe.json "image_points[0][1]" "$reader" truth truth_rowframe.json
variant truth_filed.json "$truth" '"objects": {"probe"' '"objects": {"tool"'
expect "read truth: an object filed under another name" 1 truth_filed.json "objects.tool.name" "$reader" truth truth_filed.json

echo "-- TCP report and sphere estimate (spec section 8)"
variant tcp_short.json "$tcp_report" '"tcp": [-41.6, -174.3, -145.9], "sigma"' '"tcp": [-41.6, -174.3], "sigma"'
expect "read tcp: tcp of 2 values" 1 tcp_short.json "tcp" "$reader" tcp_report tcp_short.json
variant tcp_format.json "$tcp_report" 'retrotrack.tcp/1' 'retrotrack.tcp/2'
expect "read tcp: unknown format version" 1 tcp_format.json "format" "$reader" tcp_report tcp_format.json
variant tcp_methods_type.json "$tcp_report" '"methods": {"contact": {"tcp": [-41.6, -174.3, -145.9], "sigma": [0.004, 0.004, 0.006]}, "contact_sphere"' '"methods": 3, "x": {"contact_sphere"'
expect "read tcp: methods a number" 1 tcp_methods_type.json "methods" "$reader" tcp_report tcp_methods_type.json
variant tcp_nomethod.json "$tcp_report" '"method": "contact", ' ''
expect "read tcp: missing method" 1 tcp_nomethod.json "method" "$reader" tcp_report tcp_nomethod.json
variant tcp_sigma.json "$tcp_report" '"sigma": [0.004, 0.004, 0.006]}' '"sigma": [0.004, -0.004, 0.006]}'
expect "read tcp: a negative sigma" 1 tcp_sigma.json "methods.contact.sigma[1]" "$reader" tcp_report tcp_sigma.json
variant tcp_sphere.json "$tcp_report" '"sphere": [0.0, 0.0, 95.0]' '"sphere": [0.0, 95.0]'
expect "read tcp (sphere estimate): sphere of 2 values" 1 tcp_sphere.json "methods.contact_sphere.sphere" "$reader" tcp_report tcp_sphere.json
variant tcp_sphere_sigma.json "$tcp_report" '"sphere_sigma": [0.01, 0.01, 0.01]' '"sphere_sigma": [0.01, null, 0.01]'
expect "read tcp (sphere estimate): sphere_sigma null" 1 tcp_sphere_sigma.json "methods.contact_sphere.sphere_sigma[1]" "$reader" tcp_report tcp_sphere_sigma.json
variant tcp_group_tags.json "$tcp_report" '"tags": {"position": 1}' '"tags": {"position": [1]}'
expect "read tcp: a group's tag an array" 1 tcp_group_tags.json "groups[0].tags.position" "$reader" tcp_report tcp_group_tags.json

echo "-- network check (spec section 10)"
variant check_moved.json "$check" '"moved": false' '"moved": "no"'
expect "read check: moved a string" 1 check_moved.json "cameras[0].moved" "$reader" network_check check_moved.json
variant check_dt.json "$check" '"dt_mm": 0.004' '"dt_mm": -0.004'
expect "read check: negative dt_mm" 1 check_dt.json "cameras[0].dt_mm" "$reader" network_check check_dt.json
variant check_dup.json "$check" '"id": "node2"' '"id": "node1"'
expect "read check: duplicate camera" 1 check_dup.json "cameras[1].id" "$reader" network_check check_dup.json
variant check_noref.json "$check" '"reference": "net.json", ' ''
expect "read check: missing reference" 1 check_noref.json "reference" "$reader" network_check check_noref.json
variant check_rms.json "$check" '"rms_px_after": 0.030' '"rms_px_after": null'
expect "read check: rms_px_after null" 1 check_rms.json "cameras[0].rms_px_after" "$reader" network_check check_rms.json

echo "-- TUM trajectory (spec section 11)"
variant tum_short.tum "$tum" '0.9 0.0 0.5 0.0 0.0 0.0 1.0' '0.9 0.0 0.5 0.0 0.0 0.0'
expect "read tum: a line of 7 numbers" 1 tum_short.tum "line 2" "$reader" tum tum_short.tum
variant tum_long.tum "$tum" '0.9 0.0 0.5 0.0 0.0 0.0 1.0' '0.9 0.0 0.5 0.0 0.0 0.0 1.0 7'
expect "read tum: a line of 9 numbers" 1 tum_long.tum "line 2" "$reader" tum tum_long.tum
variant tum_q.tum "$tum" '0.0 0.0 0.0 1.0' '0.0 0.0 0.0 2.0'
expect "read tum: quaternion not unit" 1 tum_q.tum "line 2" "$reader" tum tum_q.tum
variant tum_nan.tum "$tum" '0.333333 0.9' '0.333333 nan'
expect "read tum: NaN translation" 1 tum_nan.tum "line 3" "$reader" tum tum_nan.tum
long_line tum_30mb.tum $'# a trajectory\n0.0 '
expect "read tum: a line of 30 MB" 1 tum_30mb.tum "line 2" "$reader" tum tum_30mb.tum
mkdir -p "$tmp/tum_dir.tum"
expect "read tum: a directory" 1 tum_dir.tum "directory" "$reader" tum tum_dir.tum

echo "-- options (spec section 9: exit 2)"
expect "detect: an unknown option" 2 "--bogus" "--bogus" "$rt" detect "$ds" --out out_d.csv --bogus
expect "detect: --threads -1" 2 "--threads" "--threads" "$rt" detect "$ds" --out out_d.csv --threads -1 --quiet
expect "track: --threads 100000" 2 "threads" "100000" "$rt" track empty_ds --network net.json --object "$cube" --out p.csv --threads 100000 --quiet
expect "track: --frames 5:a" 2 "--frames" "--frames" "$rt" track empty_ds --network net.json --object "$cube" --out p.csv --frames 5:a "${q[@]}"
expect "track: --relative without ':'" 2 "--relative" "--relative" "$rt" track empty_ds --network net.json --object "$cube" --out p.csv --relative cube "${q[@]}"
expect "tcp: unknown --method" 2 "--method" "nonsense" "$rt" tcp "$ds/poses_truth.csv" --tool artefact --method nonsense --out t.json --quiet
expect "tcp: --expected of 2 values" 2 "--expected" "--expected" "$rt" tcp "$ds/poses_truth.csv" --tool artefact --expected 1,2 --out t.json --quiet
expect "simulate: --cameras 0" 2 "--cameras" "--cameras" "$rt" simulate s6 --cameras 0
expect "calibrate: --world nonsense" 2 "--world" "--world" "$rt" calibrate empty_ds --object "$cube" --world nonsense --out n.json "${q[@]}"
expect "run: --network and --calibration" 2 "--network" "--calibration" "$rt" run empty_ds --network net.json --calibration empty_ds --object "$cube" --object "$artefact" --out run9 "${q[@]}"
expect "read: unknown kind" 2 "KIND" "image" "$reader" image probe.json

echo "$cases cases, $failed failed"
for name in "${failed_names[@]}"; do echo "  failed: $name"; done
[ "$failed" = 0 ]
