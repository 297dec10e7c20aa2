"""Reading a taichigran H5MD trajectory back (numpy only; no Taichi): :class:`TrajectoryReader`,
its :class:`Frame` and :class:`Series`.

Damage: every dataset is written compressed with HDF5's Fletcher-32 checksum filter, the file format (HDF5
1.10) checksums all metadata, ``config_toml`` is a fixed-length string (in a checksummed object
header) with its SHA-256 in ``config_toml_sha256``, and the reader reads no variable-length string
(HDF5 keeps those in its global heap, which has no checksum). So a truncated file, a zeroed block or
a flipped byte reads as an error (:class:`~taichigran.errors.DamagedFileError`), never as different
values. Files written before the checksums were added still read, unchecked.
"""

from __future__ import annotations

import contextlib
import os
from dataclasses import dataclass

import numpy as np

from ...errors import DamagedFileError, InputError, first_line
from ...model.box import Box
from ...model.msd import MSDResults
from .layout import MSD_QUANTITIES, OBSERVABLE_UNITS, as_text, h5py_module, sha256_hex
from .repair import open_readonly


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
            raise InputError(f"{path} is not a readable HDF5 file, corrupt or truncated ({first_line(exc)})") from None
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
            raise InputError(f"{path} is not a taichigran H5MD trajectory, or it is damaged ({first_line(exc)})") from None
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
            raise DamagedFileError(self.path, f"{what}: {first_line(exc)}" if what else first_line(exc)) from None

    # ---- basics -----------------------------------------------------------------------------------
    frame_elements = ("position", "velocity", "angular_velocity", "orientation", "box_edges", "box_offset")

    @property
    def n_particles(self) -> int:
        return int(self.radius.shape[0])

    @property
    def creator(self) -> tuple[str, str]:
        with self._reading("/h5md/creator"):
            c = self._file["h5md/creator"].attrs
            return as_text(c["name"]), as_text(c["version"])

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
            return [k for k in obs if isinstance(obs[k], h5py_module().Group) and "value" in obs[k]]

    def observable(self, name: str) -> Series:
        """One time-dependent observable as a :class:`Series`."""
        if name not in self.observable_names:
            raise InputError(f"{self.path} has no observable '{name}'")
        with self._reading(f"cannot read observable {name}"):
            g = self._file["observables"][name]
            v = g["value"]
            n = min(v.shape[0], g["step"].shape[0], g["time"].shape[0])
            # the units of taichigran's own observables are those of the format; reading the
            # variable-length attribute would touch HDF5's unchecked global heap (a user
            # observable's is fixed-length)
            unit = OBSERVABLE_UNITS[name] if name in OBSERVABLE_UNITS else _unit(v)
            return Series(step=np.asarray(g["step"][:n], dtype=np.int64), time=np.asarray(g["time"][:n]),
                          value=np.asarray(v[:n], dtype=np.float64), unit=unit or None)

    def code(self) -> list[dict]:
        """The user code the run loaded (``/parameters/hooks``): name, kind, spec, file, sha256 each."""
        with self._reading("/parameters/hooks"):
            g = self._file.get("parameters/hooks")
            if g is None:
                return []
            return [{k: as_text(g[name].attrs[k]).strip() for k in g[name].attrs} for name in g]

    @property
    def user_observable_names(self) -> list[str]:
        """The observables of the run's ``[hooks]`` (each on its own clock: :meth:`observable`)."""
        return [k for k in self.observable_names if k not in OBSERVABLE_UNITS]

    def observables(self) -> dict:
        """All built-in scalar observables (on one shared clock): dict name -> (T,) values, plus
        ``step`` and ``time`` (T,). The user observables: :meth:`observable`."""
        out = {}
        n = None
        for name in self.observable_names:
            if name not in OBSERVABLE_UNITS:
                continue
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
            text = as_text(attrs["config_toml"])
            digest = attrs.get("config_toml_sha256")
        if digest is not None and as_text(digest) != sha256_hex(text):
            raise DamagedFileError(self.path, "/parameters config_toml does not match its checksum")
        return text

    def config(self):
        """The resolved :class:`~taichigran.config.Config` the run used."""
        from ...config import config_from_toml

        return config_from_toml(self.config_toml, f"{self.path} (/parameters config_toml)")

    # ---- integrity --------------------------------------------------------------------------------
    def verify(self, frames: int | None = None, observables: int | None = None) -> None:
        """Read every value in the file once, so that HDF5 checks every checksum; DamagedFileError
        at the first damaged one. ``frames``, ``observables``: check only the first so many rows of
        the frame and observable time series (what a resume keeps)."""
        h5py = h5py_module()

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



def _unit(ds):
    u = ds.attrs.get("unit")
    return None if u is None else as_text(u)


def file_is_readable(path) -> bool:
    """True when ``path`` opens as an HDF5 file (a cheap check of its superblock, not of its content:
    see :meth:`TrajectoryReader.verify`)."""
    try:
        with open_readonly(path):
            return True
    except (OSError, RuntimeError, ValueError):
        return False

