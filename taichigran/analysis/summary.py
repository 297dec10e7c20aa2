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
from .compaction import CompactionRegimes, period_means, resolution
from .exponents import PowerLawFit, Regimes, msd_at_lag
from .grouping import DEFINITIONS


@dataclass(frozen=True)
class PhiCurves:
    """Packing fraction of an ensemble: time (T,) [s]; mean and error: definition -> (T,) (error
    None for one run); period [s]: the shaking period (None when unknown)."""

    time: np.ndarray
    mean: dict
    error: dict
    period: float | None = None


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


#: the label of the exponents fitted over the last decade of lags reached (never the paper's window)
LAST_DECADE = "last decade of lags reached"


def lag_reached(lags, curve, lag: float) -> tuple[bool, float]:
    """Whether ``curve`` (L,) [m^2] on ``lags`` (L,) [s] has a finite positive value at a lag >=
    ``lag`` [s] (and one at or below it), and the longest lag it reaches [s] (0 when none)."""
    lags, curve = np.asarray(lags, float), np.asarray(curve, float)
    ok = np.isfinite(curve) & (curve > 0)
    if ok.sum() < 1:
        return False, 0.0
    top = float(lags[ok].max())
    return bool(top >= lag * (1 - 1e-9) and lags[ok].min() <= lag * (1 + 1e-9)), top


def lags_in_window(lags_reached, window) -> int:
    """The number of lags [s] of ``lags_reached`` inside ``window`` = (lo, hi) [s] (None: open)."""
    lo, hi = window
    t = np.asarray(lags_reached, float)
    return int(np.sum((t >= (lo or 0) * (1 - 1e-9)) & (t <= (hi if hi is not None else np.inf) * (1 + 1e-9))))


def last_decade(lags_reached):
    """(top / 10, top) [s], the last decade of the reached lags, or None when none is reached."""
    t = np.asarray(lags_reached, float)
    if len(t) == 0:
        return None
    top = float(t.max())
    return (top / 10.0, top)


# ---- one ensemble --------------------------------------------------------------------------------
def summarize(index, ensemble, averager, msd_lag, window, dws_model, notes) -> EnsembleResult:
    """The :class:`EnsembleResult` of one ensemble; notes about it are appended to ``notes``.

    msd_lag [s]: the fixed lag (paper 0.1 s), used wherever an ensemble's waiting time reaches
    it (else that entry is null, with its reason); window (lo, hi) [s]: the exponent fit window
    (paper dt >= 0.5 s; an exponent with fewer than 3 lags in it is null, with its reason).
    Nothing here depends on the other ensembles of the analysis."""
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
    gs["phi_regimes"] = _phi_regimes(res.phi, group)
    gs.update(msd_at_lag=[], exponent=[], exponent_last_decade=[], msd_at_lag_lab=[], exponent_lab=[],
              exponent_lab_last_decade=[], exponent_rotational=None, rotation=None, plateau_msd=None, regimes=None,
              msd_rmsd_ratio=None, dws=None, phi_axis_definition=PHI_AXIS_DEFINITION)
    if not members:
        return res
    ref = members[0].msd
    kind = translational_kind(ref)
    gs["msd_frame"] = "container" if kind == "translational_container" else "lab"
    lags, tws = ref.lags, ref.waiting_times
    mean, error = {}, {}
    for k in ref.means:
        mean[k], error[k] = _mean_curves(members, k, averager)
    phi_w = _phi_axis(res.phi, tws)
    res.msd = EnsembleMSD(lags=lags, waiting_times=tws, mean=mean, error=error, phi_w=phi_w, kind=kind)
    per_run = [r.msd.get(kind) for r in members]
    gs["phi_at_waiting_times"] = _phi_at(res.phi, tws)
    metrics = LagMetrics(members, lags, tws, phi_w, msd_lag, window, averager, label)
    gs["msd_at_lag"] = metrics.at_lag(kind, mean[kind])
    gs["exponent"], gs["exponent_last_decade"] = metrics.exponents(kind, mean[kind])
    # the lab frame too (positions as stored, container motion included: LAMMPS compute msd)
    lab = "translational"
    if kind != lab and mean.get(lab) is not None and all(r.msd.get(lab) is not None for r in members):
        gs["msd_at_lag_lab"] = metrics.at_lag(lab, mean[lab])
        gs["exponent_lab"], gs["exponent_lab_last_decade"] = metrics.exponents(lab, mean[lab])
    else:
        gs["msd_at_lag_lab"], gs["exponent_lab"], gs["exponent_lab_last_decade"] = \
            gs["msd_at_lag"], gs["exponent"], gs["exponent_last_decade"]

    # plateau and regimes at the latest waiting time that has a curve
    last = _last_finite(mean[kind])
    reg = None
    if last is not None:
        reg = Regimes().compute(lags, mean[kind][last])
        plateaus = [Regimes().compute(lags, c[last]).plateau for c in per_run]
        pst = stat(plateaus, averager) if len(members) > 1 else {"mean": finite_or_none(reg.plateau), "error": None, "n_runs": 1}
        gs["plateau_msd"] = {"waiting_time": float(tws[last]), "lag": finite_or_none(reg.plateau_lag),
                             "mean": finite_or_none(reg.plateau), "error": pst["error"], "n_runs": len(members)}
        gs["regimes"] = {"waiting_time": float(tws[last]), **reg.as_dict()}

    if res.msd.has_rotation():
        gs["rotation"] = {q: _rotation_form(metrics, q, kind, mean, last, reg) for q in ROTATION_FORMS
                          if mean.get(q) is not None and np.any(np.nan_to_num(mean[q]) > 0)}
        paper = gs["rotation"].get("rotational")
        if paper is not None:
            gs["exponent_rotational"] = paper["exponent"]
            gs["msd_rmsd_ratio"] = {"at_lag": paper["msd_ratio_at_lag"], "median_over_lags": paper["msd_ratio_median"],
                                    "waiting_time": paper["msd_ratio_waiting_time"]}
    elif params.xmu == 0:
        notes.append(f"{label}: frictionless (xmu = 0): no rotation, the rMSD and MSD/rMSD are undefined")
    notes.extend(metrics.notes)
    if last is not None:
        gs["dws"], res.g1 = _dws(res.msd, members[0].diameter, last, dws_model)
    return res


#: the packing-fraction definition of the phi axis of Fig. 4 and of ``phi`` in ``msd_at_lag`` and
#: the exponents: the surfaces' box, the definition the paper's numbers imply (docs/reproduction.md)
PHI_AXIS_DEFINITION = "surfaces"

#: the rotational displacements reported (:mod:`taichigran.model.msd`): the paper's scalar rMSD
#: (d/2 int |omega| dt)^2, the vector form r^2 |int omega dt|^2, and a body point's displacement
ROTATION_FORMS = ("rotational", "rotational_vector", "body_point")


class LagMetrics:
    """Per waiting time of one ensemble: a quantity's value at the fixed lag and its power-law
    exponents, over the members (``members``: LoadedRuns on one (t_w, lag) grid; lags (L,) [s];
    tws (W,) [s]; phi_w (W,) or None; msd_lag [s]; window (lo, hi) [s]). Entries the data cannot
    give are null with a ``reason``; :attr:`notes` says where that happened."""

    def __init__(self, members, lags, tws, phi_w, msd_lag, window, averager, label):
        self.members, self.lags, self.tws, self.phi_w = members, np.asarray(lags, float), np.asarray(tws, float), phi_w
        self.msd_lag, self.window, self.averager, self.label = float(msd_lag), tuple(window), averager, label
        self.notes = []

    def _phi(self, w):
        return finite_or_none(self.phi_w[w]) if self.phi_w is not None else None

    def _rows(self, quantity, w):
        return [np.asarray(r.msd.get(quantity)[w], float) for r in self.members]

    def at_lag(self, quantity, mean_curves) -> list:
        """[{"waiting_time", "phi", "lag", "mean", "error", "n_runs"(, "reason")}] at :attr:`msd_lag`."""
        out, missing = [], []
        for w, tw in enumerate(self.tws):
            entry = {"waiting_time": float(tw), "phi": self._phi(w), "lag": self.msd_lag}
            reached, top = lag_reached(self.lags, mean_curves[w], self.msd_lag)
            if not reached:
                entry.update(mean=None, error=None, n_runs=0,
                             reason=f"the lag {self.msd_lag:g} s is not reached at t_w = {tw:g} s (longest lag {top:.3g} s)")
                missing.append(f"{tw:g}")
            else:
                entry.update(stat([msd_at_lag(self.lags, c, self.msd_lag) for c in self._rows(quantity, w)], self.averager))
            out.append(entry)
        if missing:
            self.notes.append(f"{self.label}: {quantity} at the lag {self.msd_lag:g} s: not reached at t_w = "
                              f"{', '.join(missing)} s (null there)")
        return out

    def exponents(self, quantity, mean_curves) -> tuple[list, list]:
        """(paper-window exponents, last-decade exponents): per waiting time {"waiting_time",
        "phi", "window", "n_points", "alpha", "alpha_error", "n_runs"(, "reason"), "label"}. The
        first is null where fewer than 3 reached lags lie in :attr:`window`."""
        paper, decade, missing = [], [], []
        for w, tw in enumerate(self.tws):
            rows = self._rows(quantity, w)
            ok = np.isfinite(mean_curves[w]) & (mean_curves[w] > 0)
            reached = self.lags[ok]
            n_in = lags_in_window(reached, self.window)
            if n_in >= 3:
                paper.append(self._fit(rows, w, self.window, "fit window"))
            else:
                top = float(reached.max()) if len(reached) else 0.0
                paper.append({**self._empty(w, self.window, "fit window"),
                              "reason": f"{n_in} lags in the fit window {_window_text(self.window)} at t_w = {tw:g} s "
                                        f"(fewer than 3; longest lag {top:.3g} s)"})
                missing.append(f"{tw:g}")
            used = last_decade(reached)
            decade.append(self._fit(rows, w, used, LAST_DECADE) if used is not None and np.sum(
                (reached >= used[0] * (1 - 1e-9))) >= 3 else {**self._empty(w, used, LAST_DECADE),
                                                             "reason": "fewer than 3 lags reached"})
        if missing:
            self.notes.append(f"{self.label}: {quantity} exponent: fewer than 3 lags in the fit window "
                              f"{_window_text(self.window)} at t_w = {', '.join(missing)} s (null there; "
                              f"exponent*_last_decade fits the last decade of lags reached instead)")
        return paper, decade

    def _empty(self, w, window, label):
        return {"waiting_time": float(self.tws[w]), "phi": self._phi(w), "window": None if window is None else list(window),
                "label": label, "n_points": 0, "alpha": None, "alpha_error": None, "n_runs": 0}

    def _fit(self, rows, w, window, label):
        fits = [PowerLawFit(window, min_points=3).compute(self.lags, c) for c in rows]
        if len(rows) > 1:
            alpha = stat([f.alpha for f in fits], self.averager)
        else:
            alpha = {"mean": finite_or_none(fits[0].alpha), "error": finite_or_none(fits[0].alpha_error), "n_runs": 1}
        return {"waiting_time": float(self.tws[w]), "phi": self._phi(w), "window": list(window), "label": label,
                "n_points": int(fits[0].n_points), "alpha": alpha["mean"], "alpha_error": alpha["error"],
                "n_runs": alpha["n_runs"]}


def _window_text(window) -> str:
    lo, hi = window
    if hi is None:
        return f"dt >= {lo:g} s"
    return f"{lo if lo is not None else 0:g} s <= dt <= {hi:g} s"


def _rotation_form(metrics: LagMetrics, quantity, kind, mean, last, reg) -> dict:
    """One rotational displacement ``quantity``: its exponents (paper window and last decade), the
    MSD over it at the fixed lag per waiting time (``msd_ratio_at_lag``) and its median over the
    lags at the last waiting time, and the MSD over it in the MSD's ballistic range there
    (``ballistic_ratio``: the paper's "ballistic MSD ~ R^2 rMSD" is a ratio near 1)."""
    exponent, decade = metrics.exponents(quantity, mean[quantity])
    ratios = []
    for w, tw in enumerate(metrics.tws):
        entry = {"waiting_time": float(tw), "lag": metrics.msd_lag}
        reached, top = lag_reached(metrics.lags, mean[quantity][w], metrics.msd_lag)
        reached_t, _ = lag_reached(metrics.lags, mean[kind][w], metrics.msd_lag)
        if not (reached and reached_t):
            entry.update(mean=None, error=None, n_runs=0,
                         reason=f"the lag {metrics.msd_lag:g} s is not reached at t_w = {tw:g} s")
        else:
            vals = []
            for r in metrics.members:
                m = msd_at_lag(metrics.lags, r.msd.get(kind)[w], metrics.msd_lag)
                q = msd_at_lag(metrics.lags, r.msd.get(quantity)[w], metrics.msd_lag)
                vals.append(m / q if (np.isfinite(m) and np.isfinite(q) and q > 0) else np.nan)
            entry.update(stat(vals, metrics.averager))
        ratios.append(entry)
    median = ballistic = None
    if last is not None:
        m_last, q_last = mean[kind][last], mean[quantity][last]
        ok = np.isfinite(m_last) & np.isfinite(q_last) & (q_last > 0) & (m_last > 0)
        median = finite_or_none(np.median(m_last[ok] / q_last[ok])) if ok.any() else None
        if reg is not None and reg.ballistic_range is not None:
            lo, hi = reg.ballistic_range
            sel = ok & (metrics.lags >= lo * (1 - 1e-9)) & (metrics.lags <= hi * (1 + 1e-9))
            if sel.any():
                ballistic = {"waiting_time": float(metrics.tws[last]), "lags": [lo, hi],
                             "median": finite_or_none(np.median(m_last[sel] / q_last[sel]))}
    return {"exponent": exponent, "exponent_last_decade": decade, "msd_ratio_at_lag": ratios,
            "msd_ratio_median": median, "msd_ratio_waiting_time": None if last is None else float(metrics.tws[last]),
            "ballistic_ratio": ballistic}


#: the definitions the compaction regimes may be located in, box-independent ones first
REGIME_DEFINITIONS = ("core", "bulk", "surfaces", "centers")


def _phi_regimes(phi: PhiCurves | None, group):
    """Regimes I/II/III (:class:`~.compaction.CompactionRegimes`) of the ensemble's period-averaged
    phi(t), in the first definition of :data:`REGIME_DEFINITIONS` whose resolution
    (:func:`~.compaction.resolution`, measured on the curve at the run's N) is at most half the
    rule's ``min_gain``, so that a gain of min_gain is two resolutions; when none is that fine, the
    finest. The result names the definition, every definition's resolution and why it was chosen.
    None without a curve."""
    if phi is None:
        return None
    period = _period(group)
    rule = CompactionRegimes()
    curves, res = {}, {}
    for d in REGIME_DEFINITIONS:
        m = phi.mean.get(d)
        if m is None or np.sum(np.isfinite(m) & (phi.time > 0)) < 3:
            continue
        t, y = period_means(phi.time, m, period)
        if np.sum(t > 0) < 3:
            continue
        curves[d] = (t, y)
        res[d] = resolution(phi.time, m, period)
    if not curves:
        return None
    fine = [d for d in curves if np.isfinite(res[d]) and res[d] <= rule.min_gain / 2]
    if fine:
        chosen = fine[0]
        why = f"the first of {', '.join(REGIME_DEFINITIONS)} resolving half the minimum gain {rule.min_gain:g}"
    else:
        finite = [d for d in curves if np.isfinite(res[d])]
        chosen = min(finite, key=lambda d: res[d]) if finite else next(iter(curves))
        why = f"no definition resolves half the minimum gain {rule.min_gain:g}: the finest"
    t, y = curves[chosen]
    return {"definition": chosen, "choice": why, "resolution": {d: finite_or_none(v) for d, v in res.items()},
            "period_averaged": bool(period), **rule.compute(t, y).as_dict()}


def _period(group) -> float | None:
    """The shaking period [s] of an ensemble (None when unknown)."""
    f = group[0].params.frequency if group else None
    return 1.0 / f if f else None


def _phi_axis(phi: PhiCurves | None, times):
    """The packing fraction (:data:`PHI_AXIS_DEFINITION`) at each waiting time [s]: the mean over
    the shaking period before it (the settled bed at t = 0), (W,), or None without a curve."""
    if phi is None or phi.mean.get(PHI_AXIS_DEFINITION) is None:
        return None
    t, m = np.asarray(phi.time, float), np.asarray(phi.mean[PHI_AXIS_DEFINITION], float)
    period = phi.period
    out = []
    for tw in np.asarray(times, float):
        sel = np.isfinite(m) & (t <= tw + 1e-12) & (t > tw - (period or 0) - 1e-12) if period else np.zeros(len(t), bool)
        out.append(float(np.mean(m[sel])) if sel.sum() >= 2 else float(np.interp(tw, t, m)))
    return np.asarray(out)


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
    return final, (None if grid is None else PhiCurves(time=grid, mean=phi_mean, error=phi_err, period=_period(group)))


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
