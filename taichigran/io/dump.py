"""LAMMPS ``dump custom`` text files, which OVITO opens directly: :func:`write_dump`,
:func:`read_dump`, and the frame dicts they take (:func:`frame_from_state`).

A frame is a dict: step, box (3,2) bounds [m], position (N,3) [m] and, optional, time [s], radius,
velocity, angular_velocity, orientation (unit quaternions (w, x, y, z) body -> lab), id (LAMMPS
ids, 1..N = taichigran id + 1); SI units. The same dicts feed :func:`taichigran.io.xyz.write_xyz`
and :func:`taichigran.io.gsd.write_gsd`.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .text import float_text, write_rows

#: dump columns written by :func:`write_dump` and by the ``dump`` of
#: :func:`taichigran.io.lammps.input_script`
DUMP_COLUMNS = ("id", "type", "x", "y", "z", "radius", "vx", "vy", "vz", "omegax", "omegay", "omegaz")
#: the columns of a frame's orientation, unit quaternions (w, x, y, z) body -> lab: LAMMPS' names
#: (``compute property/atom quatw quati quatj quatk``), which OVITO maps to its Orientation
ORIENTATION_COLUMNS = ("quatw", "quati", "quatj", "quatk")

_VECTORS = {
    "position": ("x", "y", "z"),
    "velocity": ("vx", "vy", "vz"),
    "angular_velocity": ("omegax", "omegay", "omegaz"),
    "force": ("fx", "fy", "fz"),
    "torque": ("tqx", "tqy", "tqz"),
    "unwrapped_position": ("xu", "yu", "zu"),
    "orientation": ORIENTATION_COLUMNS,
}


def container_box(box_size, container_offset: float = 0.0) -> np.ndarray:
    """The container as (3,2) bounds [m]: [0, Lx], [0, Ly], [w, Lz + w]."""
    Lx, Ly, Lz = (float(v) for v in box_size)
    w = float(container_offset)
    return np.array([[0.0, Lx], [0.0, Ly], [w, Lz + w]])


def frame_from_state(state: dict, box_size) -> dict:
    """A frame for :func:`write_dump` / :func:`~taichigran.io.xyz.write_xyz` from a ``Simulation.get_state()`` dict
    (or an H5MD frame with the same keys): step, time = shaking_time, box = the container at its
    offset, position, radius, velocity, angular_velocity; ids 1..N (taichigran id + 1)."""
    frame = {
        "step": int(state.get("step", 0)),
        "time": float(state.get("shaking_time", state.get("time", 0.0))),
        "box": container_box(box_size, state.get("container_offset", 0.0)),
        "position": np.asarray(state["position"], dtype=float),
    }
    for key in ("radius", "velocity", "angular_velocity"):
        if state.get(key) is not None:
            frame[key] = np.asarray(state[key], dtype=float)
    return frame


def _frame_columns(frame: dict) -> tuple[list[str], list[np.ndarray]]:
    x = np.asarray(frame["position"], dtype=float)
    n = len(x)
    ids = np.asarray(frame.get("id", np.arange(1, n + 1)), dtype=np.int64)
    types = np.asarray(frame.get("type", np.ones(n, dtype=np.int64)), dtype=np.int64)
    names, cols = ["id", "type"], [ids, types]
    names += ["x", "y", "z"]
    cols += [x[:, 0], x[:, 1], x[:, 2]]
    if "radius" in frame:
        names.append("radius")
        cols.append(np.asarray(frame["radius"], dtype=float))
    for key in ("velocity", "angular_velocity", "orientation"):
        if key in frame and frame[key] is not None:
            a = np.asarray(frame[key], dtype=float)
            names += list(_VECTORS[key])
            cols += [a[:, k] for k in range(len(_VECTORS[key]))]
    for key, a in frame.get("extra", {}).items():
        names.append(key)
        cols.append(np.asarray(a))
    for name, col in zip(names, cols):
        if len(col) != n:
            raise InputError(f"dump column '{name}' has {len(col)} rows, expected {n}")
    return names, cols


def write_dump(path, frames, *, append: bool = False) -> None:
    """Write frames as a LAMMPS ``dump custom`` text file (OVITO opens it directly).

    frames: an iterable of dicts with step (int), box (3,2) bounds [m], position (N,3) [m] and,
    optional, time [s], radius (N,) [m], velocity (N,3) [m/s], angular_velocity (N,3) [1/s],
    orientation (N,4) unit quaternions (w, x, y, z) body -> lab, id (N,) LAMMPS ids (default
    1..N), type (N,) (default 1), extra {column name: (N,) array}. Columns: id type x y z radius
    vx vy vz omegax omegay omegaz quatw quati quatj quatk (those present), 17 significant digits;
    ``ITEM: TIME`` is written when a frame has a time. append: add to an existing file.
    """
    with open(path, "a" if append else "w") as fh:
        for frame in frames:
            names, cols = _frame_columns(frame)
            n = len(cols[0])
            box = np.asarray(frame["box"], dtype=float).reshape(3, 2)
            fh.write(f"ITEM: TIMESTEP\n{int(frame.get('step', 0))}\n")
            if frame.get("time") is not None:
                fh.write(f"ITEM: TIME\n{float_text(frame['time'])}\n")
            fh.write(f"ITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS ff ff ff\n")
            for k in range(3):
                fh.write(f"{float_text(box[k, 0])} {float_text(box[k, 1])}\n")
            fh.write("ITEM: ATOMS " + " ".join(names) + "\n")
            write_rows(fh, cols)


def _frame_from_columns(step, time_, box, names, table) -> dict:
    frame = {"step": step, "box": box, "columns": list(names)}
    if time_ is not None:
        frame["time"] = time_
    if "id" in names:
        order = np.argsort(table[:, names.index("id")], kind="stable")
        table = table[order]
    for k, name in enumerate(names):
        col = table[:, k]
        if name in ("id", "type", "mol", "proc"):
            col = col.astype(np.int64)
        frame[name] = col
    for key, comps in _VECTORS.items():
        if all(c in frame for c in comps):
            frame[key] = np.stack([frame[c] for c in comps], axis=1)
    frame["n"] = len(table)
    return frame


def read_dump(path) -> list[dict]:
    """Read a LAMMPS ``dump custom`` (or ``dump atom``-like) text file, ours or LAMMPS' own.

    Returns one dict per frame: step (int), time (float, if the file has ``ITEM: TIME``), box (3,2)
    [xlo xhi; ylo yhi; zlo zhi] (tilt factors, if any, under ``tilt``), n, columns (names in file
    order), one float64 (N,) array per column (int64 for id, type) with rows sorted by id, and the
    (N,3) arrays position, velocity, angular_velocity, force, torque, unwrapped_position and the
    (N,4) orientation (quatw quati quatj quatk) where their columns exist.
    """
    frames = []
    try:
        fh = open(path)
    except OSError as exc:
        raise InputError(f"cannot read dump file {path}: {exc.strerror}") from None
    with fh:
        lines = iter(fh)
        step, time_, n, box, tilt = None, None, None, None, None
        lineno = 0
        for line in lines:
            lineno += 1
            if not line.startswith("ITEM:"):
                if line.strip():
                    raise InputError(f"{path}:{lineno}: expected an ITEM: line, got {line.strip()[:40]!r}")
                continue
            item = line[5:].strip()
            try:
                if item == "TIMESTEP":
                    step, n, box, tilt = int(next(lines).split()[0]), None, None, None
                    lineno += 1
                elif item == "TIME":
                    time_ = float(next(lines))
                    lineno += 1
                elif item == "UNITS":
                    next(lines)
                    lineno += 1
                elif item == "NUMBER OF ATOMS":
                    n = int(next(lines))
                    lineno += 1
                elif item.startswith("BOX BOUNDS"):
                    rows = [next(lines).split() for _ in range(3)]
                    lineno += 3
                    box = np.array([[float(v) for v in r[:2]] for r in rows])
                    if len(rows[0]) > 2:
                        tilt = np.array([float(r[2]) for r in rows])
                elif item.startswith("ATOMS"):
                    names = item.split()[1:]
                    if n is None or box is None or step is None:
                        raise InputError(f"{path}:{lineno}: ATOMS before TIMESTEP, NUMBER OF ATOMS and BOX BOUNDS")
                    table = np.empty((n, len(names)), dtype=float)
                    for i in range(n):
                        parts = next(lines).split()
                        lineno += 1
                        if len(parts) != len(names):
                            raise InputError(f"{path}:{lineno}: {len(parts)} values for {len(names)} columns")
                        table[i] = [float(p) for p in parts]
                    frame = _frame_from_columns(step, time_, box, names, table)
                    if tilt is not None:
                        frame["tilt"] = tilt
                    frames.append(frame)
                    time_ = None  # LAMMPS writes UNITS and TIME before TIMESTEP
                else:
                    raise InputError(f"{path}:{lineno}: unknown dump item {item!r}")
            except StopIteration:
                raise InputError(f"{path}: truncated dump file (in ITEM: {item})") from None
            except ValueError as exc:
                if isinstance(exc, InputError):
                    raise
                raise InputError(f"{path}:{lineno}: malformed dump file ({exc})") from None
    return frames

