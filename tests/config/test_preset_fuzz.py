"""Bad input, fuzzed: no value in a preset reaches Taichi unchecked (issue 36).

Random values of every type (numbers of every size and sign, NaN and infinities, strings, lists,
booleans, inline tables, dates; :mod:`support.fuzz`) for every key of every section, alone and in
pairs, through ``--set`` and in a TOML file, on presets/quick.toml with N = 200 and 2 ms of
shaking: ``taichigran info`` (the whole config checked, the plan, sizes and memory computed,
without Taichi) exits 0 or 2, never with a traceback, and a failure is one line. The issue's two
failures are fixed examples (their ``taichigran run`` is below: refused before any field is
made). Full runs of drawn presets are in tests/cli/test_run_fuzz.py.

In the suite each property runs a fixed, derandomized set of examples; the longer fuzz:
``TAICHIGRAN_FUZZ_EXAMPLES=2000 python3 -m pytest -q -n 0 -p no:randomly tests/config/test_preset_fuzz.py``
(docs/testing.md).
"""

import contextlib
import dataclasses
import io
import os
import tempfile

import pytest
from hypothesis import event, example, given
from hypothesis import strategies as st

from taichigran.cli import main
from taichigran.config import SECTIONS, load_preset
from taichigran.config.sections import TOML_NAMES

from support.fuzz import check_outcome, fuzz_settings, near, values

#: every key of every section (TOML names), and the hook keys a --set may name
KEYS = [f"{s}.{TOML_NAMES.get((s, f.name), f.name)}" for s, cls in SECTIONS.items() for f in dataclasses.fields(cls)
        if f.name != "parameters"] + ["hooks.a.every", "hooks.a.params.p", "particles", "nosuch.key"]
#: key -> the default of its dataclass (None for the hook and unknown keys)
DEFAULTS = {f"{s}.{TOML_NAMES.get((s, f.name), f.name)}": getattr(cls(), f.name) for s, cls in SECTIONS.items()
            for f in dataclasses.fields(cls) if f.name != "parameters"}
BASE = ["--set", "particles.count=200", "--set", "shaking.duration=0.002"]
#: the issue's two failures, as --set pairs
ISSUE_CASES = [[("run.dt", "1e-30")], [("shaking.amplitude", "99999999999"), ("output.msd_waiting_times", "[1e308]")]]


def command(*argv) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in argv])
    return code, out.getvalue(), err.getvalue()


def sets(pairs) -> list:
    return [a for key, value in pairs for a in ("--set", f"{key}={value}")]


def key_and_value(key):
    """(key, a TOML value for it): any value, or (twice as often) one near the key's default."""
    plausible = near(DEFAULTS.get(key))
    return st.tuples(st.just(key), st.one_of(values, plausible, plausible))


@fuzz_settings(suite=250)
@given(st.lists(st.sampled_from(KEYS).flatmap(key_and_value), min_size=1, max_size=2))
@example(ISSUE_CASES[0])
@example(ISSUE_CASES[1])
@example([("shaking.amplitude", "99999999999")])
@example([("run.dt", "1e-30"), ("settle.check_interval", "1e308")])
@example([("shaking.duration", "1e308")])
@example([("output.msd_lags_per_decade", "99999999999")])
@example([("neighbor.skin", "1e308")])
@example([("particles.count", "1e308")])
@example([("contact.kn", "1e-300")])
def test_any_set_value_is_checked_in_one_line(pairs):
    code, _, err = command("info", "quick", *BASE, *sets(pairs))
    event(f"exit {code}")
    check_outcome(code, err)


#: the file preset: quick.toml's tables with N = 200, 2 ms of shaking and times within them
FILE_TABLES = {
    "particles": {"count": "200"}, "box": {"size": "[0.00169, 0.00169, 0.00169]"},
    "contact": {"xmu": "0.0"}, "wall": {"xmu": "0.0"},
    "shaking": {"amplitude": "3e-5", "frequency": "100.0", "duration": "0.002"},
    "run": {"dt": "1e-6", "seed": "1"},
    "output": {"frame_interval": "0.001", "observable_interval": "0.0005", "msd_waiting_times": "[0.0, 0.001]",
               "msd_lags_per_decade": "10", "msd_per_particle_lags": "[0.0005]", "checkpoint_every": "60.0"},
}
SECTION_NAMES = list(SECTIONS) + ["hooks", "nosuch"]


def preset_text(changes: dict, tables: dict) -> str:
    """FILE_TABLES with ``changes`` {(section, key): TOML value text} and ``tables`` {section:
    TOML value text}, a section replaced by a value (a table, a number, a list...)."""
    doc = {s: dict(t) for s, t in FILE_TABLES.items()}
    for (section, key), value in changes.items():
        doc.setdefault(section, {})[key] = value
    lines = [f"{section} = {value}" for section, value in tables.items()]
    for section, table in doc.items():
        if section in tables:
            continue
        lines.append(f"[{section}]")
        lines += [f"{key} = {value}" for key, value in table.items()]
    return "\n".join(lines) + "\n"


def _key(dotted):
    section, _, key = dotted.partition(".")
    return section, key or "x"


@fuzz_settings(suite=120)
@given(st.lists(st.sampled_from(KEYS).flatmap(key_and_value), min_size=1, max_size=2).map(
           lambda pairs: {_key(k): v for k, v in pairs}),
       st.dictionaries(st.sampled_from(SECTION_NAMES), values, max_size=1))
@example({("run", "dt"): "1e-30"}, {})
@example({("shaking", "amplitude"): "99999999999", ("output", "msd_waiting_times"): "1e308"}, {})
@example({("shaking", "amplitude"): "99999999999", ("output", "msd_waiting_times"): "[1e308]"}, {})
@example({("particles", "count"): "200"}, {"shaking": "5"})
def test_any_value_in_a_toml_file_is_checked_in_one_line(changes, tables):
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "fuzz.toml")
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(preset_text(changes, tables))
        code, _, err = command("info", path)
    event(f"exit {code}")
    check_outcome(code, err)


@pytest.mark.parametrize("pairs, message", [
    (ISSUE_CASES[0], "run.dt = 1e-30 s is below any useful time step"),
    (ISSUE_CASES[1], "shaking.amplitude = 1e+11 m"),
])
def test_the_issues_two_runs_are_refused_before_any_field_is_made(tmp_path, pairs, message, monkeypatch):
    """``taichigran run`` of the issue's two presets: exit 2, one line naming the key, its value and
    the limit, no run directory, and no Taichi field made (the engine is never asked for one)."""
    import taichigran.engine.pool as pool

    def no_fields(*args, **kwargs):
        raise AssertionError("an engine was built")

    monkeypatch.setattr(pool, "acquire", no_fields)
    out = tmp_path / "run"
    code, _, err = command("run", "quick", *BASE, *sets(pairs), "--out", out, "--quiet")
    check_outcome(code, err)
    assert code == 2 and message in err and ("limit" in err or "beyond" in err), err
    assert not out.exists()


def test_the_bundled_presets_pass_every_limit():
    """The checks refuse nothing the project ships (their margins: tests/config/test_limits.py)."""
    from taichigran.config import bundled_presets

    for name, path in bundled_presets().items():
        load_preset(path)
