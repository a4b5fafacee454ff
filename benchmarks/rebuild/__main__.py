"""``python -m benchmarks.rebuild``: see :mod:`.benchmark`."""

from .benchmark import main

main()
