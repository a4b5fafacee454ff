#!/usr/bin/env bash
# The README's test command: set everything up, lint, run the whole suite.
# The Blender background cases (tests/blender) run once per tested Blender:
# 4.5 LTS, 5.2 LTS and 5.3 (on Vulkan, and the cases that draw once more on
# OpenGL), each from its own virtual environment made by the bootstrap; a
# missing one is a failure here, not a skip.
#   bash scripts/test.sh                          everything, every Blender
#   ADF_BLENDER=4.5 bash scripts/test.sh tests/blender   one Blender's cases
#   ADF_BLENDER_JOBS=1 bash scripts/test.sh       cases one at a time (default: 2 in parallel)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash scripts/bootstrap.sh
.venv/bin/python -m ruff check .
export ADF_REQUIRE_BLENDERS=1
exec .venv/bin/python -m pytest "$@"
