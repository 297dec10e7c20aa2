"""Per-ensemble statistics: the groups of ``summary.json`` and the typed curves the figures draw.

:func:`summarize` turns one :class:`~.grouping.Ensemble` into an :class:`EnsembleResult`: the
packing fraction on a common time grid (:class:`PhiCurves`), the ensemble (r)MSD
(:class:`EnsembleMSD`), the predicted DWS g1 (:class:`G1Curves`) and ``summary``, the JSON group
(final phi in every definition, the compaction regimes I/II/III, MSD at the fixed lag and
exponents in the container and the lab frame, rMSD exponents, plateau, MSD regimes, MSD/rMSD,
DWS decay times).
Uncertainties are over runs (:class:`~.ensemble.EnsembleAverage`); a value a run lacks is None.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .dws import rotational_displacement
from .ensemble import common_time_grid
from .compaction import CompactionRegimes
from .exponents import PowerLawFit, Regimes, msd_at_lag
from .grouping import DEFINITIONS


@dataclass(frozen=True)
class PhiCurves:
    """Packing fraction of an ensemble: time (T,) [s]; mean and error: definition -> (T,) (error
    None for one run)."""

    time: np.ndarray
    mean: dict
    error: dict


@dataclass(frozen=True)
class EnsembleMSD:
    """(r)MSD of an ensemble on its first run's grid: lags (L,) [s], waiting_times (W,) [s];
    mean and error: quantity -> (W, L) [m^2] (error None for one run); phi_w (W,) the packing
    fraction at each t_w (or None); kind: the translational quantity the metrics use."""

    lags: np.ndarray
    waiting_times: np.ndarray
    mean: dict
    error: dict
    phi_w: np.ndarray | None
    kind: str

    def curve(self, quantity: str):
        """The (W, L) mean of ``quantity``, or None."""
        return self.mean.get(quantity)

    @property
    def translational(self) -> np.ndarray:
        """The (W, L) mean of :attr:`kind`."""
        return self.mean[self.kind]

    def has_rotation(self) -> bool:
        r = self.mean.get("rotational")
        return r is not None and bool(np.any(np.nan_to_num(r) > 0))


@dataclass(frozen=True)
class G1Curves:
    """Predicted DWS g1: lags (L,) [s], waiting_times (W,) [s]; g1: source -> (W, L)."""

    lags: np.ndarray
    waiting_times: np.ndarray
    g1: dict


@dataclass(eq=False)
class EnsembleResult:
    """Everything the figures and ``summary.json`` take from one ensemble (``index``: its place
    in the colour order; ``label``: the TeX label of the figures)."""

    index: int
    label: str
    ensemble: object
    summary: dict
    phi: PhiCurves | None = None
    msd: EnsembleMSD | None = None
    g1: G1Curves | None = None

    @property
    def params(self):
        return self.ensemble.params


# ---- statistics --------------------------------------------------------------------------------
def finite_or_none(x):
    """float(x), or None when x is None, not a number or not finite (JSON has no NaN)."""
    if x is None:
        return None
    try:
        x = float(x)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def stat(values, averager) -> dict:
    """{"mean", "error", "n_runs"} of the finite values among ``values`` (error None for one)."""
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], float)
    if len(v) == 0:
        return {"mean": None, "error": None, "n_runs": 0}
    if len(v) == 1:
        return {"mean": float(v[0]), "error": None, "n_runs": 1}
    avg = averager.compute(v[:, None])
    return {"mean": float(avg.mean[0]), "error": finite_or_none(avg.error[0]), "n_runs": int(len(v))}


def translational_kind(msd) -> str:
    """The container-frame MSD when the run has it, else the lab frame."""
    c = msd.get("translational_container")
    if c is not None and np.any(np.isfinite(c)):
        return "translational_container"
    return "translational"


def fixed_lag(runs, msd_lag: float, notes: list) -> float:
    """The fixed lag actually used (paper 0.1 s), shared by all ensembles: ``msd_lag``, or, when
    some waiting time does not reach it, the longest lag that every waiting time reaches."""
    reach = []
    for r in runs:
        if r.msd is None:
            continue
        for row in r.msd.get(translational_kind(r.msd)):
            ok = np.isfinite(row) & (row > 0)
            if ok.sum() >= 2:
                reach.append(float(r.msd.lags[ok].max()))
    if reach and min(reach) < msd_lag * (1 - 1e-9):
        used = min(reach)
        notes.append(f"the fixed lag {msd_lag:g} s is not reached at every waiting time (shortest reach "
                     f"{used:.3g} s); the MSD at a fixed lag is reported at {used:.3g} s")
        return used
    return msd_lag


def fit_window(lags_reached, window):
    """The window actually used and a note when the requested one is out of reach (fewer than 3
    lags in it: the last decade of reached lags instead)."""
    lo, hi = window
    lags_reached = np.asarray(lags_reached, float)
    if len(lags_reached) == 0:
        return window, None
    top = lags_reached.max()
    n_in = np.sum((lags_reached >= (lo or 0) * (1 - 1e-9)) & (lags_reached <= (hi if hi is not None else np.inf) * (1 + 1e-9)))
    if n_in >= 3:
        return window, None
    used = (top / 10.0, top)
    return used, (f"fewer than 3 lags in the fit window dt >= {lo:g} s (longest lag {top:.3g} s); "
                  f"fitted over the last decade of lags [{used[0]:.3g}, {used[1]:.3g}] s")


# ---- one ensemble --------------------------------------------------------------------------------
def summarize(index, ensemble, averager, lag_used, window, dws_model, notes) -> EnsembleResult:
    """The :class:`EnsembleResult` of one ensemble; notes about it are appended to ``notes``."""
    params = ensemble.params
    label = ensemble.label(tex=False)
    group = ensemble.runs
    gs = {
        "label": label,
        "runs": [r.data.directory for r in group],
        "n_runs": len(group),
        "parameters": {k: v for k, v in params.as_dict().items() if k != "seed"},
        "seeds": [r.params.seed for r in group],
    }
    res = EnsembleResult(index=index, label=ensemble.label(tex=True), ensemble=ensemble, summary=gs)
    gs["final_phi"], res.phi = _packing_fraction(group, averager)
    members = _common_grid_members(group, notes)
    gs["msd_source"] = members[0].msd.source if members else None
    gs["phi_regimes"] = _phi_regimes(res.phi)
    gs.update(msd_at_lag=[], exponent=[], msd_at_lag_lab=[], exponent_lab=[], exponent_rotational=None,
              plateau_msd=None, regimes=None, msd_rmsd_ratio=None, dws=None)
    if not members:
        return res
    ref = members[0].msd
    kind = translational_kind(ref)
    gs["msd_frame"] = "container" if kind == "translational_container" else "lab"
    lags, tws = ref.lags, ref.waiting_times
    mean, error = {}, {}
    for k in ref.means:
        mean[k], error[k] = _mean_curves(members, k, averager)
    phi_w = None
    if all(r.msd.packing_fraction is not None for r in members):
        phi_w = np.mean(np.stack([np.asarray(r.msd.packing_fraction, float) for r in members]), axis=0)
    elif res.phi is not None and "centers" in res.phi.mean:
        phi_w = np.interp(tws, res.phi.time, res.phi.mean["centers"])
    res.msd = EnsembleMSD(lags=lags, waiting_times=tws, mean=mean, error=error, phi_w=phi_w, kind=kind)
    per_run = [r.msd.get(kind) for r in members]
    gs["phi_at_waiting_times"] = _phi_at(res.phi, tws)
    gs["msd_at_lag"], gs["exponent"] = _lag_metrics(members, kind, mean[kind], lags, tws, phi_w, lag_used, window,
                                                    averager, notes)
    # the lab frame too (positions as stored, container motion included: LAMMPS compute msd)
    lab = "translational"
    if kind != lab and mean.get(lab) is not None and all(r.msd.get(lab) is not None for r in members):
        gs["msd_at_lag_lab"], gs["exponent_lab"] = _lag_metrics(members, lab, mean[lab], lags, tws, phi_w, lag_used,
                                                                window, averager, notes)
    else:
        gs["msd_at_lag_lab"], gs["exponent_lab"] = gs["msd_at_lag"], gs["exponent"]

    # plateau and regimes at the latest waiting time that has a curve
    last = _last_finite(mean[kind])
    if last is not None:
        reg = Regimes().compute(lags, mean[kind][last])
        plateaus = [Regimes().compute(lags, c[last]).plateau for c in per_run]
        pst = stat(plateaus, averager) if len(members) > 1 else {"mean": finite_or_none(reg.plateau), "error": None, "n_runs": 1}
        gs["plateau_msd"] = {"waiting_time": float(tws[last]), "lag": finite_or_none(reg.plateau_lag),
                             "mean": finite_or_none(reg.plateau), "error": pst["error"], "n_runs": len(members)}
        gs["regimes"] = {"waiting_time": float(tws[last]), **reg.as_dict()}

    rot = mean.get("rotational")
    gs["exponent_rotational"] = None
    if res.msd.has_rotation():
        gs["msd_rmsd_ratio"] = _msd_rmsd_ratio(members, kind, lags, tws, lag_used, last, mean[kind], rot, averager)
        _, gs["exponent_rotational"] = _lag_metrics(members, "rotational", rot, lags, tws, phi_w, lag_used, window,
                                                    averager, notes)
    elif params.xmu == 0:
        notes.append(f"{label}: frictionless (xmu = 0): no rotation, the rMSD and MSD/rMSD are undefined")
    if last is not None:
        gs["dws"], res.g1 = _dws(res.msd, members[0].diameter, last, dws_model)
    return res


def _lag_metrics(members, quantity, mean_curves, lags, tws, phi_w, lag_used, window, averager, notes):
    """Per waiting time: the value at the fixed lag and the power-law exponent (fit window, else
    the last reached decade) of ``quantity`` over the members; (at_lag list, exponent list)."""
    per_run = [r.msd.get(quantity) for r in members]
    at_lags, exponents, window_notes = [], [], set()
    for w, tw in enumerate(tws):
        rows = [np.asarray(c[w], float) for c in per_run]
        at_lag = stat([msd_at_lag(lags, c, lag_used) for c in rows], averager)
        reached = lags[np.isfinite(mean_curves[w])] if np.any(np.isfinite(mean_curves[w])) else np.zeros(0)
        used, note = fit_window(reached, window)
        if note:
            window_notes.add(note)
        fits = [PowerLawFit(used, min_points=3).compute(lags, c) for c in rows]
        if len(members) > 1:
            alpha = stat([f.alpha for f in fits], averager)
        else:
            alpha = {"mean": finite_or_none(fits[0].alpha), "error": finite_or_none(fits[0].alpha_error), "n_runs": 1}
        pw = finite_or_none(phi_w[w]) if phi_w is not None else None
        at_lags.append({"waiting_time": float(tw), "phi": pw, "lag": lag_used, **at_lag})
        exponents.append({"waiting_time": float(tw), "phi": pw, "window": list(used),
                          "n_points": int(fits[0].n_points), "alpha": alpha["mean"],
                          "alpha_error": alpha["error"], "n_runs": alpha["n_runs"]})
    notes.extend(sorted(window_notes))
    return at_lags, exponents


#: the definitions the compaction regimes are located in, in order of preference
REGIME_DEFINITIONS = ("core", "bulk", "centers")


def _phi_regimes(phi: PhiCurves | None):
    """Regimes I/II/III (:class:`~.compaction.CompactionRegimes`) of the ensemble mean phi(t) in
    the first definition of :data:`REGIME_DEFINITIONS` with a finite curve, or None."""
    if phi is None:
        return None
    for d in REGIME_DEFINITIONS:
        m = phi.mean.get(d)
        if m is None or np.sum(np.isfinite(m) & (phi.time > 0)) < 3:
            continue
        return {"definition": d, **CompactionRegimes().compute(phi.time, m).as_dict()}
    return None


def _phi_at(phi: PhiCurves | None, times):
    """Per time: {"waiting_time", definition: the ensemble mean phi there (None when undefined)}."""
    out = []
    for t in times:
        row = {"waiting_time": float(t)}
        for d in DEFINITIONS:
            m = None if phi is None else phi.mean.get(d)
            row[d] = None if m is None else finite_or_none(np.interp(t, phi.time, m))
        out.append(row)
    return out


def _packing_fraction(group, averager):
    """final phi per definition (summary; with "undefined": the reason when no run has a finite
    value) and the mean curves on a common time grid."""
    phi_mean, phi_err, final = {}, {}, {}
    grid = None
    for d in DEFINITIONS:
        series = [r.phi[d] for r in group if d in r.phi]
        if not series:
            reason = next((r.undefined[d] for r in group if d in r.undefined), None)
            if reason:
                final[d] = {**stat([], averager), "undefined": reason}
            continue
        final[d] = stat([float(v[-1]) for _, v in series], averager)
        if all(len(t) >= 2 for t, _ in series):
            try:
                g, values = common_time_grid(series)
            except InputError:
                continue
            if grid is None:
                grid = g
            if len(g) != len(grid) or not np.allclose(g, grid):
                values = np.stack([np.interp(grid, g, v) for v in values])
            if len(values) > 1:
                avg = averager.compute(values)
                phi_mean[d], phi_err[d] = np.asarray(avg.mean), np.asarray(avg.error)
            else:
                phi_mean[d], phi_err[d] = values[0], None
    return final, (None if grid is None else PhiCurves(time=grid, mean=phi_mean, error=phi_err))


def _common_grid_members(group, notes):
    """The group's runs with an (r)MSD on the first one's (waiting time, lag) grid."""
    with_msd = [r for r in group if r.msd is not None]
    if not with_msd:
        return []
    ref = with_msd[0].msd
    same = []
    for r in with_msd:
        c = r.msd
        if c.lags.shape == ref.lags.shape and c.waiting_times.shape == ref.waiting_times.shape \
                and np.allclose(c.lags, ref.lags, rtol=1e-6) and np.allclose(c.waiting_times, ref.waiting_times, atol=1e-9):
            same.append(r)
        else:
            notes.append(f"{r.label}: MSD lags or waiting times differ from {with_msd[0].label}; left out of the ensemble MSD")
    return same


def _mean_curves(members, kind, averager):
    stack = [r.msd.get(kind) for r in members if r.msd.get(kind) is not None]
    if not stack:
        return None, None
    if len(stack) == 1:
        return np.asarray(stack[0], float), None
    avg = averager.compute(np.stack(stack))
    return np.asarray(avg.mean), np.asarray(avg.error)


def _last_finite(curves):
    for w in range(len(curves) - 1, -1, -1):
        if np.sum(np.isfinite(curves[w]) & (curves[w] > 0)) >= 3:
            return w
    return None


def _msd_rmsd_ratio(members, kind, lags, tws, lag_used, last, msd_mean, rot, averager) -> dict:
    """MSD/rMSD at the fixed lag per waiting time, and its median over lags at the last one."""
    ratios = []
    for w, tw in enumerate(tws):
        vals = []
        for r in members:
            m = msd_at_lag(lags, r.msd.get(kind)[w], lag_used)
            q = msd_at_lag(lags, r.msd.get("rotational")[w], lag_used)
            vals.append(m / q if (np.isfinite(m) and np.isfinite(q) and q > 0) else np.nan)
        ratios.append({"waiting_time": float(tw), "lag": lag_used, **stat(vals, averager)})
    median = None
    if last is not None:
        m_last, q_last = msd_mean[last], rot[last]
        ok = np.isfinite(m_last) & np.isfinite(q_last) & (q_last > 0) & (m_last > 0)
        median = finite_or_none(np.median(m_last[ok] / q_last[ok])) if ok.any() else None
    return {"at_lag": ratios, "median_over_lags": median, "waiting_time": None if last is None else float(tws[last])}


def _dws(msd: EnsembleMSD, diameter, last, dws_model):
    """The predicted g1 of each displacement source and its decay times (summary, curves)."""
    sources = {"translational": msd.translational}
    if msd.has_rotation() and diameter:
        sources["rotational"] = rotational_displacement(msd.mean["rotational"], diameter)
    bp = msd.mean.get("body_point")
    if bp is not None and np.any(np.nan_to_num(bp) > 0):
        sources["body_point"] = bp
    g1 = {src: dws_model.g1_of(c) for src, c in sources.items()}
    decays = {src: np.atleast_1d(dws_model.compute(msd.lags, c).decay_time) for src, c in sources.items()}
    summary = {
        "waiting_time": float(msd.waiting_times[last]),
        "decay_time": {src: finite_or_none(d[last]) for src, d in decays.items()},
        "decay_time_per_waiting_time": {src: [finite_or_none(x) for x in d] for src, d in decays.items()},
    }
    return summary, G1Curves(lags=msd.lags, waiting_times=msd.waiting_times, g1=g1)
