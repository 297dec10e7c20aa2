"""The numbers behind docs/reproduction.md's Results: the paper's claims measured on the study's runs.

    taichigran sweep presets/study-compaction.toml          # the reduced study, N = 2,000
    taichigran sweep presets/study-friction.toml
    taichigran sweep presets/study-friction-long.toml       # friction shaken 10 s
    taichigran sweep presets/study-paper-compaction.toml    # N = 20,000: settled beds and the trio
    taichigran sweep presets/study-loose-starts.toml        # four starting protocols, N = 2,000
    taichigran analyze runs/study-compaction                # (and each other sweep directory)
    python3 docs/study_claims.py runs/study-* --json runs/claims.json

Reads the members' trajectories (taichigran.analysis, no taichi) and each sweep's
analysis/summary.json where there is one; prints one markdown table per claim, every value as the
mean over seeds +- its standard error (n seeds). Packing fractions are averaged over one shaking
period (10 ms: the observables of the last period up to the time named; t = 0: the settled bed).

- settled beds: the packing fraction at t = 0 in every definition, its seed scatter, against the
  paper's 0.604 (the members of families named ``*settled``);
- densification: the gain of phi from t = 0 to each time, per family, amplitude and definition;
- loose starts (the ``PROTOCOL-settled / -drift / -shaken`` families of study-loose-starts): per
  protocol the settled phi, the drift over 0.5 s without shaking, the gain at Gamma 0.40 / 0.80 /
  1.21, and whether the amplitudes order as the paper's (fastest at the intermediate one, none at
  1.21) beyond their errors;
- MSD (summary.json): the MSD at the fixed lag 0.1 s (null where a waiting time does not reach
  it) against the Lindemann value (0.1 d)^2, lab and container frame; the exponents in the
  paper's window (dt >= 0.5 s) and, labelled apart, over the last decade of lags reached;
- rotation (summary.json ``rotation``): per rotational form (the paper's scalar rMSD, the vector
  form, a body point) its exponents, MSD over it at 0.1 s and in the MSD's ballistic range;
- walls: the mean rotation rate omega_y of the spheres within one diameter of the x walls and
  omega_x of those at the y walls, from their orientations between stored frames, against the
  interior; convection: the mean vertical drift of the side band minus that of the central column.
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
DEFINITIONS = ("centers", "surfaces", "bulk", "core")
PAPER_DENSE = 0.604  # the paper's dense packing (its Fig. 3)
GAIN_TIMES = (0.05, 0.3, 0.5, 1.0, 2.0, 3.0, 6.0, 10.0)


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
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib

    with open(os.path.join(d, "config.toml"), "rb") as fh:
        return tomllib.load(fh)


def family_of(d):
    return os.path.basename(d).split("_")[0]


def seed_of(d):
    return member_config(d)["run"]["seed"]


def gamma(a, f=100.0):
    return a * (2 * math.pi * f) ** 2 / 9.81


def phi_track(d, times, definitions=DEFINITIONS):
    """{definition: {t: period-mean phi}} of one member."""
    run = RunData(d)
    return {name: {t: period_mean(run.observable(f"packing_fraction_{name}"), t) for t in times}
            for name in definitions}


def gains(tracks, t, name):
    """The per-seed gains phi(t) - phi(0) of ``name``."""
    return [None if (tr[name][t] is None or tr[name][0.0] is None) else tr[name][t] - tr[name][0.0] for tr in tracks]


# ---- the tables ---------------------------------------------------------------------------------
def settled_table(members, result):
    rows = {}
    for d in members:
        if family_of(d).endswith("settled"):
            rows.setdefault(family_of(d), []).append(phi_track(d, (0.0,)))
    if not rows:
        return
    print("## Settled beds: phi at the start of shaking (t = 0) in every definition\n")
    print("| family | " + " | ".join(f"{n}: mean +- se (n) | sd" for n in DEFINITIONS) + " |")
    print("|---|" + "---|---|" * len(DEFINITIONS))
    for fam, tracks in rows.items():
        cells = []
        for name in DEFINITIONS:
            v = [tr[name][0.0] for tr in tracks]
            st = mean_err(v)
            sd = float(np.std([x for x in v if x is not None], ddof=1)) if st[2] > 1 else None
            cells += [fmt(st), f"{sd:.4f}" if sd is not None else "-"]
            result["settled"].setdefault(fam, {})[name] = {"mean": st[0], "error": st[1], "n": st[2], "sd": sd,
                                                           "minus_paper_0.604": None if st[0] is None else st[0] - PAPER_DENSE}
        print(f"| {fam} | " + " | ".join(cells) + " |")
    print()


def densification_table(members, result):
    print("## Densification: gain of the period-averaged phi from t = 0\n")
    print("| family | A [m] | Gamma | xmu | definition | phi(0) | " + " | ".join(f"gain to {t:g} s" for t in GAIN_TIMES) + " |")
    print("|---|---|---|---|---|---|" + "---|" * len(GAIN_TIMES))
    groups = {}
    for d in members:
        if family_of(d).endswith("settled"):
            continue
        cfg = member_config(d)
        key = (family_of(d), cfg["shaking"]["amplitude"], cfg["contact"].get("xmu", 0.0))
        groups.setdefault(key, []).append(phi_track(d, (0.0,) + GAIN_TIMES))
    for key in sorted(groups, key=lambda k: (k[0], k[1])):
        fam, amp, xmu = key
        tracks = groups[key]
        for name in DEFINITIONS:
            cells = [fmt(mean_err([tr[name][0.0] for tr in tracks]))]
            stats = {}
            for t in GAIN_TIMES:
                stats[t] = mean_err(gains(tracks, t, name))
                cells.append(fmt(stats[t]))
            print(f"| {fam} | {amp:g} | {gamma(amp):.2f} | {xmu:g} | {name} | " + " | ".join(cells) + " |")
            result["densification"][f"{fam} A={amp:g} xmu={xmu:g} {name}"] = {
                "start": mean_err([tr[name][0.0] for tr in tracks]), **{str(t): s for t, s in stats.items()}}
    print()


def distinguishable(a, b, k=2.0):
    """Whether mean a exceeds mean b by more than k combined standard errors (None: cannot say)."""
    if a[0] is None or b[0] is None or a[1] is None or b[1] is None:
        return None
    return (a[0] - b[0]) > k * math.hypot(a[1], b[1])


def loose_table(members, result, t_gain=0.3, t_drift=0.5, name="bulk"):
    protocols = {}
    for d in members:
        fam = family_of(d)
        for part in ("-settled", "-drift", "-shaken"):
            if fam.endswith(part) and fam != part.lstrip("-"):
                protocols.setdefault(fam[: -len(part)], {}).setdefault(part[1:], []).append(d)
    protocols = {p: v for p, v in protocols.items() if {"settled", "drift", "shaken"} <= set(v)}
    if not protocols:
        return
    print(f"## Loose starts: settled phi, drift over {t_drift:g} s without shaking, gain by {t_gain:g} s of shaking ({name})\n")
    print("| protocol | settled centers | settled surfaces | settled bulk | settled core | drift (no shaking) | "
          "gain Gamma 0.40 | gain Gamma 0.80 | gain Gamma 1.21 | paper's order? |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for proto, parts in protocols.items():
        settled = [phi_track(d, (0.0,)) for d in parts["settled"]]
        drift = mean_err(gains([phi_track(d, (0.0, t_drift), (name,)) for d in parts["drift"]], t_drift, name))
        by_amp = {}
        for d in parts["shaken"]:
            by_amp.setdefault(member_config(d)["shaking"]["amplitude"], []).append(phi_track(d, (0.0, t_gain), (name,)))
        g = {a: mean_err(gains(tr, t_gain, name)) for a, tr in sorted(by_amp.items())}
        amps = sorted(g)
        verdict = "-"
        if len(amps) == 3:
            lo, mid, hi = (g[a] for a in amps)
            faster = distinguishable(mid, lo), distinguishable(mid, hi)
            none_at_top = hi[0] is not None and hi[1] is not None and abs(hi[0]) <= 2 * hi[1]
            if None in faster:
                verdict = "cannot tell"
            elif all(faster) and none_at_top:
                verdict = "yes"
            elif not any(faster) and not distinguishable(lo, mid) and not distinguishable(hi, mid):
                verdict = "not distinguishable"
            else:
                verdict = "no"
        cells = [fmt(mean_err([tr[n][0.0] for tr in settled])) for n in DEFINITIONS]
        cells += [fmt(drift)] + [fmt(g[a]) for a in amps] + [verdict]
        print(f"| {proto} | " + " | ".join(cells) + " |")
        result["loose"][proto] = {"settled": {n: mean_err([tr[n][0.0] for tr in settled]) for n in DEFINITIONS},
                                  "drift": drift, "gain": {f"{a:g}": s for a, s in g.items()}, "paper_order": verdict}
    print()


def _cell(row, key="mean", err="error", sci=True):
    if row is None or row.get(key) is None:
        return "-"
    m, e = row[key], row.get(err)
    return (f"{m:.2e}" if sci else f"{m:.3f}") + (f" +- {e:.1e}" if (e is not None and sci) else (f" +- {e:.3f}" if e is not None else ""))


def msd_tables(sweep_dirs, result):
    print("## MSD and exponents per ensemble (summary.json)\n")
    print("| ensemble | t_w [s] | phi(t_w) | MSD(0.1 s) lab [m^2] | / Lindemann | MSD(0.1 s) container | "
          "exponent lab, dt >= 0.5 s | exponent container, dt >= 0.5 s | exponent container, last decade [window] |")
    print("|---|---|---|---|---|---|---|---|---|")
    rot_rows = []
    for s in sweep_dirs:
        path = os.path.join(s, "analysis", "summary.json")
        if not os.path.exists(path):
            print(f"(no {path}: run taichigran analyze {s})")
            continue
        with open(path) as fh:
            summary = json.load(fh)
        for g in summary["groups"]:
            by = lambda key: {r["waiting_time"]: r for r in (g.get(key) or [])}
            lab, cont, ex_lab, ex, dec = (by(k) for k in ("msd_at_lag_lab", "msd_at_lag", "exponent_lab", "exponent",
                                                            "exponent_last_decade"))
            for tw, row in lab.items():
                m = row.get("mean")
                d = dec.get(tw)
                window = f" [{d['window'][0]:.2g}, {d['window'][1]:.2g}] s" if d and d.get("window") else ""
                cells = [f"{row['phi']:.4f}" if row.get("phi") is not None else "-", _cell(row),
                         f"{m / LINDEMANN:.2f}" if m else "-", _cell(cont.get(tw)),
                         _cell(ex_lab.get(tw), "alpha", "alpha_error", sci=False),
                         _cell(ex.get(tw), "alpha", "alpha_error", sci=False),
                         _cell(d, "alpha", "alpha_error", sci=False) + window]
                print(f"| {g['label']} | {tw:g} | " + " | ".join(cells) + " |")
            result["groups"][g["label"]] = {k: g.get(k) for k in (
                "final_phi", "phi_regimes", "msd_at_lag_lab", "msd_at_lag", "exponent", "exponent_last_decade",
                "exponent_lab", "rotation", "plateau_msd", "regimes", "phi_at_waiting_times")}
            if g.get("rotation"):
                rot_rows.append(g)
    print()
    if not rot_rows:
        return
    print("## Rotation: the three rotational displacements (summary.json `rotation`)\n")
    print("| ensemble | form | t_w [s] | exponent, dt >= 0.5 s | exponent, last decade [window] | MSD / form at 0.1 s | "
          "MSD / form, ballistic range |")
    print("|---|---|---|---|---|---|---|")
    for g in rot_rows:
        for form, r in g["rotation"].items():
            ratios = {x["waiting_time"]: x for x in r["msd_ratio_at_lag"]}
            for e, d in zip(r["exponent"], r["exponent_last_decade"]):
                tw = e["waiting_time"]
                window = f" [{d['window'][0]:.2g}, {d['window'][1]:.2g}] s" if d.get("window") else ""
                ball = r.get("ballistic_ratio")
                bcell = f"{ball['median']:.3g}" if ball and ball.get("median") is not None and abs(ball["waiting_time"] - tw) < 1e-9 else ""
                print(f"| {g['label']} | {form} | {tw:g} | {_cell(e, 'alpha', 'alpha_error', sci=False)} | "
                      f"{_cell(d, 'alpha', 'alpha_error', sci=False)}{window} | {_cell(ratios.get(tw))} | {bcell} |")
    print()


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


def walls_table(members, result):
    by_family = {}
    for d in members:
        cfg = member_config(d)
        if cfg["contact"].get("xmu", 0.0) == 0 and cfg["wall"].get("xmu", 0.0) == 0:
            continue
        w = wall_rotation(d)
        if w:
            by_family.setdefault(family_of(d), []).append(w)
    if not by_family:
        return
    print("## Walls: mean rotation rates and vertical drift between stored frames\n")
    print("| family | omega_y x=0 wall [rad/s] | omega_y x=L wall | omega_x y=0 wall | omega_x y=L wall | omega_y interior | rms rate interior | drift sides - centre [m/s] | rms drift [m/s] |")
    print("|---|---|---|---|---|---|---|---|---|")
    keys = ("omega_y_x0", "omega_y_xL", "omega_x_y0", "omega_x_yL", "omega_y_bulk", "omega_rms_bulk", "vz_side_minus_centre", "vz_rms")
    sci = {"vz_side_minus_centre", "vz_rms"}
    for fam, rows in by_family.items():
        stats = {k: mean_err([r[k] for r in rows]) for k in keys}
        print(f"| {fam} | " + " | ".join(fmt(stats[k], 2, sci=True) if k in sci else fmt(stats[k], 1) for k in keys) + " |")
        result["walls"][fam] = stats
    print()


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("sweep_dirs", nargs="+")
    p.add_argument("--json", help="write the numbers here too")
    p.add_argument("--tables", default="settled,densification,loose,msd,walls",
                   help="comma-separated subset of settled, densification, loose, msd, walls")
    a = p.parse_args(argv)
    tables = set(a.tables.split(","))
    members = [m for s in a.sweep_dirs for m in member_dirs(s)]
    result = {"settled": {}, "densification": {}, "loose": {}, "groups": {}, "walls": {}}
    if "settled" in tables:
        settled_table(members, result)
    if "densification" in tables:
        densification_table(members, result)
    if "loose" in tables:
        loose_table(members, result)
    if "msd" in tables:
        msd_tables(a.sweep_dirs, result)
    if "walls" in tables:
        walls_table(members, result)
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(result, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
