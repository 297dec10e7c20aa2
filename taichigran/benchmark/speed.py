"""``taichigran bench``: engine throughput on a settled, shaken box (and against LAMMPS).

The benchmark state is a settled packing of the paper's spheres (frictionless sedimentation at
dt = 1e-6 s, cached in :func:`taichigran.io.cache.cache_dir`); larger N tile it side by side in x and y (each
copy keeps a radius from its walls, so the tiles do not overlap). The box is shaken at
A = 3e-5 m, f = 100 Hz with dt = 1e-7 s, as in the paper, for xmu = 0 and 0.1 (pair and walls).
Compilation and warm-up steps are timed separately from the measured steps. The timed steps
are split into ``--rounds`` rounds (default 3); with ``--vs-lammps`` each of our rounds is
followed by a LAMMPS round on the same state, so that both engines sample the same minutes of a
noisy machine. ms/step is the total time over all rounds; the per-round ratios are printed too.

``--from FILE`` benchmarks another packing instead: a LAMMPS data file (``atom_style sphere``,
e.g. LAMMPS' own ``write_data`` after sedimenting in LAMMPS) or a taichigran checkpoint, its box
taken as the container and its bed put on the floor. ``--order`` decides the order in which the
engine gets the particles: ``sorted`` (default: sorted by the engine's own spatial order),
``shuffled`` (a random permutation; the engine then reorders as it does for any input) or
``as-is`` (the file's order, with the engine's reordering off, for comparison). ``--shaken S``
adds, per friction coefficient, the speed after S simulated seconds of shaking beside the speed
at the start of shaking: the bed is shaken once, frictionless, at ``--shake-dt`` (default 1e-6
s, the time step of the paper's frictionless presets; S = 1 s at the bench's 1e-7 s would be 1e7
steps), with the engine's row order kept as in any run, and cached beside it
(:func:`shaken_checkpoint`); each round then continues from that checkpoint at the bench's dt
with the case's friction, the rows as the shaken run left them and again sorted afresh (what
the order alone costs).

The Verlet skin is a performance setting (the trajectory is bitwise the same for every skin):
taichigran runs with its default (0.03 d), LAMMPS with ``--lammps-skin`` (default 0.1 d, which
ran LAMMPS at least as fast as 0.03 d here); both are printed.

``--hook drag`` adds, per friction coefficient, the same case with an extra force compiled into
the step (:func:`air_drag`, linear and quadratic air drag, as ``apps/examples/drag.py``), timed
in rounds alternating with the plain case, and prints what the hook costs per step.
"""

import hashlib
import math
import os
import platform
import resource
import time

import numpy as np

from ..config import Config
from ..io.cache import cache_dir
from ..ui import progress_bar, track

PAPER_N = 20000
PAPER_BOX = 0.004
ORDERS = ("sorted", "shuffled", "as-is")
SHUFFLE_SEED = 15
SHAKE_DT = 1e-6  # [s] the time step of --shaken's shaking (the paper's frictionless presets')

#: the extra forces ``--hook`` can add: name -> (function name in this module, parameters)
BENCH_HOOKS = {"drag": ("air_drag", {"gamma": 20.0, "beta": 1e3})}


def _air_drag():
    import taichi as ti

    @ti.func
    def air_drag(i, x, v, omega, radius, mass, t, p):
        """F = -m (gamma + beta |v|) v [N], no torque (gamma [1/s], beta [1/m])."""
        return -mass * (p.gamma + p.beta * v.norm()) * v, ti.Vector([0.0, 0.0, 0.0])

    return air_drag


_HOOK_FUNCS: dict = {}


def bench_hook(name: str) -> list:
    """The extra force terms of ``--hook NAME`` (empty for "")."""
    if not name:
        return []
    from ..engine.extra_forces import ExtraForce

    if name not in BENCH_HOOKS:
        from ..errors import InputError

        raise InputError(f"--hook must be one of {', '.join(BENCH_HOOKS)}, got {name!r}")
    func_name, params = BENCH_HOOKS[name]
    if func_name not in _HOOK_FUNCS:
        _HOOK_FUNCS[func_name] = {"air_drag": _air_drag}[func_name]()
    return [ExtraForce(name, _HOOK_FUNCS[func_name], params)]


def bench_config(n: int, box_xy: float, box_z: float, xmu: float = 0.0, **run) -> Config:
    """The paper's parameters for n spheres in an (box_xy, box_xy, box_z) box."""
    over = {
        "particles.count": n, "box.size": [box_xy, box_xy, box_z], "run.dt": 1e-7,
        "shaking.amplitude": 3e-5, "shaking.frequency": 100.0, "contact.xmu": xmu, "wall.xmu": xmu,
    }
    over.update({f"run.{k}": v for k, v in run.items() if v is not None})
    return Config().replace(over)


def settled_packing(n: int, arch: str = "cpu", threads: int = 0, log=print, progress=None) -> dict:
    """A settled frictionless packing of n spheres in a cube scaled from the paper's
    (L = 4 mm (n / 20000)^(1/3)); computed once, then loaded from the cache. ``progress``: a
    :class:`taichigran.ui.Progress` that shows the settling (simulated time against
    settle.max_time, with its ETA), as a run's does."""
    side = PAPER_BOX * (n / PAPER_N) ** (1.0 / 3.0)
    path = os.path.join(cache_dir(), f"bench-packing-{n}.npz")
    if os.path.exists(path):
        with np.load(path) as data:
            return {k: data[k] for k in data.files}
    from ..engine.simulation import Simulation

    cfg = bench_config(n, side, side, arch=arch, threads=threads).replace(
        {"run.dt": 1e-6, "settle.ke_threshold": 1e-4, "settle.max_time": 1.0})
    log(f"building the settled packing of {n} spheres (once; cached in {path}) ...")
    t0 = time.perf_counter()
    sim = Simulation(cfg)
    sim.insert_particles()
    if progress is not None:
        progress.start("settle", total=cfg.settle.max_time)
    try:
        t_settle = sim.settle(progress=None if progress is None else (lambda t, ke: progress.update(t, t)))
    finally:
        if progress is not None:
            progress.stop()
    s = sim.get_state()
    out = {"position": s["position"], "radius": s["radius"], "box": np.array([side, side, side])}
    os.makedirs(os.path.dirname(path), exist_ok=True)
    np.savez(path + ".tmp.npz", **out)
    os.replace(path + ".tmp.npz", path)
    log(f"  settled in {t_settle:.3f} s simulated, {time.perf_counter() - t0:.0f} s wall")
    sim.close()
    return out


def tiled(packing: dict, k: int) -> dict:
    """The packing repeated k x k times in x and y, in (z, y, x) cell order as an insertion
    orders its particles (neighbours near each other in memory)."""
    from ..model.insertion import spatial_order

    x, r, box = packing["position"], packing["radius"], packing["box"]
    parts = [x + np.array([i * box[0], j * box[1], 0.0]) for j in range(k) for i in range(k)]
    x, r = np.concatenate(parts), np.tile(r, k * k)
    order = spatial_order(x, 2.2 * r.max())
    return {"position": x[order], "radius": r[order], "box": np.array([k * box[0], k * box[1], box[2]])}


def packing_for(n_target: int, base_n: int, arch: str, threads: int, log, progress=None) -> dict:
    """A settled packing of about n_target spheres: the base packing tiled k x k (``progress``:
    of :func:`settled_packing`)."""
    base = settled_packing(base_n, arch, threads, log, progress)
    k = max(1, int(round(math.sqrt(n_target / base_n))))
    return tiled(base, k)  # k = 1: the base packing, reordered


def packing_from_file(path) -> dict:
    """The packing {position (N,3) [m], radius (N,) [m], box (3,) [m]} of a LAMMPS data file
    (``atom_style sphere``, rows by atom id; the densities must be the paper's) or of a
    taichigran checkpoint (rows by particle id), positions relative to the container's floor."""
    from ..errors import InputError
    from ..io.lammps import file_kind, read_data

    if file_kind(path) == "data":
        d = read_data(path)
        density = Config().particles.density
        if not np.allclose(d["density"], density, rtol=1e-9, atol=0):
            raise InputError(f"--from {path}: the bench runs the paper's spheres (density {density:g} kg/m^3); "
                             f"the file's densities are {float(d['density'].min()):g}..{float(d['density'].max()):g}")
        box = np.asarray(d["box"], dtype=float)
        return {"position": d["position"] - box[:, 0], "radius": d["radius"], "box": box[:, 1] - box[:, 0]}
    from ..config import config_from_toml
    from ..io.checkpoint import load_checkpoint

    ck = load_checkpoint(path)
    cfg = config_from_toml(ck.config_toml, path)
    x = np.array(ck.state["position"], dtype=float)
    x[:, 2] -= float(ck.state.get("container_offset", 0.0))
    return {"position": x, "radius": np.asarray(ck.state["radius"], dtype=float),
            "box": np.asarray(cfg.box.size, dtype=float)}


def ordered(packing: dict, order: str) -> dict:
    """The packing with its rows in ``order`` (one of ORDERS: sorted by the engine's order,
    shuffled with SHUFFLE_SEED, or as they are)."""
    from ..engine.ordering import engine_order

    n = len(packing["radius"])
    if order == "sorted":
        rows = engine_order(packing["position"], packing["radius"])
    elif order == "shuffled":
        rows = np.random.default_rng(SHUFFLE_SEED).permutation(n)
    else:
        rows = np.arange(n)
    return dict(packing, position=packing["position"][rows], radius=packing["radius"][rows])


def field_bytes(sim) -> int:
    """Bytes of the Taichi fields that hold this simulation's particles and cell grid."""
    from ..model.sizing import bytes_per_particle

    return sim.n * bytes_per_particle(sim.nlist.capacity) + (sim.nlist.n_cells + 1) * 8


def shaken_checkpoint(packing: dict, shaken: float, shake_dt: float = SHAKE_DT, reordering: bool = True,
                      arch: str = "cpu", threads: int = 0, log=print, progress=None) -> dict:
    """The engine checkpoint (``Simulation.get_checkpoint``) of ``packing`` after ``shaken`` [s] of
    frictionless shaking at the bench's A and f with dt = ``shake_dt`` [s], the engine's row order
    kept (``reordering``) as in any run; computed once per packing (and row order), then loaded
    from the cache. ``progress``: as in :func:`settled_packing`."""
    from ..engine.simulation import Simulation

    x, r, box = (np.ascontiguousarray(packing[k], dtype=np.float64) for k in ("position", "radius", "box"))
    key = hashlib.sha1(b"".join(a.tobytes() for a in (x, r, box)) +
                       repr((float(shaken), float(shake_dt), bool(reordering))).encode()).hexdigest()[:16]
    path = os.path.join(cache_dir(), f"bench-shaken-{len(r)}-{key}.npz")
    if os.path.exists(path):
        with np.load(path) as data:
            return {k: data[k] for k in data.files}
    cfg = bench_config(len(r), float(box[0]), float(box[2]), 0.0, dt=shake_dt, arch=arch, threads=threads)
    steps = int(round(shaken / shake_dt))
    log(f"shaking the bed {shaken:g} s at dt = {shake_dt:g} s ({steps} steps, frictionless; once, cached in {path}) ...")
    t0 = time.perf_counter()
    sim = Simulation(cfg)
    sim.reordering = reordering
    sim.set_state(position=x, radius=r)
    sim.start_shaking()
    chunk = max(1, steps // 200)
    if progress is not None:
        progress.start("shake", total=shaken)
    try:
        while sim.shaking_steps < steps:
            sim.step(min(chunk, steps - sim.shaking_steps))
            if progress is not None:
                progress.update(sim.shaking_time, sim.shaking_time)
    finally:
        if progress is not None:
            progress.stop()
    ck = dict(sim.get_checkpoint(), **{"bench/shake_dt": shake_dt})
    sim.close()
    os.makedirs(os.path.dirname(path), exist_ok=True)
    np.savez(path + ".tmp.npz", **ck)
    os.replace(path + ".tmp.npz", path)
    log(f"  shaken in {time.perf_counter() - t0:.0f} s wall, {ck['order/reorders']} reorders")
    return ck


def continue_shaken(sim, shaken_state: dict, xmu: float) -> None:
    """Put ``sim`` (a Simulation of the same packing, at its own dt) in the state of a
    :func:`shaken_checkpoint`: the same positions, velocities, spins, histories and row order,
    its shaking clock at the same time (the steps rescaled to its dt, to the nearest step), pair
    and wall friction ``xmu``, the forces recomputed before its next step."""
    ck = dict(shaken_state)
    steps = int(round(int(ck["shaking_steps"]) * float(ck["bench/shake_dt"]) / sim.dt))
    ck.update(step_count=steps, shaking_steps=steps, forces_valid=0)
    sim.set_checkpoint(ck)
    sim.set_friction(xmu, xmu)


def _timed_steps(sim, steps: int) -> float:
    """Seconds of wall time for sim.step(steps)."""
    t = time.perf_counter()
    sim.step(steps)
    return time.perf_counter() - t


def time_engine(packing: dict, xmu: float, steps: int, warmup: int, arch: str, threads: int,
                keep_state: bool = True, hook: str = "", reordering: bool = True, shaken_state: dict | None = None) -> dict:
    """ms/step of our engine on the packing, shaken, after warm-up (``hook``: with the extra
    force of :data:`BENCH_HOOKS` compiled in; reordering: the engine keeps its rows in spatial
    order). With ``shaken_state`` (a :func:`shaken_checkpoint`), also ``after_shaking``: the
    ms/step of ``steps`` steps continued from it (after ``warmup``) at this case's dt and
    friction, its row order as the shaken run left it (``ms_per_step``) and, with reordering,
    freshly sorted (``resorted_ms_per_step``)."""
    from ..engine.simulation import Simulation

    n = len(packing["radius"])
    box = packing["box"]
    cfg = bench_config(n, float(box[0]), float(box[2]), xmu, arch=arch, threads=threads)
    t0 = time.perf_counter()
    sim = Simulation(cfg, extra_forces=bench_hook(hook))
    sim.reordering = reordering
    sim.set_state(position=packing["position"], radius=packing["radius"])
    sim.start_shaking()
    sim.step(1)
    t_compile = time.perf_counter() - t0
    sim.step(max(0, warmup - 1))
    rebuilds = sim.nlist.rebuilds
    elapsed = _timed_steps(sim, steps)
    rebuilds = sim.nlist.rebuilds - rebuilds
    state = sim.get_state() if keep_state else None
    steps_run = int(sim.shaking_steps)
    after = {}
    if shaken_state is not None:
        continue_shaken(sim, shaken_state, xmu)
        reorders = sim.reorders
        sim.step(warmup)
        late_rebuilds = sim.nlist.rebuilds
        late = _timed_steps(sim, steps)
        late_rebuilds = sim.nlist.rebuilds - late_rebuilds
        after = {"shaken_s": float(shaken_state["shaking_steps"]) * float(shaken_state["bench/shake_dt"]),
                 "steps": steps, "seconds": late, "ms_per_step": 1e3 * late / steps, "steps_run": int(sim.shaking_steps),
                 "reorders_while_timed": sim.reorders - reorders, "rebuilds_while_timed": late_rebuilds,
                 "shaking_reorders": int(shaken_state["order/reorders"])}
        if reordering:
            sim.reorder()
            sim.step(warmup)
            after["resorted_seconds"] = _timed_steps(sim, steps)
            after["resorted_ms_per_step"] = 1e3 * after["resorted_seconds"] / steps
        after = {"after_shaking": after}
    result = {
        "engine": "taichigran", "n": n, "xmu": xmu, "steps": steps, "steps_run": steps_run, "seconds": elapsed,
        "ms_per_step": 1e3 * elapsed / steps, "compile_and_setup_s": t_compile,
        "particle_steps_per_s": n * steps / elapsed,
        "simulated_s_per_hour": 3600.0 / (elapsed / steps) * cfg.run.dt, "dt": cfg.run.dt,
        "schedule": f"{sim.workers} workers" if sim.workers else "per-step kernels", "backend": sim.device["backend"],
        "bytes_per_particle": field_bytes(sim) / n, "rebuilds_while_timed": rebuilds, "skin": cfg.skin,
        "contacts_per_particle": sim.coordination_number(), "state": state, "cfg": cfg, "hook": hook, **after,
    }
    sim.close()
    return result


def time_lammps(engine_result: dict, steps: int, warmup: int, threads: int, skin: float) -> dict:
    """The same state (taken after our warm-up) run by LAMMPS with the OPENMP suffix and the
    Verlet skin ``skin`` [m]."""
    from ..io import lammps

    cfg = engine_result["cfg"].replace({"neighbor.skin": skin})
    s = engine_result["state"]
    r = lammps.run_lammps(s, cfg, steps, threads=max(1, threads), suffix="omp", warmup=warmup,
                          shaking_time=s["shaking_time"])
    n = len(s["radius"])
    return {
        "engine": f"LAMMPS {r.get('version', '')}", "n": n, "xmu": engine_result["xmu"], "steps": steps,
        "steps_run": int(r["step"]),
        "seconds": r["seconds"], "ms_per_step": 1e3 * r["seconds_per_step"],
        "particle_steps_per_s": r["particle_steps_per_second"],
        "simulated_s_per_hour": 3600.0 / r["seconds_per_step"] * cfg.run.dt, "skin": skin, "dt": cfg.run.dt,
    }


def combine_rounds(runs: list) -> dict:
    """One result from the rounds of a case: totals over the rounds (steps, seconds and what
    follows from them), the first round's compile time, the rest from the last round."""
    out = dict(runs[-1])
    steps = sum(r["steps"] for r in runs)
    seconds = sum(r["seconds"] for r in runs)
    out.update(steps=steps, seconds=seconds, ms_per_step=1e3 * seconds / steps,
               particle_steps_per_s=out["n"] * steps / seconds,
               simulated_s_per_hour=3600.0 / (seconds / steps) * out["dt"],
               rounds=len(runs), round_ms_per_step=[r["ms_per_step"] for r in runs],
               round_steps=[r["steps"] for r in runs], round_steps_run=[r["steps_run"] for r in runs])
    if "compile_and_setup_s" in runs[0]:
        out["compile_and_setup_s"] = runs[0]["compile_and_setup_s"]
    if "rebuilds_while_timed" in runs[0]:
        out["rebuilds_while_timed"] = sum(r["rebuilds_while_timed"] for r in runs)
    return out


def combine_after(rounds: list, start_ms: list) -> dict:
    """The ``after_shaking`` of a case from those of its rounds (each timed right after the
    round at the start of shaking, ``start_ms`` [ms/step]): totals, and per round the ms/step
    and its ratio to the start's."""
    out = dict(rounds[-1])
    steps = sum(a["steps"] for a in rounds)
    out.update(steps=steps, seconds=sum(a["seconds"] for a in rounds),
               round_ms_per_step=[a["ms_per_step"] for a in rounds],
               round_ratios=[a["ms_per_step"] / m for a, m in zip(rounds, start_ms)])
    out["ms_per_step"] = 1e3 * out["seconds"] / steps
    out["steps_run"] = [a["steps_run"] for a in rounds]
    out["rebuilds_while_timed"] = sum(a["rebuilds_while_timed"] for a in rounds)
    if "resorted_seconds" in out:
        out["resorted_ms_per_step"] = 1e3 * sum(a["resorted_seconds"] for a in rounds) / steps
    return out


def peak_rss_bytes() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def round_steps(steps: int, rounds: int) -> list[int]:
    """``steps`` split into ``rounds`` rounds as evenly as possible (the first ones one longer)."""
    return [steps // rounds + (1 if r < steps % rounds else 0) for r in range(rounds)]


def run_cases(packing: dict, xmus, steps: int, warmup: int, rounds: int, arch: str, threads: int,
              lammps_threads: int = 0, lammps_skin: float | None = None, hook: str = "", order: str = "sorted",
              shaken: float = 0.0, shake_dt: float = SHAKE_DT, log=print, progress=None) -> list[dict]:
    """One result per friction coefficient in ``xmus``: our engine on ``packing`` for ``steps``
    timed steps in ``rounds`` rounds (:func:`combine_rounds`); with ``lammps_skin`` [particle
    diameters], each of our rounds is followed by a LAMMPS round on the same state, and the result
    holds ``lammps`` (its combined rounds), ``ratio`` (LAMMPS ms/step over ours) and
    ``round_ratios``. With ``hook``, each row is followed by the same case with the extra
    force, in rounds alternating with the plain ones; it holds ``hook_cost``, its ms/step over
    the plain row's minus 1. ``order``: one of ORDERS (:func:`ordered`; as-is turns the engine's
    reordering off). ``shaken`` [s] > 0: the last round also times the speed after that much
    shaking at ``shake_dt`` (:func:`shaken_checkpoint`; its ``after_shaking``, kept in the row).
    Each case shows a progress bar over its rounds (on a terminal)."""
    packing = ordered(packing, order)
    reordering = order != "as-is"
    shaken_state = (shaken_checkpoint(packing, shaken, shake_dt, reordering, arch, threads, log, progress)
                    if shaken > 0 else None)
    rows = []
    for xmu in xmus:
        ours_rounds, lammps_rounds, hook_rounds = [], [], []
        plan = round_steps(steps, rounds)
        what = f"xmu = {xmu:g}: rounds (setup, warm-up, timed steps{', then LAMMPS' if lammps_skin is not None else ''})"
        for r, k in track(list(enumerate(plan)), what):
            ours = time_engine(packing, xmu, k, warmup, arch, threads, reordering=reordering, shaken_state=shaken_state)
            ours_rounds.append(ours)
            if hook:
                hook_rounds.append(time_engine(packing, xmu, k, warmup, arch, threads, keep_state=False, hook=hook,
                                               reordering=reordering))
            if lammps_skin is not None:
                lammps_rounds.append(time_lammps(ours, k, warmup, lammps_threads,
                                                 lammps_skin * ours["cfg"].particles.diameter))
        row = combine_rounds(ours_rounds)
        if shaken_state is not None:
            row["after_shaking"] = combine_after([o["after_shaking"] for o in ours_rounds], row["round_ms_per_step"])
        if lammps_rounds:
            theirs = combine_rounds(lammps_rounds)
            row["lammps"] = theirs
            row["ratio"] = theirs["ms_per_step"] / row["ms_per_step"]
            row["round_ratios"] = [b / a for a, b in zip(row["round_ms_per_step"], theirs["round_ms_per_step"])]
        rows.append(row)
        if hook_rounds:
            hooked = combine_rounds(hook_rounds)
            hooked["hook_cost"] = hooked["ms_per_step"] / row["ms_per_step"] - 1.0
            rows.append(hooked)
    return rows


def run_scaling(sizes, steps: int, warmup: int, arch: str, threads: int, log, progress=None) -> list[dict]:
    """xmu = 0 on packings of about each N in ``sizes`` (tiled beyond 20000), with fewer steps for
    larger N (``steps`` x 20000 / N / 4, at least 50), each with the process' peak RSS after it
    (a spinner with the elapsed time while each one runs, on a terminal)."""
    out = []
    for n in sizes:
        pk = packing_for(n, min(n, PAPER_N), arch, threads, log, progress)
        k = max(50, steps * PAPER_N // max(n, 1) // 4)
        with progress_bar(f"N = {n}: compile, warm-up and {k} timed steps"):
            res = time_engine(pk, 0.0, k, max(1, warmup // 4), arch, threads, keep_state=False)
        del pk
        res["peak_rss_bytes"] = peak_rss_bytes()
        out.append(res)
    return out


def to_json(rows: list, scale_rows: list, threads: int) -> dict:
    """The JSON document of a benchmark: cases, scaling and the machine."""
    def clean(r):
        return {k: (clean(v) if isinstance(v, dict) else v) for k, v in r.items() if k not in ("state", "cfg")}

    return {"cases": [clean(r) for r in rows], "scaling": [clean(r) for r in scale_rows],
            "machine": {"node": platform.node(), "cores": os.cpu_count(), "threads": threads,
                        "processor": platform.processor()}}
