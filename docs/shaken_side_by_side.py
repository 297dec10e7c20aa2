"""The bench bed at the start of shaking against the same bed after 1 s of shaking, side by side.

    python3 docs/shaken_side_by_side.py --xmu 0.1 [--rounds 16]

`taichigran bench --shaken 1` times the shaken bed once per round, a few seconds after the start,
so on a noisy host its median of three rounds scatters by 10 %. Here three engines live in one
process: the bench's packing (shuffled, then in the engine's order) at its start, the same bed
after the bench's 1 s of shaking (:func:`taichigran.benchmark.speed.shaken_checkpoint`, cached) with its
rows as the shaking left them, and that bed with its rows sorted afresh. Each round restores every
engine's own state and times the bench's window (500 steps after 100 of warm-up), the engines in
alternating order; the per-round ratios to the start resolve a few per cent. What it measured is
in docs/performance.md.
"""

import argparse
import statistics
import time

from taichigran.benchmark import speed as bench
from taichigran.engine.simulation import Simulation

KINDS = ("start", "as the shaking left the rows", "rows sorted afresh")


def engines(xmu: float) -> list:
    """(Simulation, its checkpoint) for each of KINDS, at the bench's dt, pair and wall friction xmu."""
    packing = bench.ordered(bench.packing_for(20000, 20000, "cpu", 0, print), "shuffled")
    shaken = bench.shaken_checkpoint(packing, 1.0)
    box = packing["box"]
    out = []
    for kind in KINDS:
        cfg = bench.bench_config(len(packing["radius"]), float(box[0]), float(box[2]), xmu, arch="cpu", threads=0)
        sim = Simulation(cfg)
        sim.set_state(position=packing["position"], radius=packing["radius"])
        sim.start_shaking()
        sim.step(1)
        if kind != KINDS[0]:
            bench.continue_shaken(sim, shaken, xmu)
            if kind == KINDS[2]:
                sim.reorder()
        out.append((sim, sim.get_checkpoint()))
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--xmu", type=float, default=0.1, help="friction coefficient, pair and walls (default 0.1)")
    ap.add_argument("--rounds", type=int, default=16, help="rounds (default 16)")
    args = ap.parse_args(argv)
    sims = engines(args.xmu)
    ms = [[] for _ in sims]
    for r in range(args.rounds):
        for k in (range(len(sims)) if r % 2 == 0 else reversed(range(len(sims)))):
            sim, checkpoint = sims[k]
            sim.set_checkpoint(checkpoint)
            sim.step(100)
            t = time.perf_counter()
            sim.step(500)
            ms[k].append(1e3 * (time.perf_counter() - t) / 500)
    print(f"xmu = {args.xmu:g}, {args.rounds} rounds of 500 steps (after 100)")
    for k, kind in enumerate(KINDS):
        line = f"{kind}: median {statistics.median(ms[k]):.3f} ms/step"
        if k:
            q1, q2, q3 = statistics.quantiles([b / a for a, b in zip(ms[0], ms[k])], n=4)
            line += f"; its time over the start's per round: median {q2:.3f} (quartiles {q1:.3f}, {q3:.3f})"
        print(line)


if __name__ == "__main__":
    main()
