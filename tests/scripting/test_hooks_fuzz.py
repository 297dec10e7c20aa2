"""``[hooks]`` tables, fuzzed (issue 36): missing modules and names, modules that do not import,
objects of the wrong kind or signature, bad params, times and units. ``taichigran info`` (which
loads and checks every hook, as a run does before it starts) exits 0 or 2 with one line, never a
traceback. What user code does inside the step (raise, return a string, NaN, a changing shape)
is a simulation failure, exit 3 with one line: tests/cli/test_run_fuzz.py runs those.

In the suite a fixed, derandomized set of examples; the longer fuzz:
``TAICHIGRAN_FUZZ_EXAMPLES=2000 python3 -m pytest -q -n 0 -p no:randomly tests/scripting/test_hooks_fuzz.py``
(docs/testing.md).
"""

import contextlib
import io
import os
import tempfile
import textwrap

import pytest
from hypothesis import event, example, given
from hypothesis import strategies as st

from taichigran.cli import main

from support.fuzz import check_outcome, fuzz_settings, values

#: the user code the drawn hooks name: functions of every signature, objects of other kinds
CODE = textwrap.dedent('''
    import numpy as np
    import taichi as ti

    def top(ctx, fraction=0.5):
        return 1.0

    def takes_nothing():
        return 1.0

    def two_required(ctx, a, b):
        return a + b

    def keyword_only(ctx, *, must):
        return must

    def anything(*args, **kwargs):
        return 1.0

    def raises(ctx, **params):
        raise RuntimeError("the detector is saturated")

    def string(ctx, **params):
        return "abc"

    def ragged(ctx, **params):
        return [[1.0], [1.0, 2.0]]

    def growing(ctx, **params):
        return np.zeros(ctx.step % 3 + 1)

    def nan(ctx, **params):
        return float("nan")

    def nothing(ctx, **params):
        return None

    def stops(ctx, **params):
        ctx.stop()

    VALUE = 3

    class Thing:
        pass

    @ti.func
    def drag(i, x, v, omega, radius, mass, t, p):
        return -p.gamma * mass * v, ti.Vector([0.0, 0.0, 0.0])

    @ti.func
    def short(i, x, v):
        return v, v

    def not_a_func(i, x, v, omega, radius, mass, t, p):
        return 0
''')
MODULES = {"code.py": CODE, "broken.py": "def f(:\n", "raising.py": "raise RuntimeError('at import')\n",
           "exits.py": "import sys\nsys.exit(0)\n",
           "needs.py": "import nosuch_package_of_taichigran_tests\n"}
NAMES = ["top", "takes_nothing", "two_required", "keyword_only", "anything", "raises", "string", "ragged",
         "growing", "nan", "nothing", "stops", "VALUE", "Thing", "drag", "short", "not_a_func", "nosuch", "np.pi",
         "Thing.__init__"]
SPECS = ([f'"code.py:{n}"' for n in NAMES] + [f'"code:{n}"' for n in ("top", "drag")]
         + ['"broken.py:f"', '"raising.py:f"', '"exits.py:f"', '"needs.py:f"', '"missing.py:f"',
            '"nosuch_module_xyz:f"',
            '"os.path:join"', '"math:pi"', '"code"', '":"', '"code.py:"', '":top"', '"a:b:c"', '""', "5", "[]"])
PARAMS = ['{gamma = 1.0}', '{fraction = 0.3}', '{a = 1, b = 2}', '{must = 1}', '{a = "x"}', '{p = [1, 2]}',
          '{x = {y = 1}}', '{}', '{gamma = nan}', '{gamma = true}']
TIMES = ['1e-3', '0.0005', '0', '-1', '1e308', 'nan', '"a"']
AT = ['[1e-3]', '[0.0, 0.001]', '[]', '[-1]', '[1e308]', '["a"]', '1e-3']

GOOD = {"observable": ['"code.py:top"', '"code:top"', '"code.py:anything"'], "callback": ['"code.py:anything"'],
        "force": ['"code.py:drag"']}
FIELDS = {"force": st.sampled_from(SPECS), "observable": st.sampled_from(SPECS), "callback": st.sampled_from(SPECS),
          "params": st.one_of(st.sampled_from(PARAMS), values), "every": st.one_of(st.sampled_from(TIMES), values),
          "at": st.one_of(st.sampled_from(AT), values),
          "unit": st.sampled_from(['"m"', '"m s-1"', '""', "5", '"no such unit"']), "nosuch": values}


@st.composite
def hook_table(draw):
    """A [hooks.NAME] table: one kind of code (right or wrong), what that kind needs, then 0-2
    fields drawn (replacing or adding)."""
    kind = draw(st.sampled_from(["observable", "observable", "callback", "callback", "force"]))
    table = {kind: draw(st.one_of(st.sampled_from(GOOD[kind]), st.sampled_from(SPECS)))}
    if kind == "force":
        table["params"] = "{gamma = 1.0}"
    else:
        table["every"] = "1e-3"
    for field in draw(st.lists(st.sampled_from(list(FIELDS)), max_size=2, unique=True)):
        table[field] = draw(FIELDS[field])
    return table


hooks = st.dictionaries(st.sampled_from(["a", "a", "b", "time", "bad name"]), hook_table(), min_size=1, max_size=2)

PRESET = "[particles]\ncount = 60\n[box]\nsize = [0.0008, 0.0008, 0.0008]\n[shaking]\nduration = 0.002\n"


def preset_text(tables: dict) -> str:
    lines = [PRESET]
    for name, table in tables.items():
        lines.append(f'[hooks."{name}"]')
        lines += [f"{k} = {v}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="module")
def folder():
    with tempfile.TemporaryDirectory() as path:
        for name, text in MODULES.items():
            with open(os.path.join(path, name), "w") as fh:
                fh.write(text)
        yield path


@fuzz_settings(suite=80)
@given(hooks)
@example({"a": {"observable": '"missing.py:f"', "every": "1e-3"}})
@example({"a": {"callback": '"code.py:takes_nothing"', "every": "1e-3"}})
@example({"a": {"observable": '"code.py:two_required"'}})
@example({"a": {"force": '"code.py:short"'}})
@example({"a": {"callback": '"raising.py:f"', "at": "[1e-3]"}})
@example({"a": {"observable": '"exits.py:f"'}})
@example({"a": {"observable": '"code.py:top"', "at": "[1e308]"}})
def test_any_hooks_table_is_loaded_or_refused_in_one_line(folder, tables):
    path = os.path.join(folder, "preset.toml")
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(preset_text(tables))
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["info", path])
    event(f"exit {code}")
    check_outcome(code, err.getvalue())
