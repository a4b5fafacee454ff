"""Process memory readings for the benchmarks (Linux /proc)."""

from __future__ import annotations


def rss_mb() -> float:
    """Resident set size of this process in MiB (NaN where /proc is unavailable)."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float("nan")
