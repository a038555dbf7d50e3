#!/usr/bin/env bash
# The main job: set up .venv on first use (the package with its 'viewer' extra, nothing for tests),
# print the kinematics summary of a configuration, and write the viewer page of the same
# configuration (arm, SEW plane, vertical plane, ψ) to out/<arm>.html.
set -euo pipefail
usage() {
  cat <<'TXT'
usage: bash run.sh [k1207 fk options]

Prints `k1207 fk` for the given options (default: the K-1207 at its sample configuration) and
writes the viewer page of the same arm and configuration: out/k1207.html, out/panda.html with
--panda, out/urdf-arm.html with --urdf. --json changes only the summary. The first run makes
.venv and installs k1207 with its 'viewer' extra ('panda' too with --panda; K1207_VENV: another place).

examples:
  bash run.sh
  bash run.sh --q -0.3,0.5,0,1.2,0,0.4,0 --json
  bash run.sh --panda
TXT
  if command -v k1207 >/dev/null 2>&1; then
    echo
    echo "options of k1207 fk:"
    k1207 fk --help | sed -n '/^options:/,$p'
  fi
}
for arg in "$@"; do
  case "$arg" in -h|--help) usage; exit 0 ;; esac
done
extras=viewer
for arg in "$@"; do
  case "$arg" in --panda) extras=viewer,panda ;; esac  # the Panda's model comes from example-robot-data
done
KEXTRAS="${KEXTRAS:-$extras}" source "$(dirname "$0")/scripts/env.sh"
k1207 fk "$@"
# the viewer takes every option of fk except --json
view=()
name=k1207
for arg in "$@"; do
  case "$arg" in
    --json) ;;
    --panda) view+=("$arg"); name=panda ;;
    --urdf|--urdf=*) view+=("$arg"); name=urdf-arm ;;
    *) view+=("$arg") ;;
  esac
done
mkdir -p "$(cd "$(dirname "$0")" && pwd)/out"
page="$(cd "$(dirname "$0")" && pwd)/out/$name.html"
{  # on stderr, so that stdout stays the summary alone (e.g. with --json)
  echo
  echo "== viewer page (standalone, no server) =="
  k1207 view --html "$page" ${view[@]+"${view[@]}"}
  echo "open $page in a browser; for a live viewer on 127.0.0.1: k1207 view"
} >&2
