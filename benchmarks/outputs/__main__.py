"""``python -m benchmarks.outputs``: see :mod:`.benchmark`."""

from .benchmark import main

main()
