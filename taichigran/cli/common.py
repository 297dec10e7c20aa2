"""Helpers shared by the command modules."""

from __future__ import annotations

import os
import sys


def one_line(exc) -> str:
    """An exception's message on one line."""
    return " ".join(str(exc).split())


def add_set_option(parser, **kw) -> None:
    parser.add_argument("--set", action="append", metavar="KEY=VALUE", **kw)


def load_preset_with_overrides(preset: str, sets):
    """The Config of ``preset`` (a file or a bundled name) with the ``--set KEY=VALUE`` overrides.
    A preset that is the ``config.toml`` of a run directory is first checked against the copy in
    the run's ``trajectory.h5`` (a damaged file: InputError naming it). The preset's MSD waiting
    times and per-particle lags beyond a ``shaking.duration`` shortened here are dropped, with
    one warning line on stderr naming them; those set here stay (and are errors of the plan)."""
    from ..config import drop_times_beyond_duration, load_preset, parse_override
    from ..io.run_files import check_config_file

    overrides = dict(parse_override(text) for text in sets or ())
    if os.path.isfile(preset):
        check_config_file(preset)
    cfg = load_preset(preset, overrides=overrides)
    if "shaking.duration" not in overrides:
        return cfg
    cfg, dropped = drop_times_beyond_duration(cfg, keep=overrides)
    if dropped:
        names = "; ".join(f"{key} {', '.join(f'{v:g}' for v in values)} s" for key, values in dropped.items())
        print(f"taichigran: warning: shaking.duration = {cfg.shaking.duration:g} s: dropped the preset's {names} "
              "(beyond the run)", file=sys.stderr)
    return cfg


def quiet_taichi(quiet: bool) -> None:
    """Taichi prints a version banner on import; --quiet turns it off (its one "Starting on arch"
    line at initialization cannot be switched off without hiding stdout from it)."""
    if quiet:
        os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "False")
