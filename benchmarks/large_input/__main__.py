"""``python -m benchmarks.large_input``: see :mod:`.benchmark`."""

from .benchmark import main

main()
