"""H5MD 1.1 trajectories: :class:`TrajectoryWriter` writes ``trajectory.h5``, :class:`TrajectoryReader`
reads it back (numpy only; no Taichi).

The layout is the one of ``docs/output-format.md`` (H5MD 1.1 with the ``units`` module, SI):

- ``/h5md``: ``version = [1, 1]``, ``author/name``, ``creator/name = "taichigran"``, ``creator/version``,
  ``modules/units`` (``version = [1, 0]``, ``system = "SI"``).
- ``/particles/all``: ``box`` (``dimension = 3``, ``boundary = none x 3``, time-dependent ``edges``
  and ``offset``), ``position``, ``velocity``, ``angular_velocity``, ``orientation`` (time-dependent,
  all hard-linked to one ``step``/``time`` pair), ``radius``, ``mass``, ``id`` (time-independent).
- ``/observables``: one time-dependent element per scalar observable (one shared ``step``/``time``),
  and the group ``msd`` with the on-the-fly (r)MSD results.
- ``/parameters``: ``config_toml`` (the resolved config) and one subgroup per config section.

``step`` counts time steps on the shaking clock (0 at the start of shaking) and ``time`` is the
shaking time [s]. Every value dataset with a physical dimension has a ``unit`` attribute written as
the H5MD units module prescribes (space-separated factors, signed powers: ``"m s-1"``, ``"m+2"``).
Datasets are chunked, gzip-compressed and extendable; the file is flushed after every write.

Damage: every dataset is written compressed with HDF5's Fletcher-32 checksum filter, the file format (HDF5
1.10) checksums all metadata, ``config_toml`` is a fixed-length string (in a checksummed object
header) with its SHA-256 in ``config_toml_sha256``, and the reader reads no variable-length string
(HDF5 keeps those in its global heap, which has no checksum). So a truncated file, a zeroed block or
a flipped byte reads as an error (:class:`~taichigran.errors.DamagedFileError`), never as different
values. Files written before the checksums were added still read, unchecked.

Crash safety: the writer works in HDF5's single-writer/multiple-reader (SWMR) mode, whose ordered
flushes leave the file valid whatever instant the process dies at, so that everything flushed
before a checkpoint survives a SIGKILL or a power cut. (Without SWMR a chunk rewritten after the last
flush can destroy rows flushed long before.) While a run writes, and after it was killed, the file
is marked "open for writing": :func:`open_readonly` (and so :class:`TrajectoryReader`) reads it
anyway, ``taichigran resume`` repairs it, and other HDF5 tools need SWMR read mode or ``h5clear -s``.

Reading, for the analysis and render code::

    with TrajectoryReader("runs/quick/trajectory.h5") as tr:
        tr.n_particles, tr.n_frames                 # N, T
        tr.frame_steps, tr.frame_times              # (T,) int64 steps, (T,) float64 times [s]
        tr.radius, tr.mass, tr.ids                  # (N,) [m], (N,) [kg], (N,) int
        f = tr.frame(-1)                            # a Frame: .position (N,3) [m], .velocity, ...
        pos = tr.read("position", slice(0, 10))     # (10, N, 3) [m]
        obs = tr.observables()                      # dict name -> (T_obs,) arrays, plus "step", "time"
        series = tr.observable("packing_fraction_centers")   # a Series: .step, .time, .value, .unit
        msd = tr.msd()                              # MSDResults or None
        cfg = tr.config()                           # the run's taichigran.config.Config

A missing, truncated or corrupt file, or an HDF5 file that is not a taichigran H5MD trajectory,
raises :class:`~taichigran.errors.InputError` with a one-line message naming the file
(:class:`~taichigran.errors.DamagedFileError` when the file is damaged); :meth:`TrajectoryReader.verify`
reads every value once to find damage anywhere.
"""

from __future__ import annotations

import contextlib
import getpass
import hashlib
import os
from dataclasses import dataclass

import numpy as np

from ..errors import DamagedFileError, InputError
from ..model.box import Box
from ..model.msd import QUANTITIES, MSDResults
from .files import remove_if_present, replace_durably

H5MD_VERSION = (1, 1)
UNITS_MODULE_VERSION = (1, 0)

#: unit strings (H5MD units module, "SI" system) of the frame elements
FRAME_UNITS = {
    "position": "m",
    "velocity": "m s-1",
    "angular_velocity": "s-1",
    "orientation": None,  # unit quaternion (w, x, y, z), dimensionless
}
#: the scalar observables of ``/observables`` and their units (None: dimensionless)
OBSERVABLE_UNITS = {
    "packing_fraction_centers": None,
    "packing_fraction_surfaces": None,
    "packing_fraction_bulk": None,
    "container_offset": "m",
    "container_velocity": "m s-1",
    "kinetic_energy_translational": "J",
    "kinetic_energy_rotational": "J",
    "coordination_number": None,
}
#: the (r)MSD quantities of ``/observables/msd`` (all [m+2])
MSD_QUANTITIES = QUANTITIES

#: every chunk compressed and checksummed (HDF5's Fletcher-32), so that a damaged chunk fails to read
#: instead of reading wrong; compressed also where it saves little: a zeroed chunk (with its zeroed
#: checksum) passes Fletcher-32, but is no valid deflate stream
_COMPRESSION = dict(compression="gzip", compression_opts=4, shuffle=True, fletcher32=True)
#: file format bounds: HDF5 1.10 is the oldest format with SWMR
_LIBVER = ("v110", "latest")


def _h5py():
    import h5py

    return h5py


def _vlen_ascii(h5py):
    return h5py.string_dtype("ascii")


def _set_unit(obj, unit):
    if unit:
        h5py = _h5py()
        obj.attrs.create("unit", unit, dtype=_vlen_ascii(h5py))


def _fixed_string(text: str) -> np.bytes_:
    """A scalar fixed-length string (H5MD mandates fixed-length for author/creator names)."""
    return np.bytes_(str(text).encode("utf-8") or b" ")


def _particle_chunk(n: int) -> int:
    return max(1, min(n, 32768))


def _checked_dataset(group, name, data):
    """A time-independent dataset, chunked so that it can carry the checksum filter (values as given)."""
    data = np.asarray(data)
    if data.size == 0 or data.ndim == 0:
        return group.create_dataset(name, data=data)
    return group.create_dataset(name, data=data, chunks=True, **_COMPRESSION)


def _sha256(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _attr_value(value):
    """A config value as an HDF5 attribute value."""
    if isinstance(value, bool):
        return np.bool_(value)
    if isinstance(value, (list, tuple)):
        return np.asarray(value, dtype=np.float64)
    return value


# ==================================================================================================
# writer
# ==================================================================================================
class TrajectoryWriter:
    """Write a taichigran H5MD 1.1 trajectory.

    Parameters
    ----------
    path : str
        The file to create (an existing file is replaced: the caller decides whether that is allowed).
    radius, mass : (N,) numpy.ndarray
        Particle radii [m] and masses [kg] in id order (time independent).
    config : taichigran.config.Config
        The resolved run configuration, stored in ``/parameters``.
    msd_layout : dict, optional
        Shapes and axes of the on-the-fly (r)MSD results (see :meth:`MSDAccumulator.layout
        <taichigran.run.msd.MSDAccumulator.layout>`): ``waiting_times`` (W,) [s], ``lags`` (L,) [s],
        ``lag_steps`` (L,), ``per_particle_lags`` (P,) [s], ``body_point_radius`` [m] (0: each
        particle's own radius). The results start as NaN and are filled by :meth:`write_msd`.
    author : str, optional
        ``/h5md/author/name`` (default: the login name).

    Use :meth:`open_existing` to continue a file after a resume.
    """

    def __init__(self, path, *, radius, mass, config, msd_layout=None, author=None):
        h5py = _h5py()
        from .. import __version__

        radius = np.asarray(radius, dtype=np.float64)
        mass = np.asarray(mass, dtype=np.float64)
        n = radius.shape[0]
        if radius.shape != (n,) or mass.shape != (n,):
            raise ValueError("radius and mass must be (N,) arrays")
        self.path = os.fspath(path)
        self.n_particles = n
        f = h5py.File(self.path, "w", libver=_LIBVER)
        self._file = f
        try:
            h = f.create_group("h5md")
            h.attrs.create("version", np.asarray(H5MD_VERSION, dtype=np.int32))
            a = h.create_group("author")
            a.attrs["name"] = _fixed_string(author or _login_name())
            c = h.create_group("creator")
            c.attrs["name"] = _fixed_string("taichigran")
            c.attrs["version"] = _fixed_string(__version__)
            u = h.create_group("modules").create_group("units")
            u.attrs.create("version", np.asarray(UNITS_MODULE_VERSION, dtype=np.int32))
            u.attrs.create("system", "SI", dtype=_vlen_ascii(h5py))

            p = f.create_group("particles/all")
            box = p.create_group("box")
            box.attrs.create("dimension", np.int32(3))
            box.attrs["boundary"] = np.array([b"none"] * 3, dtype="S4")
            pos = p.create_group("position")
            self._new_step_time(pos)
            self._new_value(pos, (n, 3), FRAME_UNITS["position"], chunk_particles=True)
            for name in ("velocity", "angular_velocity", "orientation"):
                g = p.create_group(name)
                g["step"], g["time"] = pos["step"], pos["time"]  # hard links: one frame clock
                self._new_value(g, (n, 4 if name == "orientation" else 3), FRAME_UNITS[name], chunk_particles=True)
            for name in ("edges", "offset"):
                g = box.create_group(name)
                g["step"], g["time"] = pos["step"], pos["time"]
                self._new_value(g, (3,), "m")
            _set_unit(_checked_dataset(p, "radius", radius), "m")
            _set_unit(_checked_dataset(p, "mass", mass), "kg")
            _checked_dataset(p, "id", np.arange(n, dtype=np.int64))

            obs = f.create_group("observables")
            first = None
            for name, unit in OBSERVABLE_UNITS.items():
                g = obs.create_group(name)
                if first is None:
                    self._new_step_time(g)
                    first = g
                else:
                    g["step"], g["time"] = first["step"], first["time"]
                self._new_value(g, (), unit)
            if msd_layout is not None:
                self._create_msd(obs, msd_layout)

            par = f.create_group("parameters")
            # fixed-length text: in the checksummed object header (HDF5 keeps variable-length
            # strings in its global heap, which has no checksum; a damaged one can even hang a reader)
            toml = config.to_toml().encode("utf-8")
            par.attrs.create("config_toml", np.bytes_(toml), dtype=h5py.string_dtype("utf-8", max(1, len(toml))))
            par.attrs["config_toml_sha256"] = np.bytes_(hashlib.sha256(toml).hexdigest())
            for section, table in config.to_dict().items():
                s = par.create_group(section)
                for key, value in table.items():
                    s.attrs[key] = _attr_value(value)
            f.flush()
            f.swmr_mode = True  # every object exists now; from here on the file only grows
        except BaseException:
            f.close()
            raise
        self._bind()

    # ---- construction helpers ---------------------------------------------------------------------
    @staticmethod
    def _new_step_time(group):
        group.create_dataset("step", shape=(0,), maxshape=(None,), dtype=np.int64, chunks=(1024,), **_COMPRESSION)
        t = group.create_dataset("time", shape=(0,), maxshape=(None,), dtype=np.float64, chunks=(1024,), **_COMPRESSION)
        _set_unit(t, "s")

    def _new_value(self, group, item_shape, unit, chunk_particles=False):
        if chunk_particles:
            chunks = (1, _particle_chunk(item_shape[0])) + tuple(item_shape[1:])
        else:
            chunks = (1024,) + tuple(item_shape)
        d = group.create_dataset(
            "value", shape=(0,) + tuple(item_shape), maxshape=(None,) + tuple(item_shape),
            dtype=np.float64, chunks=chunks, **_COMPRESSION,
        )
        _set_unit(d, unit)

    def _create_msd(self, obs, layout):
        w = np.asarray(layout["waiting_times"], dtype=np.float64)
        lags = np.asarray(layout["lags"], dtype=np.float64)
        lag_steps = np.asarray(layout["lag_steps"], dtype=np.int64)
        pp = np.asarray(layout["per_particle_lags"], dtype=np.float64)
        n, nw, nl, npp = self.n_particles, len(w), len(lags), len(pp)
        g = obs.create_group("msd")
        g.attrs["body_point_radius"] = float(layout["body_point_radius"])
        _set_unit(_checked_dataset(g, "waiting_times", w), "s")
        _set_unit(_checked_dataset(g, "lags", lags), "s")
        _checked_dataset(g, "lag_steps", lag_steps)
        _checked_dataset(g, "packing_fraction", np.full(nw, np.nan))
        for q in MSD_QUANTITIES:
            _set_unit(_checked_dataset(g, q, np.full((nw, nl), np.nan)), "m+2")
        ppg = g.create_group("per_particle")
        _set_unit(_checked_dataset(ppg, "lags", pp), "s")
        for q in MSD_QUANTITIES:
            d = ppg.create_dataset(
                q, shape=(nw, npp, n), dtype=np.float64, fillvalue=np.nan,
                chunks=(1, 1, _particle_chunk(n)) if nw and npp else None, **(_COMPRESSION if nw and npp else {}),
            )
            _set_unit(d, "m+2")

    def _bind(self):
        f = self._file
        p = f["particles/all"]
        self._frame_groups = {name: p[name] for name in FRAME_UNITS}
        self._frame_groups["edges"] = p["box/edges"]
        self._frame_groups["offset"] = p["box/offset"]
        self._frame_step = p["position/step"]
        self._frame_time = p["position/time"]
        self._obs_groups = {name: f["observables"][name] for name in OBSERVABLE_UNITS}
        first = next(iter(self._obs_groups.values()))
        self._obs_step, self._obs_time = first["step"], first["time"]
        self._msd = f["observables/msd"] if "msd" in f["observables"] else None

    # ---- reopening (resume) -----------------------------------------------------------------------
    @classmethod
    def open_existing(cls, path, *, frames: int, observables: int) -> "TrajectoryWriter":
        """Reopen a trajectory written by this class and truncate it to ``frames`` frames and
        ``observables`` observable rows (the counts stored in a checkpoint): whatever was written
        after that checkpoint is dropped and will be written again identically.

        A file still marked open by a writer that was killed, or one in a format older than SWMR,
        is first rebuilt (:func:`rebuild`). The rows kept are read once first
        (:meth:`TrajectoryReader.verify`): a damaged file raises DamagedFileError untouched."""
        h5py = _h5py()
        self = cls.__new__(cls)
        self.path = os.fspath(path)
        if not os.path.exists(self.path):
            raise InputError(f"trajectory not found: {self.path}")
        with TrajectoryReader(self.path) as reader:
            reader.verify(frames=frames, observables=observables)
        try:
            f = h5py.File(self.path, "r+", libver=_LIBVER)
        except OSError as exc:
            if not _marked_open(exc):
                raise InputError(f"{self.path} is not a readable HDF5 file, corrupt or truncated ({_short(exc)})") from None
            f = None
        #: why the file was rebuilt before reopening ("" when it was not)
        self.rebuilt = ""
        if f is None or f.id.get_create_plist().get_version()[0] < 3:  # superblock v3: SWMR-capable
            self.rebuilt = "left open by a writer that was killed" if f is None else "older than SWMR"
            if f is not None:
                f.close()
            rebuild(self.path)
            try:
                f = h5py.File(self.path, "r+", libver=_LIBVER)
            except OSError as exc:
                raise InputError(f"{self.path} is not a writable HDF5 file ({_short(exc)})") from None
        self._file = f
        try:
            self._bind()
        except KeyError:
            self._file.close()
            raise InputError(f"{self.path} is not a taichigran H5MD trajectory") from None
        self.n_particles = self._frame_groups["position"]["value"].shape[1]
        have_f, have_o = self._frame_step.shape[0], self._obs_step.shape[0]
        if have_f < frames or have_o < observables:
            self._file.close()
            raise InputError(
                f"{self.path} holds {have_f} frames and {have_o} observable rows, fewer than the checkpoint's "
                f"{frames} and {observables}: it does not belong to this checkpoint"
            )
        try:
            self._truncate(frames, observables)
            self._file.swmr_mode = True
        except (OSError, RuntimeError, ValueError) as exc:
            self._file.close()
            raise InputError(f"{self.path} is damaged: cannot truncate it to the checkpoint ({_short(exc)})") from None
        return self

    def _truncate(self, frames: int, observables: int):
        self._frame_step.resize((frames,))
        self._frame_time.resize((frames,))
        for g in self._frame_groups.values():
            g["value"].resize(frames, axis=0)
        self._obs_step.resize((observables,))
        self._obs_time.resize((observables,))
        for g in self._obs_groups.values():
            g["value"].resize(observables, axis=0)
        self._file.flush()

    # ---- writing ----------------------------------------------------------------------------------
    @property
    def frames_written(self) -> int:
        """Number of frames in the file."""
        return int(self._frame_step.shape[0])

    @property
    def observables_written(self) -> int:
        """Number of observable rows in the file."""
        return int(self._obs_step.shape[0])

    @property
    def last_frame_step(self) -> int | None:
        n = self.frames_written
        return int(self._frame_step[n - 1]) if n else None

    @property
    def last_observable_step(self) -> int | None:
        n = self.observables_written
        return int(self._obs_step[n - 1]) if n else None

    @staticmethod
    def _append(dataset, value):
        i = dataset.shape[0]
        dataset.resize(i + 1, axis=0)
        dataset[i] = value

    def write_frame(self, step: int, time: float, *, position, velocity, angular_velocity, orientation,
                    box_edges, box_offset):
        """Append one frame: ``position``, ``velocity``, ``angular_velocity`` (N,3) [m, m/s, 1/s],
        ``orientation`` (N,4) unit quaternions (w,x,y,z), ``box_edges`` (3,) container edge lengths
        [m], ``box_offset`` (3,) lower corner of the container [m]; ``step`` on the shaking clock,
        ``time`` [s]. Flushes the file."""
        self._append(self._frame_step, int(step))
        self._append(self._frame_time, float(time))
        for name, value in (("position", position), ("velocity", velocity), ("angular_velocity", angular_velocity),
                            ("orientation", orientation), ("edges", box_edges), ("offset", box_offset)):
            self._append(self._frame_groups[name]["value"], np.asarray(value, dtype=np.float64))
        self._file.flush()

    def write_observables(self, step: int, time: float, values: dict):
        """Append one row of the scalar observables (``values``: name -> float, every name of
        :data:`OBSERVABLE_UNITS`). Flushes the file."""
        missing = set(OBSERVABLE_UNITS) - set(values)
        if missing:
            raise ValueError(f"missing observables: {sorted(missing)}")
        self._append(self._obs_step, int(step))
        self._append(self._obs_time, float(time))
        for name, g in self._obs_groups.items():
            self._append(g["value"], float(values[name]))
        self._file.flush()

    def write_msd(self, means: dict, packing_fraction=None, per_particle: dict | None = None):
        """Store (r)MSD results: ``means`` name -> (W, L) [m^2] (every name of :data:`MSD_QUANTITIES`
        present is rewritten), ``packing_fraction`` (W,), and ``per_particle`` as
        ``{name: [(w, p, values (N,)), ...]}`` slices. Flushes the file."""
        if self._msd is None:
            raise RuntimeError("this trajectory was created without an msd layout")
        for name, value in means.items():
            self._msd[name][...] = value
        if packing_fraction is not None:
            self._msd["packing_fraction"][...] = packing_fraction
        for name, slices in (per_particle or {}).items():
            d = self._msd["per_particle"][name]
            for w, p, values in slices:
                d[w, p, :] = values
        self._file.flush()

    def flush(self):
        self._file.flush()

    def close(self):
        """Flush and close the file (idempotent)."""
        if getattr(self, "_file", None) is not None and self._file.id.valid:
            self._file.flush()
            self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _login_name() -> str:
    try:
        return getpass.getuser()
    except Exception:
        return "unknown"


def _short(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def _marked_open(exc: OSError) -> bool:
    """Whether HDF5 refused to open a file because its superblock marks it open for writing."""
    return "already open for write" in str(exc)


def open_readonly(path):
    """Open an HDF5 file for reading without file locking; a file that a running (or killed) SWMR
    writer marks open is opened in SWMR read mode. OSError when it cannot be opened (missing,
    not HDF5, truncated, damaged superblock)."""
    h5py = _h5py()
    path = os.fspath(path)
    try:
        return h5py.File(path, "r", locking=False)
    except OSError as exc:
        if not _marked_open(exc):
            raise
    return h5py.File(path, "r", locking=False, swmr=True)


def rebuild(path) -> None:
    """Copy the trajectory ``path`` object by object (chunks, filters, attributes and hard links
    kept) into a fresh SWMR-capable file and put that in its place atomically. This clears the
    "open for writing" mark a killed writer leaves, and upgrades files older than SWMR. The
    original is untouched if anything fails (InputError)."""
    h5py = _h5py()
    path = os.fspath(path)
    tmp = path + ".rebuild"
    try:
        src = open_readonly(path)
    except OSError as exc:
        raise InputError(f"{path} is not a readable HDF5 file, corrupt or truncated ({_short(exc)})") from None
    try:
        with src, h5py.File(tmp, "w", libver=_LIBVER) as dst:
            for key in src.attrs:
                dst.attrs.create(key, src.attrs[key], dtype=src.attrs.get_id(key).dtype)
            for name in src:
                src.copy(src[name], dst, name=name)
        replace_durably(tmp, path)
    except (OSError, RuntimeError, KeyError) as exc:
        remove_if_present(tmp)
        raise InputError(f"cannot rebuild {path} ({_short(exc)}); the file is left as it was") from None
    except BaseException:
        remove_if_present(tmp)
        raise


# ==================================================================================================
# reader
# ==================================================================================================
@dataclass(frozen=True)
class Frame:
    """One stored frame, arrays in id order: position, velocity, angular_velocity (N,3) [m, m/s, 1/s];
    orientation (N,4) unit quaternions (w,x,y,z) body -> lab; box_edges (3,) [m]; box_offset (3,)
    [m] (lower container corner, (0, 0, w(t))); step (shaking clock), time [s]."""

    index: int
    step: int
    time: float
    position: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    orientation: np.ndarray
    box_edges: np.ndarray
    box_offset: np.ndarray

    @property
    def box(self) -> Box:
        """The container as a :class:`~taichigran.model.box.Box` (corners (3,) [m])."""
        return Box.from_h5md(self.box_edges, self.box_offset)


@dataclass(frozen=True)
class Series:
    """One time-dependent observable: step (T,) int64, time (T,) [s], value (T,...), unit (str or None)."""

    step: np.ndarray
    time: np.ndarray
    value: np.ndarray
    unit: str | None


class TrajectoryReader:
    """Read a taichigran H5MD trajectory (see the module docstring for an overview).

    Parameters
    ----------
    path : str
        ``trajectory.h5`` or a run directory holding it.

    The file stays open (read-only, by :func:`open_readonly`, so that a running or killed simulation
    can be inspected) until :meth:`close` or the end of a ``with`` block.
    """

    def __init__(self, path):
        path = os.fspath(path)
        if os.path.isdir(path):
            path = os.path.join(path, "trajectory.h5")
        self.path = path
        if not os.path.exists(path):
            raise InputError(f"trajectory not found: {path}")
        try:
            self._file = open_readonly(path)
        except (OSError, RuntimeError, ValueError) as exc:
            raise InputError(f"{path} is not a readable HDF5 file, corrupt or truncated ({_short(exc)})") from None
        try:
            f = self._file
            version = tuple(int(v) for v in f["h5md"].attrs["version"])
            self._particles = f["particles/all"]
            self._pos = self._particles["position"]
            self.frame_steps = np.asarray(self._pos["step"][...], dtype=np.int64)
            self.frame_times = np.asarray(self._pos["time"][...], dtype=np.float64)
            self.radius = np.asarray(self._particles["radius"][...], dtype=np.float64)
            self.mass = np.asarray(self._particles["mass"][...], dtype=np.float64)
            self.ids = np.asarray(self._particles["id"][...], dtype=np.int64)
        except (KeyError, OSError, RuntimeError, ValueError) as exc:
            self._file.close()
            raise InputError(f"{path} is not a taichigran H5MD trajectory, or it is damaged ({_short(exc)})") from None
        if version[0] != 1:
            self._file.close()
            raise InputError(f"{path} has H5MD version {version}, expected 1.x")
        #: number of frames actually readable (the shortest of the hard-linked value datasets)
        with self._reading():
            self.n_frames = min([len(self.frame_steps)] + [self._value(n).shape[0] for n in self.frame_elements])

    @contextlib.contextmanager
    def _reading(self, what: str = ""):
        """h5py's errors on a damaged file (a checksum mismatch, corrupt metadata, a truncated
        chunk: OSError, RuntimeError, KeyError, ValueError) as DamagedFileError naming the file."""
        try:
            yield
        except InputError:
            raise
        except (OSError, RuntimeError, KeyError, ValueError) as exc:
            raise DamagedFileError(self.path, f"{what}: {_short(exc)}" if what else _short(exc)) from None

    # ---- basics -----------------------------------------------------------------------------------
    frame_elements = ("position", "velocity", "angular_velocity", "orientation", "box_edges", "box_offset")

    @property
    def n_particles(self) -> int:
        return int(self.radius.shape[0])

    @property
    def creator(self) -> tuple[str, str]:
        with self._reading("/h5md/creator"):
            c = self._file["h5md/creator"].attrs
            return _text(c["name"]), _text(c["version"])

    def _value(self, name):
        if name == "box_edges":
            return self._particles["box/edges/value"]
        if name == "box_offset":
            return self._particles["box/offset/value"]
        return self._particles[name]["value"]

    def read(self, name: str, frames=slice(None)) -> np.ndarray:
        """The stored values of one frame element (``position``, ``velocity``, ``angular_velocity``,
        ``orientation``, ``box_edges``, ``box_offset``) for ``frames`` (an index, slice or index
        array): (N,3)/(N,4)/(3,) per frame, e.g. (T,N,3) for a slice."""
        if name not in self.frame_elements:
            raise InputError(f"unknown frame element '{name}' (one of {', '.join(self.frame_elements)})")
        idx = _normalize_index(frames, self.n_frames)
        with self._reading(f"cannot read {name}"):
            ds = self._value(name)
            if isinstance(idx, np.ndarray):  # h5py needs increasing indices: read frame by frame
                return np.stack([np.asarray(ds[int(i)], dtype=np.float64) for i in idx]) if idx.size else \
                    np.zeros((0,) + ds.shape[1:])
            return np.asarray(ds[idx], dtype=np.float64)

    def frame(self, i: int) -> Frame:
        """Frame ``i`` (negative counts from the end)."""
        if not -self.n_frames <= i < self.n_frames:
            raise IndexError(f"frame {i} out of range (the file has {self.n_frames} frames)")
        i = i % self.n_frames
        data = {name: self.read(name, i) for name in self.frame_elements}
        return Frame(index=i, step=int(self.frame_steps[i]), time=float(self.frame_times[i]), **data)

    def __iter__(self):
        for i in range(self.n_frames):
            yield self.frame(i)

    def __len__(self):
        return self.n_frames

    # ---- observables ------------------------------------------------------------------------------
    @property
    def observable_names(self) -> list[str]:
        with self._reading("/observables"):
            obs = self._file.get("observables")
            if obs is None:
                return []
            return [k for k in obs if isinstance(obs[k], _h5py().Group) and "value" in obs[k]]

    def observable(self, name: str) -> Series:
        """One time-dependent observable as a :class:`Series`."""
        if name not in self.observable_names:
            raise InputError(f"{self.path} has no observable '{name}'")
        with self._reading(f"cannot read observable {name}"):
            g = self._file["observables"][name]
            v = g["value"]
            n = min(v.shape[0], g["step"].shape[0], g["time"].shape[0])
            # the units of taichigran's own observables are those of the format; reading the
            # variable-length attribute would touch HDF5's unchecked global heap
            unit = OBSERVABLE_UNITS[name] if name in OBSERVABLE_UNITS else _unit(v)
            return Series(step=np.asarray(g["step"][:n], dtype=np.int64), time=np.asarray(g["time"][:n]),
                          value=np.asarray(v[:n], dtype=np.float64), unit=unit)

    def observables(self) -> dict:
        """All scalar observables: dict name -> (T,) values, plus ``step`` and ``time`` (T,)."""
        out = {}
        n = None
        for name in self.observable_names:
            s = self.observable(name)
            n = len(s.value) if n is None else min(n, len(s.value))
            out[name] = s
        if not out:
            return {"step": np.zeros(0, np.int64), "time": np.zeros(0)}
        first = next(iter(out.values()))
        table = {"step": first.step[:n], "time": first.time[:n]}
        table.update({k: s.value[:n] for k, s in out.items()})
        return table

    # ---- msd --------------------------------------------------------------------------------------
    def msd(self) -> MSDResults | None:
        """The on-the-fly (r)MSD results, or None if the run recorded none."""
        with self._reading("/observables/msd"):
            g = self._file.get("observables/msd")
        if g is None:
            return None
        with self._reading("cannot read the msd results"):
            pp = g["per_particle"]
            return MSDResults(
                waiting_times=g["waiting_times"][...], lags=g["lags"][...], lag_steps=g["lag_steps"][...],
                packing_fraction=g["packing_fraction"][...],
                means={q: g[q][...] for q in MSD_QUANTITIES if q in g},
                per_particle_lags=pp["lags"][...], per_particle={q: pp[q][...] for q in MSD_QUANTITIES if q in pp},
                body_point_radius=float(g.attrs.get("body_point_radius", 0.0)), source="on-the-fly",
            )

    # ---- config -----------------------------------------------------------------------------------
    @property
    def config_toml(self) -> str:
        """The resolved config's TOML text; checked against ``config_toml_sha256`` where the file has it."""
        with self._reading("/parameters"):
            attrs = self._file["parameters"].attrs if "parameters" in self._file else {}
            if "config_toml" not in attrs:
                raise InputError(f"{self.path} has no /parameters config_toml")
            text = _text(attrs["config_toml"])
            digest = attrs.get("config_toml_sha256")
        if digest is not None and _text(digest) != _sha256(text):
            raise DamagedFileError(self.path, "/parameters config_toml does not match its checksum")
        return text

    def config(self):
        """The resolved :class:`~taichigran.config.Config` the run used."""
        from ..config import config_from_toml

        return config_from_toml(self.config_toml, f"{self.path} (/parameters config_toml)")

    # ---- integrity --------------------------------------------------------------------------------
    def verify(self, frames: int | None = None, observables: int | None = None) -> None:
        """Read every value in the file once, so that HDF5 checks every checksum; DamagedFileError
        at the first damaged one. ``frames``, ``observables``: check only the first so many rows of
        the frame and observable time series (what a resume keeps)."""
        h5py = _h5py()

        def check(name, obj):
            if not isinstance(obj, h5py.Dataset) or obj.size == 0:
                return
            if obj.ndim == 0:
                obj[()]
                return
            rows = obj.shape[0]
            if obj.maxshape[0] is None:  # a time series: the frame or the observable clock
                limit = frames if name.startswith("particles/") else observables
                rows = rows if limit is None else min(rows, limit)
            row_bytes = max(1, obj.dtype.itemsize * obj.size // obj.shape[0])
            block = max(1, (1 << 24) // row_bytes)
            if obj.chunks:
                block = max(obj.chunks[0], block // obj.chunks[0] * obj.chunks[0])
            for start in range(0, rows, block):
                obj[start:min(rows, start + block)]

        with self._reading("verify"):
            self._file.visititems(check)
        try:
            self.config_toml
        except DamagedFileError:
            raise
        except InputError:  # no stored config: nothing to check
            pass

    def close(self):
        if getattr(self, "_file", None) is not None and self._file.id.valid:
            self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _normalize_index(frames, n):
    if isinstance(frames, (int, np.integer)):
        i = int(frames)
        if not -n <= i < n:
            raise IndexError(f"frame {i} out of range (the file has {n} frames)")
        return i % n
    if isinstance(frames, slice):
        return slice(*frames.indices(n))
    idx = np.asarray(frames, dtype=np.int64)
    idx = np.where(idx < 0, idx + n, idx)
    if idx.size and (idx.min() < 0 or idx.max() >= n):
        raise IndexError(f"frame index out of range (the file has {n} frames)")
    return idx


def _text(value) -> str:
    if isinstance(value, bytes):
        return value.decode("utf-8")
    if isinstance(value, np.ndarray) and value.shape == ():
        return _text(value[()])
    return str(value)


def _unit(ds):
    u = ds.attrs.get("unit")
    return None if u is None else _text(u)


def file_is_readable(path) -> bool:
    """True when ``path`` opens as an HDF5 file (a cheap check of its superblock, not of its content:
    see :meth:`TrajectoryReader.verify`)."""
    try:
        with open_readonly(path):
            return True
    except (OSError, RuntimeError, ValueError):
        return False


__all__ = [
    "TrajectoryWriter", "TrajectoryReader", "Frame", "Series", "MSDResults",
    "FRAME_UNITS", "OBSERVABLE_UNITS", "MSD_QUANTITIES", "file_is_readable",
    "open_readonly", "rebuild",
]
