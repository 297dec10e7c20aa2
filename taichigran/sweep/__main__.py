"""``python -m taichigran.sweep``: the same as ``taichigran sweep``."""

import sys

from .command import main

sys.exit(main())
