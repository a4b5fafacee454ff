"""The command line every interleaved-rounds benchmark takes: ``--quick``, ``--rounds N``, ``--out DIR``."""

from __future__ import annotations

import argparse
from pathlib import Path

from .provenance import ROOT, git_revision, machine, versions


def rounds_arguments(name: str, doc: str, quick: str, rounds: int, argv=None) -> argparse.Namespace:
    """Parse ``python -m benchmarks.<name>``'s arguments; ``quick`` says what ``--quick`` runs instead."""
    ap = argparse.ArgumentParser(prog=f"python -m benchmarks.{name}", description=doc.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help=f"{quick} (run by the tests)")
    ap.add_argument("--rounds", type=int, default=rounds, help=f"interleaved rounds (default {rounds})")
    ap.add_argument("--out", default=str(Path(ROOT) / "docs" / "benchmarks"), help="folder for the .json/.md")
    return ap.parse_args(argv)


def provenance() -> dict:
    """The header every report's document starts with: git revision, machine, package versions."""
    return {"git": git_revision(), "machine": machine(), "versions": versions()}
