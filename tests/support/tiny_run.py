"""The tests' tiny system, written once: 60 of the paper's spheres in a 0.8 mm box, dt 1e-6 s,
one thread, settled within 0.2 s, no checkpoints on the wall clock, no analysis at the end (its
compiled engine is in Taichi's offline cache after the first test that builds it). Each test
adds the keys it is about (shaking.duration, the output intervals, ...) or leaves out one of the
base keys (``without``); :func:`tiny_toml` writes only the keys asked for, so that a test may
append tables of its own ([shaking] when it names no shaking key, [hooks.NAME])."""

from taichigran.config import Config
from taichigran.config.writer import toml_value

#: the dotted keys every tiny run shares
TINY_KEYS = {
    "particles.count": 60, "box.size": [0.0008, 0.0008, 0.0008], "run.dt": 1e-6, "run.threads": 1,
    "settle.max_time": 0.2, "output.checkpoint_every": 0.0, "output.analyze": False,
}


def tiny_keys(overrides: dict | None = None, without=()) -> dict:
    keys = {k: v for k, v in TINY_KEYS.items() if k not in without}
    keys.update(overrides or {})
    return keys


def tiny_config(overrides: dict | None = None, without=()) -> Config:
    """The tiny system's Config with ``overrides`` (dotted keys), less the base keys ``without``."""
    return Config().replace(tiny_keys(overrides, without))


def tiny_toml(overrides: dict | None = None, without=()) -> str:
    """The TOML text of the same keys (and only those), one table per section."""
    tables: dict = {}
    for dotted, value in tiny_keys(overrides, without).items():
        section, key = dotted.split(".", 1)
        tables.setdefault(section, {})[key] = value
    lines = []
    for section, table in tables.items():
        lines.append(f"[{section}]")
        lines += [f"{key} = {toml_value(value)}" for key, value in table.items()]
    return "\n".join(lines) + "\n"


#: the keys of the CLI tests' run: a few ms of shaking, frames and observables every 0.5 ms
CLI_RUN = {"output.frame_interval": 0.0005, "output.observable_interval": 0.0005, "output.msd_waiting_times": [0.0],
           "output.msd_per_particle_lags": [0.0005]}


def write_tiny(folder, duration=2e-3, checkpoint_every=0.0, name="tiny.toml"):
    path = folder / name
    path.write_text(tiny_toml({**CLI_RUN, "shaking.duration": duration, "output.checkpoint_every": checkpoint_every}))
    return path
