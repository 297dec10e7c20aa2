"""Runs read for the report, and their ensembles: runs whose configurations differ only by
``run.seed`` (and by run-time settings: arch, threads, output).

:func:`load_run` reads what the report needs from one run directory (parameters, packing
fractions, the (r)MSD on the fly or from the frames) into a :class:`LoadedRun`;
:func:`ensembles` groups them into :class:`Ensemble` objects in the paper's colour order.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field

import numpy as np

from ..config import PACKING_DEFINITIONS
from ..errors import InputError
from ..model.msd import MSDResults
from .data import RunData
from .dump import DumpRun
from .msd import msd_from_frames
from .packing import EXCEEDS_ITS_VOLUME, OVERLAPPING, UNDEFINED_REASONS, PackingFraction, undefined_reason

#: the packing-fraction definitions of ``/observables/packing_fraction_*``
DEFINITIONS = PACKING_DEFINITIONS
# configuration keys that do not change the physics of a run (ensemble members may differ in them)
_RUNTIME_KEYS = {("run", "seed"), ("run", "arch"), ("run", "threads")}
_RUNTIME_SECTIONS = {"output"}


@dataclass(frozen=True)
class RunParameters:
    """The physics of a run that labels it: amplitude A [m], frequency f [Hz], Gamma, pair and wall
    friction xmu, whether it starts from a dense state (initial.from), its seed, the packing
    fraction it starts from (initial.at_packing_fraction, None when not set). None: unknown."""

    amplitude: float | None = None
    frequency: float | None = None
    gamma: float | None = None
    xmu: float | None = None
    wall_xmu: float | None = None
    dense_start: bool = False
    seed: int | None = None
    start_packing_fraction: float | None = None

    @classmethod
    def of(cls, cfg) -> "RunParameters":
        if cfg is None:
            return cls()
        return cls(
            amplitude=cfg.shaking.amplitude, frequency=cfg.shaking.frequency, gamma=cfg.gamma,
            xmu=cfg.contact.xmu, wall_xmu=cfg.wall.xmu, dense_start=bool(cfg.initial.source),
            seed=cfg.run.seed, start_packing_fraction=cfg.initial.at_packing_fraction or None,
        )

    def as_dict(self) -> dict:
        return asdict(self)

    def label(self, tex: bool) -> str:
        """"A = .., Gamma = .., xmu = .." (TeX for the figures), "" when the parameters are unknown."""
        a, g, mu = self.amplitude, self.gamma, self.xmu
        if a is None:
            return ""
        if tex:
            text = rf"$A$ = {a:.2g} m, $\Gamma$ = {g:.2f}" + ("" if mu is None else rf", $x_\mu$ = {mu:g}")
        else:
            text = f"A = {a:.2g} m, Gamma = {g:.2f}" + ("" if mu is None else f", xmu = {mu:g}")
        if self.dense_start:
            phi0 = self.start_packing_fraction
            text += f", from phi = {phi0:.3f}" if (phi0 and not tex) else (rf", from $\phi$ = {phi0:.3f}" if phi0 else ", from a saved state")
        return text


@dataclass(eq=False)
class LoadedRun:
    """One run as the report uses it: ``phi`` maps a definition (:data:`DEFINITIONS`) to
    (time (T,) [s], value (T,)); ``msd`` the (r)MSD (on the fly, else from the frames) or None;
    ``diameter`` [m] the mean particle diameter; ``notes`` what was computed in place of what;
    ``undefined`` maps a definition without a value to report to the reason (a one-layer bed; a value above 1:
    overlapping spheres)."""

    data: RunData
    label: str
    params: RunParameters
    key: tuple
    diameter: float | None
    phi: dict = field(default_factory=dict)
    msd: MSDResults | None = None
    notes: list = field(default_factory=list)
    undefined: dict = field(default_factory=dict)


@dataclass(eq=False)
class Ensemble:
    """Runs that differ only by seed (and run-time settings), in the order given. ``distinction``:
    the config values that set it apart from another ensemble of the same parameter label
    (e.g. "wall.kt = 12.2, run.dt = 2e-06"; "" when the label alone is unique)."""

    runs: list
    distinction: str = ""

    @property
    def params(self) -> RunParameters:
        return self.runs[0].params

    def label(self, tex: bool) -> str:
        text = self.params.label(tex) or self.runs[0].label
        return f"{text}, {self.distinction}" if self.distinction else text


def ensemble_key(cfg, label) -> tuple:
    """What ensemble members share: every config value but the run-time ones (a run without a
    config is an ensemble of its own)."""
    if cfg is None:
        return ("run", label)
    items = []
    for section, table in cfg.to_dict().items():
        if section in _RUNTIME_SECTIONS:
            continue
        for key, value in table.items():
            if (section, key) in _RUNTIME_KEYS:
                continue
            if section == "initial" and key == "from":
                value = bool(value)  # dense starts from different source runs still form one ensemble
            items.append((section, key, json.dumps(value)))
    return tuple(items)


def load_run(path, frame_fallback: bool = True) -> LoadedRun:
    """Read one run (a run directory or trajectory.h5, or a :class:`~.dump.DumpRun`): packing
    fractions from the recorded observables (else computed from the frames), the (r)MSD from
    ``/observables/msd`` (else, with ``frame_fallback``, from the frames)."""
    data = path if isinstance(path, DumpRun) else RunData(path)
    cfg = data.config
    params = RunParameters.of(cfg)
    if isinstance(data, DumpRun) and data.motion is not None:
        params = RunParameters(amplitude=data.motion.amplitude, frequency=data.motion.frequency, gamma=data.motion.gamma)
    run = LoadedRun(data=data, label=data.label, params=params, key=ensemble_key(cfg, data.label), diameter=None)
    if isinstance(data, DumpRun):
        run.notes.extend(data.notes)
    if len(data.radius):
        run.diameter = 2.0 * float(np.mean(data.radius))
    elif cfg is not None:
        run.diameter = cfg.particles.diameter
    recorded = {d: data.observable(f"packing_fraction_{d}") for d in DEFINITIONS}
    recorded = {d: (s.time, s.value) for d, s in recorded.items() if s is not None}
    missing = [d for d in DEFINITIONS if d not in recorded]
    if missing and data.has_frames:  # a definition the run did not record: from its frames
        fr = data.frames(fields=())
        pf = PackingFraction().compute(fr.position, fr.radius, fr.box)
        recorded.update({d: (fr.time, getattr(pf, d)) for d in missing})
        run.notes.append(f"packing fractions ({', '.join(missing)}) computed from the frames "
                         f"(no /observables/packing_fraction_{missing[0] if len(missing) == 1 else '*'})")
    surfaces = recorded.get("surfaces", (None, None))[1]
    for d, (time, value) in recorded.items():
        t, v = np.asarray(time, float), np.atleast_1d(np.asarray(value, float)).reshape(-1)
        shaking = np.isfinite(t) & (t >= 0)
        same = surfaces is not None and np.shape(surfaces) == v.shape
        reasons = [undefined_reason(d, v[k], surfaces[k] if same else None) if shaking[k] else None
                   for k in range(len(v))]
        ok = shaking & np.array([why is None for why in reasons], dtype=bool)
        above = [why for why in reasons if why in (OVERLAPPING, EXCEEDS_ITS_VOLUME)]
        if ok.sum() >= 1:
            run.phi[d] = (t[ok], v[ok])
            if above:  # a value above 1 is no packing fraction: those times are left out
                run.notes.append(f"packing fraction ({d}) undefined at {len(above)} of {int(shaking.sum())} "
                                 f"times, left out: {above[0]}")
        elif shaking.any():
            why = above[0] if above else UNDEFINED_REASONS[d]
            run.undefined[d] = why
            run.notes.append(f"packing fraction ({d}) undefined: {why}")
    msd = data.msd
    if msd is not None and msd.translational is not None and np.any(np.isfinite(msd.translational)):
        run.msd = msd
    elif frame_fallback and data.has_frames and data.n_frames() >= 3:
        shaking = data.frame_times() >= 0
        if shaking.sum() >= 3:
            fr = data.frames(np.nonzero(shaking)[0])
            try:
                tws = data.waiting_times if isinstance(data, DumpRun) else None
                tws = tws or _frame_waiting_times(fr.time, cfg)
                run.msd = msd_from_frames(fr, waiting_times=tws)
                run.notes.append("MSD computed from the stored frames (no /observables/msd)")
            except InputError as exc:
                run.notes.append(f"no MSD from the frames: {exc}")
    return run


def _frame_waiting_times(times, cfg):
    """The configured waiting times within the first half of the frames, else four spread there."""
    t0, t1 = float(times[0]), float(times[-1])
    if cfg is not None:
        tws = [t for t in cfg.output.msd_waiting_times if t0 <= t <= t0 + 0.5 * (t1 - t0)]
        if tws:
            return tws
    return list(np.linspace(t0, t0 + 0.5 * (t1 - t0), 4))


def ensembles(runs) -> list:
    """The runs grouped by :func:`ensemble_key` into :class:`Ensemble` objects, in first-seen
    order, then sorted by amplitude, largest first (the paper's colour order)."""
    order, groups = [], {}
    for r in runs:
        if r.key not in groups:
            groups[r.key] = []
            order.append(r.key)
        groups[r.key].append(r)
    out = [Ensemble(groups[k]) for k in order]
    _distinguish(out)
    out.sort(key=lambda g: -(g.params.amplitude or 0.0))
    return out


def _distinguish(groups) -> None:
    """Give the ensembles that share a parameter label the config values in which they differ."""
    by_label = {}
    for g in groups:
        by_label.setdefault(g.label(False), []).append(g)
    for same in by_label.values():
        keys = [dict(((sec, k), v) for sec, k, v in g.runs[0].key) if g.runs[0].key[:1] != ("run",) else {}
                for g in same]
        if len(same) < 2 or not all(keys):
            continue
        names = sorted({n for k in keys for n in k})
        differing = [n for n in names if len({k.get(n) for k in keys}) > 1]
        if len(differing) > 1:  # the run length tells ensembles apart only when nothing else does
            differing = [n for n in differing if n not in _LENGTH_KEYS]
        for g, k in zip(same, keys):
            g.distinction = ", ".join(f"{sec}.{key} = {_short(k.get((sec, key)))}" for sec, key in differing)


_LENGTH_KEYS = {("shaking", "duration")}


def _short(value_json) -> str:
    if value_json is None:
        return "unset"
    value = json.loads(value_json)
    return f"{value:g}" if isinstance(value, float) else str(value)
