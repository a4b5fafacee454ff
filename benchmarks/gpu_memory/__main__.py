"""``python -m benchmarks.gpu_memory``: see :mod:`.benchmark`."""

from .benchmark import main

main()
