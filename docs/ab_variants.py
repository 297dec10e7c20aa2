"""Engine variants timed side by side in one process, and checked bitwise against the first.

    git worktree add /tmp/variant HEAD      # then edit the variant
    python3 docs/ab_variants.py --xmu 0.1 . /tmp/variant [more checkouts]

Each checkout's ``taichigran`` package is copied under its own name and imported into this
process (Taichi initialized once), each builds the bench's settled packing (shuffled, as
``taichigran bench --order shuffled``), and the variants then alternate short rounds of steps
(A B B A ...), so that every variant samples the same minutes of a noisy machine: the per-round
ratios to the first variant resolve a few per cent where separate processes, minutes apart,
scatter by 10-30 %. After the rounds every variant has taken the same steps; the largest
position difference from the first variant says whether the change kept the trajectory
bitwise. What it measured is in docs/performance.md.
"""

import argparse
import importlib
import os
import re
import shutil
import statistics
import sys
import tempfile
import time

import numpy as np


def import_as(checkout: str, name: str, into: str):
    """The checkout's taichigran package, copied to into/name and imported as `name`."""
    dst = os.path.join(into, name)
    shutil.copytree(os.path.join(checkout, "taichigran"), dst, ignore=shutil.ignore_patterns("__pycache__"))
    for root, _, files in os.walk(dst):
        for f in files:
            if f.endswith(".py"):
                path = os.path.join(root, f)
                with open(path) as fh:
                    text = fh.read()
                renamed = re.sub(r"\btaichigran\.", f"{name}.", text)
                if renamed != text:
                    with open(path, "w") as fh:
                        fh.write(renamed)
    return importlib.import_module(name)


def bench_module(name: str):
    """The benchmark module of a checkout imported as ``name`` (``benchmark.speed``; ``bench`` in
    checkouts before the benchmark package)."""
    try:
        return importlib.import_module(name + ".benchmark.speed")
    except ModuleNotFoundError:
        return importlib.import_module(name + ".bench")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkouts", nargs="+", help="repository checkouts; the first is the reference")
    ap.add_argument("--xmu", type=float, default=0.1, help="friction coefficient, pair and walls (default 0.1)")
    ap.add_argument("--n", type=int, default=20000, help="particles (default 20000)")
    ap.add_argument("--steps", type=int, default=200, help="steps per round (default 200)")
    ap.add_argument("--rounds", type=int, default=24, help="rounds per variant (default 24)")
    args = ap.parse_args(argv)

    workdir = tempfile.mkdtemp(prefix="ab-variants-")
    sys.path.insert(0, workdir)
    names = [f"variant{k}" for k in range(len(args.checkouts))]
    for checkout, name in zip(args.checkouts, names):
        import_as(checkout, name, workdir)
    bench0 = bench_module(names[0])
    packing = bench0.ordered(bench0.packing_for(args.n, args.n, "cpu", 0, print), "shuffled")
    box = packing["box"]
    sims = []
    for k, name in enumerate(names):
        if k:  # Taichi is initialized once, by the first variant
            importlib.import_module(name + ".engine.runtime")._current = \
                importlib.import_module(names[0] + ".engine.runtime")._current
        bench = bench_module(name)
        simulation = importlib.import_module(name + ".engine.simulation")
        cfg = bench.bench_config(len(packing["radius"]), float(box[0]), float(box[2]), args.xmu, arch="cpu", threads=0)
        sim = simulation.Simulation(cfg)
        sim.set_state(position=packing["position"], radius=packing["radius"])
        sim.start_shaking()
        t = time.perf_counter()
        sim.step(1)
        print(f"{args.checkouts[k]}: compiled in {time.perf_counter() - t:.1f} s", flush=True)
        sim.step(args.steps)  # warm-up
        sims.append(sim)

    ms = [[] for _ in sims]
    for r in range(args.rounds):
        order = range(len(sims)) if r % 2 == 0 else reversed(range(len(sims)))
        for k in order:
            t = time.perf_counter()
            sims[k].step(args.steps)
            ms[k].append(1e3 * (time.perf_counter() - t) / args.steps)

    x0 = sims[0].get_state()["position"]
    print(f"xmu = {args.xmu:g}, N = {len(packing['radius'])}, {args.rounds} rounds of {args.steps} steps")
    for k, checkout in enumerate(args.checkouts):
        line = f"{checkout}: median {statistics.median(ms[k]):.3f} ms/step"
        if k:
            ratios = [a / b for a, b in zip(ms[0], ms[k])]
            q1, q2, q3 = statistics.quantiles(ratios, n=4)
            dx = float(np.abs(sims[k].get_state()["position"] - x0).max())
            line += (f", speed-up over the first per round: median {q2:.3f} (quartiles {q1:.3f}, {q3:.3f}); "
                     f"max |dx| from the first {dx:.3g} m" + (" (bitwise the same)" if dx == 0 else ""))
        print(line)
    shutil.rmtree(workdir, ignore_errors=True)


if __name__ == "__main__":
    main()
