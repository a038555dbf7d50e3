#!/usr/bin/env bash
# The test suite: system packages (when root and missing), .venv, then pytest.
set -euo pipefail
cd "$(dirname "$0")"
need=()
command -v check_urdf >/dev/null 2>&1 || need+=(liburdfdom-tools)
command -v chromium >/dev/null 2>&1 || need+=(chromium)  # the viewer's browser test (headless, SwiftShader WebGL)
if [ "${#need[@]}" -gt 0 ] && [ "$(id -u)" = 0 ]; then
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}" >/dev/null
fi
KEXTRAS="${KEXTRAS:-test,validate,panda}" source scripts/env.sh
ruff check src tests benchmarks scripts viz
ruff format --check src tests benchmarks scripts viz
mypy  # the configuration is in pyproject.toml ([tool.mypy])
python -m pytest "$@"
