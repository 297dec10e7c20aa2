"""``taichigran presets``: the bundled presets with N, simulated time and estimated wall time;
``--copy DIR``: a copy of every bundled preset and sweep file, to edit."""

from __future__ import annotations

import os

from ..errors import ExitCode, InputError
from ..ui import format_seconds

NAME = "presets"
HELP = "list the bundled presets with N, simulated and estimated wall time; --copy DIR copies them to edit"


def add_arguments(p) -> None:
    p.add_argument("--copy", metavar="DIR", default=None,
                   help="copy every bundled preset and sweep file into DIR (created; nothing is overwritten), to edit")


def copy(folder) -> int:
    """``--copy DIR``: the bundled presets and sweep files copied into DIR, one line saying so."""
    from ..config import copy_presets, is_sweep_file

    written = copy_presets(folder)
    sweeps = sum(is_sweep_file(p) for p in written)
    folder = os.path.dirname(written[0])
    print(f"copied {len(written) - sweeps} presets and {sweeps} sweep files to {folder}; edit them there and run "
          f"one by its path, e.g. taichigran run {os.path.join(folder, 'quick.toml')}")
    return ExitCode.OK


def run(args) -> int:
    if args.copy is not None:
        return copy(args.copy)
    from ..config import bundled_presets, load_preset, presets_dir
    from ..run.plan import Plan, seconds_per_step

    rows, last_valid = [], None  # the footer names the estimate's source for the last valid preset
    for name, path in bundled_presets().items():
        try:
            cfg = load_preset(path)
            plan = Plan.from_config(cfg)
        except InputError as exc:
            rows.append((name, "-", "-", "-", f"(invalid: {exc})"))
            continue
        wall = plan.wall_time_estimate()
        last_valid = cfg
        rows.append((name, f"{cfg.particles.count:,}", f"{plan.settle_estimate + cfg.shaking.duration:.3g} s",
                     "~" + format_seconds(wall["total"]), cfg.output.description))
    if not rows:
        print(f"no presets in {presets_dir()}")
        return ExitCode.OK
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"presets in {presets_dir()}", title_justify="left", show_edge=False)
    for col, kw in (("name", {"style": "bold"}), ("N", {"justify": "right"}), ("simulated", {"justify": "right"}),
                    ("est. wall", {"justify": "right"}), ("description", {})):
        table.add_column(col, **kw)
    for row in rows:
        table.add_row(*row)
    Console(width=max(110, Console().width)).print(table)
    if last_valid is not None:
        print(f"simulated = settling (estimated) + shaking; wall-time estimates: {seconds_per_step(last_valid)[1]}")
    print("run one by its name (taichigran run quick); to edit them: taichigran presets --copy DIR")
    return ExitCode.OK
