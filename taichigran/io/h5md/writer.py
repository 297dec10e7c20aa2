"""Writing a taichigran H5MD trajectory: :class:`TrajectoryWriter` (numpy and h5py only).

Crash safety: the writer works in HDF5's single-writer/multiple-reader (SWMR) mode, whose ordered
flushes leave the file valid whatever instant the process dies at, so that everything flushed
before a checkpoint survives a SIGKILL or a power cut. (Without SWMR a chunk rewritten after the last
flush can destroy rows flushed long before.) A file left open by a killed writer is repaired when it
is reopened (:meth:`TrajectoryWriter.open_existing`, :func:`~taichigran.io.h5md.repair.rebuild`).

A full disk: HDF5 keeps what it could not flush and flushes it again whenever the file is closed,
at the latest when the process exits, where a flush that fails again crashes the process. So
while it is open the writer holds a little disk space beside its file (PATH + RESERVE_SUFFIX,
:func:`reserve_bytes`): a write that fails gives it back at once, closes the file (the flush now
has room) and raises a :class:`~taichigran.errors.WriteError` naming the file and the cause.
The rows written before stay; a resume truncates the file to its checkpoint as always.
"""

from __future__ import annotations

import contextlib
import getpass
import hashlib
import os

import numpy as np

from ...errors import InputError, first_line
from ..files import remove_if_present, write_failure
from .layout import (
    COMPRESSION, FRAME_UNITS, H5MD_VERSION, LIBVER, MSD_QUANTITIES, OBSERVABLE_UNITS, UNITS_MODULE_VERSION,
    attr_value, checked_dataset, fixed_string, h5py_module, particle_chunk, set_unit, vlen_ascii,
)
from .reader import TrajectoryReader
from .repair import marked_open, rebuild


#: the space reserve beside a trajectory being written (module docstring)
RESERVE_SUFFIX = ".reserve"


def reserve_bytes(n_particles: int) -> int:
    """The size [bytes] of a writer's space reserve: room for what HDF5 may hold unflushed after a
    failed write (the rows since the last flush, at most a frame of 13 float64 per particle,
    twice over) and its metadata (256 KiB)."""
    return 2 * 13 * 8 * int(n_particles) + (256 << 10)


class SpaceReserve:
    """``nbytes`` of disk held in the file ``path`` until :meth:`release` (module docstring).
    A WriteError naming ``path`` when the disk has not that much room left."""

    def __init__(self, path, nbytes: int):
        self.path = os.fspath(path)
        try:
            with open(self.path, "wb") as fh:
                if hasattr(os, "posix_fallocate"):
                    os.posix_fallocate(fh.fileno(), 0, int(nbytes))
                else:
                    fh.write(b"\0" * int(nbytes))
        except OSError as exc:
            remove_if_present(self.path)
            raise write_failure(exc, self.path) or exc from None

    def release(self) -> None:
        """Give the space back (idempotent)."""
        remove_if_present(self.path)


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
    user_observables : dict, optional
        ``{name: (shape, unit)}``: the user observables (``[hooks]``), each an element
        ``/observables/NAME`` with its own ``step``/``time`` and values of that shape (``()``: a
        number), ``unit`` in H5MD notation ("" or None: dimensionless).
    code : list of dict, optional
        The user code of the run (name, kind, spec, file, sha256 each), stored as the attributes
        of ``/parameters/hooks/NAME``.

    Use :meth:`open_existing` to continue a file after a resume. Every write raises a
    :class:`~taichigran.errors.WriteError` when the file cannot be written (``failed`` holds it;
    the file is then closed, the rows written before it kept).
    """

    def __init__(self, path, *, radius, mass, config, msd_layout=None, author=None, user_observables=None, code=()):
        h5py = h5py_module()
        from ... import __version__

        radius = np.asarray(radius, dtype=np.float64)
        mass = np.asarray(mass, dtype=np.float64)
        n = radius.shape[0]
        if radius.shape != (n,) or mass.shape != (n,):
            raise ValueError("radius and mass must be (N,) arrays")
        self.path = os.fspath(path)
        self.n_particles = n
        self.failed = None
        self._reserve = SpaceReserve(self.path + RESERVE_SUFFIX, reserve_bytes(n))
        try:
            f = h5py.File(self.path, "w", libver=LIBVER)
        except BaseException as exc:
            self._reserve.release()
            raise write_failure(exc, self.path) or exc from None
        self._file = f
        try:
            with self._writing():
                self._create(f, radius, mass, config, msd_layout, author, user_observables, code, __version__)
        except BaseException:
            self.close()
            raise
        self._bind()

    def _create(self, f, radius, mass, config, msd_layout, author, user_observables, code, version):
        """Every group and dataset of a new file, then SWMR mode."""
        h5py = h5py_module()
        n = self.n_particles
        h = f.create_group("h5md")
        h.attrs.create("version", np.asarray(H5MD_VERSION, dtype=np.int32))
        a = h.create_group("author")
        a.attrs["name"] = fixed_string(author or _login_name())
        c = h.create_group("creator")
        c.attrs["name"] = fixed_string("taichigran")
        c.attrs["version"] = fixed_string(version)
        u = h.create_group("modules").create_group("units")
        u.attrs.create("version", np.asarray(UNITS_MODULE_VERSION, dtype=np.int32))
        u.attrs.create("system", "SI", dtype=vlen_ascii(h5py))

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
        set_unit(checked_dataset(p, "radius", radius), "m")
        set_unit(checked_dataset(p, "mass", mass), "kg")
        checked_dataset(p, "id", np.arange(n, dtype=np.int64))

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
        for name, (shape, unit) in (user_observables or {}).items():
            if name in obs:
                raise InputError(f"observable name {name!r} is taken by a built-in one; rename the hook")
            g = obs.create_group(name)
            self._new_step_time(g)
            d = g.create_dataset("value", shape=(0,) + tuple(shape), maxshape=(None,) + tuple(shape),
                                 dtype=np.float64, chunks=(max(1, 1024 // max(1, int(np.prod(shape)))),) + tuple(shape),
                                 **COMPRESSION)
            if unit:  # fixed-length: in the checksummed object header (see the reader)
                d.attrs["unit"] = np.bytes_(unit.encode("ascii"))

        par = f.create_group("parameters")
        # fixed-length text: in the checksummed object header (HDF5 keeps variable-length
        # strings in its global heap, which has no checksum; a damaged one can even hang a reader)
        toml = config.to_toml().encode("utf-8")
        par.attrs.create("config_toml", np.bytes_(toml), dtype=h5py.string_dtype("utf-8", max(1, len(toml))))
        par.attrs["config_toml_sha256"] = np.bytes_(hashlib.sha256(toml).hexdigest())
        for section, table in config.to_dict().items():
            if section == "hooks":
                continue  # below, with the code's files and hashes
            s = par.create_group(section)
            for key, value in table.items():
                s.attrs[key] = attr_value(value)
        if code:
            hooks = par.create_group("hooks")
            for record in code:
                g = hooks.create_group(record["name"])
                for key, value in record.items():
                    g.attrs[key] = np.bytes_(str(value).encode("utf-8") or b" ")
        f.flush()
        f.swmr_mode = True  # every object exists now; from here on the file only grows

    # ---- construction helpers ---------------------------------------------------------------------
    @staticmethod
    def _new_step_time(group):
        group.create_dataset("step", shape=(0,), maxshape=(None,), dtype=np.int64, chunks=(1024,), **COMPRESSION)
        t = group.create_dataset("time", shape=(0,), maxshape=(None,), dtype=np.float64, chunks=(1024,), **COMPRESSION)
        set_unit(t, "s")

    def _new_value(self, group, item_shape, unit, chunk_particles=False):
        if chunk_particles:
            chunks = (1, particle_chunk(item_shape[0])) + tuple(item_shape[1:])
        else:
            chunks = (1024,) + tuple(item_shape)
        d = group.create_dataset(
            "value", shape=(0,) + tuple(item_shape), maxshape=(None,) + tuple(item_shape),
            dtype=np.float64, chunks=chunks, **COMPRESSION,
        )
        set_unit(d, unit)

    def _create_msd(self, obs, layout):
        w = np.asarray(layout["waiting_times"], dtype=np.float64)
        lags = np.asarray(layout["lags"], dtype=np.float64)
        lag_steps = np.asarray(layout["lag_steps"], dtype=np.int64)
        pp = np.asarray(layout["per_particle_lags"], dtype=np.float64)
        n, nw, nl, npp = self.n_particles, len(w), len(lags), len(pp)
        g = obs.create_group("msd")
        g.attrs["body_point_radius"] = float(layout["body_point_radius"])
        set_unit(checked_dataset(g, "waiting_times", w), "s")
        set_unit(checked_dataset(g, "lags", lags), "s")
        checked_dataset(g, "lag_steps", lag_steps)
        checked_dataset(g, "packing_fraction", np.full(nw, np.nan))
        for q in MSD_QUANTITIES:
            set_unit(checked_dataset(g, q, np.full((nw, nl), np.nan)), "m+2")
        ppg = g.create_group("per_particle")
        set_unit(checked_dataset(ppg, "lags", pp), "s")
        for q in MSD_QUANTITIES:
            d = ppg.create_dataset(
                q, shape=(nw, npp, n), dtype=np.float64, fillvalue=np.nan,
                chunks=(1, 1, particle_chunk(n)) if nw and npp else None, **(COMPRESSION if nw and npp else {}),
            )
            set_unit(d, "m+2")

    def _bind(self):
        """Hold every dataset the writer writes, for as long as the file is open. (A dataset whose
        last handle goes flushes its cached rows right then, where a full disk could not be
        answered: the writes must reach the disk at the writer's own flushes.)"""
        f = self._file
        p = f["particles/all"]
        groups = {name: p[name] for name in FRAME_UNITS}
        groups["edges"], groups["offset"] = p["box/edges"], p["box/offset"]
        self._frame_values = {name: g["value"] for name, g in groups.items()}
        self._frame_step = p["position/step"]
        self._frame_time = p["position/time"]
        obs = f["observables"]
        self._obs_values = {name: obs[name]["value"] for name in OBSERVABLE_UNITS}
        first = obs[next(iter(OBSERVABLE_UNITS))]
        self._obs_step, self._obs_time = first["step"], first["time"]
        self._msd = None
        if "msd" in obs:
            m = obs["msd"]
            self._msd = {name: m[name] for name in m if isinstance(m[name], h5py_module().Dataset)}
            self._msd_per_particle = {name: d for name, d in m["per_particle"].items()} if "per_particle" in m else {}
        #: the user observables: name -> (step, time, value) datasets
        self._user = {name: (obs[name]["step"], obs[name]["time"], obs[name]["value"]) for name in obs
                      if name not in OBSERVABLE_UNITS and name != "msd"}

    # ---- reopening (resume) -----------------------------------------------------------------------
    @classmethod
    def open_existing(cls, path, *, frames: int, observables: int, user_observables=None) -> "TrajectoryWriter":
        """Reopen a trajectory written by this class and truncate it to ``frames`` frames,
        ``observables`` observable rows and ``user_observables`` ({name: rows}) rows of the user
        observables (the counts stored in a checkpoint): whatever was written after that
        checkpoint is dropped and will be written again identically.

        A file still marked open by a writer that was killed, or one in a format older than SWMR,
        is first rebuilt (:func:`rebuild`). The rows kept are read once first
        (:meth:`TrajectoryReader.verify`): a damaged file raises DamagedFileError untouched."""
        h5py = h5py_module()
        self = cls.__new__(cls)
        self.path = os.fspath(path)
        self.failed = None
        self._reserve = None
        if not os.path.exists(self.path):
            raise InputError(f"trajectory not found: {self.path}")
        with TrajectoryReader(self.path) as reader:
            reader.verify(frames=frames, observables=observables)
            n = reader.n_particles
        self._reserve = SpaceReserve(self.path + RESERVE_SUFFIX, reserve_bytes(n))
        try:
            self._reopen(h5py, frames, observables, user_observables)
        except BaseException:
            self._reserve.release()
            raise
        return self

    def _reopen(self, h5py, frames: int, observables: int, user_observables) -> None:
        """The body of :meth:`open_existing`, once its space reserve is held."""
        try:
            f = h5py.File(self.path, "r+", libver=LIBVER)
        except OSError as exc:
            if not marked_open(exc):
                raise InputError(f"{self.path} is not a readable HDF5 file, corrupt or truncated ({first_line(exc)})") from None
            f = None
        #: why the file was rebuilt before reopening ("" when it was not)
        self.rebuilt = ""
        if f is None or f.id.get_create_plist().get_version()[0] < 3:  # superblock v3: SWMR-capable
            self.rebuilt = "left open by a writer that was killed" if f is None else "older than SWMR"
            if f is not None:
                f.close()
            rebuild(self.path)
            try:
                f = h5py.File(self.path, "r+", libver=LIBVER)
            except OSError as exc:
                raise InputError(f"{self.path} is not a writable HDF5 file ({first_line(exc)})") from None
        self._file = f
        try:
            self._bind()
        except KeyError:
            self._file.close()
            raise InputError(f"{self.path} is not a taichigran H5MD trajectory") from None
        self.n_particles = self._frame_values["position"].shape[1]
        have_f, have_o = self._frame_step.shape[0], self._obs_step.shape[0]
        if have_f < frames or have_o < observables:
            self._file.close()
            raise InputError(
                f"{self.path} holds {have_f} frames and {have_o} observable rows, fewer than the checkpoint's "
                f"{frames} and {observables}: it does not belong to this checkpoint"
            )
        try:
            with self._writing():
                self._truncate(frames, observables)
                for name, rows in (user_observables or {}).items():
                    for d in self._user[name]:
                        d.resize(int(rows), axis=0)
                self._file.flush()
                self._file.swmr_mode = True
        except (OSError, RuntimeError, ValueError) as exc:
            if isinstance(exc, OSError) and exc is self.failed:
                raise
            self._close_quietly()
            raise InputError(f"{self.path} is damaged: cannot truncate it to the checkpoint ({first_line(exc)})") from None

    def _truncate(self, frames: int, observables: int):
        self._frame_step.resize((frames,))
        self._frame_time.resize((frames,))
        for d in self._frame_values.values():
            d.resize(frames, axis=0)
        self._obs_step.resize((observables,))
        self._obs_time.resize((observables,))
        for d in self._obs_values.values():
            d.resize(observables, axis=0)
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
        with self._writing():
            self._append(self._frame_step, int(step))
            self._append(self._frame_time, float(time))
            for name, value in (("position", position), ("velocity", velocity), ("angular_velocity", angular_velocity),
                                ("orientation", orientation), ("edges", box_edges), ("offset", box_offset)):
                self._append(self._frame_values[name], np.asarray(value, dtype=np.float64))
            self._file.flush()

    def write_observables(self, step: int, time: float, values: dict):
        """Append one row of the scalar observables (``values``: name -> float, every name of
        :data:`OBSERVABLE_UNITS`). Flushes the file."""
        missing = set(OBSERVABLE_UNITS) - set(values)
        if missing:
            raise ValueError(f"missing observables: {sorted(missing)}")
        with self._writing():
            self._append(self._obs_step, int(step))
            self._append(self._obs_time, float(time))
            for name, d in self._obs_values.items():
                self._append(d, float(values[name]))
            self._file.flush()

    @property
    def user_observables_written(self) -> dict:
        """{name: rows} of the user observables."""
        return {name: int(step.shape[0]) for name, (step, _, _) in self._user.items()}

    def user_observable_shape(self, name: str) -> tuple:
        """The shape of one value of the user observable ``name`` (fixed at creation)."""
        return tuple(self._user[name][2].shape[1:])

    def last_user_observable_step(self, name: str) -> int | None:
        d = self._user[name][0]
        return int(d[d.shape[0] - 1]) if d.shape[0] else None

    def write_user_observable(self, name: str, step: int, time: float, value):
        """Append one value (of the shape given at creation) of the user observable ``name``. Flushes."""
        steps, times, values = self._user[name]
        value = np.asarray(value, dtype=np.float64)
        if value.shape != values.shape[1:]:
            raise ValueError(f"observable {name}: value of shape {value.shape}, expected {values.shape[1:]}")
        with self._writing():
            self._append(steps, int(step))
            self._append(times, float(time))
            self._append(values, value)
            self._file.flush()

    def write_msd(self, means: dict, packing_fraction=None, per_particle: dict | None = None):
        """Store (r)MSD results: ``means`` name -> (W, L) [m^2] (every name of :data:`MSD_QUANTITIES`
        present is rewritten), ``packing_fraction`` (W,), and ``per_particle`` as
        ``{name: [(w, p, values (N,)), ...]}`` slices. Flushes the file."""
        if self._msd is None:
            raise RuntimeError("this trajectory was created without an msd layout")
        with self._writing():
            for name, value in means.items():
                self._msd[name][...] = value
            if packing_fraction is not None:
                self._msd["packing_fraction"][...] = packing_fraction
            for name, slices in (per_particle or {}).items():
                d = self._msd_per_particle[name]
                for w, p, values in slices:
                    d[w, p, :] = values
            self._file.flush()

    def flush(self):
        with self._writing():
            self._file.flush()

    @contextlib.contextmanager
    def _writing(self):
        """Around every write: one that fails (a full disk, a quota, an I/O error) gives the space
        reserve back, closes the file (HDF5's flush now has room) and is raised as the WriteError
        naming the file, kept in ``failed``; later writes raise it again."""
        if self.failed is not None:
            raise self.failed
        try:
            yield
        except (OSError, RuntimeError) as exc:
            failure = write_failure(exc, self.path)
            if failure is None:
                raise
            self.failed = failure
            self._reserve.release()
            self._close_quietly()
            raise failure from None

    def _close_quietly(self) -> bool:
        """Close the file without raising; False when HDF5 could not flush it even now."""
        try:
            if self._file.id.valid:
                self._file.close()
        except (OSError, RuntimeError):
            return False
        return True

    def close(self):
        """Flush and close the file and give the space reserve back (idempotent; after a failed
        write the file is closed already)."""
        if getattr(self, "_file", None) is not None and self._file.id.valid and self.failed is None:
            with self._writing():
                self._file.flush()
                self._file.close()
        if getattr(self, "_reserve", None) is not None:
            self._reserve.release()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _login_name() -> str:
    try:
        return getpass.getuser()
    except Exception:
        return "unknown"
