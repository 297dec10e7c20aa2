"""LAMMPS interchange: data files, input scripts that reproduce the model, dumps, extended XYZ.

The model of MODEL.md sections 2-4 is LAMMPS' classic granular model, so a taichigran state can be
handed to LAMMPS and run there step for step:

- :func:`write_data` writes a state as an ``atom_style sphere`` data file;
- :func:`input_script` writes the equivalent LAMMPS commands (``pair_style gran/hooke/history``,
  six ``fix wall/gran hooke/history`` walls shaken with ``wiggle z``, ``fix nve/sphere``, gravity);
- :func:`run_lammps` runs LAMMPS in this process through its Python module (PyPI ``lammps`` +
  ``mpich``) and returns the final state in id order and the wall-clock time of the timed run.

Trajectory files that OVITO opens directly: :func:`write_dump` / :func:`read_dump` (LAMMPS
``dump custom`` text format) and :func:`write_xyz` / :func:`read_xyz` (extended XYZ).

Conventions: SI units (LAMMPS ``units si``); taichigran particle ids are 0..N-1 (row order),
LAMMPS atom ids are 1..N (id + 1). Importing this module needs numpy only.

The shaking. taichigran's container offset is w(t) = A sin(2 pi f t + phase) on the shaking clock
t, with walls at x in [0, Lx], y in [0, Ly], z in [w, Lz + w], all moving with velocity w'(t) e_z.
LAMMPS' ``wiggle z A 1/f`` moves a z-plane wall by A (1 - cos(2 pi f s)) with s the time since
the fix was defined, and gives every plane wall the velocity A 2 pi f sin(2 pi f s) e_z (x- and
y-planes keep their place: FixWallGran moves a wall only along its own axis). With the z walls
defined at lo = -A and hi = Lz - A, LAMMPS' offset is -A cos(2 pi f s) = A sin(2 pi f s - pi/2):
ours with phase -pi/2. Any other phase (and a state taken at shaking time t0) is a shift of the
LAMMPS clock by k0 = (2 pi f t0 + phase + pi/2) / (2 pi f dt) steps, applied with
``reset_timestep`` after the walls are defined (the walls keep their time origin); k0 must be an
integer (for phase 0: 1/(4 f dt), e.g. 25000 for f = 100 Hz, dt = 1e-7 s).

Two properties of LAMMPS 22Jul2025 that matter here: its ``fix wall/gran hooke/history``
multiplies the wall's kt by the contact radius (compare frictional walls analytically, not with
this release), and with a wall gamma_n of 0 it gives NaN wall forces (seen for any gamma_t; its
granular model seems to hold the wall's gamma_t as a ratio to gamma_n), so :func:`input_script`
refuses wall.gamma_n = 0.
"""

from __future__ import annotations

import contextlib
import ctypes
import math
import os
import sys
import tempfile
import time

import numpy as np

from ..errors import InputError

INSTALL_HINT = "install LAMMPS' Python module with: pip install lammps mpich"

#: dump columns written by :func:`write_dump` and by the ``dump`` of :func:`input_script`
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


def _num(x: float) -> str:
    """A float as text that reads back to the same double."""
    return repr(float(x))


# ---------------------------------------------------------------------------------------------
# data file
# ---------------------------------------------------------------------------------------------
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
        f"time {_num(state.get('time', 0.0))} s, shaking time {_num(state.get('shaking_time', 0.0))} s",
        "",
        f"{n} atoms",
        "1 atom types",
        "",
    ]
    for k, axis in enumerate("xyz"):
        lines.append(f"{_num(box[k, 0])} {_num(box[k, 1])} {axis}lo {axis}hi")
    lines += ["", "Atoms # sphere", ""]
    for i in range(n):
        lines.append(f"{i + 1} 1 {_num(2.0 * r[i])} {_num(density[i])} {_num(x[i, 0])} {_num(x[i, 1])} {_num(x[i, 2])}")
    lines += ["", "Velocities", ""]
    for i in range(n):
        lines.append(
            f"{i + 1} {_num(v[i, 0])} {_num(v[i, 1])} {_num(v[i, 2])} {_num(w[i, 0])} {_num(w[i, 1])} {_num(w[i, 2])}"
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


# ---------------------------------------------------------------------------------------------
# input script
# ---------------------------------------------------------------------------------------------
def wiggle_clock_shift(cfg, shaking_time: float = 0.0) -> int:
    """The number of steps k0 by which LAMMPS' wiggle clock must lead so that its wall motion
    A (1 - cos(2 pi f (k + k0) dt)) - A equals ours, A sin(2 pi f (t0 + k dt) + phase), at every
    step k (see the module docstring). InputError if the phase is off the time-step grid."""
    f, dt = cfg.shaking.frequency, cfg.run.dt
    if f == 0:
        return 0
    steps_per_period = 1.0 / (f * dt)
    k0 = (shaking_time * f + (cfg.shaking.phase + math.pi / 2) / (2 * math.pi)) * steps_per_period
    k0r = round(k0)
    if abs(k0 - k0r) > 1e-6:
        raise InputError(
            f"LAMMPS' wiggle can reproduce shaking.phase = {cfg.shaking.phase!r} at shaking time "
            f"{shaking_time!r} s only on the time-step grid: (2 pi f t0 + phase + pi/2) / (2 pi f dt) = "
            f"{k0:.6f} steps is not an integer"
        )
    period_steps = round(steps_per_period)
    if abs(steps_per_period - period_steps) < 1e-9 * steps_per_period and period_steps > 0:
        k0r %= period_steps
    if k0r < 0:
        raise InputError(
            f"LAMMPS' wiggle cannot reproduce shaking.phase = {cfg.shaking.phase!r}: the clock shift "
            f"{k0r} steps is negative and the period is not a whole number of steps"
        )
    return int(k0r)


def _walls(cfg, shaking: bool) -> list[str]:
    w, c = cfg.wall, cfg.contact
    if w.gamma_n <= 0:
        raise InputError(
            "LAMMPS 22Jul2025's fix wall/gran needs wall.gamma_n > 0 (it gives NaN wall forces "
            "for wall gamma_n = 0)"
        )
    law = f"hooke/history {_num(w.kn)} {_num(w.kt)} {_num(w.gamma_n)} {_num(w.gamma_t)} {_num(w.xmu)} {int(c.dampflag)}"
    Lx, Ly, Lz = (float(v) for v in cfg.box.size)
    A, f = cfg.shaking.amplitude, cfg.shaking.frequency
    shake = shaking and A != 0 and f != 0
    zlo, zhi = (-A, Lz - A) if shake else (0.0, Lz)
    wiggle = f" wiggle z {_num(A)} {_num(1.0 / f)}" if shake else ""
    planes = [
        ("wall_xlo", f"xplane {_num(0.0)} NULL"),
        ("wall_xhi", f"xplane NULL {_num(Lx)}"),
        ("wall_ylo", f"yplane {_num(0.0)} NULL"),
        ("wall_yhi", f"yplane NULL {_num(Ly)}"),
        ("wall_zlo", f"zplane {_num(zlo)} NULL"),
        ("wall_zhi", f"zplane NULL {_num(zhi)}"),
    ]
    return [f"fix {name} all wall/gran {law} {plane}{wiggle}" for name, plane in planes]


def _script_parts(cfg, data_file, nsteps, *, shaking=True, shaking_time=0.0, threads=1, suffix=None,
                  dump=None, dump_every=None, thermo=0):
    """(setup commands, run commands) of :func:`input_script`."""
    c = cfg.contact
    if suffix not in (None, "omp"):
        raise InputError(f"unknown LAMMPS suffix {suffix!r} (use None or 'omp')")
    if int(threads) < 1:
        raise InputError(f"LAMMPS threads must be >= 1, got {threads}")
    head = [
        "# taichigran model (MODEL.md sections 2-4) as LAMMPS commands",
        "units si",
        "atom_style sphere",
        "atom_modify map array",
        "boundary f f f",
        "newton on",
        "comm_modify vel yes",
    ]
    if suffix == "omp":
        head += [f"package omp {int(threads)}", "suffix omp"]
    head += [
        f"read_data {data_file}",
        f"pair_style gran/hooke/history {_num(c.kn)} {_num(c.kt)} {_num(c.gamma_n)} {_num(c.gamma_t)} "
        f"{_num(c.xmu)} {int(c.dampflag)}",
        "pair_coeff * *",
        f"neighbor {_num(cfg.skin)} bin",
        "neigh_modify delay 0 every 1 check yes",
        f"timestep {_num(cfg.run.dt)}",
        "fix integrate all nve/sphere",
    ]
    head += _walls(cfg, shaking)
    if cfg.gravity.g != 0:
        head.append(f"fix gravity all gravity {_num(cfg.gravity.g)} vector 0 0 -1")
    if shaking and cfg.shaking.amplitude != 0 and cfg.shaking.frequency != 0:
        k0 = wiggle_clock_shift(cfg, shaking_time)
        if k0:
            head.append(f"# shift the wiggle clock (walls keep their time origin, step 0): phase and t0")
            head.append(f"reset_timestep {k0}")
    head.append(f"thermo {int(thermo)}")
    run = []
    if dump:
        every = int(dump_every or max(1, nsteps))
        run += [
            f"dump traj all custom {every} {dump} {' '.join(DUMP_COLUMNS)}",
            "dump_modify traj sort id format float %.17g",
        ]
    run.append(f"run {int(nsteps)}")
    return head, run


def input_script(cfg, data_file, nsteps: int, *, shaking: bool = True, shaking_time: float = 0.0,
                 threads: int = 1, suffix: str | None = None, dump: str | None = None,
                 dump_every: int | None = None) -> str:
    """LAMMPS commands that run the state in ``data_file`` for ``nsteps`` steps with our model.

    cfg: the :class:`~taichigran.config.Config` (contact, wall, gravity, shaking, dt, skin, box);
    shaking: walls shaken as MODEL.md section 3 (else fixed at [0, L]); shaking_time: the shaking
    clock t0 [s] of the state (sets the wiggle phase); threads, suffix: ``suffix="omp"`` uses the
    OPENMP styles with ``threads`` threads; dump: a file name for ``dump custom`` of
    :data:`DUMP_COLUMNS` every ``dump_every`` steps (default: first and last step), sorted by id,
    17 significant digits.
    """
    head, run = _script_parts(cfg, data_file, nsteps, shaking=shaking, shaking_time=shaking_time,
                              threads=threads, suffix=suffix, dump=dump, dump_every=dump_every)
    return "\n".join(head + run) + "\n"


# ---------------------------------------------------------------------------------------------
# running LAMMPS in-process
# ---------------------------------------------------------------------------------------------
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


def run_lammps(state: dict, cfg, nsteps: int, *, threads: int = 1, suffix: str | None = None,
               shaking: bool = True, shaking_time: float | None = None, warmup: int = 0,
               workdir=None, dump_every: int | None = None) -> dict:
    """Run ``state`` for ``nsteps`` steps in LAMMPS (in this process) with our model.

    state: as from ``Simulation.get_state()`` (position, velocity, angular_velocity, radius, mass;
    shaking_time if present sets the wiggle phase unless ``shaking_time`` is given); cfg: the
    Config; threads/suffix: ``suffix="omp", threads=2`` for the OPENMP styles on 2 threads.

    warmup = 0 (for agreement tests): one LAMMPS ``run nsteps``, whose setup computes the forces
    without advancing the shear history, exactly as MODEL.md asks; ``seconds`` then includes that
    setup. warmup > 0 (for timing): ``run warmup`` first, then the timed ``run nsteps pre no post
    no``; that second run's setup recomputes the forces once more (round-off different from one
    continuous run), so use it for timing only.

    Returns a dict: position, velocity, angular_velocity, force, torque (N,3) in id order; step
    (int, steps run in all), seconds (wall clock of the timed run), seconds_per_step,
    particle_steps_per_second, threads, suffix, version. workdir: where the data file and input
    script are written (default: a temporary folder, removed afterwards); with ``dump_every``,
    a dump ``traj.dump`` is written there too.
    """
    lammps = _import_lammps()
    if nsteps < 0 or warmup < 0:
        raise InputError("nsteps and warmup must be >= 0")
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
            out = {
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
        finally:
            lmp.close()
        return out
    finally:
        if tmp is not None:
            tmp.cleanup()


# ---------------------------------------------------------------------------------------------
# frames for the trajectory writers
# ---------------------------------------------------------------------------------------------
def container_box(box_size, container_offset: float = 0.0) -> np.ndarray:
    """The container as (3,2) bounds [m]: [0, Lx], [0, Ly], [w, Lz + w]."""
    Lx, Ly, Lz = (float(v) for v in box_size)
    w = float(container_offset)
    return np.array([[0.0, Lx], [0.0, Ly], [w, Lz + w]])


def frame_from_state(state: dict, box_size) -> dict:
    """A frame for :func:`write_dump` / :func:`write_xyz` from a ``Simulation.get_state()`` dict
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


# ---------------------------------------------------------------------------------------------
# LAMMPS dump files (dump custom text format)
# ---------------------------------------------------------------------------------------------
def _write_rows(fh, cols) -> None:
    """Columns (each (N,)) as text rows: integers as integers, floats with 17 significant digits
    (reads back to the same double)."""
    if not len(cols) or not len(cols[0]):
        return
    def fmt_of(c):
        dtype = np.asarray(c).dtype
        if dtype == object or dtype.kind in "US":
            return "%s"
        return "%d" if np.issubdtype(dtype, np.integer) else "%.17g"

    fmt = [fmt_of(c) for c in cols]
    table = np.empty((len(cols[0]), len(cols)), dtype=object)
    for k, c in enumerate(cols):
        table[:, k] = c
    np.savetxt(fh, table, fmt=fmt, delimiter=" ")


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
                fh.write(f"ITEM: TIME\n{_num(frame['time'])}\n")
            fh.write(f"ITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS ff ff ff\n")
            for k in range(3):
                fh.write(f"{_num(box[k, 0])} {_num(box[k, 1])}\n")
            fh.write("ITEM: ATOMS " + " ".join(names) + "\n")
            _write_rows(fh, cols)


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


# ---------------------------------------------------------------------------------------------
# extended XYZ
# ---------------------------------------------------------------------------------------------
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
    frames: dicts as for :func:`write_dump` (box (3,2), position, optional radius, velocity,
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
                f'Lattice="{_num(L[0])} 0 0 0 {_num(L[1])} 0 0 0 {_num(L[2])}" '
                f'Origin="{_num(box[0, 0])} {_num(box[1, 0])} {_num(box[2, 0])}" '
                f'Properties={":".join(props)}'
            )
            if frame.get("time") is not None:
                comment += f" Time={_num(frame['time'])}"
            comment += f' Timestep={int(frame.get("step", 0))} pbc="F F F"'
            fh.write(f"{n}\n{comment}\n")
            _write_rows(fh, cols)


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
