#!/usr/bin/env python
"""The interactive sandbox: a GGUI window running a preset live (same as ``taichigran sandbox``).

    python apps/sandbox.py presets/quick.toml [--set particles.count=800] [--console] [--out DIR]

Keys: Space pause, N step, S start shaking, T tap, M motion kind, O pour, I intruder, W save as
run, P screenshot, V video, C colour mode, X cut plane, R reset, arrows / left-drag orbit, + -
zoom, Esc quit; click a sphere to pick it, right-click to remove the spheres around it. See
docs/sandbox.md and taichigran/sandbox/window.py.
"""

import sys

from taichigran.cli import main

if __name__ == "__main__":
    sys.exit(main(["sandbox"] + sys.argv[1:]))
