"""LAMMPS input scripts that run a taichigran state with the model of docs/model.md sections 2-4
(contact law to integration): :func:`input_script`.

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

import math

from ...errors import InputError
from ..dump import DUMP_COLUMNS
from ..text import float_text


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
    law = f"hooke/history {float_text(w.kn)} {float_text(w.kt)} {float_text(w.gamma_n)} {float_text(w.gamma_t)} {float_text(w.xmu)} {int(c.dampflag)}"
    Lx, Ly, Lz = (float(v) for v in cfg.box.size)
    A, f = cfg.shaking.amplitude, cfg.shaking.frequency
    shake = shaking and A != 0 and f != 0
    zlo, zhi = (-A, Lz - A) if shake else (0.0, Lz)
    wiggle = f" wiggle z {float_text(A)} {float_text(1.0 / f)}" if shake else ""
    planes = [
        ("wall_xlo", f"xplane {float_text(0.0)} NULL"),
        ("wall_xhi", f"xplane NULL {float_text(Lx)}"),
        ("wall_ylo", f"yplane {float_text(0.0)} NULL"),
        ("wall_yhi", f"yplane NULL {float_text(Ly)}"),
        ("wall_zlo", f"zplane {float_text(zlo)} NULL"),
        ("wall_zhi", f"zplane NULL {float_text(zhi)}"),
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
    if cfg.shaking.kind != "sine" or cfg.gravity.schedule != "constant" or cfg.hooks:
        raise InputError(f"a LAMMPS input exists for the sinusoidal shaking along z, a constant g and no "
                         f"hooks only (this config: shaking.kind = {cfg.shaking.kind!r}, gravity.schedule = "
                         f"{cfg.gravity.schedule!r}{', hooks ' + ', '.join(cfg.hooks) if cfg.hooks else ''})")
    head = [
        "# taichigran model (docs/model.md sections 2-4: contact law to integration) as LAMMPS commands",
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
        f"pair_style gran/hooke/history {float_text(c.kn)} {float_text(c.kt)} {float_text(c.gamma_n)} {float_text(c.gamma_t)} "
        f"{float_text(c.xmu)} {int(c.dampflag)}",
        "pair_coeff * *",
        f"neighbor {float_text(cfg.skin)} bin",
        "neigh_modify delay 0 every 1 check yes",
        f"timestep {float_text(cfg.run.dt)}",
        "fix integrate all nve/sphere",
    ]
    head += _walls(cfg, shaking)
    if cfg.gravity.g != 0:
        head.append(f"fix gravity all gravity {float_text(cfg.gravity.g)} vector 0 0 -1")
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
    shaking: walls shaken as in docs/model.md section 3, container motion (else fixed at [0, L]);
    shaking_time: the shaking clock t0 [s] of the state (sets the wiggle phase); threads, suffix:
    ``suffix="omp"`` uses the OPENMP styles with ``threads`` threads; dump: a file name for ``dump custom`` of
    :data:`DUMP_COLUMNS` every ``dump_every`` steps (default: first and last step), sorted by id,
    17 significant digits.
    """
    head, run = _script_parts(cfg, data_file, nsteps, shaking=shaking, shaking_time=shaking_time,
                              threads=threads, suffix=suffix, dump=dump, dump_every=dump_every)
    return "\n".join(head + run) + "\n"
