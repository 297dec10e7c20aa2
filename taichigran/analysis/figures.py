"""The paper's figures (docs/model.md section 7: figures) and the predicted DWS curves, from typed entries.

Every function takes the small dataclasses below (numpy arrays in SI units), draws on a headless
figure and writes ``STEM.png`` (300 dpi) and ``STEM.pdf``; it returns the written paths.
:mod:`.figure_choice` builds the entries from the ensemble results and decides which figures
the data allows; :mod:`.figure_style` holds the shared look.

Conventions: SI units on the axes (lags and times in s, MSD in m^2, lengths in mm in the field
maps); successive waiting times light (early) to dark (late) in one colour family per
ensemble; grey guide lines ~dt and ~dt^2; the Lindemann line (0.1 d)^2 dashed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .figure_style import (
    DOUBLE,
    SINGLE,
    add_guides,
    draw_field_panel,
    family,
    legend,
    new_figure,
    positive,
    save,
    style,
    waiting_time_colors,
)

__all__ = [
    "PhiEntry", "ProfileEntry", "MSDEntry", "MSDRMSDEntry", "PhiInset", "ParameterPoint", "G1Entry",
    "figure_packing_fraction", "figure_profile", "figure_msd", "figure_msd_rmsd", "figure_parameter",
    "figure_fields", "figure_dws",
]


@dataclass(frozen=True)
class PhiEntry:
    """One ensemble's phi(t): time (T,) [s]; mean, error: definition -> (T,) (error None or
    absent for one run); index: the ensemble's colour."""

    label: str
    index: int
    time: np.ndarray
    mean: dict
    error: dict
    n_runs: int = 1


@dataclass(frozen=True)
class ProfileEntry:
    """A solid-fraction z-profile: height (B,) [m above the floor], fraction (B,), diameter [m],
    plateau (z1, z2, phi) or None, a matplotlib colour."""

    label: str
    height: np.ndarray
    fraction: np.ndarray
    diameter: float
    plateau: tuple | None
    color: object


@dataclass(frozen=True)
class MSDEntry:
    """One ensemble's MSD: lags (L,) [s], waiting_times (W,) [s], lab (W, L) [m^2], container
    (W, L) [m^2] or None."""

    label: str
    index: int
    lags: np.ndarray
    waiting_times: np.ndarray
    lab: np.ndarray
    container: np.ndarray | None = None


@dataclass(frozen=True)
class MSDRMSDEntry:
    """MSD and rMSD (W, L) [m^2] (rmsd None without rotation) of one ensemble; kind
    ``frictional``, ``frictionless`` or ``dense`` (frictional from the dense configuration)."""

    label: str
    kind: str
    lags: np.ndarray
    waiting_times: np.ndarray
    msd: np.ndarray
    rmsd: np.ndarray | None = None


@dataclass(frozen=True)
class PhiInset:
    """phi(t) for the inset of Fig. 3, markers (marker_times [s], marker_phi) at the waiting times,
    and a horizontal line at ``reference`` (the dense start's phi) when given; ``definition``: the
    packing-fraction definition of ``phi``."""

    time: np.ndarray
    phi: np.ndarray
    kind: str
    marker_times: np.ndarray
    marker_phi: np.ndarray
    reference: float | None = None
    definition: str = "centers"


@dataclass(frozen=True)
class ParameterPoint:
    """One (ensemble, t_w) point of Fig. 4: phi(t_w); MSD at the fixed lag [m^2] and the exponent
    alpha (NaN when absent) with their errors (None); Gamma; frictional; the ensemble index; t_w
    [s]; the fit window (lo, hi) [s] actually used."""

    phi: float
    msd: float
    msd_error: float | None
    alpha: float
    alpha_error: float | None
    gamma: float | None
    frictional: bool
    ensemble: int
    waiting_time: float
    window: tuple


@dataclass(frozen=True)
class G1Entry:
    """One ensemble's predicted g1: lags (L,) [s], waiting_times (W,) [s], g1: source -> (W, L)
    for the sources translational, rotational (R^2 <dtheta^2> from the rMSD), body_point."""

    label: str
    index: int
    lags: np.ndarray
    waiting_times: np.ndarray
    g1: dict


# ---- Fig. 1: packing fraction ----------------------------------------------------------------
DEFINITION_LABELS = {
    "centers": "centres' bounding box",
    "surfaces": "surfaces' bounding box",
    "bulk": "bulk plateau of $\\phi(z)$",
    "core": "core, away from all boundaries",
}
DEFINITION_STYLES = {"centers": "-", "surfaces": "--", "bulk": ":", "core": "-."}


def figure_packing_fraction(groups, stem: str, experiment=None, definition: str = "surfaces") -> list:
    """phi(t), mean over each ensemble with its uncertainty band.

    groups: list of :class:`PhiEntry`. Panel (a): ``definition`` (default the surfaces' bounding
    box, the definition the paper's numbers imply; docs/reproduction.md), with the measured
    phi(t) (an :class:`~.experiment.ExperimentCurve`, black points) when given; panel (b): every
    definition present for every ensemble (the paper's literal centres' box among them)."""
    with style():
        fig = new_figure(DOUBLE, 2.7)
        ax_a, ax_b = fig.subplots(1, 2)
        for g in groups:
            _, color = family(g.index)
            t = np.asarray(g.time)
            for ax, defs in ((ax_a, (definition,)), (ax_b, tuple(DEFINITION_STYLES))):
                for d in defs:
                    m = g.mean.get(d)
                    if m is None or not np.any(np.isfinite(m)):
                        continue
                    label = g.label if (ax is ax_a or d == definition) else None
                    if ax is ax_a and g.n_runs > 1:
                        label = f"{g.label} ({g.n_runs} runs)"
                    ax.plot(t, m, color=color, ls=DEFINITION_STYLES[d], label=label)
                    e = (g.error or {}).get(d)
                    if e is not None and np.any(np.isfinite(e)):
                        ax.fill_between(t, m - np.nan_to_num(e), m + np.nan_to_num(e), color=color, alpha=0.22, lw=0)
        for ax in (ax_a, ax_b):
            ax.set_xlabel(r"shaking time $t$ [s]")
            ax.set_ylabel(r"packing fraction $\phi$")
        ax_a.set_title(f"(a) {DEFINITION_LABELS[definition]}", loc="left")
        ax_b.set_title("(b) all definitions", loc="left")
        if experiment is not None:
            _experiment_points(ax_a, experiment)
        legend(ax_a, loc="lower right")
        if not ax_a.lines:  # e.g. a one-layer bed: the box has no volume
            ax_a.text(0.5, 0.5, "undefined (see summary.json)", transform=ax_a.transAxes, ha="center", color="0.4")
        from matplotlib.lines import Line2D

        handles = [Line2D([], [], color="0.2", ls=DEFINITION_STYLES[d], label=DEFINITION_LABELS[d]) for d in DEFINITION_STYLES]
        ax_b.legend(handles=handles, loc="lower right")
        return save(fig, stem)


def figure_profile(profiles, stem: str) -> list:
    """Solid-fraction z-profiles. profiles: list of :class:`ProfileEntry`."""
    with style():
        fig = new_figure(SINGLE, 3.0)
        ax = fig.add_subplot()
        for p in profiles:
            d = p.diameter
            ax.plot(p.fraction, np.asarray(p.height) / d, color=p.color, lw=1.0, label=p.label)
            if p.plateau is not None and np.all(np.isfinite(p.plateau)):
                z1, z2, phi = p.plateau
                ax.plot([phi, phi], [z1 / d, z2 / d], color=p.color, lw=2.5, alpha=0.6, solid_capstyle="butt")
        ax.set_xlabel(r"local solid fraction $\phi(z)$")
        ax.set_ylabel(r"height above the floor $z/d$")
        ax.set_xlim(left=0)
        legend(ax, loc="upper right")
        return save(fig, stem)


# ---- Fig. 2: MSD at successive waiting times ---------------------------------------------------
def figure_msd(groups, stem: str, lindemann: float | None = None) -> list:
    """MSD(dt) at successive waiting times, light (early) to dark (late), guides ~dt and ~dt^2.

    groups: list of :class:`MSDEntry`. Panel (a) lab frame (as LAMMPS compute msd);
    panel (b) the container frame, when present."""
    from matplotlib.lines import Line2D

    with_container = any(g.container is not None for g in groups)
    with style():
        fig = new_figure(DOUBLE if with_container else SINGLE + 0.6, 3.0)
        axes = list(fig.subplots(1, 2, sharey=True)) if with_container else [fig.add_subplot()]
        panels = [("lab", "(a) lab frame"), ("container", "(b) container frame, $w(t)$ subtracted")][: len(axes)]
        for ax, (key, title) in zip(axes, panels):
            drawn, handles = [], []
            for g in groups:
                curves = getattr(g, key)
                if curves is None:
                    continue
                fam, _ = family(g.index)
                colors = waiting_time_colors(len(curves), fam)
                for c, y in zip(colors, curves):
                    x, yy = positive(g.lags, y)
                    ax.loglog(x, yy, color=c)
                    drawn.append(y)
                handles.append(Line2D([], [], color=colors[-1], label=g.label))
                lags = g.lags
            if drawn:
                add_guides(ax, lags, drawn)
            if lindemann is not None:
                ax.axhline(lindemann, color="k", ls="--", lw=0.8, label=r"Lindemann $(0.1d)^2$")
            tws = groups[0].waiting_times
            same = all(len(g.waiting_times) == len(tws) and np.allclose(g.waiting_times, tws) for g in groups)
            text = (r"light $\to$ dark: $t_w$ = " + ", ".join(f"{t:.3g}" for t in tws) + " s") if same \
                else r"light $\to$ dark: increasing $t_w$"
            guides, glabels = ax.get_legend_handles_labels()
            ax.legend(handles + guides, [h.get_label() for h in handles] + glabels, loc="best", fontsize=6,
                      title=text, title_fontsize=6, alignment="left")
            ax.set_xlabel(r"lag $\Delta t$ [s]")
            ax.set_title(title, loc="left")
        axes[0].set_ylabel(r"MSD [m$^2$]")
        return save(fig, stem)


# ---- Fig. 3: MSD vs rMSD ----------------------------------------------------------------------
LINESTYLES = {"frictional": "-", "frictionless": "--", "dense": ":"}


def _experiment_points(ax, curve) -> None:
    """A measured curve (:class:`~.experiment.ExperimentCurve`) as black points."""
    import os

    ax.plot(curve.x, curve.y, "o", color="k", ms=2.5, zorder=4, label=f"experiment ({os.path.basename(curve.path)})")


def figure_msd_rmsd(entries, stem: str, inset=None, experiment=None) -> list:
    """Translational MSD (blues) and rMSD (reds), light to dark in t_w; line style by run kind:
    solid frictional, dashed frictionless, dotted frictional from the dense configuration.

    entries: list of :class:`MSDRMSDEntry`; inset: list of :class:`PhiInset` (phi(t) with markers at
    the waiting times, a horizontal line at the dense start's phi, e.g. 0.604, when given);
    experiment: a measured MSD(lag) (:class:`~.experiment.ExperimentCurve`), black points."""
    from matplotlib.lines import Line2D

    with style():
        fig = new_figure(SINGLE + 1.0, 3.3)
        ax = fig.add_subplot()
        drawn = []
        for e in entries:
            ls = LINESTYLES.get(e.kind, "-")
            for key, fam in (("msd", "Blues"), ("rmsd", "Reds")):
                curves = getattr(e, key)
                if curves is None:
                    continue
                colors = waiting_time_colors(len(curves), fam)
                for c, y in zip(colors, curves):
                    x, yy = positive(e.lags, y)
                    ax.loglog(x, yy, color=c, ls=ls)
                    if key == "msd":
                        drawn.append(y)
        if drawn:
            add_guides(ax, entries[0].lags, drawn)
        if experiment is not None:
            _experiment_points(ax, experiment)
        names = {"frictional": None, "frictionless": None, "dense": None}
        for e in entries:
            names[e.kind] = names[e.kind] or e.label
        handles = [Line2D([], [], color=c, label=lab) for c, lab in
                   ((waiting_time_colors(3, "Blues")[-1], "MSD"), (waiting_time_colors(3, "Reds")[-1], "rMSD"))]
        kind_text = {"frictional": "frictional", "frictionless": "frictionless", "dense": "from dense packing"}
        handles += [Line2D([], [], color="0.3", ls=LINESTYLES[k], label=f"{kind_text[k]}: {names[k]}")
                    for k in ("frictional", "frictionless", "dense") if names[k]]
        guides, glabels = ax.get_legend_handles_labels()
        ax.legend(handles + guides, [h.get_label() for h in handles] + glabels, loc="upper left", fontsize=6)
        ax.set_xlabel(r"lag $\Delta t$ [s]")
        ax.set_ylabel(r"MSD, rMSD [m$^2$]")
        if inset:
            ins = ax.inset_axes([0.66, 0.1, 0.31, 0.28])
            for s_ in inset:
                ls = LINESTYLES.get(s_.kind, "-")
                ins.plot(s_.time, s_.phi, color="0.2", ls=ls, lw=0.9)
                if len(s_.marker_times):
                    ins.scatter(s_.marker_times, s_.marker_phi, s=10, zorder=3,
                                c=waiting_time_colors(len(s_.marker_times), "Blues"), edgecolors="k", linewidths=0.3)
            refs = [s_.reference for s_ in inset if s_.reference]
            if refs:
                ins.axhline(refs[0], color="0.5", lw=0.7)
            ins.set_xlabel(r"$t$ [s]", fontsize=6, labelpad=1)
            ins.set_ylabel(rf"$\phi_\mathrm{{{inset[0].definition}}}$", fontsize=6, labelpad=1)
            ins.tick_params(labelsize=5.5)
            ins.minorticks_off()
        return save(fig, stem)


# ---- Fig. 4: MSD at a fixed lag and the exponent against phi ---------------------------------------
def figure_parameter(points, stem: str, lag: float, window_label: str, lindemann: float | None,
                     phi_definition: str = "centers") -> list:
    """(a) MSD at ``lag`` against phi(t_w), (b) the power-law exponent against phi(t_w), phi in
    ``phi_definition`` (:mod:`taichigran.analysis.packing`).

    points: list of :class:`ParameterPoint`. Circles frictionless, diamonds frictional; colour by Gamma; thin grey
    lines join an ensemble's points in t_w order; the Lindemann line in (a)."""
    import matplotlib

    with style():
        fig = new_figure(SINGLE + 0.5, 4.6)
        ax_a, ax_b = fig.subplots(2, 1, sharex=True)
        gammas = np.array([p.gamma for p in points if p.gamma is not None and np.isfinite(p.gamma)])
        norm = matplotlib.colors.Normalize(vmin=min(0.4, gammas.min()) if len(gammas) else 0.4,
                                           vmax=max(1.4, gammas.max()) if len(gammas) else 1.4)
        cmap = matplotlib.colormaps["viridis"]
        for fr, marker, name in ((False, "o", "frictionless"), (True, "D", "frictional")):
            sel = [p for p in points if bool(p.frictional) == fr]
            if not sel:
                continue
            phi = np.array([p.phi for p in sel], float)
            col = [cmap(norm(p.gamma)) if p.gamma is not None else "0.3" for p in sel]
            for ax, key in ((ax_a, "msd"), (ax_b, "alpha")):
                y = np.array([getattr(p, key) for p in sel], float)
                err = np.array([getattr(p, key + "_error") if getattr(p, key + "_error") is not None else np.nan for p in sel], float)
                ok = np.isfinite(phi) & np.isfinite(y)
                if not ok.any():
                    continue
                ax.errorbar(phi[ok], y[ok], yerr=np.where(np.isfinite(err[ok]), err[ok], 0.0), fmt="none",
                            ecolor="0.5", elinewidth=0.6, capsize=1.5, zorder=1)
                ax.scatter(phi[ok], y[ok], c=[col[i] for i in np.nonzero(ok)[0]], marker=marker, s=22,
                           edgecolors="k", linewidths=0.4, zorder=2)
        if lindemann is not None:
            ax_a.axhline(lindemann, color="k", ls="--", lw=0.9)
        ax_a.set_yscale("log")
        ax_a.set_ylabel(rf"MSD($\Delta t$ = {lag:.3g} s) [m$^2$]")
        ax_b.set_ylabel(r"exponent $\alpha$")
        ax_b.axhline(1.0, color="0.6", lw=0.6)
        ax_b.set_xlabel(rf"packing fraction $\phi_\mathrm{{{phi_definition}}}(t_w)$")
        ax_a.set_title("(a)", loc="left")
        ax_b.set_title("(b)", loc="left")
        ax_b.text(0.02, 0.96, window_label, transform=ax_b.transAxes, va="top", ha="left", fontsize=6.5,
                  bbox=dict(facecolor="white", edgecolor="none", alpha=0.8, pad=1.0))
        # each ensemble's points in the order of its waiting times
        for ens in sorted({p.ensemble for p in points if p.ensemble is not None}):
            sel = sorted((p for p in points if p.ensemble == ens), key=lambda p: p.waiting_time)
            if len(sel) < 2:
                continue
            phi = np.array([p.phi for p in sel], float)
            for ax, key in ((ax_a, "msd"), (ax_b, "alpha")):
                y = np.array([getattr(p, key) for p in sel], float)
                ok = np.isfinite(phi) & np.isfinite(y)
                ax.plot(phi[ok], y[ok], color="0.75", lw=0.7, zorder=0)
        from matplotlib.lines import Line2D

        handles = [Line2D([], [], ls="", marker=m, mfc="0.85", mec="k", mew=0.5, ms=5, label=n)
                   for fr, m, n in ((False, "o", "frictionless"), (True, "D", "frictional"))
                   if any(bool(p.frictional) == fr for p in points)]
        if lindemann is not None:
            handles.append(Line2D([], [], color="k", ls="--", lw=0.9, label=r"Lindemann $(0.1d)^2$"))
        ax_a.legend(handles=handles, loc="best")
        sm = matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap)
        fig.colorbar(sm, ax=[ax_a, ax_b], label=r"$\Gamma = A(2\pi f)^2/g$", shrink=0.6, pad=0.02)
        return save(fig, stem)


# ---- Fig. 5: velocity fields --------------------------------------------------------------------
def figure_fields(field, stem: str, title: str = "") -> list:
    """(a) translational velocity (container motion subtracted), (b) (omega_x, omega_z),
    (c) omega_y, each averaged over y and the frame window; (b) and (c) only when the field
    has angular velocities."""
    kinds = [k for k, ok in (("velocity", field.velocity_xz is not None),
                              ("angular", field.angular_velocity_xz is not None),
                              ("omega_y", field.angular_velocity_y is not None)) if ok]
    with style():
        fig = new_figure(2.55 * len(kinds) + 0.3, 2.7)
        axes = fig.subplots(1, len(kinds))
        axes = np.atleast_1d(axes)
        names = {"velocity": "translational", "angular": r"angular $(\omega_x, \omega_z)$", "omega_y": r"$\omega_y$"}
        for i, (ax, k) in enumerate(zip(axes, kinds)):
            draw_field_panel(ax, field, k)
            ax.set_title(f"({'abc'[i]}) {names[k]}", loc="left")
        if title:
            fig.suptitle(title, fontsize=8)
        return save(fig, stem)


# ---- Fig. 6: predicted DWS g1 -----------------------------------------------------------------
def figure_dws(entries, stem: str, description: str) -> list:
    """Predicted g1(t) from the translational MSD (container frame) and from rotation, at every
    waiting time (light to dark).

    entries: list of :class:`G1Entry`. ``description`` (the geometry and its inputs) is printed under the axes."""
    from matplotlib.lines import Line2D

    styles = {"translational": ("-", "translation, container frame"),
              "rotational": ("--", r"rotation, $R^2\langle\Delta\theta^2\rangle$ ($R = d/2$)"),
              "body_point": (":", "body-fixed point (orientations)")}
    with style():
        fig = new_figure(SINGLE + 0.6, 3.0)
        ax = fig.add_subplot()
        used = set()
        groups = []
        for e in entries:
            fam, _ = family(e.index)
            for src, (ls, _) in styles.items():
                g = e.g1.get(src)
                if g is None:
                    continue
                used.add(src)
                rows = np.atleast_2d(g)
                colors = waiting_time_colors(len(rows), fam)
                for c, row in zip(colors, rows):
                    ok = np.isfinite(row) & (np.asarray(e.lags) > 0)
                    ax.semilogx(np.asarray(e.lags)[ok], row[ok], color=c, ls=ls)
            groups.append(Line2D([], [], color=waiting_time_colors(3, fam)[-1], label=e.label))
        kinds = [Line2D([], [], color="0.3", ls=styles[s][0], label=styles[s][1]) for s in styles if s in used]
        tws = entries[0].waiting_times
        title = (r"light $\to$ dark: $t_w$ = " + ", ".join(f"{t:.3g}" for t in tws) + " s") if tws is not None else None
        leg = ax.legend(handles=kinds, loc="lower left", fontsize=6, title=title, title_fontsize=6, alignment="left")
        if len(entries) > 1:
            ax.add_artist(leg)
            ax.legend(handles=groups, loc="upper right", fontsize=5.5)
        ax.set_xlabel(r"lag $t$ [s]")
        ax.set_ylabel(r"predicted $g_1(t)$")
        ax.set_ylim(-0.02, 1.05)
        fig.text(0.01, 0.0, description, fontsize=5.5, color="0.3", ha="left", va="bottom")
        fig.get_layout_engine().set(rect=(0, 0.05, 1, 0.95))
        return save(fig, stem)
