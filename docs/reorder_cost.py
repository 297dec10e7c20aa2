"""The cost of one reorder against 20 steps, 2 threads (issue 15): on a packing file (e.g. the
LAMMPS-sedimented bed of docs/lammps_sediment.py), or without an argument on the bench's own
20,000-sphere packing; the packing is shuffled first. Also the memory: the fields' bytes per
particle and the process' resident memory before and after the reorders (no growth: a reorder
allocates nothing but its N-integer order), and, side by side, the same reorder done through
numpy copies (tests/support/reorder_numpy.py, the engine's way until 2026-12-18).

    python3 docs/reorder_cost.py [lammps-bed.data]
"""
import os
import sys
import time

import numpy as np

from taichigran import Simulation
from taichigran.benchmark import speed as bench
from taichigran.engine.ordering import engine_order
from taichigran.engine.runtime import init_taichi

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))
from support.reorder_numpy import permute_numpy  # noqa: E402


def resident_bytes() -> int:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * 4096


init_taichi("cpu", 2)
source = bench.packing_from_file(sys.argv[1]) if len(sys.argv) > 1 else bench.packing_for(20000, 20000, "cpu", 2, print)
packing = bench.ordered(source, "shuffled")
n = len(packing["radius"])
for xmu in (0.0, 0.1):
    sim = Simulation(bench.bench_config(n, packing["box"][0], packing["box"][2], xmu=xmu))
    sim.set_state(position=packing["position"], radius=packing["radius"])
    sim.start_shaking()
    sim.step(200)
    sim.reorder()  # compiles the reorder kernel
    sim.step(20)
    rss = resident_bytes()
    reorder, steps = [], []
    for _ in range(5):
        t = time.perf_counter(); sim.reorder(); reorder.append(time.perf_counter() - t)
        t = time.perf_counter(); sim.step(20); steps.append(time.perf_counter() - t)  # with the rebuild it requests
    grown = resident_bytes() - rss
    through_numpy = []
    for _ in range(5):
        t = time.perf_counter()
        order = engine_order(sim.state.position.to_numpy(), sim.state.radius.to_numpy())
        permute_numpy(sim.state, sim.nlist, order)
        sim._order.moved(order)
        through_numpy.append(time.perf_counter() - t)
        sim.step(20)
    print(f"N = {n}, xmu = {xmu}: one reorder {1e3 * np.median(reorder):.1f} ms (rounds "
          f"{', '.join(f'{1e3 * r:.1f}' for r in reorder)}), 20 steps after it {1e3 * np.median(steps):.1f} ms (rounds "
          f"{', '.join(f'{1e3 * s:.1f}' for s in steps)}): a reorder costs "
          f"{np.median(reorder) / np.median(steps) * 20:.1f} steps; fields {bench.field_bytes(sim) / n:.0f} bytes/particle, "
          f"resident memory {grown / n:+.1f} bytes/particle over the 5 reorders; through numpy "
          f"{1e3 * np.median(through_numpy):.1f} ms ({np.median(through_numpy) / np.median(steps) * 20:.1f} steps)")
    sim.close()
