"""``taichigran bench --contention``: steps/s of runs that share the machine's cores, side by side.

Users start two runs in two terminals, leave a sweep running while they try a preset, or run
beside a compile or a browser. The cases, on the bench's packing and shaking (``--n``, ``--xmu``;
each friction coefficient in turn):

- *alone*: one run;
- *two at once*: two runs started together;
- *beside a busy process*: one run beside a process that keeps one core busy (a spinning loop,
  as ``yes > /dev/null``);

each for taichigran with its default threads (all cores; the worker count adapts,
:mod:`taichigran.engine.worker_count`), for taichigran with ``run.threads = 1``, and with
``--vs-lammps`` for LAMMPS at the bench's settings (its OPENMP styles on ``--threads`` or all
cores, the ``--lammps-skin``). Every run is a process of its own: it builds its engine (compiled,
or loaded from the cache), warms up for ``--warmup`` steps, and waits; all the runs of a case
then start their timed steps at the same instant, in calls of CHUNKS-th of ``--steps``, and the
first to finish its ``--steps`` stops the others after their current call, so that every rate is
measured while all of them run. ``--rounds`` repeats the cases, alternating them within each
round, so that all of them sample the same minutes of a noisy machine. A case's rate per run is
its steps over its seconds, summed over the rounds; *together* is the sum over its runs.
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.connection
import os
import time
from dataclasses import dataclass

from ..errors import InputError

#: a run's timed steps go in this many calls (the runner, too, steps from event to event)
CHUNKS = 100
#: seconds a run may take to build its engine and warm up before the case is given up
READY_TIMEOUT = 900.0


@dataclass(frozen=True)
class Case:
    """One situation: ``copies`` runs of ``engine`` (taichigran or LAMMPS) on ``threads`` threads
    (0: the default, all cores), beside ``busy`` busy processes."""

    situation: str
    engine: str
    threads: int
    copies: int = 1
    busy: int = 0

    @property
    def label(self) -> str:
        if self.engine == "LAMMPS":
            return "LAMMPS (OPENMP, all threads)" if not self.threads else f"LAMMPS (OPENMP, {self.threads} threads)"
        return "taichigran (default threads)" if not self.threads else f"taichigran (run.threads = {self.threads})"


SITUATIONS = (("alone", 1, 0), ("two at once", 2, 0), ("beside a busy process", 1, 1))


def cases(lammps: bool, lammps_threads: int) -> list[Case]:
    """The cases of a contention bench, in the order of its table."""
    out = []
    engines = [("taichigran", 0), ("taichigran", 1)] + ([("LAMMPS", lammps_threads)] if lammps else [])
    for engine, threads in engines:
        for situation, copies, busy in SITUATIONS:
            out.append(Case(situation, engine, threads, copies, busy))
    return out


# ---- the processes ----------------------------------------------------------------------------------
def _busy() -> None:
    """A busy process: one core spinning until it is terminated."""
    while True:
        pass


def _timed(step, steps: int, stop) -> tuple[int, float]:
    """(steps done, seconds): ``step(k)`` in CHUNKS calls until ``steps`` or until ``stop`` is set."""
    chunk = max(1, steps // CHUNKS)
    done = 0
    t0 = time.perf_counter()
    while done < steps and not stop.is_set():
        k = min(chunk, steps - done)
        step(k)
        done += k
    return done, time.perf_counter() - t0


def _taichigran_run(spec: dict, conn, stop) -> dict:
    from .speed import bench_config
    from ..engine.simulation import Simulation

    pk = spec["packing"]
    box = pk["box"]
    cfg = bench_config(len(pk["radius"]), float(box[0]), float(box[2]), spec["xmu"], arch="cpu",
                       threads=spec["threads"])
    sim = Simulation(cfg)
    sim.reordering = spec["reordering"]
    sim.set_state(position=pk["position"], radius=pk["radius"])
    sim.start_shaking()
    changes = []
    clock = {"go": time.perf_counter()}
    sim.worker_count.log = lambda line: changes.append((time.perf_counter() - clock["go"], line))
    sim.step(max(1, spec["warmup"]))
    conn.send(("ready",))
    conn.recv()
    clock["go"] = time.perf_counter()
    done, seconds = _timed(sim.step, spec["steps"], stop)
    out = {"steps": done, "seconds": seconds, "workers": sim.active_workers, "changes": changes}
    sim.close()
    return out


def _lammps_run(spec: dict, conn, stop) -> dict:
    from ..config import config_from_toml
    from ..io.lammps.run import lammps_session

    cfg = config_from_toml(spec["config"], "the contention bench's config")
    with lammps_session(spec["state"], cfg, threads=spec["threads"], suffix="omp") as lmp:
        lmp.command(f"run {max(1, spec['warmup'])}")
        conn.send(("ready",))
        conn.recv()
        done, seconds = _timed(lambda k: lmp.command(f"run {k} pre no post no"), spec["steps"], stop)
    return {"steps": done, "seconds": seconds, "workers": spec["threads"], "changes": []}


def _run(spec: dict, conn, stop) -> None:
    """The body of one run's process: build, warm up, say "ready", wait for "go", step, report
    (its stdout, where Taichi and LAMMPS print their banners, goes to the null device)."""
    os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "False")
    os.dup2(os.open(os.devnull, os.O_WRONLY), 1)
    try:
        result = (_taichigran_run if spec["engine"] == "taichigran" else _lammps_run)(spec, conn, stop)
        conn.send(("done", result))
    except BaseException as exc:  # reported by the parent as one line
        conn.send(("error", f"{type(exc).__name__}: {' '.join(str(exc).split())}"))


def run_case(case: Case, spec: dict) -> list[dict]:
    """The runs of ``case`` (``spec``: what every run needs, :func:`measure`), started together;
    one result per run: steps, seconds, workers (of its latest launch), changes (its worker-count
    changes: seconds after the start of the timed steps, log line)."""
    ctx = multiprocessing.get_context("spawn")
    stop = ctx.Event()
    busy = [ctx.Process(target=_busy, daemon=True) for _ in range(case.busy)]
    runs, pipes = [], []
    run_spec = dict(spec, engine=case.engine,
                    threads=case.threads if case.engine == "taichigran" else spec["lammps_threads"])
    try:
        for p in busy:
            p.start()
        for _ in range(case.copies):
            here, there = ctx.Pipe()
            p = ctx.Process(target=_run, args=(run_spec, there, stop), daemon=True)
            p.start()
            runs.append(p)
            pipes.append(here)
        for c in pipes:
            _expect(c, "ready", case)
        for c in pipes:
            c.send(("go",))
        results = [None] * len(pipes)
        while any(r is None for r in results):
            waiting = [c for c, r in zip(pipes, results) if r is None]
            for c in multiprocessing.connection.wait(waiting):
                results[pipes.index(c)] = _expect(c, "done", case)
                stop.set()  # the first to finish ends the case: the others stop after their call
        return results
    finally:
        stop.set()
        for p in busy:
            p.terminate()
        for p in runs + busy:
            p.join(timeout=30)
            if p.is_alive():
                p.kill()


def _expect(conn, what: str, case: Case):
    if not conn.poll(READY_TIMEOUT):
        raise InputError(f"contention bench: a run of {case.label} {case.situation} did not get {what} "
                         f"within {READY_TIMEOUT:g} s")
    try:
        message = conn.recv()
    except EOFError:
        raise InputError(f"contention bench: a run of {case.label} {case.situation} ended without a result") from None
    if message[0] == "error":
        raise InputError(f"contention bench: a run of {case.label} {case.situation} failed: {message[1]}")
    return message[1] if len(message) > 1 else None


def shaking_start_state(packing: dict, cfg) -> dict:
    """The state (Simulation.get_state) of ``packing`` at the start of shaking under ``cfg``: what
    LAMMPS gets, as in ``taichigran bench --vs-lammps`` (masses from the config's density)."""
    from ..engine.simulation import Simulation

    sim = Simulation(cfg)
    try:
        sim.set_state(position=packing["position"], radius=packing["radius"])
        sim.start_shaking()
        return sim.get_state()
    finally:
        sim.close()


def measure(packing: dict, xmu: float, steps: int, warmup: int, rounds: int, lammps_threads: int = 0,
            lammps_skin: float | None = None, reordering: bool = True, progress=None) -> dict:
    """Every case of :func:`cases` (LAMMPS with ``lammps_skin`` [particle diameters], None: not) on
    ``packing`` with friction ``xmu``, ``rounds`` times, alternating. Returns {"xmu", "steps",
    "rounds", "rows"}: one row per case with its runs' rates [steps/s] (``rates``, summed over the
    rounds), ``together`` (their sum), ``round_together`` (per round) and ``changes`` (the
    worker-count changes of its taichigran runs)."""
    from .speed import bench_config

    n = len(packing["radius"])
    box = packing["box"]
    spec = {"packing": packing, "xmu": xmu, "steps": steps, "warmup": warmup, "reordering": reordering,
            "lammps_threads": lammps_threads or os.cpu_count() or 1}
    lammps = lammps_skin is not None
    if lammps:
        cfg = bench_config(n, float(box[0]), float(box[2]), xmu, arch="cpu")
        cfg = cfg.replace({"neighbor.skin": lammps_skin * cfg.particles.diameter})
        spec.update(config=cfg.to_toml(), state=shaking_start_state(packing, cfg))
    todo = cases(lammps, spec["lammps_threads"])
    measured = {c: [] for c in todo}
    for r in range(rounds):
        for c in todo:
            measured[c].append(run_case(c, spec))
            if progress is not None:
                progress()
    rows = []
    for c in todo:
        runs = measured[c]
        rates = [sum(rr[i]["steps"] for rr in runs) / sum(rr[i]["seconds"] for rr in runs) for i in range(c.copies)]
        rows.append({"situation": c.situation, "engine": c.engine, "threads": c.threads, "label": c.label,
                     "copies": c.copies, "busy": c.busy, "rates": rates, "together": sum(rates),
                     "round_together": [sum(x["steps"] / x["seconds"] for x in rr) for rr in runs],
                     "workers": [[x["workers"] for x in rr] for rr in runs],
                     "changes": [[x["changes"] for x in rr] for rr in runs]})
    return {"n": n, "xmu": xmu, "steps": steps, "warmup": warmup, "rounds": rounds, "rows": rows}


def verdicts(result: dict) -> list[str]:
    """The issue's targets checked on a :func:`measure` result, and LAMMPS under the same loads
    (one line each)."""
    rows = {(r["situation"], r["engine"], r["threads"]): r for r in result["rows"]}
    lines = []
    alone, two = rows.get(("alone", "taichigran", 0)), rows.get(("two at once", "taichigran", 0))
    busy, busy_one = rows.get(("beside a busy process", "taichigran", 0)), rows.get(("beside a busy process", "taichigran", 1))
    if alone and two:
        per_round = ", ".join(f"{100 * t / a:.0f} %" for t, a in zip(two["round_together"], alone["round_together"]))
        lines.append(f"two default runs at once: together {100 * two['together'] / alone['together']:.0f} % of one "
                     f"alone (target >= 85 %; per round {per_round})")
    if busy and busy_one:
        per_round = ", ".join(f"{a / b:.2f}x" for a, b in zip(busy["round_together"], busy_one["round_together"]))
        lines.append(f"one default run beside a busy process: {busy['together'] / busy_one['together']:.2f}x "
                     f"run.threads = 1 beside it (target >= 1; per round {per_round})")
    lammps = {s: r for (s, e, _), r in rows.items() if e == "LAMMPS"}
    if lammps:
        a = lammps["alone"]["together"]
        lines.append(f"LAMMPS: two at once together {100 * lammps['two at once']['together'] / a:.0f} % of one alone, "
                     f"beside a busy process {100 * lammps['beside a busy process']['together'] / a:.0f} %")
        ours = [(s, rows.get((s, "taichigran", 0))) for s, _, _ in SITUATIONS]
        lines.append("taichigran (default threads) over LAMMPS: "
                     + ", ".join(f"{s} {r['together'] / lammps[s]['together']:.2f}x" for s, r in ours if r))
    return lines


def table(result: dict, title: str):
    """The rich Table of a :func:`measure` result."""
    from rich.table import Table

    t = Table(title=title)
    for col in ("situation", "engine", "steps/s per run", "together", "vs alone", "worker changes"):
        t.add_column(col, justify="left" if col in ("situation", "engine", "worker changes") else "right")
    alone = {(r["engine"], r["threads"]): r["together"] for r in result["rows"] if r["situation"] == "alone"}
    for r in result["rows"]:
        changes = [line for rr in r["changes"] for run in rr for _, line in run]
        moves = sorted({line.split(" at step")[0].replace("CPU workers ", "") for line in changes})
        t.add_row(r["situation"], r["label"], " and ".join(f"{v:,.0f}" for v in r["rates"]), f"{r['together']:,.0f}",
                  f"{r['together'] / alone[(r['engine'], r['threads'])]:.2f}",
                  (f"{len(changes)}: " + ", ".join(moves)) if changes else "")
    return t
