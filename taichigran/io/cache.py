"""The user's cache directory of taichigran: the benchmark's packings, the measured run speeds
behind the cost estimates, the Vulkan probe's answer. ``TAICHIGRAN_CACHE`` when set (the test
suite gives each session its own), else ``$XDG_CACHE_HOME/taichigran``, else
``~/.cache/taichigran``."""

from __future__ import annotations

import os


def cache_dir() -> str:
    """The cache directory (not created here: whoever writes a file in it creates it)."""
    return os.environ.get("TAICHIGRAN_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "taichigran")
