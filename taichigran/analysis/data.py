"""The reader layer: the one place on the analysis side that knows the file formats.

Two sources are read into the same plain containers (numpy arrays, SI units, rows in particle
id order), so that every analysis class works on either, and on arrays from anywhere else:

- a taichigran run directory (``config.toml`` + ``trajectory.h5``, H5MD 1.1, the layout of
  ``docs/output-format.md``), read through the runs' own
  :class:`taichigran.io.h5md.TrajectoryReader`: :class:`RunData`;
- a LAMMPS dump file, read with :func:`taichigran.io.dump.read_dump`:
  :func:`frames_from_lammps_dump`.

Every problem with a file (missing, not HDF5, a required element absent or malformed) raises
:class:`~taichigran.errors.InputError` with a one-line message naming the file.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, first_line
from ..model.box import Box
from ..model.msd import MSDResults

TRAJECTORY = "trajectory.h5"
CONFIG = "config.toml"


@dataclass(frozen=True)
class TimeSeries:
    """One H5MD time-dependent element: ``step`` (T,) int, ``time`` (T,) [s] on the shaking
    clock, ``value`` (T, ...) in the element's ``unit``."""

    step: np.ndarray
    time: np.ndarray
    value: np.ndarray
    unit: str = ""

    def at_steps(self, steps) -> np.ndarray:
        """The values at the given steps (exact matches; InputError when a step is missing)."""
        steps = np.asarray(steps)
        index = np.searchsorted(self.step, steps)
        index = np.clip(index, 0, len(self.step) - 1)
        if len(self.step) == 0 or np.any(self.step[index] != steps):
            raise InputError("an observable is missing at some frame steps")
        return self.value[index]


@dataclass(frozen=True)
class Frames:
    """Particle frames, rows in id order, SI units.

    time (T,) [s] (shaking clock); step (T,) int; position (T,N,3) [m] lab frame;
    velocity (T,N,3) [m/s]; angular_velocity (T,N,3) [1/s]; orientation (T,N,4) unit
    quaternions (w,x,y,z) body->lab; radius (N,) [m]; mass (N,) [kg];
    container_offset (T,) [m] the container's z offset w(t); container_velocity (T,) [m/s] w'(t);
    container_offset_vector (T,3) [m] the container's displacement u(t) = w(t) e_axis (a run's
    ``box/offset``, the lower corner: (0, 0, w) for vertical shaking, (w, 0, 0) for horizontal),
    the one the container frame subtracts where present;
    box: the container of each frame, a :class:`~taichigran.model.box.Box` of corners (T,3) [m].
    Any field but time, step, position and radius may be None when the source lacks it.
    """

    time: np.ndarray
    step: np.ndarray
    position: np.ndarray
    radius: np.ndarray
    velocity: np.ndarray | None = None
    angular_velocity: np.ndarray | None = None
    orientation: np.ndarray | None = None
    mass: np.ndarray | None = None
    container_offset: np.ndarray | None = None
    container_velocity: np.ndarray | None = None
    box: Box | None = None
    container_offset_vector: np.ndarray | None = None

    @property
    def n_frames(self) -> int:
        return len(self.time)

    @property
    def n_particles(self) -> int:
        return self.position.shape[1]


class RunData:
    """A run read from disk: a run directory, or a ``trajectory.h5`` file directly.

    >>> run = RunData("runs/quick")
    >>> phi = run.observable("packing_fraction_centers")     # TimeSeries or None
    >>> frames = run.frames(slice(-20, None))                 # the last 20 frames
    >>> msd = run.msd                                          # MSDResults or None

    The H5MD file is read with :class:`taichigran.io.h5md.TrajectoryReader` (the runs' own
    reader: read-only, no file locking, truncated frames skipped), opened for each read and
    closed again, so that a run still being written can be analysed.
    """

    def __init__(self, path):
        path = os.fspath(path)
        if os.path.isdir(path):
            self.directory = path
            self.trajectory_path = os.path.join(path, TRAJECTORY)
        elif os.path.isfile(path):
            self.directory = os.path.dirname(os.path.abspath(path))
            self.trajectory_path = path
        else:
            raise InputError(f"run not found: {path}")
        if not os.path.isfile(self.trajectory_path):
            raise InputError(f"no {TRAJECTORY} in {path}")
        self.path = path
        with self._open() as tr:
            self._observable_names = tuple(n for n in tr.observable_names if n != "msd")
            self._n_frames = int(tr.n_frames)
            self._frame_times = np.asarray(tr.frame_times[: tr.n_frames], dtype=float)
            self._frame_steps = np.asarray(tr.frame_steps[: tr.n_frames], dtype=np.int64)
            self.radius = np.asarray(tr.radius, dtype=float)
            self.mass = np.asarray(tr.mass, dtype=float)
            self._has_msd = tr.msd() is not None
            try:
                self._config_text = tr.config_toml
            except InputError:
                self._config_text = None
        self._config = None
        self._msd = None

    # ---- metadata ----------------------------------------------------------------------
    @property
    def label(self) -> str:
        return os.path.basename(os.path.normpath(self.directory))

    @property
    def config(self):
        """The run's resolved :class:`~taichigran.config.Config` (from ``config.toml`` or the
        file's ``/parameters`` text), or None when neither is present."""
        if self._config is None:
            self._config = _load_config(self.directory, self._config_text)
        return self._config or None

    @property
    def observable_names(self) -> tuple:
        return self._observable_names

    @property
    def user_observable_names(self) -> tuple:
        """The observables of the run's hooks (not taichigran's own, each on its own clock)."""
        from ..io.h5md.layout import OBSERVABLE_UNITS

        return tuple(n for n in self._observable_names if n not in OBSERVABLE_UNITS)

    @property
    def has_frames(self) -> bool:
        return self._n_frames > 0

    def n_frames(self) -> int:
        return self._n_frames

    def frame_times(self) -> np.ndarray:
        """Times (T,) [s] of the stored frames (shaking clock)."""
        return self._frame_times.copy()

    # ---- observables -------------------------------------------------------------------
    def observable(self, name: str) -> TimeSeries | None:
        """One ``/observables/NAME`` element, or None when the run did not record it."""
        if name not in self._observable_names:
            return None
        with self._open() as tr:
            s = tr.observable(name)
        return TimeSeries(step=s.step, time=np.asarray(s.time, float), value=s.value, unit=s.unit or "")

    @property
    def msd(self) -> MSDResults | None:
        """The on-the-fly (r)MSD of ``/observables/msd``, or None."""
        if not self._has_msd:
            return None
        if self._msd is None:
            with self._open() as tr:
                m = tr.msd()
            shape = (len(m.waiting_times), len(m.lags))
            for kind, arr in m.means.items():
                if np.shape(arr) != shape:
                    raise InputError(f"{self.trajectory_path}: /observables/msd/{kind} has shape {np.shape(arr)}, expected {shape}")
            self._msd = m
        return self._msd

    # ---- frames ------------------------------------------------------------------------
    def frames(self, select=slice(None), fields=None) -> Frames | None:
        """Frames ``select`` (a slice or an index array) as :class:`Frames`, or None when the run
        stored none. ``fields``: names to read among velocity, angular_velocity, orientation
        (default all); position, radius, mass and the container motion are always read."""
        if not self.has_frames:
            return None
        wanted = ("velocity", "angular_velocity", "orientation") if fields is None else tuple(fields)
        index = np.arange(self._n_frames)[select] if not isinstance(select, np.ndarray) else np.asarray(select, dtype=np.int64)
        index = np.atleast_1d(index)
        if len(index) == 0:
            return None
        if np.any(index < 0) or np.any(index >= self._n_frames):
            raise InputError(f"frame selection out of range (the run has {self._n_frames} frames)")
        contiguous = bool(np.all(np.diff(index) == 1))
        sel = slice(int(index[0]), int(index[-1]) + 1) if contiguous else index
        with self._open() as tr:
            position = tr.read("position", sel)
            data = {name: tr.read(name, sel) for name in wanted}
            edges = tr.read("box_edges", sel)
            lower = tr.read("box_offset", sel)
            names = set(tr.observable_names)
            obs = {n: tr.observable(n) for n in ("container_offset", "container_velocity") if n in names}
        steps = self._frame_steps[index]
        offset = _at_steps(obs.get("container_offset"), steps)
        if offset is None:
            offset = lower[:, 2].copy()
        return Frames(
            time=self._frame_times[index],
            step=steps,
            position=position,
            radius=self.radius,
            velocity=data.get("velocity"),
            angular_velocity=data.get("angular_velocity"),
            orientation=data.get("orientation"),
            mass=self.mass,
            container_offset=offset,
            container_velocity=_at_steps(obs.get("container_velocity"), steps),
            box=Box.from_h5md(edges, lower),
            container_offset_vector=np.asarray(lower, dtype=float),
        )

    # ---- internals ---------------------------------------------------------------------
    def _open(self):
        from ..io.h5md import TrajectoryReader

        return TrajectoryReader(self.trajectory_path)

    def __repr__(self):
        return f"RunData({self.path!r})"


def _load_config(directory: str, text_from_file):
    from ..config import config_from_toml

    text = None
    path = os.path.join(directory, CONFIG)
    if os.path.isfile(path):
        with open(path, "rb") as fh:
            text = fh.read().decode("utf-8", errors="replace")
    elif text_from_file is not None:
        text = text_from_file.decode() if isinstance(text_from_file, bytes) else str(text_from_file)
    if text is None:
        return False
    try:
        return config_from_toml(text, path)
    except InputError as exc:
        raise InputError(f"bad run configuration in {directory}: {first_line(exc)}") from None


def _at_steps(series, steps):
    """The series' values at ``steps`` (exact matches), or None when a step is missing."""
    if series is None:
        return None
    index = np.searchsorted(series.step, steps)
    index = np.clip(index, 0, max(len(series.step) - 1, 0))
    if len(series.step) == 0 or np.any(series.step[index] != steps):
        return None
    return np.asarray(series.value[index], dtype=float)


def frames_from_lammps_dump(path, dt: float | None = None, time_origin_step: int | None = None) -> Frames:
    """Frames from a LAMMPS dump file, read with :func:`taichigran.io.dump.read_dump`.

    Times: the dump's own ``ITEM: TIME`` when every snapshot has one and ``dt`` is None, else
    (step - origin) dt with origin = ``time_origin_step`` (default the first snapshot's step),
    dt the LAMMPS time step [s]. Columns used: x y z and radius (required), vx vy vz,
    omegax omegay omegaz; rows in id order. The box bounds of each snapshot become
    ``box``; the container motion is not in a dump (None).
    """
    from ..io.dump import read_dump

    snapshots = read_dump(path)
    if not snapshots:
        raise InputError(f"LAMMPS dump {path} has no snapshots")
    first = snapshots[0]
    if "position" not in first:
        raise InputError(f"LAMMPS dump {path} lacks the x y z columns")
    if "radius" not in first:
        raise InputError(f"LAMMPS dump {path} lacks the radius column")
    n = len(first["position"])
    if any(len(s["position"]) != n for s in snapshots):
        raise InputError(f"LAMMPS dump {path}: the number of atoms changes between snapshots")
    steps = np.array([int(s["step"]) for s in snapshots], dtype=np.int64)
    if dt is None:
        missing = sum("time" not in s for s in snapshots)
        if missing:
            which = "" if missing == len(snapshots) else f" in {missing} of its {len(snapshots)} snapshots"
            raise InputError(f"LAMMPS dump {path} has no ITEM: TIME{which}: its times need the LAMMPS time step "
                             "dt [s] (taichigran analyze --dt SECONDS)")
        times = np.array([float(s["time"]) for s in snapshots])
    else:
        if not dt > 0:
            raise InputError(f"dt must be positive, got {dt!r}")
        origin = steps[0] if time_origin_step is None else int(time_origin_step)
        times = (steps - origin) * float(dt)

    def stack(key):
        if not all(key in s for s in snapshots):
            return None
        return np.stack([np.asarray(s[key], dtype=float) for s in snapshots])

    boxes = np.stack([np.asarray(s["box"], dtype=float) for s in snapshots])
    return Frames(
        time=times,
        step=steps,
        position=stack("position"),
        radius=np.asarray(first["radius"], dtype=float),
        velocity=stack("velocity"),
        angular_velocity=stack("angular_velocity"),
        mass=np.asarray(first["mass"], dtype=float) if "mass" in first else None,
        box=Box.from_bounds(boxes),
    )
