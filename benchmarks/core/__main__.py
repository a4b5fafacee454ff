"""``python -m benchmarks.core``: see :mod:`.benchmark`."""

from .benchmark import main

main()
