"""Extended XYZ (OVITO, ASE): :func:`write_xyz`, :func:`read_xyz`; frames as for
:func:`taichigran.io.dump.write_dump`."""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .text import float_text, write_rows


_XYZ_PROPERTIES = (  # (key in frame, xyz property name, type, components)
    ("id", "id", "I", 1),
    ("species", "species", "S", 1),
    ("position", "pos", "R", 3),
    ("radius", "radius", "R", 1),
    ("velocity", "velo", "R", 3),
    ("angular_velocity", "omega", "R", 3),
    ("orientation", "orientation", "R", 4),
)
XYZ_SPECIES = "X"  # a placeholder element (ASE: dummy atom); OVITO sizes particles by Radius
#: the component order of the extended XYZ ``orientation`` property: OVITO's (x, y, z, w), i.e.
#: columns 1, 2, 3, 0 of our (w, x, y, z) quaternions
XYZ_QUATERNION_ORDER = (1, 2, 3, 0)


def write_xyz(path, frames, *, append: bool = False) -> None:
    """Write frames as extended XYZ (OVITO, ASE): per frame a count line, then a comment line
    ``Lattice="Lx 0 0 0 Ly 0 0 0 Lz" Origin="xlo ylo zlo" Properties=id:I:1:species:S:1:pos:R:3:
    radius:R:1:velo:R:3:omega:R:3:orientation:R:4 Time=t Timestep=k pbc="F F F"`` (the properties
    present), then one line per particle (species "X"; OVITO maps id, pos, radius, velo, omega and
    orientation to its standard properties; orientation is written in OVITO's order x y z w).
    frames: dicts as for :func:`~taichigran.io.dump.write_dump` (box (3,2), position, optional radius, velocity,
    angular_velocity, orientation, id (default 1..N), step, time)."""
    with open(path, "a" if append else "w") as fh:
        for frame in frames:
            x = np.asarray(frame["position"], dtype=float)
            n = len(x)
            box = np.asarray(frame["box"], dtype=float).reshape(3, 2)
            L = box[:, 1] - box[:, 0]
            data = {"id": np.asarray(frame.get("id", np.arange(1, n + 1)), dtype=np.int64),
                    "species": None, "position": x}
            for key in ("radius", "velocity", "angular_velocity", "orientation"):
                if frame.get(key) is not None:
                    data[key] = np.asarray(frame[key], dtype=float).reshape(n, -1)
            if "orientation" in data:
                data["orientation"] = data["orientation"][:, XYZ_QUATERNION_ORDER]
            props, cols = [], []
            for key, name, typ, ncomp in _XYZ_PROPERTIES:
                if key not in data:
                    continue
                props.append(f"{name}:{typ}:{ncomp}")
                if key == "species":
                    cols.append(np.full(n, XYZ_SPECIES, dtype=object))
                else:
                    a = data[key].reshape(n, -1)
                    cols += [a[:, k] for k in range(a.shape[1])]
            comment = (
                f'Lattice="{float_text(L[0])} 0 0 0 {float_text(L[1])} 0 0 0 {float_text(L[2])}" '
                f'Origin="{float_text(box[0, 0])} {float_text(box[1, 0])} {float_text(box[2, 0])}" '
                f'Properties={":".join(props)}'
            )
            if frame.get("time") is not None:
                comment += f" Time={float_text(frame['time'])}"
            comment += f' Timestep={int(frame.get("step", 0))} pbc="F F F"'
            fh.write(f"{n}\n{comment}\n")
            write_rows(fh, cols)


def _parse_xyz_comment(text: str) -> dict:
    out, i, s = {}, 0, text.strip()
    while i < len(s):
        while i < len(s) and s[i] == " ":
            i += 1
        j = s.find("=", i)
        if j < 0:
            break
        key = s[i:j]
        if j + 1 < len(s) and s[j + 1] == '"':
            k = s.index('"', j + 2)
            out[key] = s[j + 2:k]
            i = k + 1
        else:
            k = s.find(" ", j + 1)
            k = len(s) if k < 0 else k
            out[key] = s[j + 1:k]
            i = k
    return out


def read_xyz(path) -> list[dict]:
    """Read extended XYZ frames written by :func:`write_xyz` (or any file with a Lattice and a
    Properties key). Returns dicts: step, time (if present), box (3,2), n, and one array per
    property under our names (id, species, position, radius, velocity, angular_velocity from
    omega, orientation (w, x, y, z) from OVITO's x y z w; others under their own names), rows in
    file order."""
    frames = []
    try:
        fh = open(path)
    except OSError as exc:
        raise InputError(f"cannot read xyz file {path}: {exc.strerror}") from None
    names = {name: key for key, name, _, _ in _XYZ_PROPERTIES}
    with fh:
        lines = fh.read().splitlines()
    pos = 0
    while pos < len(lines):
        if not lines[pos].strip():
            pos += 1
            continue
        try:
            n = int(lines[pos])
            meta = _parse_xyz_comment(lines[pos + 1])
            spec = meta["Properties"].split(":")
            lattice = np.array([float(v) for v in meta["Lattice"].split()]).reshape(3, 3)
        except (ValueError, IndexError, KeyError) as exc:
            raise InputError(f"{path}:{pos + 1}: malformed extended XYZ header ({exc})") from None
        origin = np.array([float(v) for v in meta.get("Origin", "0 0 0").split()])
        rows = [lines[pos + 2 + i].split() for i in range(n)]
        if len(rows) != n or any(len(r) != len(rows[0]) for r in rows):
            raise InputError(f"{path}: truncated or ragged extended XYZ frame at line {pos + 1}")
        frame = {"step": int(meta.get("Timestep", 0)), "n": n,
                 "box": np.stack([origin, origin + np.diag(lattice)], axis=1)}
        if "Time" in meta:
            frame["time"] = float(meta["Time"])
        col = 0
        for k in range(0, len(spec), 3):
            name, typ, ncomp = spec[k], spec[k + 1], int(spec[k + 2])
            block = [r[col:col + ncomp] for r in rows]
            col += ncomp
            key = names.get(name, name)
            if typ == "S":
                frame[key] = np.array([b[0] for b in block]) if ncomp == 1 else np.array(block)
                continue
            a = np.array(block, dtype=np.int64 if typ == "I" else float)
            frame[key] = a[:, 0] if ncomp == 1 else a
        if "orientation" in frame:
            frame["orientation"] = frame["orientation"][:, np.argsort(XYZ_QUATERNION_ORDER)]
        frames.append(frame)
        pos += 2 + n
    return frames
