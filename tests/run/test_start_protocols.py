"""The preparation variants of [settle] (docs/model.md, "Protocol"): shaking before the bed is at
rest, an overlapping placement relaxed before gravity, settling with other friction."""

import numpy as np
import pytest

from taichigran.config import Config
from taichigran.errors import InputError
from taichigran.io.h5md import TrajectoryReader
from taichigran.run.runner import Run


def tiny(**over) -> Config:
    """60 spheres in a 0.8 mm box, dt 1e-6 s, 500 shaking steps."""
    base = {
        "particles.count": 60, "box.size": [8e-4, 8e-4, 8e-4], "run.dt": 1e-6, "run.threads": 1,
        "shaking.duration": 5e-4, "settle.max_time": 0.2, "output.frame_interval": 5e-4,
        "output.observable_interval": 5e-4, "output.msd_waiting_times": [0.0], "output.msd_per_particle_lags": [],
        "output.checkpoint_every": 0.0, "output.analyze": False,
    }
    base.update(over)
    return Config().replace(base)


def _start(directory):
    """(log text, the first frame's positions, the observables' first row)."""
    with open(directory / "log.txt") as fh:
        log = fh.read()
    with TrajectoryReader(directory) as tr:
        pos = tr.read("position", 0)
        ke = tr.observable("kinetic_energy_translational").value[0]
    return log, pos, ke


def test_shaking_at_a_stated_settling_time_starts_a_moving_bed(tmp_path):
    """settle.time = 0.02 s: the shaking starts with the bed still moving (kinetic energy far
    above the rest criterion's), where the default waits until it is at rest."""
    cfg = tiny(**{"settle.time": 0.02})
    run = Run.create(cfg, tmp_path / "early", quiet=True).execute()
    assert run.status == "done"
    log, _, ke = _start(tmp_path / "early")
    assert "shaking starts after settle.time = 0.02 s simulated" in log
    Run.create(tiny(), tmp_path / "rest", quiet=True).execute()
    _, _, ke_rest = _start(tmp_path / "rest")
    threshold = cfg.settle.ke_threshold * cfg.particle_mass * cfg.gravity.g * cfg.particles.diameter * cfg.particles.count
    assert ke > 100 * threshold and ke_rest < threshold


def test_an_overlapping_placement_is_relaxed_then_settles(tmp_path):
    cfg = tiny(**{"settle.placement": "overlapping"})
    run = Run.create(cfg, tmp_path / "ov", quiet=True).execute()
    assert run.status == "done"
    log, pos, _ = _start(tmp_path / "ov")
    assert "placed in the whole box, overlaps relaxed" in log and "at rest after" in log
    r = 0.5 * cfg.particles.diameter
    assert np.all(pos[:, 2] < cfg.box.size[2]) and np.all(pos[:, :2] > r * 0.99)
    # a different placement from the default insertion of the same seed
    Run.create(tiny(), tmp_path / "ins", quiet=True).execute()
    assert not np.allclose(_start(tmp_path / "ins")[1], pos)


def test_settling_with_friction_then_frictionless_shaking(tmp_path):
    """settle.xmu = 0.1: the bed settles with pair friction (its settled state differs from the
    frictionless settling of the same insertion), then shakes frictionless (the config's xmu)."""
    cfg = tiny(**{"settle.xmu": 0.1, "settle.wall_xmu": 0.0})
    assert cfg.settling_config().contact.xmu == 0.1 and cfg.contact.xmu == 0.0
    run = Run.create(cfg, tmp_path / "fr", quiet=True).execute()
    assert run.status == "done"
    log, pos, _ = _start(tmp_path / "fr")
    assert "settle: with xmu = 0.1 / wall 0" in log and "then shaking with xmu = 0 / wall 0" in log
    Run.create(tiny(), tmp_path / "fl", quiet=True).execute()
    assert not np.allclose(_start(tmp_path / "fl")[1], pos)
    assert tiny().settling_config() is not None and tiny().settling_config() == tiny()


@pytest.mark.parametrize("over, match", [
    ({"settle.placement": "poured"}, "settle.placement must be one of insertion, overlapping"),
    ({"settle.placement": "overlapping", "box.insertion_height": 2e-3}, "box.insertion_height is not used"),
    ({"settle.time": -1.0}, "settle.time"),
    ({"settle.xmu": -0.1}, "settle.xmu"),
    ({"settle.wall_xmu": 0.1, "wall.kt": 0.0}, "wall.kt must be positive when settle.wall_xmu > 0"),
])
def test_bad_settle_variants_are_one_line_errors(over, match):
    with pytest.raises(InputError, match=match):
        tiny(**over)


def test_an_unstable_settling_friction_is_refused_before_anything_is_written(tmp_path):
    """Wall friction during settling with the paper's wall kt (1.22e4 N/m) needs dt < 4.6e-7 s."""
    cfg = tiny(**{"settle.wall_xmu": 0.1, "run.dt": 2e-6})
    with pytest.raises(InputError, match="unstable"):
        Run.create(cfg, tmp_path / "x", quiet=True)
    assert not (tmp_path / "x").exists()


def test_the_settle_variants_round_trip_through_toml():
    from taichigran.config import config_from_toml

    cfg = tiny(**{"settle.xmu": 0.1, "settle.placement": "overlapping", "settle.time": 0.05})
    assert config_from_toml(cfg.to_toml(), "test") == cfg
    settle = cfg.to_dict()["settle"]
    assert settle["xmu"] == 0.1 and "wall_xmu" not in settle  # an unset optional key is left out
    assert "xmu" not in tiny().to_dict()["settle"]
