# Sourced by run.sh and test.sh: make .venv (once) and install the package with its extras.
# KEXTRAS selects the extras (run.sh: viewer; test.sh: test,validate,panda);
# K1207_VENV overrides the location.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="${K1207_VENV:-$here/.venv}"
extras="${KEXTRAS:-test,validate,panda}"
stamp="$venv/.k1207-installed-$(echo "$extras" | tr ',' '-')"
if [ ! -f "$stamp" ] || [ "$here/pyproject.toml" -nt "$stamp" ]; then
  echo "installing k1207[$extras] into $venv (pip; once, about a minute on first use)…" >&2
  if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
  fi
  "$venv/bin/python" -m pip install --quiet --upgrade pip 2>/dev/null
  "$venv/bin/python" -m pip install --quiet -e "$here[$extras]"
  touch "$stamp"
fi
export PATH="$venv/bin:$PATH"
