"""Bad [shaking] and [gravity] tables: exit 2 with one line naming the problem, before anything
runs (``taichigran info`` and ``taichigran run``)."""

import textwrap

import pytest

from taichigran.cli import main

BASE = """
[particles]
count = 20
[box]
size = [0.0008, 0.0008, 0.0008]
[run]
dt = 1e-6
[shaking]
duration = 1e-3
{shaking}
[gravity]
{gravity}
"""

MODULE = '''
class NotAMotion:
    """Has offset and velocity, but is no ContainerMotion."""

    def offset(self, t):
        return 0.0

    def velocity(self, t):
        return 0.0
'''

CASES = [
    ('kind = "wobble"', "", "shaking.kind must be one of"),
    ('kind = "taps"\ntap_duration = 1e-3', "", "needs shaking.tap_period"),
    ('kind = "two-frequency"\namplitude2 = 1e-5', "", "needs shaking.frequency2"),
    ('kind = "sine"\ntap_period = 1e-2', "", "shaking.tap_period is not a parameter of kind 'sine'"),
    ('kind = "taps"\ntap_duration = 2e-2\ntap_period = 1e-2', "", "must not exceed shaking.tap_period"),
    ('kind = "motions.py:NotAMotion"', "", "is not a ContainerMotion subclass"),
    ('kind = "nosuchfile.py:Motion"', "", "no such file"),
    ("", 'schedule = "piecewise"\ntimes = [0.0, 0.2, 0.1]\nvalues = [9.81, 0.0, 9.81]', "strictly increasing"),
    ("", 'schedule = "piecewise"\ntimes = [0.0, 0.1]\nvalues = [9.81]', "same length"),
    ("", 'schedule = "piecewise"\ntimes = [0.0]', "needs gravity.values"),
    ("", 'schedule = "piecewise"\ntimes = [0.0]\nvalues = [9.81]\ng = 9.81', "gravity.g is not a key"),
    ("", 'schedule = "function"\nfunction = "motions.py:NotAMotion"', "is not a @ti.func"),
    ("", 'schedule = "zero-g"', "gravity.schedule must be one of"),
]


@pytest.mark.parametrize("command", ["info", "run"])
@pytest.mark.parametrize("shaking,gravity,message", CASES, ids=[c[2] for c in CASES])
def test_bad_motion_and_gravity_exit_2_with_one_line(tmp_path, capsys, command, shaking, gravity, message):
    (tmp_path / "motions.py").write_text(textwrap.dedent(MODULE))
    preset = tmp_path / "bad.toml"
    preset.write_text(BASE.format(shaking=shaking, gravity=gravity))
    argv = [command, str(preset)] + (["--out", str(tmp_path / "out"), "--quiet"] if command == "run" else [])
    code = main(argv)
    out, err = capsys.readouterr()
    assert code == 2, (out, err)
    assert message in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_the_motion_and_gravity_keys_round_trip_and_the_default_config_reads_as_before():
    import os

    from taichigran.config import Config, config_from_toml, load_preset

    examples = os.path.join(os.path.dirname(__file__), "..", "..", "apps", "examples")
    for name in ("taps.toml", "two_frequency.toml", "microgravity.toml", "parabolic_flight.toml"):
        cfg = load_preset(os.path.join(examples, name))
        assert cfg.base_dir == os.path.dirname(os.path.abspath(os.path.join(examples, name)))
        again = config_from_toml(cfg.to_toml(), name)
        assert again == cfg and again.to_dict() == cfg.to_dict()
    taps = load_preset(os.path.join(examples, "taps.toml"))
    assert "frequency" not in taps.to_dict()["shaking"] and taps.gamma is None
    flight = load_preset(os.path.join(examples, "parabolic_flight.toml"))
    assert flight.gravity.reference == 9.81 and "g" not in flight.to_dict()["gravity"]
    text = Config().to_toml()  # the paper's sine and constant g write the keys they always wrote
    assert "kind" not in text and "schedule" not in text and "amplitude2" not in text
    assert Config().gamma == pytest.approx(1.2072, abs=1e-4)
