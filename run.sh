#!/usr/bin/env bash
# The main job: set up .venv on first use, print the kinematics summary of a sample configuration,
# and write the viewer page of the same configuration (arm, SEW plane, vertical plane, ψ) to out/k1207.html.
set -euo pipefail
KEXTRAS="${KEXTRAS:-test}" source "$(dirname "$0")/scripts/env.sh"
k1207 fk "$@"
# the viewer takes the configuration options of fk (--q, --deg, --zero-offset), not --json
view=()
while [ "$#" -gt 0 ]; do
  case "$1" in
    --q) view+=("$1" "$2"); shift ;;
    --q=*|--deg|--zero-offset) view+=("$1") ;;
  esac
  shift
done
page="$(cd "$(dirname "$0")" && pwd)/out/k1207.html"
{  # on stderr, so that stdout stays the summary alone (e.g. with --json)
  echo
  echo "== viewer page (standalone, no server) =="
  k1207 view --html "$page" ${view[@]+"${view[@]}"}
  echo "open $page in a browser; for a live viewer on 127.0.0.1: k1207 view"
} >&2
