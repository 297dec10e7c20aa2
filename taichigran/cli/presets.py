"""``taichigran presets``: the bundled presets with N, simulated time and estimated wall time."""

from __future__ import annotations

from ..errors import ExitCode, InputError
from ..ui import format_seconds

NAME = "presets"
HELP = "list the bundled presets with N, simulated and estimated wall time"


def add_arguments(p) -> None:
    pass


def run(args) -> int:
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
    return ExitCode.OK
