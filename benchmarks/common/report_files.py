"""Writing a benchmark's committed pair of files: the JSON document and its Markdown report."""

from __future__ import annotations

import json
from pathlib import Path


def write_report(out: str | Path, stem: str, doc: dict, text: str) -> None:
    """Write ``out/stem.json`` (``doc``) and ``out/stem.md`` (``text``), making the folder; print ``text``."""
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{stem}.json").write_text(json.dumps(doc, indent=1))
    (folder / f"{stem}.md").write_text(text)
    print(text)
