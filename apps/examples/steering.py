#!/usr/bin/env python
"""Steering a run from Python with callbacks (between step calls, off the hot path).

    python apps/examples/steering.py [RUN_DIR]

200 frictionless spheres are shaken; every 1e-3 s of shaking a callback looks at the packing
fraction (the paper's, centres' bounding box): once it reaches PHI_FRICTION it switches
pair friction on (xmu = 0.1), and once it reaches PHI_STOP, or at STOP_AT, it ends the run
cleanly (the last frame, the observables and a checkpoint are written). Another callback halves
the shaking amplitude at 0.01 s.
"""

import os
import sys

from taichigran.config import load_preset
from taichigran.run.runner import Run

HERE = os.path.dirname(os.path.abspath(__file__))
PHI_FRICTION = 0.85
PHI_STOP = 0.95
STOP_AT = 0.015  # s of shaking


def steer(ctx, phi_friction, phi_stop, stop_at):
    """Friction on at phi >= phi_friction; stop at phi >= phi_stop or t >= stop_at [s]."""
    phi = ctx.observables.get("packing_fraction_centers", 0.0)
    if phi >= phi_friction and ctx.sim.cfg.contact.xmu == 0:
        ctx.sim.set_friction(xmu=0.1)
        ctx.log(f"steering: phi = {phi:.4f} at t = {ctx.time:.4g} s: friction on (xmu = 0.1)")
    if phi >= phi_stop or ctx.time >= stop_at:
        ctx.stop(f"phi = {phi:.4f} at t = {ctx.time:.4g} s")


def halve_amplitude(ctx):
    ctx.sim.set_shaking(amplitude=0.5 * ctx.sim.cfg.shaking.amplitude)
    ctx.log(f"steering: amplitude halved to {ctx.sim.cfg.shaking.amplitude:g} m at t = {ctx.time:.4g} s")


def main(out: str) -> int:
    cfg = load_preset(os.path.join(HERE, "observable.toml"), overrides={"shaking.duration": 0.03})
    run = Run.create(cfg, out, overwrite=True, quiet=True)
    run.add_callback("steer", steer, every=1e-3,
                     params={"phi_friction": PHI_FRICTION, "phi_stop": PHI_STOP, "stop_at": STOP_AT})
    run.add_callback("halve", halve_amplitude, at=[0.01])
    result = run.execute()
    print(result.message)
    return result.exit_code


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else os.path.join("runs", "steering")))
