"""The sandbox's frame rate and the steps per second behind it, at N = 1,500 and 20,000, on the
display at hand (under Xvfb with Mesa's lavapipe: the software renderer of CI).

    python3 docs/sandbox_speed.py [--sizes 1500,20000] [--frames 30] [--window 1280x800] [--threads 1]

Each size runs ``taichigran sandbox quick`` from a settled bed (``initial.from``: the benchmark's
settled packing of 1,500 spheres, :func:`taichigran.benchmark.speed.settled_packing`, as it is, or tiled
4 x 4 and cut to the lowest 20,000), shaking at once, for ``--frames`` redraws with the steps
per redraw adapting (drawing a fifth of the wall time), and prints the window's closing line:
frames per second, steps per second while stepping and overall, and the share of the wall time
spent drawing, over the redraws after the first three (they compile the kernels and adapt the
steps per redraw: :data:`taichigran.sandbox.window.SUMMARY_SKIP`). Without DISPLAY it starts its
own Xvfb.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile

import numpy as np

from taichigran.sandbox.window import SUMMARY_SKIP


def bed(n: int, folder: str) -> tuple[str, list]:
    """A LAMMPS data file of a settled bed of n spheres (1,500 or tiled to 20,000) and its box [m]."""
    from taichigran.benchmark.speed import settled_packing, tiled
    from taichigran.config import Config
    from taichigran.io.lammps.data import write_data

    packing = settled_packing(1500)
    if n == 1500:
        x, r, box = packing["position"], packing["radius"], packing["box"]
    else:
        big = tiled(packing, 4)
        x, r = big["position"], big["radius"]
        lowest = np.argsort(x[:, 2], kind="stable")[:n]
        lowest.sort()
        x, r = x[lowest], r[lowest]
        box = big["box"]
    box = [float(b) for b in box]
    cfg = Config().replace({"particles.count": n, "box.size": box})
    mass = cfg.particles.density * 4.0 / 3.0 * np.pi * r**3
    path = os.path.join(folder, f"bed-{n}.data")
    write_data(path, {"position": x, "radius": r, "mass": mass}, cfg, box=np.array([[0.0, b] for b in box]))
    return path, box


def xvfb():
    read, write = os.pipe()
    server = subprocess.Popen(["Xvfb", "-displayfd", str(write), "-screen", "0", "1920x1080x24", "-nolisten", "tcp"],
                              pass_fds=(write,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(write)
    with os.fdopen(read) as fh:
        return server, f":{fh.readline().strip()}"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--sizes", default="1500,20000")
    p.add_argument("--frames", type=int, default=30, help="redraws while shaking, after the first three")
    p.add_argument("--window", default="1280x800")
    p.add_argument("--threads", type=int, default=1,
                   help="run.threads (default 1: on a host busy with other work, two spinning workers stall each other)")
    args = p.parse_args(argv)
    server = None
    env = dict(os.environ)
    if not env.get("DISPLAY"):
        server, env["DISPLAY"] = xvfb()
    folder = tempfile.mkdtemp(prefix="taichigran-sandbox-speed-")
    try:
        for n in (int(s) for s in args.sizes.split(",")):
            path, box = bed(n, folder)
            cmd = [sys.executable, "-m", "taichigran.cli", "sandbox", "quick", "--set", f"initial.from={path}",
                   "--set", f"particles.count={n}", "--set", f"box.size=[{box[0]!r}, {box[1]!r}, {box[2]!r}]",
                   "--set", f"run.threads={args.threads}",
                   "--size", args.window, "--frames", str(args.frames + SUMMARY_SKIP),
                   "--out", os.path.join(folder, f"out-{n}")]
            proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
            lines = [line for line in proc.stdout.splitlines() if "sandbox closed" in line]
            print(f"N = {n}: " + (lines[-1] if lines else f"failed (exit {proc.returncode}): {proc.stderr[-2000:]}"),
                  flush=True)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
        if server is not None:
            server.terminate()
    return 0


if __name__ == "__main__":
    sys.exit(main())
