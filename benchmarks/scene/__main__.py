"""``python -m benchmarks.scene``: see :mod:`.benchmark`."""

from .benchmark import main

main()
