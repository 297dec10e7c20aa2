"""taichigran.config.document: the Config's derived quantities, dotted access, overrides that
change a kind, and the one TOML parser's error."""

import math

import pytest

from taichigran.config import DEFAULT_SKIN, Config, config_from_toml, from_dict
from taichigran.errors import InputError


def test_derived_quantities():
    cfg = Config()
    assert cfg.particle_mass == pytest.approx(1600.0 * math.pi * (140e-6) ** 3 / 6, rel=1e-15)
    assert cfg.skin == DEFAULT_SKIN * 140e-6 and cfg.replace({"neighbor.skin": 1e-5}).skin == 1e-5
    assert cfg.gamma == pytest.approx(3e-5 * (2 * math.pi * 100) ** 2 / 9.81)
    assert cfg.replace({"shaking.kind": "taps", "shaking.tap_duration": 1e-3, "shaking.tap_period": 1e-2}).gamma is None


def test_get_reads_dotted_keys_toml_names_included():
    cfg = Config().replace({"initial.from": "runs/a", "shaking.amplitude": 2e-5})
    assert cfg.get("initial.from") == "runs/a" and cfg.initial.source == "runs/a"
    assert cfg.get("shaking.amplitude") == 2e-5


def test_replace_validates_keeps_base_dir_and_leaves_the_original_alone():
    cfg = Config(base_dir="/presets")
    new = cfg.replace({"particles.count": 10})
    assert new.particles.count == 10 and cfg.particles.count == 20000 and new.base_dir == "/presets"
    with pytest.raises(InputError, match="particles.count must be >= 1"):
        cfg.replace({"particles.count": 0})


def test_a_new_shaking_kind_keeps_only_the_keys_both_kinds_read():
    cfg = Config().replace({"shaking.kind": "ramp", "shaking.amplitude_end": 1e-5, "shaking.ramp_time": 0.1,
                            "shaking.amplitude": 2e-5, "shaking.duration": 0.5})
    back = cfg.replace({"shaking.kind": "sine"})
    assert back.shaking.amplitude == 2e-5 and back.shaking.duration == 0.5 and back.shaking.amplitude_end is None
    user = cfg.replace({"shaking.kind": "mine.py:Wobble"})
    assert user.shaking.amplitude == 2e-5 and user.shaking.parameters == {}
    gravity = Config().replace({"gravity.g": 5.0}).replace({"gravity.schedule": "function", "gravity.function": "g.py:g"})
    assert gravity.gravity.g == 9.81  # not carried over to another schedule


def test_from_dict_needs_a_document_of_tables_and_the_parser_names_the_source():
    with pytest.raises(InputError, match="a preset must be a TOML document of tables"):
        from_dict([1])
    with pytest.raises(InputError, match="malformed TOML in my.toml: "):
        config_from_toml("[particles\n", "my.toml")
    assert config_from_toml("", "empty") == Config()
