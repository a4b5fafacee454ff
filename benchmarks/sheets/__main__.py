"""``python -m benchmarks.sheets``: see :mod:`.study`."""

from .study import main

main()
