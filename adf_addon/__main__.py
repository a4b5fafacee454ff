"""``python -m adf_addon``: the command line."""

import sys

from .cli.main import main

sys.exit(main())
