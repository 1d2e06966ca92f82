#!/usr/bin/env bash
# Create the project's virtual environment and install the project into it.
#   scripts/bootstrap.sh [PYTHON] [VENV]
# PYTHON defaults to python3.12; when that command does not run (e.g. a pyenv shim
# whose version is not selected) the newest pyenv-installed interpreter of the same
# version is used instead.
set -euo pipefail
PY=${1:-python3.12}
VENV=${2:-.venv}

resolve_python() {
  local want=$1
  if "$want" -c 'import sys' >/dev/null 2>&1; then echo "$want"; return 0; fi
  local ver=${want#python}
  local root=${PYENV_ROOT:-$HOME/.pyenv}
  local cand
  cand=$(ls -d "$root"/versions/"$ver"*/bin/"$want" 2>/dev/null | sort -V | tail -n 1 || true)
  if [ -n "$cand" ] && "$cand" -c 'import sys' >/dev/null 2>&1; then echo "$cand"; return 0; fi
  return 1
}

if ! PYBIN=$(resolve_python "$PY"); then
  echo "error: cannot run '$PY' (set PYTHON=..., e.g. make test PYTHON=python3.13)" >&2
  exit 1
fi
if ! "$PYBIN" -c 'import sys; sys.exit(sys.version_info < (3, 12))'; then
  echo "error: $PYBIN is $("$PYBIN" -V 2>&1); cfpeek needs Python >= 3.12" >&2
  exit 1
fi
echo "bootstrap: $("$PYBIN" -V) -> $VENV"
if [ ! -x "$VENV/bin/python" ]; then
  "$PYBIN" -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install --quiet --upgrade pip >/dev/null 2>&1 || true
"$VENV/bin/python" -m pip install --quiet -e ".[test]"
# check that the FE stack imports the way the library imports it
"$VENV/bin/python" -c 'import micro.fe as d; print("bootstrap: DOLFINx", d.dolfinx.__version__)'
touch "$VENV/.installed"
