"""taichigran.config.writer: TOML values, the tables a config writes (each shaking kind and
gravity schedule its own keys), and text that loads back to an equal config."""

import math

import pytest

from taichigran.config import Config, bundled_presets, config_from_toml, load_preset
from taichigran.config.writer import toml_value


@pytest.mark.parametrize("value, text", [
    (True, "true"), (3, "3"), (0.1, "0.1"), (math.inf, "inf"), (-math.inf, "-inf"), (math.nan, "nan"),
    ('say "hi" \\ there', '"say \\"hi\\" \\\\ there"'), ((1, 2.5), "[1, 2.5]"), ({"a": 1, "b": [True]}, "{a = 1, b = [true]}"),
])
def test_toml_values(value, text):
    assert toml_value(value) == text


def test_an_object_toml_cannot_hold_is_refused():
    with pytest.raises(TypeError, match="cannot write"):
        toml_value(object())


def test_each_kind_and_schedule_writes_its_own_keys_only():
    tables = Config().replace({"shaking.kind": "taps", "shaking.tap_duration": 1e-3, "shaking.tap_period": 1e-2}).to_dict()
    assert set(tables["shaking"]) == {"kind", "amplitude", "tap_duration", "tap_period", "duration"}
    assert set(Config().to_dict()["shaking"]) == {"amplitude", "frequency", "phase", "duration"}  # sine: no kind
    assert set(Config().to_dict()["gravity"]) == {"g"}
    assert "hooks" not in Config().to_dict()
    assert Config().to_dict()["initial"]["from"] == ""  # the TOML name of initial.source


@pytest.mark.parametrize("name", sorted(bundled_presets()))
def test_every_bundled_preset_loads_back_from_its_own_text(name):
    cfg = load_preset(name)
    assert config_from_toml(cfg.to_toml(), name) == cfg


def test_hooks_a_user_motion_and_a_gravity_table_load_back():
    text = """
[shaking]
kind = "mine.py:Wobble"
amplitude = 1e-5
wobble = 3.0
[gravity]
schedule = "piecewise"
times = [0.0, 0.5]
values = [[0.0, 0.0, -9.81], [0.0, 0.0, -4.0]]
interpolation = "linear"
[hooks.drag]
force = "d.py:d"
params = {gamma = 2.0, v = [1.0, 2.0]}
[hooks.top]
observable = "o.py:o"
at = [0.1, 0.2]
unit = "m"
"""
    cfg = config_from_toml(text, "test")
    again = config_from_toml(cfg.to_toml(), "again")
    assert again == cfg and again.shaking.parameters == {"wobble": 3.0}
    assert cfg.to_dict()["hooks"]["top"] == {"observable": "o.py:o", "at": [0.1, 0.2], "unit": "m"}
