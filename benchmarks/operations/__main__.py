"""``python -m benchmarks.operations``: see :mod:`.benchmark`."""

from .benchmark import main

main()
