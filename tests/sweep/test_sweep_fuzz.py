"""Sweep files, fuzzed (issue 36): malformed families, unknown keys, bad ``from``, bad seeds, bad
ranges and overrides. Reading a drawn sweep file either refuses it with one InputError line
(``taichigran sweep`` exits 2 with that line, before any Dask cluster starts) or expands it into
members that each hold a validated config or a one-line reason; never a traceback, never more
members than :data:`~taichigran.spec.MAX_MEMBERS`.

In the suite a fixed, derandomized set of examples; the longer fuzz:
``TAICHIGRAN_FUZZ_EXAMPLES=2000 python3 -m pytest -q -n 0 -p no:randomly tests/sweep/test_sweep_fuzz.py``
(docs/testing.md).
"""

import contextlib
import io
import os
import tempfile

import pytest
from hypothesis import event, example, given
from hypothesis import strategies as st

from taichigran.cli import main
from taichigran.errors import InputError
from taichigran.sweep.spec import MAX_MEMBERS, load_sweep

from support.fuzz import check_outcome, fuzz_settings, values

BASE = """[particles]
count = 60
[box]
size = [0.0008, 0.0008, 0.0008]
[run]
dt = 1e-6
threads = 1
[shaking]
duration = 0.002
[output]
msd_waiting_times = [0.0]
msd_per_particle_lags = [0.0005]
analyze = false
"""
KEYS = ["shaking.amplitude", "shaking.frequency", "run.dt", "run.seed", "particles.count", "contact.xmu",
        "output.frame_interval", "initial.from", "nosuch.key", "shaking", "hooks.a.every", "run.nosuch"]
NAMES = ['"a"', '"b"', '"fam-1"', '""', '"bad name"', '"x/y"', "5", "[]", '"a"']
BASES = ['"base"', '"base.toml"', '"quick"', '"nosuch"', '""', '"."', "5", '"sweep.toml"']
SEEDS = ["3", "1", "0", "-1", "99999999999", f"{MAX_MEMBERS + 1}", "[1, 2]", "[1, 1]", "[]", "[-1]", '"a"', "2.5",
         "true", "[1.5]", "{a = 1}"]
NUMS = ["1", "2", "3", "0", "-1", "99999999999", "1e308", "2.5", '"a"', "nan", "inf"]


def inline(table: dict) -> str:
    return "{" + ", ".join(f"{k} = {v}" for k, v in table.items()) + "}"


PLAUSIBLE = ["3e-5", "2e-5", "1e-5", "1e-6", "100.0", "60.0", "2", "0.1", "0.0"]
number = st.one_of(st.sampled_from(PLAUSIBLE), st.sampled_from(PLAUSIBLE), values)
dotted = st.sampled_from(KEYS).map(lambda k: f'"{k}"')
assignments = st.dictionaries(dotted, number, max_size=2).map(inline)
ranges = st.fixed_dictionaries({"start": st.sampled_from(NUMS), "stop": st.sampled_from(NUMS)},
                               optional={"num": st.sampled_from(NUMS), "step": st.sampled_from(NUMS + ["1e-300"]),
                                         "other": st.sampled_from(NUMS)}).map(inline)
vary_values = st.one_of(st.lists(number, min_size=1, max_size=3).map(lambda v: f"[{', '.join(v)}]"), ranges, values)
#: a field of a [[family]] table -> its drawn values (right ones often, wrong ones of every kind)
FIELDS = {
    "name": st.sampled_from(NAMES),
    "base": st.sampled_from(BASES),
    "seeds": st.sampled_from(SEEDS),
    "set": st.one_of(assignments, values),
    "vary": st.one_of(st.dictionaries(dotted, vary_values, min_size=1, max_size=2).map(inline), values),
    "zip": st.one_of(st.dictionaries(dotted, vary_values, min_size=1, max_size=2).map(inline), values),
    "from": st.one_of(st.fixed_dictionaries({"family": st.sampled_from(['"a"', '"b"', '"c"'] + NAMES)},
                                            optional={"where": assignments}).map(inline), values),
    "override": st.one_of(st.fixed_dictionaries({}, optional={"where": assignments, "set": assignments,
                                                               "other": values}).map(inline), values),
    "nosuch": values,
}


@st.composite
def families(draw):
    """1-3 [[family]] tables: named a, b, c from base.toml, each with 0-3 fields drawn."""
    out = []
    for name in ("a", "b", "c")[:draw(st.integers(1, 3))]:
        fields = draw(st.lists(st.sampled_from(list(FIELDS)), max_size=3, unique=True))
        fam = {"name": f'"{name}"', "base": '"base"'}
        fam.update({f: draw(FIELDS[f]) for f in fields})
        out.append(fam)
    return out


head = st.one_of(st.just({}), st.just({"description": '"a study"'}),
                st.fixed_dictionaries({}, optional={"description": values, "out": st.one_of(st.just('"out"'), values),
                                                    "nosuch": values}))


def sweep_text(head_table: dict, families: list, extra: str) -> str:
    lines = ["[sweep]"] + [f"{k} = {v}" for k, v in head_table.items()]
    for fam in families:
        lines.append("[[family]]")
        lines += [f"{k} = {v}" for k, v in fam.items()]
    return "\n".join(lines) + "\n" + extra


#: a vary table of one range of amplitudes, its num or step to fill in
AMPLITUDES = '{{"shaking.amplitude" = {{start = 0, stop = 1, {}}}}}'


def command(*argv) -> tuple[int, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in argv])
    return code, err.getvalue()


@fuzz_settings(suite=150)
@given(head, families(), st.sampled_from(["", "", "", "[nosuch]\n", "family = 5\n", "[[family]]\n"]))
@example({}, [{"name": '"a"', "base": '"base"', "seeds": "99999999999"}], "")
@example({}, [{"name": '"a"', "base": '"base"', "vary": AMPLITUDES.format("num = 99999999999")}], "")
@example({}, [{"name": '"a"', "base": '"base"', "vary": AMPLITUDES.format("step = 1e-300")}], "")
@example({}, [{"name": '"a"', "base": '"base"', "vary": AMPLITUDES.format("step = 1").replace("stop = 1", "stop = inf")}], "")
@example({"out": "5"}, [{"name": '"a"', "base": '"base"'}], "")
@example({}, [{"name": '"a"', "base": '"base"', "from": '{family = "a"}'}], "")
def test_any_sweep_file_is_refused_in_one_line_or_expands_into_checked_members(head_table, families, extra):
    with tempfile.TemporaryDirectory() as folder:
        with open(os.path.join(folder, "base.toml"), "w") as fh:
            fh.write(BASE)
        path = os.path.join(folder, "sweep.toml")
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(sweep_text(head_table, families, extra))
        try:
            sweep = load_sweep(path, out_dir=os.path.join(folder, "out"))
        except InputError as exc:
            event("refused")
            assert "\n" not in str(exc)
            code, err = command("sweep", path, "--out", os.path.join(folder, "out"))  # before any cluster
            check_outcome(code, err, allowed=(2,))
            assert str(exc) in err
            return
    event(f"{sum(m.error is None for m in sweep.members)} valid of {len(sweep.members)} members")
    assert 0 < len(sweep.members) <= MAX_MEMBERS
    for m in sweep.members:
        assert (m.config is None) != (m.error is None), m
        assert m.error is None or "\n" not in m.error


@pytest.mark.parametrize("family, message", [
    ('seeds = 99999999999', "seeds must be a count from 1 to 10000, got 99999999999"),
    ('vary = { "shaking.amplitude" = { start = 0, stop = 1, num = 99999999999 } }',
     "the range has 99999999999 values, beyond the 10000 members a sweep may have"),
    ('vary = { "shaking.amplitude" = { start = 0, stop = 1, step = 1e-300 } }', "the range has 10001 values"),
    ('vary = { "shaking.amplitude" = { start = 0, stop = inf, step = 1 } }', "must be finite numbers"),
    ('seeds = 200\nvary = { "shaking.amplitude" = [1e-5, 2e-5, 3e-5], "shaking.frequency" = '
     '{ start = 50, stop = 100, num = 20 } }', "expands to 12000 members (3 x 20 x 200), beyond the 10000"),
])
def test_a_sweep_beyond_its_member_limit_is_refused_before_it_is_expanded(tmp_path, family, message):
    (tmp_path / "base.toml").write_text(BASE)
    path = tmp_path / "sweep.toml"
    path.write_text(f'[[family]]\nname = "a"\nbase = "base"\n{family}\n')
    with pytest.raises(InputError, match=message.replace("(", r"\(").replace(")", r"\)")):
        load_sweep(path, out_dir=tmp_path / "out")


def test_a_sweep_out_that_is_no_path_is_refused(tmp_path):
    (tmp_path / "base.toml").write_text(BASE)
    path = tmp_path / "sweep.toml"
    path.write_text('[sweep]\nout = 5\n[[family]]\nname = "a"\nbase = "base"\n')
    with pytest.raises(InputError, match=r"\[sweep\] out must be a path \(a string\), got 5"):
        load_sweep(path)
