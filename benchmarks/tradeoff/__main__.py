"""``python -m benchmarks.tradeoff``: see :mod:`.benchmark`."""

from .benchmark import main

main()
