"""``taichigran info PRESET``: the resolved config, stability limit, steps, memory and cost."""

from __future__ import annotations

from ..errors import ExitCode
from ..ui import format_bytes, format_seconds
from .common import add_set_option, load_preset_with_overrides

NAME = "info"
HELP = "resolved config, stability limit, steps, memory and cost of a preset"


def add_arguments(p) -> None:
    p.add_argument("preset", metavar="PRESET")
    add_set_option(p)


def check_user_code(cfg) -> None:
    """Load the user code the preset names for the motion and gravity (InputError, exit 2, when
    it is missing or of the wrong kind), without starting Taichi (imported only for such code)."""
    if cfg.shaking.is_user_class:
        from ..engine.motions import motion_class

        motion_class(cfg.shaking.kind, cfg.base_dir)
    if cfg.gravity.schedule == "function":
        from ..engine.gravity import load_function

        load_function(cfg.gravity.function, cfg.base_dir)


def run(args) -> int:
    """Exit 2 (after printing everything) when the time step is unstable or the run needs more
    memory than this machine has."""
    from ..model import stability
    from ..model.shaking import describe as describe_motion
    from ..run.plan import Plan, physical_memory

    cfg = load_preset_with_overrides(args.preset, args.set)
    check_user_code(cfg)
    plan = Plan.from_config(cfg)
    limit, spring = stability.stability_limit(cfg)
    wall = plan.wall_time_estimate()
    mem = plan.memory_bytes()
    available = physical_memory()
    too_big = available is not None and mem["total"] > available
    print(cfg.to_toml())
    steps = (f"settle ~{plan.settle_steps_estimate:,} (~{plan.settle_estimate:.3g} s, at most "
             f"{cfg.settle.max_time:g} s) + shake {plan.shake_steps:,} ({cfg.shaking.duration:g} s)"
             if not cfg.initial.source else
             f"shake {plan.shake_steps:,} ({cfg.shaking.duration:g} s), starting from {cfg.initial.source}"
             + (f" at phi >= {cfg.initial.at_packing_fraction:g}" if cfg.initial.at_packing_fraction else ""))
    lines = [
        ("description", cfg.output.description or "-"),
        ("particles", f"{cfg.particles.count:,}, d = {cfg.particles.diameter:g} m, box {cfg.box.size} m"),
        ("time step", f"dt = {cfg.run.dt:g} s; stability limit {limit:.3g} s ({spring} spring); "
                      f"dt / limit = {cfg.run.dt / limit:.2f}" + ("  UNSTABLE" if cfg.run.dt >= limit else "")),
        ("contact time", f"pair {stability.contact_time(cfg):.3g} s = {stability.contact_time(cfg) / cfg.run.dt:.0f} steps"),
        ("shaking", f"{describe_motion(cfg.shaking, cfg.gamma)}, xmu = {cfg.contact.xmu:g} (wall {cfg.wall.xmu:g})"),
        ("gravity", cfg.gravity.describe()),
        ("steps", steps),
        ("output", f"{plan.n_frames} frames (every {plan.frame_every:,} steps), {plan.n_observables:,} observable rows, "
                   f"(r)MSD at {len(plan.waiting_steps)} waiting times x {plan.n_lags} lags"),
        ("memory", f"~{format_bytes(mem['total'])} (engine {format_bytes(mem['engine'])}, (r)MSD {format_bytes(mem['msd'])})"
                   + (f"  MORE THAN THIS MACHINE'S {format_bytes(available)}" if too_big else "")),
        ("disk", f"trajectory.h5 ~{format_bytes(plan.disk_bytes())} (before compression)"),
        ("cost", f"~{format_seconds(wall['total'])} wall ({wall['seconds_per_step'] * 1e3:.3g} ms per step, "
                 f"{wall['source']}; arch {cfg.run.arch}, threads {cfg.run.threads or 'all'})"),
    ]
    lines += [("note", note) for note in plan.notes]
    if cfg.hooks or any(":" in str(getattr(getattr(cfg, sec), key, "")) for sec, key in (("shaking", "kind"),
                                                                                         ("gravity", "function"))):
        from ..scripting.hooks import load_hooks

        for r in load_hooks(cfg).records:  # imports the modules: a bad hook exits 2 here
            lines.append(("hook", f"{r.name}: {r.kind} {r.spec} (file {r.file or '-'}, sha256 {r.sha256 or '-'})"))
    width = max(len(k) for k, _ in lines)
    for k, v in lines:
        print(f"# {k:<{width}}  {v}")
    return ExitCode.INPUT if cfg.run.dt >= limit or too_big else ExitCode.OK
