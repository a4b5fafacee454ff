#!/usr/bin/env bash
# The README's main job on a built-in default: set everything up, build a
# surface ADF of a generated torus and print its stats.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash scripts/bootstrap.sh
mkdir -p out
.venv/bin/python -m adf_addon build demo:torus -o out/demo-torus.npz --kind surface --max-level 7 "$@"
