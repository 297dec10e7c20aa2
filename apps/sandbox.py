#!/usr/bin/env python
"""The interactive sandbox: a GGUI window running a preset live (same as ``taichigran sandbox``).

    python apps/sandbox.py presets/quick.toml [--set particles.count=800] [--size 1280x800]

Keys: Space pause, N step, S start shaking, R reset, C colour mode, X cut plane, P screenshot,
arrows / left-drag orbit, + - zoom, Esc quit; the presets window (top right) switches to another
bundled preset, the plots (lower left) show phi(t) and the kinetic energy live. See
taichigran/app/sandbox.py.
"""

import sys

from taichigran.cli import main

if __name__ == "__main__":
    sys.exit(main(["sandbox"] + sys.argv[1:]))
