#!/usr/bin/env bash
# The main job: set up .venv on first use, then print the kinematics summary of a sample configuration.
set -euo pipefail
KEXTRAS="${KEXTRAS:-test}" source "$(dirname "$0")/scripts/env.sh"
k1207 fk "$@"
