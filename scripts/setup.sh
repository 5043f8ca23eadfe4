#!/usr/bin/env bash
# Idempotent set-up: system libraries, the .venv virtual environment, the package with pinned deps.
set -euo pipefail
cd "$(dirname "$0")/.."

need_apt=()
ldconfig -p | grep -q 'libusb-1.0.so.0' || need_apt+=(libusb-1.0-0)      # Open3D
ldconfig -p | grep -q 'libGL.so.1' || need_apt+=(libgl1)                 # Open3D
ldconfig -p | grep -q 'libgomp.so.1' || need_apt+=(libgomp1)             # Open3D, torch
command -v git >/dev/null || need_apt+=(git)                             # DVC, lineage
if [ ${#need_apt[@]} -gt 0 ]; then
  SUDO=""; [ "$(id -u)" = 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${need_apt[@]}" >/dev/null
fi

PY=${PYTHON:-python3.11}
command -v "$PY" >/dev/null || PY=python3
"$PY" -c 'import sys; assert sys.version_info[:2] == (3, 11), "rndf needs Python 3.11"'
[ -x .venv/bin/python ] || "$PY" -m venv .venv

stamp=.venv/.rndf-installed
want=$(sha256sum pyproject.toml | cut -d' ' -f1)
if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  .venv/bin/python -m pip install -q --upgrade pip
  # torch first, by exact version: its CPU build; an unpinned torch would pull a CUDA build
  .venv/bin/python -m pip install -q "torch==2.13.0"
  .venv/bin/python -m pip install -q -e ".[dev,cluster]"
  echo "$want" > "$stamp"
fi

# the DVC store this checkout pushes to and pulls from (.dvc/config names a default beside the repository)
if [ -n "${RNDF_DVC_REMOTE:-}" ]; then
  .venv/bin/dvc remote modify --local storage url "$RNDF_DVC_REMOTE"
fi
