"""``python -m benchmarks.cracks``: see :mod:`.study`."""

from .study import main

main()
