"""The test extra's interchange packages (ovito, MDAnalysis, gsd): a test module skips without
them, except in CI (TAICHIGRAN_REQUIRE_EXTRAS=1), where a missing one fails."""

import importlib
import os

import pytest

HINT = "install the test extra: pip install -e '.[test]'"


def require(module: str):
    """The imported ``module``; skips the calling test module when it is missing, outside CI."""
    if os.environ.get("TAICHIGRAN_REQUIRE_EXTRAS") == "1":
        return importlib.import_module(module)
    return pytest.importorskip(module, reason=f"{module} is not installed: {HINT}")
