"""``python -m benchmarks.render``: see :mod:`.benchmark`."""

from .benchmark import main

main()
