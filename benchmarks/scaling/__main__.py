"""``python -m benchmarks.scaling``: see :mod:`.benchmark`."""

from .benchmark import main

main()
