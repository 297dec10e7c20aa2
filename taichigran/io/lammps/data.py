"""LAMMPS data files (``atom_style sphere``, SI units): :func:`write_data`, :func:`read_data`, and
:func:`file_kind`, which tells a data file from a dump. Ids: taichigran 0..N-1, LAMMPS 1..N."""

from __future__ import annotations

import math

import numpy as np

from ...errors import InputError
from ..text import float_text


def _sphere_density(radius: np.ndarray, mass: np.ndarray) -> np.ndarray:
    """Densities [kg/m^3] for which LAMMPS' ``atom_style sphere`` reader, which computes
    rmass = density * (4 pi / 3 r^3) in that order of operations, gives back ``mass``: exactly
    where such a double exists (almost always), else to one ulp."""
    volume = 4.0 * math.pi / 3.0 * radius * radius * radius
    density = mass / volume
    for _ in range(4):
        got = density * volume
        off = got != mass
        if not off.any():
            break
        density[off] = np.nextafter(density[off], np.where(got[off] < mass[off], np.inf, -np.inf))
    return density


def box_bounds(state: dict, cfg, *, shaking: bool = True) -> np.ndarray:
    """The LAMMPS simulation box (3, 2) [m] for a state: the container, the z range its walls
    sweep while shaking and the particles, with a margin of one largest diameter (LAMMPS'
    boundaries are ``f f f``: an atom outside the box would be lost)."""
    L = np.asarray(cfg.box.size, dtype=float)
    x = np.asarray(state["position"], dtype=float)
    r = np.asarray(state["radius"], dtype=float)
    A = abs(cfg.shaking.amplitude) if shaking else 0.0
    margin = 2.0 * float(r.max())
    lo = np.minimum([0.0, 0.0, -A], (x - r[:, None]).min(axis=0)) - margin
    hi = np.maximum([L[0], L[1], L[2] + A], (x + r[:, None]).max(axis=0)) + margin
    return np.stack([lo, hi], axis=1)


def write_data(path, state: dict, cfg, *, shaking: bool = True, box=None) -> None:
    """Write a state as a LAMMPS data file (``atom_style sphere``).

    state: a dict as from ``Simulation.get_state()``: position, velocity, angular_velocity (N,3)
    [m, m/s, 1/s] and radius, mass (N,) [m, kg] in id order; cfg: the
    :class:`~taichigran.config.Config` (the container sets the box). Atoms section
    ``id type diameter density x y z`` (ids 1..N, type 1; the density is chosen so that LAMMPS
    recomputes the given masses, to the bit almost always, else to one ulp), Velocities section ``id vx vy vz omegax omegay omegaz``.
    box: (3,2) simulation-box bounds [m]; default :func:`box_bounds`.
    """
    x = np.asarray(state["position"], dtype=float)
    n = len(x)
    v = np.asarray(state.get("velocity", np.zeros((n, 3))), dtype=float)
    w = np.asarray(state.get("angular_velocity", np.zeros((n, 3))), dtype=float)
    r = np.asarray(state["radius"], dtype=float)
    m = np.asarray(state["mass"], dtype=float)
    for name, a, shape in (("position", x, (n, 3)), ("velocity", v, (n, 3)), ("angular_velocity", w, (n, 3)),
                           ("radius", r, (n,)), ("mass", m, (n,))):
        if a.shape != shape:
            raise InputError(f"state['{name}'] has shape {a.shape}, expected {shape}")
    if not (np.all(r > 0) and np.all(m > 0)):
        raise InputError("every radius and mass must be positive for a LAMMPS data file")
    box = box_bounds(state, cfg, shaking=shaking) if box is None else np.asarray(box, dtype=float)
    density = _sphere_density(r, m)
    lines = [
        f"LAMMPS data file written by taichigran (atom_style sphere, units si), "
        f"time {float_text(state.get('time', 0.0))} s, shaking time {float_text(state.get('shaking_time', 0.0))} s",
        "",
        f"{n} atoms",
        "1 atom types",
        "",
    ]
    for k, axis in enumerate("xyz"):
        lines.append(f"{float_text(box[k, 0])} {float_text(box[k, 1])} {axis}lo {axis}hi")
    lines += ["", "Atoms # sphere", ""]
    for i in range(n):
        lines.append(f"{i + 1} 1 {float_text(2.0 * r[i])} {float_text(density[i])} {float_text(x[i, 0])} {float_text(x[i, 1])} {float_text(x[i, 2])}")
    lines += ["", "Velocities", ""]
    for i in range(n):
        lines.append(
            f"{i + 1} {float_text(v[i, 0])} {float_text(v[i, 1])} {float_text(v[i, 2])} {float_text(w[i, 0])} {float_text(w[i, 1])} {float_text(w[i, 2])}"
        )
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")


_DATA_HEADER = {"atoms": "atoms", "atom types": "atom_types", "xlo xhi": "x", "ylo yhi": "y",
                "zlo zhi": "z", "xy xz yz": "tilt"}


def _data_sections(path, lines) -> tuple[dict, dict]:
    """(header, sections) of a LAMMPS data file's lines: header values by :data:`_DATA_HEADER`
    name; sections {name: (comment after '#', [(line number, tokens)])}. A section starts at a
    line whose first character is a letter; text after '#' is a comment."""
    header, sections, current = {}, {}, None
    for lineno, raw in enumerate(lines[1:], start=2):  # the first line is a title
        text, _, comment = raw.partition("#")
        tokens = text.split()
        if not tokens:
            continue
        if tokens[0][0].isalpha() or tokens[0][0] == "_":
            current = " ".join(tokens)
            sections[current] = (comment.strip(), [])
            continue
        if current is not None:
            sections[current][1].append((lineno, tokens))
            continue
        for key, name in _DATA_HEADER.items():
            words = key.split()
            if tokens[-len(words):] == words:
                try:
                    header[name] = [float(v) for v in tokens[:-len(words)]]
                except ValueError:
                    raise InputError(f"{path}:{lineno}: malformed header line {raw.strip()!r}") from None
                break
    return header, sections


def read_data(path) -> dict:
    """Read an ``atom_style sphere`` LAMMPS data file (``write_data`` output, ours or LAMMPS' own).

    Atoms lines ``id type diameter density x y z [ix iy iz]`` (the optional image flags, and any
    ``# ...`` comment, at the end of a line), an optional Velocities section ``id vx vy vz omegax
    omegay omegaz``; other sections are skipped. Returns a dict with rows sorted by id: n, box
    (3,2) [m], id, type (N,) int64, radius (N,) [m] (half the diameter), density (N,) [kg/m^3],
    mass (N,) [kg] (density * 4 pi / 3 r^3, as LAMMPS computes it), position (N,3) [m] (as in the
    file), image (N,3) int64 (zeros when absent), and velocity, angular_velocity (N,3) [m/s, 1/s]
    when the file has a Velocities section. InputError (one line, naming the file) for a missing
    or malformed file, a triclinic box, another atom style, or atoms without a diameter.
    """
    try:
        with open(path) as fh:
            lines = fh.read().splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read LAMMPS data file {path}: {getattr(exc, 'strerror', None) or exc}") from None
    header, sections = _data_sections(path, lines)
    for label, name in _DATA_HEADER.items():
        if name in ("atoms", "x", "y", "z") and name not in header:
            raise InputError(f"{path}: not a LAMMPS data file (no '... {label}' header line)")
    if any(header.get("tilt", [0.0])):
        raise InputError(f"{path}: a triclinic box (xy xz yz = {header['tilt']}); the container is a rectangular box")
    n = int(header["atoms"][0])
    box = np.array([header[k][:2] for k in "xyz"], dtype=float)
    if "Atoms" not in sections:
        raise InputError(f"{path}: the data file has no Atoms section")
    style, rows = sections["Atoms"]
    if style and style.split()[0] != "sphere":
        raise InputError(f"{path}: atom_style {style.split()[0]}: a run needs atom_style sphere "
                         f"(id type diameter density x y z), for the particle diameters")
    if len(rows) != n:
        raise InputError(f"{path}: {len(rows)} Atoms lines for {n} atoms")
    widths = {len(t) for _, t in rows}
    if not widths <= {7, 10}:
        lineno, tokens = next((ln, t) for ln, t in rows if len(t) not in (7, 10))
        raise InputError(f"{path}:{lineno}: {len(tokens)} values in an Atoms line; atom_style sphere has "
                         f"id type diameter density x y z [ix iy iz] (the file lacks diameters?)")
    try:
        atoms = np.array([[float(v) for v in t[:7]] for _, t in rows], dtype=float).reshape(n, 7)
        image = np.array([[int(v) for v in t[7:10]] if len(t) == 10 else [0, 0, 0] for _, t in rows],
                         dtype=np.int64).reshape(n, 3)
    except ValueError as exc:
        raise InputError(f"{path}: malformed Atoms line ({exc})") from None
    ids = atoms[:, 0].astype(np.int64)
    order = np.argsort(ids, kind="stable")
    ids, atoms, image = ids[order], atoms[order], image[order]
    if np.any(np.diff(ids) == 0):
        raise InputError(f"{path}: atom id {int(ids[np.nonzero(np.diff(ids) == 0)[0][0]])} appears twice")
    radius = 0.5 * atoms[:, 2]
    if not np.all(radius > 0):
        i = int(np.nonzero(~(radius > 0))[0][0])
        raise InputError(f"{path}: atom {int(ids[i])} has diameter {atoms[i, 2]!r}; "
                         f"every sphere needs a positive diameter")
    out = {
        "n": n, "box": box, "id": ids, "type": atoms[:, 1].astype(np.int64), "radius": radius,
        "density": atoms[:, 3], "mass": atoms[:, 3] * (4.0 * math.pi / 3.0 * radius * radius * radius),
        "position": atoms[:, 4:7].copy(), "image": image,
    }
    if "Velocities" in sections:
        _, vrows = sections["Velocities"]
        if len(vrows) != n or any(len(t) != 7 for _, t in vrows):
            raise InputError(f"{path}: the Velocities section needs {n} lines of id vx vy vz omegax omegay omegaz")
        try:
            vel = np.array([[float(v) for v in t] for _, t in vrows], dtype=float)
        except ValueError as exc:
            raise InputError(f"{path}: malformed Velocities line ({exc})") from None
        vel = vel[np.argsort(vel[:, 0], kind="stable")]
        if not np.array_equal(vel[:, 0].astype(np.int64), ids):
            raise InputError(f"{path}: the Velocities section's ids differ from the Atoms section's")
        out["velocity"], out["angular_velocity"] = vel[:, 1:4], vel[:, 4:7]
    return out


def file_kind(path) -> str | None:
    """"data" for a LAMMPS data file, "dump" for a LAMMPS dump text file, None for anything else
    (judged from the first 8 KiB: a dump starts with ``ITEM:``, a data file has a title line and
    then an ``N atoms`` header line)."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(8192)
    except OSError:
        return None
    if b"\0" in head:
        return None
    try:
        lines = head.decode("utf-8", errors="strict").splitlines()
    except UnicodeDecodeError:
        return None
    body = [line.strip() for line in lines if line.strip()]
    if body and body[0].startswith("ITEM:"):
        return "dump"
    for line in lines[1:]:
        tokens = line.partition("#")[0].split()
        if len(tokens) == 2 and tokens[1] == "atoms" and tokens[0].isdigit():
            return "data"
    return None
