# Sourced by the scripts beside it: creates or reuses .venv/ at the repository
# root and installs the package with its pinned dependencies (constraints.txt).
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
VENV="$ROOT/.venv"
if [ ! -x "$VENV/bin/python" ]; then
  PY=$(command -v python3.11 || command -v python3)
  "$PY" -m venv "$VENV"
fi
STAMP="$VENV/.aslip-installed"
PKG="$ROOT/aslip_planner_ros"
WANT=$(cat "$ROOT/constraints.txt" "$PKG/setup.py" | sha256sum | cut -d' ' -f1)
if [ "$(cat "$STAMP" 2>/dev/null || true)" != "$WANT" ]; then
  echo "installing pinned dependencies into $VENV ..." >&2
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check \
    -c "$ROOT/constraints.txt" --config-settings editable_mode=compat \
    -e "$PKG[ros,build,test,cluster]"
  echo "$WANT" >"$STAMP"
fi
# The interface package (aslip_planner_interfaces), built into the venv itself.
"$VENV/bin/python" "$ROOT/scripts/build_interfaces.py"
export PATH="$VENV/bin:$PATH"
cd "$ROOT"
