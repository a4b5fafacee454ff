#!/usr/bin/env bash
# The README's test command: set everything up, lint, run the whole suite.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash scripts/bootstrap.sh
.venv/bin/python -m ruff check .
exec .venv/bin/python -m pytest "$@"
