"""``taichigran bench``: the options, tables and JSON of :mod:`taichigran.benchmark.speed` (which measures)."""

from __future__ import annotations

import argparse
import json
import os
import platform

from ..errors import ExitCode, InputError
from .common import numbers

NAME = "bench"
HELP = "engine throughput on a settled, shaken box (optionally against LAMMPS)"


def add_arguments(p) -> None:
    from ..benchmark import speed as bench

    p.description = bench.__doc__
    p.formatter_class = argparse.RawDescriptionHelpFormatter
    p.add_argument("--n", type=int, default=bench.PAPER_N, help="particles (default 20000)")
    p.add_argument("--steps", type=int, default=2000, help="timed steps per case (default 2000)")
    p.add_argument("--warmup", type=int, default=200, help="untimed steps after compilation (default 200)")
    p.add_argument("--rounds", type=int, default=3,
                   help="split the timed steps into this many rounds, alternating with LAMMPS' (default 3)")
    p.add_argument("--arch", default="cpu", help="Taichi backend: cpu, gpu, cuda, vulkan (default cpu)")
    p.add_argument("--threads", type=int, default=0, help="CPU threads (0 = all cores)")
    p.add_argument("--xmu", default="0,0.1", help="comma-separated friction coefficients (default 0,0.1)")
    p.add_argument("--vs-lammps", action="store_true", help="run LAMMPS on the same state and print the ratio")
    p.add_argument("--lammps-skin", type=float, default=0.1,
                   help="LAMMPS' Verlet skin in particle diameters (default 0.1)")
    p.add_argument("--hook", default="", choices=("",) + tuple(bench.BENCH_HOOKS),
                   help="also time each case with this extra force compiled into the step (drag: air drag)")
    p.add_argument("--scaling", default="", help="comma-separated N for a scaling table, e.g. 2000,20000,80000,180000")
    p.add_argument("--from", dest="source", default="",
                   help="benchmark this packing: a LAMMPS data file (atom_style sphere) or a taichigran checkpoint")
    p.add_argument("--order", choices=bench.ORDERS, default="sorted",
                   help="the particles' order given to the engine: sorted (default), shuffled, "
                        "as-is (the input's, with the engine's reordering off)")
    p.add_argument("--shaken", type=float, default=0.0, metavar="S",
                   help="also time the steps after S simulated seconds of shaking (default 0: not); the bed is "
                        "shaken once, frictionless, at --shake-dt, and cached")
    p.add_argument("--shake-dt", type=float, default=bench.SHAKE_DT, metavar="DT",
                   help=f"time step [s] of --shaken's shaking (default {bench.SHAKE_DT:g})")
    p.add_argument("--contention", action="store_true",
                   help="instead: steps/s alone, two at once and beside a busy process, for taichigran (default "
                        "threads and run.threads = 1) and, with --vs-lammps, LAMMPS, side by side "
                        "(taichigran.benchmark.contention)")
    p.add_argument("--json", default="", help="also write the results to this JSON file")


def run(args) -> int:
    import numpy as np
    from rich.console import Console
    from rich.table import Table

    from ..benchmark import speed as bench
    from ..ui import Progress

    console = Console(width=max(120, Console().width))
    xmus = numbers(args.xmu, "--xmu")
    scaling = numbers(args.scaling, "--scaling", int)
    if args.n < 2 or args.steps < 1 or any(n < 2 for n in scaling):
        raise InputError("bench needs --n >= 2 and --steps >= 1")
    if not 1 <= args.rounds <= args.steps:
        raise InputError(f"--rounds must be between 1 and --steps ({args.steps}), got {args.rounds}")
    if not args.shaken >= 0:
        raise InputError(f"--shaken must be >= 0 (simulated seconds), got {args.shaken:g}")
    if not args.shake_dt > 0:
        raise InputError(f"--shake-dt must be > 0 (seconds), got {args.shake_dt:g}")
    if not args.lammps_skin > 0:
        raise InputError(f"--lammps-skin must be > 0 (particle diameters), got {args.lammps_skin:g}")
    if args.vs_lammps:
        from ..io import lammps

        if not lammps.lammps_available():
            raise InputError(f"--vs-lammps needs LAMMPS' Python module: {lammps.INSTALL_HINT}")
    threads = args.threads or os.cpu_count()
    log = lambda msg: console.print(msg, style="dim")  # noqa: E731
    progress = Progress()  # the settling of a packing not yet cached takes minutes
    if args.source:
        if not os.path.exists(args.source):
            raise InputError(f"--from: file not found: {args.source}")
        packing = bench.packing_from_file(args.source)
    else:
        packing = bench.packing_for(args.n, min(args.n, bench.PAPER_N), args.arch, args.threads, log, progress)
    if args.contention:
        return _contention(args, bench.ordered(packing, args.order), xmus, threads, console)
    rows = bench.run_cases(packing, xmus, args.steps, args.warmup, args.rounds, args.arch, args.threads,
                           lammps_threads=threads, lammps_skin=args.lammps_skin if args.vs_lammps else None,
                           hook=args.hook, order=args.order, shaken=args.shaken, shake_dt=args.shake_dt,
                           log=log, progress=progress)

    source = args.source or "settled packing"
    table = Table(title=f"taichigran bench: {platform.node()} · {os.cpu_count()} cores · {threads} threads · "
                        f"arch {args.arch} · {source}, order {args.order}")
    for col in ("engine", "N", "xmu", "skin/d", "ms/step", "particle-steps/s", "sim s / wall h", "compile+setup s"):
        table.add_column(col, justify="right")
    if args.vs_lammps:
        table.add_column("speed-up", justify="right")
    for row in rows:
        d = row["cfg"].particles.diameter
        engine = f"taichigran ({row['schedule']})" + (f" + {row['hook']} hook" if row.get("hook") else "")
        cells = [engine, str(row["n"]), f"{row['xmu']:g}", f"{row['skin'] / d:.2g}",
                 f"{row['ms_per_step']:.3f}",
                 f"{row['particle_steps_per_s']:.3g}", f"{row['simulated_s_per_hour']:.3g}",
                 f"{row['compile_and_setup_s']:.1f}"]
        if args.vs_lammps:
            cells.append(f"{row['ratio']:.2f}x" if "ratio" in row else "")
        table.add_row(*cells)
        if args.vs_lammps and "lammps" in row:
            lam = row["lammps"]
            table.add_row(lam["engine"], str(lam["n"]), f"{lam['xmu']:g}", f"{lam['skin'] / d:.2g}", f"{lam['ms_per_step']:.3f}",
                          f"{lam['particle_steps_per_s']:.3g}", f"{lam['simulated_s_per_hour']:.3g}", "", "")
    console.print(table)
    for row in rows:
        if "hook_cost" in row:
            console.print(f"xmu = {row['xmu']:g}: the {row['hook']} hook costs {100 * row['hook_cost']:+.1f} % per step "
                          f"(rounds: {', '.join(f'{v:.3f}' for v in row['round_ms_per_step'])} ms/step)")
        if "after_shaking" in row:
            a = row["after_shaking"]
            resorted = (f"; {a['resorted_ms_per_step']:.3f} with the rows sorted afresh"
                        if "resorted_ms_per_step" in a else "")
            console.print(f"xmu = {row['xmu']:g}: {a['ms_per_step']:.3f} ms/step after {a['shaken_s']:g} s of shaking, "
                          f"{row['ms_per_step']:.3f} at its start; per round "
                          + ", ".join(f"{q:.2f}x" for q in a["round_ratios"])
                          + f" (median {float(np.median(a['round_ratios'])):.2f}x); "
                          f"{a['shaking_reorders']} reorders while shaking{resorted}; neighbour-list rebuilds in "
                          f"the timed steps: {a['rebuilds_while_timed']} after shaking, {row['rebuilds_while_timed']} at the start")
    if args.vs_lammps and args.rounds > 1:
        for row in (r for r in rows if "round_ratios" in r):
            console.print(f"xmu = {row['xmu']:g}: speed-up per round " +
                          ", ".join(f"{q:.2f}x" for q in row["round_ratios"]) +
                          f" (median {float(np.median(row['round_ratios'])):.2f}x)")
    console.print(f"fields: {rows[0]['bytes_per_particle']:.0f} bytes/particle; "
                  f"process peak RSS {bench.peak_rss_bytes() / 1e6:.0f} MB; "
                  f"contacts/particle {rows[0]['contacts_per_particle']:.2f}")

    scale_rows = bench.run_scaling(scaling, args.steps, args.warmup, args.arch, args.threads, log, progress) if scaling else []
    if scale_rows:
        st = Table(title="scaling (xmu = 0; N > 20000: the 20000-sphere packing tiled k x k in x, y)")
        for col in ("N", "schedule", "ms/step", "ns / particle-step", "particle-steps/s", "field bytes/particle",
                    "peak RSS MB"):
            st.add_column(col, justify="right")
        for res in scale_rows:
            st.add_row(str(res["n"]), res["schedule"], f"{res['ms_per_step']:.3f}", f"{1e9 / res['particle_steps_per_s']:.1f}",
                       f"{res['particle_steps_per_s']:.3g}", f"{res['bytes_per_particle']:.0f}",
                       f"{res['peak_rss_bytes'] / 1e6:.0f}")
        console.print(st)
        if len(scale_rows) > 1 and scale_rows[-1]["n"] > scale_rows[0]["n"]:
            a, b = scale_rows[-2], scale_rows[-1]
            marginal = (b["peak_rss_bytes"] - a["peak_rss_bytes"]) / b["n"]
            console.print(f"peak memory per particle: the process peak grew by {marginal:.0f} bytes per particle "
                          f"during the N = {b['n']} case (its fields, packing and copies are all new)")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(bench.to_json(rows, scale_rows, threads), fh, indent=1)
    return ExitCode.OK



def _contention(args, packing, xmus, threads, console) -> int:
    """``--contention``: the cases of :mod:`taichigran.benchmark.contention` for each friction coefficient."""
    from ..benchmark import contention
    from ..ui import progress_bar

    if args.arch != "cpu":
        raise InputError(f"--contention measures the CPU schedule: use --arch cpu, got {args.arch!r}")
    skin = args.lammps_skin if args.vs_lammps else None
    results = []
    for xmu in xmus:
        total = len(contention.cases(args.vs_lammps, threads)) * args.rounds
        with progress_bar(f"xmu = {xmu:g}: {total} cases (each: start, compile, warm up, timed steps)", total) as bar:
            result = contention.measure(packing, xmu, args.steps, args.warmup, args.rounds, lammps_threads=threads,
                                        lammps_skin=skin, reordering=args.order != "as-is", progress=bar.advance)
        results.append(result)
        title = (f"taichigran bench --contention: {platform.node()} · {os.cpu_count()} cores · N = {result['n']} · "
                 f"xmu = {xmu:g} · {args.steps} steps after {args.warmup}, {args.rounds} rounds")
        console.print(contention.table(result, title))
        for line in contention.verdicts(result):
            console.print(line)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"contention": results, "machine": {"node": platform.node(), "cores": os.cpu_count(),
                                                          "processor": platform.processor()}}, fh, indent=1)
    return ExitCode.OK
