"""The figure of the user observables (a preset's ``[hooks.NAME] observable``, stored in
``/observables/NAME``): one panel per observable, each run's values against the shaking time
(an array-valued observable: one line per component). Numpy and matplotlib only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .figure_style import DOUBLE, SINGLE, family, legend, new_figure, save, style

#: panels per row
COLUMNS = 2


@dataclass(frozen=True)
class ObservableEntry:
    """One run's series of one user observable: ``name``, ``label`` (the run), ``index`` (its
    ensemble's colour), time (T,) [s], value (T, ...), unit ("" dimensionless)."""

    name: str
    label: str
    index: int
    time: np.ndarray
    value: np.ndarray
    unit: str = ""


def entries_of(ensembles) -> list:
    """The user observables of every run of ``ensembles`` (grouping.Ensemble) as entries."""
    out = []
    for index, ens in enumerate(ensembles):
        for run in ens.runs:
            for name in getattr(run.data, "user_observable_names", ()):
                s = run.data.observable(name)
                if s is not None and len(s.time):
                    out.append(ObservableEntry(name=name, label=run.label, index=index, time=np.asarray(s.time),
                                               value=np.asarray(s.value), unit=s.unit or ""))
    return out


def figure_observables(entries, stem: str) -> list:
    """One panel per observable name (in order of appearance); returns the written paths."""
    names = list(dict.fromkeys(e.name for e in entries))
    rows = (len(names) + COLUMNS - 1) // COLUMNS
    with style():
        fig = new_figure(DOUBLE if len(names) > 1 else SINGLE, 2.4 * rows)
        axes = np.atleast_1d(fig.subplots(rows, min(COLUMNS, len(names)), squeeze=False).ravel())
        for ax, name in zip(axes, names):
            unit = ""
            for e in (e for e in entries if e.name == name):
                _, color = family(e.index)
                v = e.value.reshape(len(e.time), -1)
                for k in range(v.shape[1]):
                    ax.plot(e.time, v[:, k], color=color, lw=1.0 if v.shape[1] == 1 else 0.7,
                            label=e.label if k == 0 else None)
                unit = unit or e.unit
            ax.set_xlabel(r"shaking time $t$ [s]")
            ax.set_ylabel(f"{name} [{unit}]" if unit else name)
            ax.set_title(name, loc="left")
            legend(ax, loc="best")
        for ax in axes[len(names):]:
            ax.set_visible(False)
        return save(fig, stem)
