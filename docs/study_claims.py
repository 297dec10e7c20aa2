"""The numbers behind docs/reproduction.md's Results: the paper's claims measured on the study's runs.

    taichigran sweep presets/study-compaction.toml --out runs/study-compaction
    taichigran sweep presets/study-friction.toml --out runs/study-friction
    taichigran analyze runs/study-compaction
    taichigran analyze runs/study-friction
    python3 docs/study_claims.py runs/study-compaction runs/study-friction --json runs/claims.json

Reads the members' trajectories (taichigran.analysis, no taichi) and the two analyses'
summary.json; prints one markdown table per claim, every value as the mean over seeds +- its
standard error (n seeds). Packing fractions are averaged over one shaking period (10 ms, the
observables of the last period up to the time named; t = 0: the settled bed, at rest).

- densification: phi at t = 0, 0.05, 0.3, 0.5, 1 and 2 s (bulk and core) per ensemble, the gain;
- friction: the frictional families against the frictionless members of the same Gamma at the
  same shaking time;
- MSD: the cage plateau (summary.json `plateau_msd`) and the phi it was reached at, the MSD at
  0.1 s against the Lindemann value (0.1 d)^2, in the lab and the container frame;
- rotation: rMSD / MSD (summary.json `msd_rmsd_ratio`), the exponents of both;
- walls (wall_rotation): the mean rotation rate omega_y of the spheres within one diameter of the
  x walls and omega_x of those at the y walls, from their orientations one period apart (rolling
  on a wall that moves along z has opposite signs on opposite walls: a directed rotation),
  against the interior; convection: the mean vertical drift of the side band minus that of the
  central column, against its seed-to-seed scatter.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

import numpy as np

from taichigran.analysis.data import RunData
from taichigran.sweep.analysis import member_dirs

PERIOD = 0.01  # [s], the 100 Hz shaking
LINDEMANN = (0.1 * 140e-6) ** 2  # [m^2]


def mean_err(values):
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=float)
    if len(v) == 0:
        return (None, None, 0)
    err = float(v.std(ddof=1) / math.sqrt(len(v))) if len(v) > 1 else None
    return (float(v.mean()), err, int(len(v)))


def fmt(stat, digits=4, sci=False):
    m, e, n = stat
    if m is None:
        return "-"
    f = (lambda x: f"{x:.2e}") if sci else (lambda x: f"{x:.{digits}f}")
    return f"{f(m)} +- {f(e)} ({n})" if e is not None else f"{f(m)} ({n})"


def period_mean(series, t):
    """The mean of a TimeSeries over (t - PERIOD, t] (t = 0: its first value); None beyond it."""
    if series is None or t > series.time[-1] + 1e-9:
        return None
    if t <= 0:
        return float(series.value[0])
    sel = (series.time > t - PERIOD + 1e-12) & (series.time <= t + 1e-12)
    return float(np.mean(series.value[sel])) if sel.any() else None


def member_config(d):
    import tomllib

    with open(os.path.join(d, "config.toml"), "rb") as fh:
        return tomllib.load(fh)


def family_of(d):
    return os.path.basename(d).split("_")[0]


def densification(members, times=(0.0, 0.05, 0.3, 0.5, 1.0, 2.0), definitions=("bulk", "core")):
    """{(family, A, xmu, wall kt): {definition: {t: [phi per seed]}}}"""
    out = {}
    for d in members:
        cfg = member_config(d)
        key = (family_of(d), cfg["shaking"]["amplitude"], cfg["contact"].get("xmu", 0.0), cfg["wall"].get("kt"))
        run = RunData(d)
        for name in definitions:
            series = run.observable(f"packing_fraction_{name}")
            for t in times:
                out.setdefault(key, {}).setdefault(name, {}).setdefault(t, []).append(period_mean(series, t))
    return out


def gamma(a, f=100.0):
    return a * (2 * math.pi * f) ** 2 / 9.81


def rotation_steps(q0, q1):
    """Rotation vectors [rad] (..., 3) taking orientations q0 to q1 (unit quaternions (w, x, y, z),
    body -> lab): q1 q0^-1 as angle x axis, angle in [0, pi]."""
    w0, v0 = q0[..., :1], -q0[..., 1:]  # q0^-1 (unit)
    w1, v1 = q1[..., :1], q1[..., 1:]
    w = w1 * w0 - np.sum(v1 * v0, axis=-1, keepdims=True)
    v = w1 * v0 + w0 * v1 + np.cross(v1, v0)
    sign = np.where(w < 0, -1.0, 1.0)
    w, v = w * sign, v * sign
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    angle = 2 * np.arctan2(norm, w)
    return np.where(norm > 0, v / np.where(norm > 0, norm, 1) * angle, 0.0)


def wall_rotation(d, diameter=140e-6):
    """Directed rotation and convection from the stored frames (all at the same phase of the
    shaking: frames every whole period): per frame interval, each sphere's rotation (from its
    orientations) and vertical displacement over the interval's length, classed by where the
    sphere was at its start. Returns the mean rotation rates [rad/s] omega_y of the spheres within
    one diameter of the x = 0 and x = L walls, omega_x at y = 0 and y = L, omega_y in the interior
    (more than 2 d from every side wall), the rms rotation rate there, and the mean vertical drift
    [m/s] of the side band (within 2 d of a side wall) minus that of the central column (the middle
    half in x and y)."""
    run = RunData(d)
    fr = run.frames(slice(None), fields=("orientation",))
    if fr is None or fr.orientation is None or fr.n_frames < 3:
        return None
    fr_t = fr.time[1:]  # skip the first interval (the start of shaking)
    dt = np.diff(fr_t)
    lower = fr.box.lower if fr.box.lower.ndim == 2 else np.broadcast_to(fr.box.lower, (fr.n_frames, 3))
    upper = fr.box.upper if fr.box.upper.ndim == 2 else np.broadcast_to(fr.box.upper, (fr.n_frames, 3))
    x = (fr.position - lower[:, None, :])[1:]
    size = (upper - lower)[1:, None, :]
    rate = rotation_steps(fr.orientation[1:-1], fr.orientation[2:]) / dt[:, None, None]
    drift = (x[1:, :, 2] - x[:-1, :, 2]) / dt[:, None]
    x, size = x[:-1], size[:-1]
    near = lambda c, side: (x[..., c] < diameter) if side == 0 else (x[..., c] > size[..., c] - diameter)
    interior = np.ones(x.shape[:2], bool)
    centre = np.ones(x.shape[:2], bool)
    for c in (0, 1):
        interior &= (x[..., c] > 2 * diameter) & (x[..., c] < size[..., c] - 2 * diameter)
        centre &= np.abs(x[..., c] - size[..., c] / 2) < size[..., c] / 4
    band = ~interior
    return {
        "omega_y_x0": float(rate[..., 1][near(0, 0)].mean()), "omega_y_xL": float(rate[..., 1][near(0, 1)].mean()),
        "omega_x_y0": float(rate[..., 0][near(1, 0)].mean()), "omega_x_yL": float(rate[..., 0][near(1, 1)].mean()),
        "omega_y_bulk": float(rate[..., 1][interior].mean()),
        "omega_rms_bulk": float(np.sqrt((rate[interior] ** 2).sum(-1).mean())),
        "vz_side_minus_centre": float(drift[band].mean() - drift[centre].mean()),
        "vz_rms": float(np.sqrt((drift ** 2).mean())), "intervals": int(len(dt)),
    }


def groups_by_label(summary_path):
    with open(summary_path) as fh:
        return json.load(fh)["groups"]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("sweep_dirs", nargs="+")
    p.add_argument("--json", help="write the numbers here too")
    a = p.parse_args(argv)
    members = [m for s in a.sweep_dirs for m in member_dirs(s)]
    result = {"densification": {}, "groups": {}, "walls": {}}

    print("## Densification: period-averaged phi (bulk / core) at shaking time t\n")
    dens = densification(members)
    print("| family | A [m] | Gamma | xmu | wall kt [N/m] | definition | t = 0 | gain to 0.05 s | gain to 0.3 s | gain to 0.5 s | gain to 1 s | gain to 2 s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for key in sorted(dens, key=lambda k: (k[0], k[1])):
        fam, amp, xmu, kt = key
        for name, by_t in dens[key].items():
            start = by_t[0.0]
            cells = [fmt(mean_err(start))]
            for t in (0.05, 0.3, 0.5, 1.0, 2.0):
                gains = [None if (b is None or s is None) else b - s for s, b in zip(start, by_t[t])]
                cells.append(fmt(mean_err(gains)))
            print(f"| {fam} | {amp:g} | {gamma(amp):.2f} | {xmu:g} | {kt:g} | {name} | " + " | ".join(cells) + " |")
            result["densification"][f"{fam} A={amp:g} xmu={xmu:g} kt={kt:g} {name}"] = {
                str(t): mean_err([None if (b is None or s is None) else b - s for s, b in zip(start, v)])
                for t, v in by_t.items()} | {"start": mean_err(start)}

    print("\n## MSD, rMSD and exponents per ensemble (summary.json)\n")
    print("| ensemble | t_w [s] | phi_centers(t_w) | MSD(0.1 s) lab [m^2] | / Lindemann | exponent lab | exponent container | exponent rMSD | plateau MSD [m^2] | MSD/rMSD |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for s in a.sweep_dirs:
        path = os.path.join(s, "analysis", "summary.json")
        if not os.path.exists(path):
            print(f"(no {path}: run taichigran analyze {s})")
            continue
        for g in groups_by_label(path):
            rot = {r["waiting_time"]: r for r in (g.get("exponent_rotational") or [])}
            cont = {r["waiting_time"]: r for r in (g.get("exponent") or [])}
            lab = {r["waiting_time"]: r for r in (g.get("exponent_lab") or [])}
            ratio = g.get("msd_rmsd_ratio") or {}
            ratios = {r["waiting_time"]: r for r in ratio.get("at_lag", [])} if isinstance(ratio, dict) else {}
            plateau = (g.get("plateau_msd") or {})
            for row in g.get("msd_at_lag_lab") or []:
                tw = row["waiting_time"]
                m = row["mean"]
                cells = [
                    f"{row['phi']:.4f}" if row.get("phi") is not None else "-",
                    f"{m:.2e} +- {row['error']:.1e}" if m is not None and row.get("error") is not None else (f"{m:.2e}" if m else "-"),
                    f"{m / LINDEMANN:.2f}" if m else "-",
                    f"{lab[tw]['alpha']:.3f} +- {lab[tw]['alpha_error']:.3f}" if tw in lab and lab[tw]["alpha"] is not None and lab[tw]["alpha_error"] is not None else "-",
                    f"{cont[tw]['alpha']:.3f} +- {cont[tw]['alpha_error']:.3f}" if tw in cont and cont[tw]["alpha"] is not None and cont[tw]["alpha_error"] is not None else "-",
                    f"{rot[tw]['alpha']:.3f} +- {rot[tw]['alpha_error'] or 0:.3f}" if tw in rot and rot[tw].get("alpha") is not None else "-",
                    f"{plateau['mean']:.2e}" if plateau.get("mean") and abs(plateau.get("waiting_time", -1) - tw) < 1e-9 else "",
                    f"{ratios[tw]['mean']:.2e}" if tw in ratios and ratios[tw].get("mean") is not None else "-",
                ]
                print(f"| {g['label']} | {tw:g} | " + " | ".join(cells) + " |")
            result["groups"][g["label"]] = {k: g.get(k) for k in ("final_phi", "phi_regimes", "msd_at_lag_lab", "msd_at_lag",
                                                                   "exponent", "exponent_lab", "exponent_rotational",
                                                                   "plateau_msd", "regimes", "msd_rmsd_ratio", "phi_at_waiting_times")}

    print("\n## Walls: mean rotation rates and vertical drift between stored frames (one per period)\n")
    print("| family | omega_y x=0 wall [rad/s] | omega_y x=L wall | omega_x y=0 wall | omega_x y=L wall | omega_y interior | rms rate interior | drift sides - centre [m/s] | rms drift [m/s] |")
    print("|---|---|---|---|---|---|---|---|---|")
    by_family = {}
    for d in members:
        cfg = member_config(d)
        if cfg["contact"].get("xmu", 0.0) == 0 and cfg["wall"].get("xmu", 0.0) == 0:
            continue
        w = wall_rotation(d)
        if w:
            by_family.setdefault(family_of(d), []).append(w)
    for fam, rows in by_family.items():
        keys = ("omega_y_x0", "omega_y_xL", "omega_x_y0", "omega_x_yL", "omega_y_bulk", "omega_rms_bulk", "vz_side_minus_centre", "vz_rms")
        stats = {k: mean_err([r[k] for r in rows]) for k in keys}
        sci = {"vz_side_minus_centre", "vz_rms"}
        print(f"| {fam} | " + " | ".join(fmt(stats[k], 2, sci=k in sci) if k in sci else fmt(stats[k], 1) for k in keys) + " |")
        result["walls"][fam] = stats
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(result, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
