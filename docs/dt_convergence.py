"""Compare the observables of ensembles that differ only by the time step (docs/reproduction.md).

    taichigran sweep presets/study-dt.toml
    taichigran analyze runs/study-dt
    python3 docs/dt_convergence.py runs/study-dt/analysis/summary.json

For each pair of ensembles at dt and dt/2 (same label, i.e. the same physics but run.dt), and for
each observable (the final packing fraction in every definition, the MSD at the fixed lag and the
exponent at every waiting time, in the container and the lab frame), it prints both means, their
difference and the seed-to-seed scatter (the pooled standard deviation over seeds,
sqrt((s1^2 + s2^2) / 2) with s = standard error x sqrt(n_runs)). A pair passes when every
difference is within that scatter. Exit status 0 when every pair passes, 1 otherwise.
Needs only the standard library.
"""

from __future__ import annotations

import json
import math
import os
import sys

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib


def run_dt(run_dir: str) -> float:
    with open(os.path.join(run_dir, "config.toml"), "rb") as fh:
        return float(tomllib.load(fh)["run"]["dt"])


def observables(group: dict) -> dict:
    """name -> (mean, standard error, n_runs) of one ensemble of summary.json."""
    out = {}
    for d, v in (group.get("final_phi") or {}).items():
        out[f"final phi ({d})"] = (v.get("mean"), v.get("error"), v.get("n_runs"))
    for key, frame in (("msd_at_lag", "container"), ("msd_at_lag_lab", "lab")):
        for row in group.get(key) or []:
            out[f"MSD at {row['lag']:g} s, t_w = {row['waiting_time']:g} s ({frame})"] = (row["mean"], row["error"], row["n_runs"])
    for key, frame in (("exponent", "container"), ("exponent_lab", "lab")):
        for row in group.get(key) or []:
            out[f"exponent, t_w = {row['waiting_time']:g} s ({frame})"] = (row["alpha"], row["alpha_error"], row["n_runs"])
    return out


def seed_scatter(error, n):
    if error is None or not n or n < 2:
        return None
    return error * math.sqrt(n)


def compare(summary: dict) -> bool:
    by_label = {}
    for g in summary["groups"]:
        dts = {run_dt(r) for r in g["runs"]}
        if len(dts) != 1:
            raise SystemExit(f"ensemble {g['label']!r} mixes time steps {sorted(dts)}")
        by_label.setdefault(g["label"], []).append((dts.pop(), g))
    ok_all, pairs = True, 0
    for label, items in by_label.items():
        items.sort(key=lambda x: -x[0])
        for (dt1, g1), (dt2, g2) in zip(items, items[1:]):
            pairs += 1
            print(f"\n{label}: dt = {dt1:g} s vs {dt2:g} s ({g1['n_runs']} and {g2['n_runs']} seeds)")
            o1, o2 = observables(g1), observables(g2)
            ok_pair = True
            for name in o1:
                if name not in o2:
                    continue
                (m1, e1, n1), (m2, e2, n2) = o1[name], o2[name]
                s1, s2 = seed_scatter(e1, n1), seed_scatter(e2, n2)
                if m1 is None or m2 is None or s1 is None or s2 is None:
                    continue
                scatter = math.sqrt(0.5 * (s1**2 + s2**2))
                diff = m2 - m1
                ok = abs(diff) <= scatter
                ok_pair &= ok
                print(f"  {'ok  ' if ok else 'FAIL'} {name:48s} {m1:11.4g} {m2:11.4g}  diff {diff:+10.3g}  "
                      f"seed scatter {scatter:9.3g}  ({abs(diff) / scatter if scatter > 0 else float('inf'):.2f} x)")
            print(f"  -> {'passes' if ok_pair else 'FAILS'}: dt = {dt1:g} s {'agrees' if ok_pair else 'does not agree'} "
                  f"with dt/2 within the seed scatter")
            ok_all &= ok_pair
    if pairs == 0:
        raise SystemExit("no two ensembles differ only by run.dt")
    return ok_all


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit(__doc__)
    with open(sys.argv[1]) as fh:
        sys.exit(0 if compare(json.load(fh)) else 1)
