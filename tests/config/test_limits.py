"""The limits of a preset (issue 36): each refusal is one InputError naming the key, its value and
the limit, at the limit itself (just beyond it refused, just within it accepted), and the
bundled presets and sweeps keep a wide margin to every one of them."""

import glob
import math

import pytest

from taichigran.config import Config, config_from_toml, is_sweep_file, load_preset
from taichigran.config.validation import MAX_STEPS_PER_CONTACT, _impact_speed
from taichigran.errors import InputError
from taichigran.model.sizing import MAX_FIELD_ENTRIES, config_capacity
from taichigran.model.stability import diameter_range, impact_overlap
from taichigran.run import plan as plan_module
from taichigran.run.plan import MAX_STEPS, Plan

QUICK = {"particles.count": 200, "shaking.duration": 0.002, "output.msd_waiting_times": [0.0],
         "output.msd_per_particle_lags": [0.001]}


def quick(**overrides) -> Config:
    return load_preset("quick", overrides={**QUICK, **overrides})


def refused(match: str, **overrides) -> str:
    with pytest.raises(InputError, match=match) as err:
        Plan.from_config(quick(**overrides))
    assert "\n" not in str(err.value)
    return str(err.value)


def sphere_mass(cfg) -> float:
    d = cfg.particles.diameter
    return cfg.particles.density * math.pi * d**3 / 6


def test_a_time_step_below_any_useful_value():
    cfg = quick()
    m = sphere_mass(cfg)
    t_contact = min(math.pi * math.sqrt(m / 2 / cfg.contact.kn), math.pi * math.sqrt(m / cfg.wall.kn))  # the wall's
    floor = t_contact / MAX_STEPS_PER_CONTACT
    message = refused(r"run.dt = .* s is below any useful time step", **{"run.dt": 0.99 * floor})
    assert f"dt >= {floor:.3g} s" in message
    quick(**{"run.dt": 1.01 * floor})
    refused(r"run.dt = 1e-30 s is below any useful time step", **{"run.dt": 1e-30})  # the issue's


@pytest.mark.parametrize("kind, key, extra", [
    ("sine", "frequency", {}),
    ("two-frequency", "frequency2", {"shaking.amplitude2": 1e-9}),
])
def test_a_shaking_period_must_last_more_than_two_steps(kind, key, extra):
    dt = 1e-6
    base = {"shaking.kind": kind, "shaking.amplitude": 1e-9, **extra}
    message = refused(rf"shaking.{key} = 500000 Hz: its period 2e-06 s is not longer than two time steps",
                      **base, **{f"shaking.{key}": 0.5 / dt})
    assert "run.dt = 1e-06 s" in message and "Nyquist" in message
    quick(**base, **{f"shaking.{key}": 0.49 / dt})


def test_a_tap_shorter_than_two_steps_is_refused():
    taps = {"shaking.kind": "taps", "shaking.amplitude": 1e-9, "shaking.tap_period": 1e-3}
    refused(r"shaking.tap_duration = 2e-06 s is not longer than two time steps", **taps,
            **{"shaking.tap_duration": 2e-6})
    quick(**taps, **{"shaking.tap_duration": 2.1e-6})


def amplitude_limit(cfg) -> float:
    """The sine amplitude at which the overlap at the container's peak speed reaches a radius."""
    m, r = sphere_mass(cfg), 0.5 * cfg.particles.diameter
    depth_per_speed = max(impact_overlap(cfg.contact.kn, cfg.contact.gamma_n, m / 2, 1.0),
                          impact_overlap(cfg.wall.kn, cfg.wall.gamma_n, m, 1.0))
    return r / depth_per_speed / (2 * math.pi * cfg.shaking.frequency)


def test_an_amplitude_whose_peak_speed_drives_a_sphere_beyond_its_radius():
    a = amplitude_limit(quick())
    assert 1e-2 < a < 3e-2  # 2 cm at 100 Hz: a peak speed of 12 m/s
    message = refused(r"the container's peak speed .* \(shaking.amplitude = .* m, shaking.frequency = 100 Hz\) "
                      r"drives a sphere of 0.00014 m .* m deep into another sphere", **{"shaking.amplitude": 1.01 * a})
    assert "beyond its radius 7e-05 m" in message
    quick(**{"shaking.amplitude": 0.99 * a})
    refused(r"shaking.amplitude = 1e\+11 m", **{"shaking.amplitude": 99999999999})  # the issue's


def test_gravity_whose_free_fall_drives_a_sphere_beyond_its_radius():
    cfg = quick()
    solid = cfg.particles.count * math.pi * cfg.particles.diameter**3 / 6
    speed, _ = _impact_speed(cfg, solid)
    v_limit = speed * 0.5 * cfg.particles.diameter / max(
        impact_overlap(cfg.contact.kn, cfg.contact.gamma_n, sphere_mass(cfg) / 2, speed),
        impact_overlap(cfg.wall.kn, cfg.wall.gamma_n, sphere_mass(cfg), speed))
    g_limit = 9.81 * (v_limit / speed) ** 2  # the fall speed grows as sqrt(g)
    refused(r"the free fall from the insertion height .* \(gravity.g = .* m/s\^2\) at .* m/s drives",
            **{"gravity.g": 1.01 * g_limit})
    quick(**{"gravity.g": 0.99 * g_limit})


def test_contacts_too_soft_to_carry_the_settled_bed():
    cfg = quick()
    lx, ly, _ = cfg.box.size
    d = cfg.particles.diameter
    layers = cfg.particles.count * math.pi * d**3 / 6 / (0.58 * lx * ly) / d
    kn_limit = layers * sphere_mass(cfg) * 9.81 / (0.5 * d)
    message = refused(r"the weight of the settled bed \(.* layers, gravity.g = 9.81 m/s\^2\) presses a sphere",
                      **{"contact.kn": 0.99 * kn_limit})
    assert "contact.kn = " in message and "beyond its radius 7e-05 m" in message
    quick(**{"contact.kn": 1.01 * kn_limit})


@pytest.mark.parametrize("overrides, match", [
    ({"particles.density": 5e-324}, r"particles.diameter = 0.00014 m with particles.density = .* kg/m\^3: "
                                    r"sphere masses 0 to 0 kg, outside the range of f64 numbers"),
    ({"contact.kn": 1e308}, r"contact.kn = 1e\+308 N/m on spheres of .* kg: the contact frequency sqrt\(k / m\) = inf"),
    ({"wall.xmu": 0.1, "wall.kt": 1e308}, r"wall.kt = 1e\+308 N/m"),
])
def test_scales_outside_f64(overrides, match):
    refused(match, **overrides)


def test_integers_are_int64_and_seeds_non_negative():
    refused(r"particles.count must be an integer \(int64\), got 1e\+19", **{"particles.count": 1e19})
    refused(r"particles.count must be an integer \(int64\)", **{"particles.count": 2**63})
    refused(r"run.seed must be >= 0, got -1", **{"run.seed": -1})


@pytest.mark.parametrize("key", ["shaking.duration", "settle.max_time", "settle.check_interval", "settle.time",
                                 "output.frame_interval", "output.observable_interval"])
def test_every_time_is_at_most_2_to_the_53_steps(key):
    dt = 1e-6
    message = refused(rf"{key} = 1e\+10 s is 1e\+16 steps of run.dt = 1e-06 s, beyond the 9.01e\+15 \(2\^53\) steps",
                      **{key: 1e10, "run.dt": dt})
    assert "\n" not in message
    Plan.from_config(quick(**{key: 0.99 * MAX_STEPS * dt, "run.dt": dt}))


def test_the_hooks_times_are_counted_too():
    text = load_preset("quick").to_toml() + '\n[hooks.a]\nobservable = "code.py:f"\nat = [1e308]\n'
    with pytest.raises(InputError, match=r"hooks.a.at = 1e\+308 s is .* steps"):
        Plan.from_config(config_from_toml(text, "test"))


def test_the_cell_grid_and_the_neighbour_list_fit_int32_indices():
    message = refused(r"box.size = \[1.0, 1.0, 1.0\] m needs a neighbour grid of 3.3.e\+11 cells of 0.000144 m",
                      **{"box.size": [1.0, 1.0, 1.0]})
    assert f"beyond the {MAX_FIELD_ENTRIES} entries of a Taichi field (int32 indices)" in message
    refused(r"shaking.amplitude: the container's reach 1e\+308 m needs a neighbour grid",
            **{"shaking.amplitude": 1e308, "shaking.frequency": 0.0})
    skin = {"neighbor.skin": 0.01}
    capacity = config_capacity(quick(**skin))
    n = MAX_FIELD_ENTRIES // capacity + 1
    refused(rf"particles.count = {n} with {capacity} partner slots per sphere", **skin, **{"particles.count": n})
    Plan.from_config(quick(**skin, **{"particles.count": n - 1}))


def test_a_run_beyond_the_machines_memory_is_refused_where_it_would_run(monkeypatch, capsys):
    from taichigran.cli import main

    plan = Plan.from_config(quick())
    total = plan.memory_bytes()["total"]
    monkeypatch.setattr(plan_module, "physical_memory", lambda: total - 1)
    with pytest.raises(InputError, match=r"the run would allocate ~.* GB, more than this machine's .* GB: "
                                         r"particles.count = 200"):
        plan.check_memory()
    monkeypatch.setattr(plan_module, "physical_memory", lambda: total)
    plan.check_memory()
    monkeypatch.setattr(plan_module, "physical_memory", lambda: 999)
    assert main(["info", "quick", "--set", "particles.count=200", "--set", "shaking.duration=0.002"]) == 2
    assert "MORE THAN THIS MACHINE'S 999 B" in capsys.readouterr().out


def test_a_lag_grid_finer_than_a_step_is_counted_without_being_built():
    """msd_lags_per_decade beyond the steps: the grid holds every step (no more), and the plan of a
    long run counts its bound instead of building 10^12 lags."""
    plan = Plan.from_config(quick(**{"output.msd_lags_per_decade": 10**12}))
    assert plan.n_lags == plan.shake_steps
    long = Plan.from_config(quick(**{"output.msd_lags_per_decade": 10**18, "shaking.duration": 1e6}))
    assert long.n_lags == long.shake_steps + 1  # the bound: every step, and the per-particle lag


def all_bundled_configs():
    from taichigran.sweep.spec import load_sweep

    for path in sorted(glob.glob("presets/*.toml")):
        if is_sweep_file(path):
            yield from ((m.name, m.config) for m in load_sweep(path, out_dir="/nonexistent").members)
        else:
            yield path, load_preset(path)


def test_the_bundled_presets_keep_a_wide_margin_to_the_limits():
    """Overlaps at most 1/20 of a radius, time steps at least 500 times the floor, fields well
    within int32: the limits refuse only what no study of this bed could mean."""
    for name, cfg in all_bundled_configs():
        p = cfg.particles
        d_min, d_max = diameter_range(cfg)
        m_min, m_max = (p.density * math.pi * d**3 / 6 for d in (d_min, d_max))
        solid = p.count * math.pi * p.diameter**3 / 6
        speed, _ = _impact_speed(cfg, solid)
        depth = max(impact_overlap(cfg.contact.kn, cfg.contact.gamma_n, m_max / 2, speed),
                    impact_overlap(cfg.wall.kn, cfg.wall.gamma_n, m_max, speed))
        assert depth < 0.05 * 0.5 * d_max, name
        t_contact = min(math.pi * math.sqrt(m_min / 2 / cfg.contact.kn), math.pi * math.sqrt(m_min / cfg.wall.kn))
        assert cfg.run.dt > 500 * t_contact / MAX_STEPS_PER_CONTACT, name
        assert p.count * config_capacity(cfg) < MAX_FIELD_ENTRIES / 100, name
