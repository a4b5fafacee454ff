#!/usr/bin/env bash
# The README's main job, on the newest Blender (.venv: bpy 5.3.1): set
# everything up, build the Blender extension zips, install the one for this
# platform and Python into a throw-away Blender user repository, build
# Suzanne's ADF with the Build ADF operator, save out/demo.blend and write the overlay's
# pictures to out/ (scripts/blender_demo.py; extra arguments go to it, e.g.
# --level 7 --size 384).
#
#   bash scripts/demo.sh --core [args]   the core-library job instead: a surface
#                                        ADF of a generated torus and its stats
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash scripts/bootstrap.sh
mkdir -p out
if [[ "${1:-}" == "--core" ]]; then
  shift
  exec .venv/bin/python -m adf_addon build demo:torus -o out/demo-torus.npz --kind surface --max-level 7 "$@"
fi
# Wheels are cached in wheels/: only the first run downloads them (pip).
.venv/bin/python scripts/build_extension.py
exec .venv/bin/python scripts/blender_demo.py --out out "$@"
