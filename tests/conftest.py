"""Session-wide settings of the test suite."""

import os

import pytest


def pytest_configure(config):
    """The environment of the suite's runs (in-process and subprocesses alike). They record
    their speed (taichigran.run.plan.record_throughput) in a cache of their own, not in the
    user's ~/.cache/taichigran: the tiny systems of the tests would otherwise feed the cost
    estimates of the user's real runs."""
    if "TAICHIGRAN_CACHE" not in os.environ:
        import tempfile

        os.environ["TAICHIGRAN_CACHE"] = tempfile.mkdtemp(prefix="taichigran-test-cache-")
    # The suite builds hundreds of small engines and compiling their kernels is most of its time:
    # compile them without Taichi's advanced IR optimization (3x quicker, bitwise the same results;
    # taichigran.engine.runtime). The runs started as subprocesses inherit it.
    os.environ.setdefault("TAICHIGRAN_QUICK_COMPILE", "1")
    # One offline cache per pytest-xdist worker (kept on, as in use): two workers sharing Taichi's
    # cache fail to take its lock and skip writing it.
    worker = os.environ.get("PYTEST_XDIST_WORKER")
    if worker and "TI_OFFLINE_CACHE_FILE_PATH" not in os.environ:
        os.environ["TI_OFFLINE_CACHE_FILE_PATH"] = os.path.join(os.path.expanduser("~"), ".cache", "taichi", f"ticache-{worker}")


def pytest_sessionstart(session):
    """In CI (TAICHIGRAN_REQUIRE_LAMMPS=1) the LAMMPS cross-checks must run, not skip."""
    if os.environ.get("TAICHIGRAN_REQUIRE_LAMMPS") == "1":
        from taichigran.io.lammps import INSTALL_HINT, lammps_available

        if not lammps_available():
            raise pytest.UsageError(f"TAICHIGRAN_REQUIRE_LAMMPS=1 but LAMMPS cannot be loaded: {INSTALL_HINT}")


@pytest.fixture
def rng():
    """A seeded numpy random generator."""
    import numpy as np

    return np.random.default_rng(12345)


@pytest.fixture(scope="session", autouse=True)
def taichi_on_all_cores():
    """Taichi is initialized once per process and keeps its first settings. Initialize it here
    with all cores, so that the in-process runs of presets with ``run.threads = 1`` (tests/cli)
    do not leave the CPU-schedule tests, which need two workers at once, a single thread."""
    try:
        import taichi  # noqa: F401
    except ImportError:
        return
    from taichigran.engine.runtime import init_taichi

    init_taichi("cpu", 0)
