#!/usr/bin/env bash
# Create (or refresh) the project environment in .venv/ at the repository root, from nothing.
#   bash scripts/setup.sh            # idempotent: reinstalls only when requirements or setup.py changed
# Afterwards .venv/bin/stmot is the command line and .venv/bin/python -m pytest runs the tests.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
venv="$root/.venv"
py=${PYTHON:-python3}

stamp_src=$(cat requirements.txt setup.py scripts/setup.sh | sha256sum | cut -d' ' -f1)
if [ -f "$venv/.stmot-setup" ] && [ "$(cat "$venv/.stmot-setup")" = "$stamp_src" ]; then
  exit 0
fi

if [ ! -x "$venv/bin/python" ]; then
  echo "setup: creating $venv" >&2
  "$py" -m venv "$venv"
fi
pip=("$venv/bin/python" -m pip --disable-pip-version-check -q)
"${pip[@]}" install --upgrade pip >/dev/null
echo "setup: installing Python dependencies" >&2
"${pip[@]}" install -r requirements.txt
# TrackEval's metadata pulls in the GUI build of OpenCV (opencv-python), which clashes with the headless one
# over the cv2 package; its metric code needs only numpy and scipy, so it is installed without dependencies.
"${pip[@]}" install --no-deps "trackeval==1.3.0"
"${pip[@]}" install --no-deps -e .
"$venv/bin/python" -c "import cv2, numpy, scipy, trackeval, stmot_ros.core.tracker" >/dev/null
echo "$stamp_src" > "$venv/.stmot-setup"
echo "setup: ready ($venv)" >&2
