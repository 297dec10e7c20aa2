"""``python -m taichigran.cli``: the same as the ``taichigran`` command."""

import sys

from . import main

sys.exit(main())
