"""``python -m benchmarks.view_row``: see :mod:`.benchmark`."""

from .benchmark import main

main()
