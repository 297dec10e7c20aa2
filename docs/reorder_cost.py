"""The cost of one reorder against 20 steps, on the LAMMPS-sedimented bed, 2 threads (issue 15)."""
import sys, time
import numpy as np
from taichigran import bench
from taichigran.engine.runtime import init_taichi

init_taichi("cpu", 2)
packing = bench.ordered(bench.packing_from_file(sys.argv[1]), "shuffled")
for xmu in (0.0, 0.1):
    cfg = bench.bench_config(len(packing["radius"]), packing["box"][0], packing["box"][2], xmu=xmu)
    from taichigran import Simulation
    sim = Simulation(cfg)
    sim.set_state(position=packing["position"], radius=packing["radius"])
    sim.start_shaking() if hasattr(sim, "start_shaking") else None
    sim.step(200)
    reorder, steps = [], []
    for _ in range(5):
        t = time.perf_counter(); sim.step(20); steps.append(time.perf_counter() - t)
        t = time.perf_counter(); sim._reorder(); reorder.append(time.perf_counter() - t)
    sim.step(20)
    print(f"xmu = {xmu}: one reorder {1e3 * np.median(reorder):.0f} ms (rounds {', '.join(f'{1e3*r:.0f}' for r in reorder)}), "
          f"20 steps {1e3 * np.median(steps):.0f} ms (rounds {', '.join(f'{1e3*s:.0f}' for s in steps)}): "
          f"reorder = {np.median(reorder) / np.median(steps) * 20:.1f} steps")
    sim.close()
