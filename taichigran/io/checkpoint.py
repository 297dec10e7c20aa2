"""Checkpoint files: everything needed to continue a run bitwise, written atomically.

``checkpoint.h5`` (HDF5) holds

- ``/engine``: the dict of ``Simulation.get_checkpoint()`` (state, orientations, forces and torques,
  contact histories with partner ids, neighbour data, clocks, the engine's RNG state,
  accumulators), stored value for value with its Python type so that it loads back identical;
- ``/state``: ``Simulation.get_state()`` at the same step (plain arrays for inspection and for
  ``initial.from``);
- ``/run``: the run's own clocks and flags (phase, the engine step at which shaking started, the
  shaking step, whether the run is complete, wall time spent);
- ``/msd``: the (r)MSD accumulator (:meth:`taichigran.run.msd.MSDAccumulator.state_dict`);
- ``/writers``: how many frames and observable rows ``trajectory.h5`` held at this step;
- attribute ``config_toml``: the resolved config;
- attribute ``content_sha256``: the SHA-256 of all of the above, value for value (:func:`content_digest`),
  in the checksummed metadata of an HDF5 1.10 file: a checkpoint damaged anywhere (a zeroed block,
  a flipped byte) fails to load instead of loading different values.

:func:`save_checkpoint` writes ``PATH.tmp``, fsyncs it and renames it over ``PATH``
(``os.replace``): a crash at any moment, or a full disk, leaves either the previous or the new
checkpoint, never a partial one. :func:`load_checkpoint` raises :class:`~taichigran.errors.InputError` with one line for
a missing file, :class:`~taichigran.errors.DamagedFileError` for a truncated or damaged one (a file
without ``content_sha256``, from before it was added, loads unchecked).
"""

from __future__ import annotations

import hashlib
import io
import os
from dataclasses import dataclass, field

import numpy as np

from ..errors import DamagedFileError, InputError, first_line
from .files import remove_if_present, replace_durably, write_failure

FORMAT_VERSION = 1
#: HDF5 1.10 file format: checksummed superblock, object headers and indexes
_LIBVER = ("v110", "latest")


@dataclass
class Checkpoint:
    """The content of a checkpoint file (see the module docstring)."""

    engine: dict
    state: dict
    run: dict
    msd: dict | None = None
    writers: dict = field(default_factory=dict)
    config_toml: str = ""


# ---- typed tree <-> HDF5 ---------------------------------------------------------------------------
def _tag(obj, kind: str) -> None:
    """The Python type of a stored value, as fixed-length text (see the str case of _write_value)."""
    obj.attrs["py"] = np.bytes_(kind.encode())


def _write_value(group, key, value):
    if isinstance(value, dict):
        sub = group.create_group(key)
        _tag(sub, "dict")
        for k, v in value.items():
            _write_value(sub, _escape(k), v)
        return
    if value is None:
        d = group.create_dataset(key, data=np.zeros(0, np.int8))
        _tag(d, "none")
    elif isinstance(value, np.ndarray):
        if value.dtype == object:
            raise TypeError(f"checkpoint entry {key!r}: object arrays cannot be stored")
        d = group.create_dataset(key, data=value)
        _tag(d, "ndarray")
    elif isinstance(value, np.generic):  # before float/int: np.float64 is a float
        d = group.create_dataset(key, data=value)
        _tag(d, "npscalar")
    elif isinstance(value, bool):
        d = group.create_dataset(key, data=np.bool_(value))
        _tag(d, "bool")
    elif isinstance(value, int):
        d = group.create_dataset(key, data=np.int64(value))
        _tag(d, "int")
    elif isinstance(value, float):
        d = group.create_dataset(key, data=np.float64(value))
        _tag(d, "float")
    elif isinstance(value, str):  # UTF-8 bytes, not a variable-length string (HDF5's unchecked global heap)
        d = group.create_dataset(key, data=np.frombuffer(value.encode("utf-8"), dtype=np.uint8))
        _tag(d, "str")
    elif isinstance(value, (list, tuple)):
        sub = group.create_group(key)
        _tag(sub, "list" if isinstance(value, list) else "tuple")
        for i, v in enumerate(value):
            _write_value(sub, str(i), v)
    else:
        raise TypeError(f"checkpoint entry {key!r} has unsupported type {type(value).__name__}")


def _read_value(obj):
    import h5py

    kind = obj.attrs.get("py", "ndarray")
    if isinstance(kind, bytes):
        kind = kind.decode()
    if isinstance(obj, h5py.Group):
        if kind in ("list", "tuple"):
            items = [_read_value(obj[str(i)]) for i in range(len(obj))]
            return items if kind == "list" else tuple(items)
        return {_unescape(k): _read_value(obj[k]) for k in obj}
    if kind == "none":
        return None
    if kind == "bool":
        return bool(obj[()])
    if kind == "int":
        return int(obj[()])
    if kind == "float":
        return float(obj[()])
    if kind == "str":
        v = obj[()]
        if isinstance(v, np.ndarray):
            return v.tobytes().decode("utf-8")
        return v.decode("utf-8") if isinstance(v, bytes) else str(v)
    if kind == "npscalar":
        return obj[()]
    return obj[...]


def _escape(key) -> str:
    key = str(key)
    return key.replace("%", "%25").replace("/", "%2F") if key not in (".",) else "%2E"


def _unescape(key: str) -> str:
    return key.replace("%2E", ".").replace("%2F", "/").replace("%25", "%")


def _flatten(tree: dict, prefix="") -> dict:
    out = {}
    for k, v in tree.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}/"))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _nest(flat: dict) -> dict:
    """{"a/b": 1} -> {"a": {"b": 1}} (for the msd state, whose keys are paths)."""
    out: dict = {}
    for k, v in flat.items():
        parts = k.split("/")
        d = out
        for p in parts[:-1]:
            d = d.setdefault(p, {})
        d[parts[-1]] = v
    return out


def content_digest(ck: Checkpoint) -> str:
    """SHA-256 of a checkpoint's content: every key, type, dtype, shape and value, in sorted key
    order (the order in which HDF5 lists a group), so that a checkpoint read back has the digest it
    was written with."""
    h = hashlib.sha256()

    def feed(tag: str, payload: bytes = b""):
        h.update(tag.encode() + b"\0" + len(payload).to_bytes(8, "little") + payload)

    def walk(value):
        if isinstance(value, dict):
            feed("dict", str(len(value)).encode())
            for k in sorted(value, key=str):
                feed("key", str(k).encode())
                walk(value[k])
        elif isinstance(value, (list, tuple)):
            feed(type(value).__name__, str(len(value)).encode())
            for v in value:
                walk(v)
        elif value is None:
            feed("none")
        elif isinstance(value, (np.ndarray, np.generic)):
            a = np.ascontiguousarray(value)
            feed(f"array {a.dtype.str} {a.shape}", a.tobytes())
        elif isinstance(value, (bool, int, float, str)):
            feed(type(value).__name__, repr(value).encode())
        else:
            raise TypeError(f"checkpoint entry of unsupported type {type(value).__name__}")

    walk({"format_version": FORMAT_VERSION, "config_toml": ck.config_toml, "engine": ck.engine, "state": ck.state,
          "run": ck.run, "writers": ck.writers, "msd": ck.msd})
    return h.hexdigest()


# ---- public API ------------------------------------------------------------------------------------
def save_checkpoint(path, ck: Checkpoint) -> None:
    """Write ``ck`` to ``path`` atomically (temporary file in the same folder, fsync, os.replace).

    The HDF5 file is built in memory and written out by Python: a write that fails (a full disk)
    raises a :class:`~taichigran.errors.WriteError` naming ``path``, removes the temporary file
    and leaves the previous checkpoint as it was (HDF5 writing to a full disk itself would keep
    what it could not flush and fail again, fatally, when the process exits)."""
    import h5py

    path = os.fspath(path)
    tmp = path + ".tmp"
    image = io.BytesIO()
    with h5py.File(image, "w", libver=_LIBVER) as f:
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["content_sha256"] = np.bytes_(content_digest(ck))  # fixed length: in the checksummed header
        f.attrs["config_toml"] = np.bytes_(ck.config_toml.encode("utf-8"))  # fixed length, see _write_value
        for name, tree in (("engine", ck.engine), ("state", ck.state), ("run", ck.run), ("writers", ck.writers)):
            _write_value(f, name, dict(tree))
        if ck.msd is not None:
            g = f.create_group("msd")
            _tag(g, "dict")
            for k, v in _nest(ck.msd).items():
                _write_value(g, k, v)
    try:
        with open(tmp, "wb") as fh:
            fh.write(image.getbuffer())
        replace_durably(tmp, path)
    except BaseException as exc:
        remove_if_present(tmp)
        failure = write_failure(exc, path)
        if failure is None:
            raise
        raise failure from None


def load_checkpoint(path) -> Checkpoint:
    """Read a checkpoint written by :func:`save_checkpoint`."""
    import h5py

    path = os.fspath(path)
    if os.path.isdir(path):
        path = os.path.join(path, "checkpoint.h5")
    if not os.path.exists(path):
        raise InputError(f"checkpoint not found: {path}")
    try:
        with h5py.File(path, "r", locking=False) as f:
            version = int(f.attrs.get("format_version", -1))
            if version != FORMAT_VERSION:
                raise InputError(f"{path} is not a taichigran checkpoint (format version {version})")
            config_toml = f.attrs["config_toml"]
            config_toml = config_toml.decode() if isinstance(config_toml, bytes) else str(config_toml)
            engine = _read_value(f["engine"])
            state = _read_value(f["state"])
            run = _read_value(f["run"])
            writers = _read_value(f["writers"])
            msd = _flatten(_read_value(f["msd"])) if "msd" in f else None
            digest = f.attrs.get("content_sha256")
    except InputError:
        raise
    except (OSError, KeyError, RuntimeError, ValueError, TypeError, IndexError) as exc:
        raise DamagedFileError(path, f"not a readable checkpoint, corrupt or truncated: {first_line(exc)}") from None
    ck = Checkpoint(engine=engine, state=state, run=run, msd=msd, writers=writers, config_toml=config_toml)
    if digest is not None and _text(digest) != content_digest(ck):
        raise DamagedFileError(path, "its content does not match its checksum")
    return ck


def _text(value) -> str:
    return value.decode("ascii", errors="replace") if isinstance(value, bytes) else str(value)
