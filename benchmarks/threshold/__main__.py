"""``python -m benchmarks.threshold``: see :mod:`.study`."""

from .study import main

main()
