# Sourced by the acceptance scripts: a rendered dataset kept between runs,
# and the check of a script's inputs.
#
# fresh_dataset_dir OUT
#   Clears OUT for a new render when it is a dataset or empty; exits 2 if not.
#
# parse_render_args DEFAULT_SCENES ARG...
#   The common command line (RETROTRACK RENDERER SCORER OUT_DIR [--scenes N]
#   [--seed S]) into retrotrack, renderer, scorer, out, scenes and seed.
#
# require_inputs RETROTRACK PYTHON FILE...
#   Exits the script with 2 (naming what is wrong; $me names the script)
#   unless RETROTRACK and PYTHON are executable and every FILE exists.
#
# render_stamp ARG... -- FILE...
#   Prints the stamp of a render_views.py render made with ARGs from FILEs
#   (the renderer first, then its inputs): the options, then the files'
#   hashes, the renderer's modules beside it (plate_scene.py) included.
#   Scripts that render the same dataset make the same stamp, so one render
#   serves them all.
#
# render_cached DS STAMP FILE... -- COMMAND...
#   Runs COMMAND (which renders into DS) unless DS holds every FILE and
#   DS/../render.stamp equals STAMP (what made it: the render options and the
#   hashes of the renderer and its inputs). Only ever deletes something that
#   looks like a dataset (or an empty folder). Exits the script with 2 when
#   DS is something else, 1 when rendering fails; $me names the script.
render_cached() {
  local ds=$1 stamp=$2
  shift 2
  local stamp_file
  stamp_file="$(dirname "$ds")/render.stamp"
  local fresh=1
  while [ "$1" != "--" ]; do
    [ -f "$ds/$1" ] || fresh=0
    shift
  done
  shift
  if [ $fresh -eq 1 ] && [ -f "$stamp_file" ] && [ "$(cat "$stamp_file")" = "$stamp" ]; then
    echo "== dataset $ds is up to date (render.stamp), not rendering again"
    return 0
  fi
  fresh_dataset_dir "$ds"
  rm -f -- "$stamp_file"
  echo "== $(basename "$2") $ds ${*:4}"
  local start
  start=$(date +%s)
  "$@" || {
    echo "$me: rendering failed" >&2
    exit 1
  }
  echo "   render took $(( $(date +%s) - start )) s"
  printf '%s\n' "$stamp" > "$stamp_file"
}

render_stamp() {
  local args=()
  while [ "$1" != "--" ]; do
    args+=("$1")
    shift
  done
  shift
  # The renderer's own modules count as inputs too (plate_scene.py).
  local modules=()
  [ -f "$(dirname "$1")/plate_scene.py" ] && modules+=("$(dirname "$1")/plate_scene.py")
  printf 'render_views.py %s\n%s' "${args[*]}" \
    "$(sha256sum "$@" "${modules[@]}" | awk '{print $1}' | tr '\n' ' ')"
}

# fresh_dataset_dir OUT
#   Removes OUT so that a script can render into it afresh, but only when it
#   looks like a dataset (it holds dataset.json) or is an empty folder; exits
#   the script with 2 otherwise ($me names the script).
fresh_dataset_dir() {
  local out=$1
  [ -e "$out" ] || return 0
  if [ -f "$out/dataset.json" ] || [ -z "$(ls -A "$out" 2>/dev/null)" ]; then
    rm -rf -- "$out"
  else
    echo "$me: $out exists and is not a dataset; not overwriting it" >&2
    exit 2
  fi
}

# parse_render_args DEFAULT_SCENES ARG...
#   The acceptance scripts' common command line, RETROTRACK RENDERER SCORER
#   OUT_DIR [--scenes N] [--seed S]: sets retrotrack, renderer, scorer, out,
#   scenes (DEFAULT_SCENES unless given) and seed (1); calls the script's
#   usage (exit 2) on anything else and exits 2 when N is not a positive
#   integer or S not a non-negative one ($me names the script).
parse_render_args() {
  scenes=$1
  shift
  [ $# -ge 4 ] || usage
  retrotrack=$1
  renderer=$2
  scorer=$3
  out=$4
  shift 4
  seed=1
  while [ $# -gt 0 ]; do
    case "$1" in
      --scenes) [ $# -ge 2 ] || usage; scenes=$2; shift 2 ;;
      --seed) [ $# -ge 2 ] || usage; seed=$2; shift 2 ;;
      *) usage ;;
    esac
  done
  case "$scenes" in ''|*[!0-9]*|0|00*) echo "$me: --scenes $scenes is not a positive integer" >&2; exit 2 ;; esac
  case "$seed" in ''|*[!0-9]*) echo "$me: --seed $seed is not a non-negative integer" >&2; exit 2 ;; esac
}

require_inputs() {
  local retrotrack=$1 python=$2
  shift 2
  local f
  for f in "$@"; do
    if [ ! -f "$f" ]; then
      echo "$me: $f not found" >&2
      exit 2
    fi
  done
  if [ ! -x "$retrotrack" ]; then
    echo "$me: retrotrack binary $retrotrack is not executable" >&2
    exit 2
  fi
  if [ ! -x "$python" ]; then
    echo "$me: Python interpreter $python not found" >&2
    exit 2
  fi
}
