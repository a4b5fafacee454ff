"""``python -m benchmarks.batch``: see :mod:`.benchmark`."""

from .benchmark import main

main()
