#!/usr/bin/env bash
# Make (or refresh) .venv at the repository root with the pinned dependencies and this
# package installed editable, so `dogclutch`, `sim_node`, ... are in .venv/bin.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
venv="$root/.venv"
stamp="$venv/.requirements.sha"
want=$(cat "$root/requirements.txt" "$root/setup.py" | sha256sum | cut -d' ' -f1)
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  "$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$root/requirements.txt"
  "$venv/bin/python" -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e "$root"
  # setup.cfg puts the executables in lib/dogclutch_ros, where `ros2 run` looks in a colcon
  # workspace; link them into .venv/bin too.
  for exe in "$venv"/lib/dogclutch_ros/*; do
    ln -sf "$exe" "$venv/bin/$(basename "$exe")"
  done
  echo "$want" > "$stamp"
fi
