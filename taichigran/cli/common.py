"""Helpers shared by the command modules: ``--set``, the comma-separated numbers and the frame
selection of an option's value, and the preset a command line names."""

from __future__ import annotations

import os
import sys

from ..errors import InputError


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


def numbers(text: str, option: str, cast=float, count: int | None = None) -> list:
    """The comma-separated numbers of an option's value (``"0,0.1"``; empty items skipped), each
    ``cast`` (float or int); InputError naming the option when one is not a number, or when
    there are not ``count`` of them."""
    try:
        values = [cast(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise InputError(f"{option} expects comma-separated numbers, got {text!r}") from None
    if count is not None and len(values) != count:
        raise InputError(f"{option} expects {count} numbers, got {len(values)}")
    return values


def frame_indices(text: str, n: int, option: str) -> list[int]:
    """The frames of a trajectory of ``n`` frames that an option's value selects: an index K
    (negative counts from the end), ``first``, ``last``, ``all`` (or empty), or a slice
    START:STOP[:STEP] of the indices (Python's, any part may be left out; STEP not 0).
    InputError naming the option for another text or an index out of range."""
    text = str(text).strip()
    if text in ("", "all"):
        return list(range(n))
    if text == "first":
        text = "0"
    elif text == "last":
        text = "-1"
    try:
        if ":" in text:
            parts = [int(p) if p.strip() else None for p in text.split(":")]
            if len(parts) > 3 or parts[2:] == [0]:
                raise ValueError
            return list(range(n))[slice(*parts)]
        k = int(text)
    except ValueError:
        raise InputError(f"{option} expects an index K (negative counts from the end), first, last, all or "
                         f"START:STOP[:STEP], got {text!r}") from None
    if not -n <= k < n:
        raise InputError(f"{option} {k} is out of range: the trajectory has {n} frames (0..{n - 1})")
    return [k % n]
