"""Running a benchmark's helper process and reading the JSON document it prints last."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

from .provenance import ROOT


def run_json(args: list, timeout: float, cwd: Path | str = ROOT, env: dict | None = None) -> dict:
    """Run ``args`` and return the JSON document at the end of its output (one line, or an indented block that
    starts with ``{``); RuntimeError with the last lines of its stderr if it fails."""
    proc = subprocess.run([str(a) for a in args], cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, args))} failed: {proc.stderr.strip().splitlines()[-3:]}")
    lines = proc.stdout.strip().splitlines()
    start = max(i for i, line in enumerate(lines) if line.startswith("{"))
    return json.loads("\n".join(lines[start:]))
