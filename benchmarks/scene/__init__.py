"""Scene benchmark: ADFs planned for a camera against one level for the whole scene (see benchmark.py)."""
