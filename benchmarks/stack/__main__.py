"""``python -m benchmarks.stack``: see :mod:`.benchmark`."""

from .benchmark import main

main()
