"""LAMMPS run in this process through its Python module (PyPI ``lammps`` + ``mpich``):
:func:`run_lammps`, :func:`lammps_session` (set up, for a caller's own ``run`` commands),
:func:`lammps_available`, and the loader that finds the ``mpich`` wheel's
libmpi (so that no LD_LIBRARY_PATH is needed)."""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
import tempfile
import time

import numpy as np

from ...errors import InputError
from .data import write_data
from .script import _script_parts

INSTALL_HINT = "install LAMMPS' Python module with: pip install lammps mpich"

_lammps_class = None
_LIBMPI_NAMES = ("libmpi.so.12", "libmpi.so", "libmpi.12.dylib", "libmpi.dylib")


def _mpich_library() -> str | None:
    """The path of the ``mpich`` wheel's libmpi, or None. The wheel installs it into the data
    folder of its environment (``sys.prefix/lib`` for a virtual environment or a system install,
    ``site.USER_BASE/lib`` for ``pip install --user``), a folder the dynamic loader does not search,
    and LAMMPS' library links to it by name: it must be loaded before ``import lammps``, unless the
    user sets LD_LIBRARY_PATH."""
    import importlib.metadata
    import site

    try:
        files = importlib.metadata.distribution("mpich").files or []
        found = {os.path.basename(str(f)): str(f.locate()) for f in files
                 if os.path.basename(str(f)) in _LIBMPI_NAMES}
    except importlib.metadata.PackageNotFoundError:
        found = {}
    for name in _LIBMPI_NAMES:
        if name in found and os.path.exists(found[name]):
            return os.path.realpath(found[name])
    for folder in (sys.prefix, getattr(site, "USER_BASE", None) or ""):
        for name in _LIBMPI_NAMES:
            candidate = os.path.join(folder, "lib", name)
            if folder and os.path.exists(candidate):
                return candidate
    return None


def _import_lammps():
    """LAMMPS' Python class, with libmpi (from the ``mpich`` wheel) loaded first."""
    global _lammps_class
    if _lammps_class is not None:
        return _lammps_class
    libmpi = _mpich_library()
    if libmpi is not None:
        with contextlib.suppress(OSError):
            ctypes.CDLL(libmpi, mode=ctypes.RTLD_GLOBAL)
    try:
        from lammps import lammps
    except Exception as exc:  # ImportError, or OSError from a missing libmpi
        raise InputError(f"LAMMPS is not available ({type(exc).__name__}: {exc}); {INSTALL_HINT}") from None
    _lammps_class = lammps
    return lammps


def lammps_available() -> bool:
    """True if LAMMPS' Python module loads and has the GRANULAR package."""
    try:
        cls = _import_lammps()
        lmp = cls(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    except Exception:
        return False
    try:
        return bool(lmp.has_package("GRANULAR"))
    finally:
        lmp.close()


def lammps_version() -> str:
    """The LAMMPS version date as an int-like string (e.g. '20250722'), or '' when unavailable."""
    try:
        cls = _import_lammps()
        lmp = cls(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    except Exception:
        return ""
    try:
        return str(lmp.version())
    finally:
        lmp.close()


def _gather(lmp, name: str, n: int, width: int) -> np.ndarray:
    """Per-atom array ``name`` of the local atoms (one process: all of them) in id order."""
    ids = np.asarray(lmp.numpy.extract_atom("id"))[:n].astype(np.int64)
    a = np.array(lmp.numpy.extract_atom(name))[:n]
    out = np.empty((n, width) if width > 1 else (n,), dtype=float)
    out[ids - 1] = a
    return out


@contextlib.contextmanager
def lammps_session(state: dict, cfg, *, threads: int = 1, suffix: str | None = None, shaking: bool = True,
                   shaking_time: float | None = None, workdir=None, dump_every: int | None = None, nsteps: int = 0):
    """LAMMPS (in this process) with ``state`` and our model set up, ready for ``run`` commands:
    yields the ``lammps`` object (closed afterwards). The arguments are those of
    :func:`run_lammps` (``nsteps``: the run length a dump's default interval is taken from)."""
    lammps = _import_lammps()
    if shaking_time is None:
        shaking_time = float(state.get("shaking_time", 0.0))
    n = len(np.asarray(state["position"]))
    tmp = None
    if workdir is None:
        tmp = tempfile.TemporaryDirectory(prefix="taichigran-lammps-")
        workdir = tmp.name
    try:
        data_file = os.path.join(workdir, "state.data")
        write_data(data_file, state, cfg, shaking=shaking)
        dump = os.path.join(workdir, "traj.dump") if dump_every else None
        head, run = _script_parts(cfg, data_file, nsteps, shaking=shaking, shaking_time=shaking_time,
                                  threads=threads, suffix=suffix, dump=dump, dump_every=dump_every)
        with open(os.path.join(workdir, "in.taichigran"), "w") as fh:
            fh.write("\n".join(head + run) + "\n")
        lmp = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
        try:
            lmp.commands_list(head)
            # exact radii and masses (the data file reproduces a mass to one ulp at worst)
            ids = np.asarray(lmp.numpy.extract_atom("id"))[:n].astype(np.int64) - 1
            lmp.numpy.extract_atom("radius")[:n] = np.asarray(state["radius"], dtype=float)[ids]
            lmp.numpy.extract_atom("rmass")[:n] = np.asarray(state["mass"], dtype=float)[ids]
            lmp.commands_list(run[:-1])
            yield lmp
        finally:
            lmp.close()
    finally:
        if tmp is not None:
            tmp.cleanup()


def run_lammps(state: dict, cfg, nsteps: int, *, threads: int = 1, suffix: str | None = None,
               shaking: bool = True, shaking_time: float | None = None, warmup: int = 0,
               workdir=None, dump_every: int | None = None) -> dict:
    """Run ``state`` for ``nsteps`` steps in LAMMPS (in this process) with our model.

    state: as from ``Simulation.get_state()`` (position, velocity, angular_velocity, radius, mass;
    shaking_time if present sets the wiggle phase unless ``shaking_time`` is given); cfg: the
    Config; threads/suffix: ``suffix="omp", threads=2`` for the OPENMP styles on 2 threads.

    warmup = 0 (for agreement tests): one LAMMPS ``run nsteps``, whose setup computes the forces
    without advancing the shear history, exactly as docs/model.md asks; ``seconds`` then includes that
    setup. warmup > 0 (for timing): ``run warmup`` first, then the timed ``run nsteps pre no post
    no``; that second run's setup recomputes the forces once more (round-off different from one
    continuous run), so use it for timing only.

    Returns a dict: position, velocity, angular_velocity, force, torque (N,3) in id order; step
    (int, steps run in all), seconds (wall clock of the timed run), seconds_per_step,
    particle_steps_per_second, threads, suffix, version. workdir: where the data file and input
    script are written (default: a temporary folder, removed afterwards); with ``dump_every``,
    a dump ``traj.dump`` is written there too.
    """
    _import_lammps()  # a missing LAMMPS says how to install it before anything else
    if nsteps < 0 or warmup < 0:
        raise InputError("nsteps and warmup must be >= 0")
    n = len(np.asarray(state["position"]))
    with lammps_session(state, cfg, threads=threads, suffix=suffix, shaking=shaking, shaking_time=shaking_time,
                        workdir=workdir, dump_every=dump_every, nsteps=nsteps) as lmp:
        if warmup:
            lmp.command(f"run {int(warmup)}")
            t0 = time.perf_counter()
            lmp.command(f"run {int(nsteps)} pre no post no")
        else:
            t0 = time.perf_counter()
            lmp.command(f"run {int(nsteps)}")
        seconds = time.perf_counter() - t0
        natoms = int(lmp.get_natoms())
        if natoms != n:
            raise InputError(f"LAMMPS lost atoms: {n - natoms} of {n} left the simulation box")
        return {
            "position": _gather(lmp, "x", n, 3),
            "velocity": _gather(lmp, "v", n, 3),
            "angular_velocity": _gather(lmp, "omega", n, 3),
            "force": _gather(lmp, "f", n, 3),
            "torque": _gather(lmp, "torque", n, 3),
            "step": int(warmup + nsteps),
            "seconds": seconds,
            "seconds_per_step": seconds / nsteps if nsteps else float("nan"),
            "particle_steps_per_second": n * nsteps / seconds if nsteps and seconds > 0 else float("nan"),
            "threads": int(threads),
            "suffix": suffix,
            "version": str(lmp.version()),
        }
