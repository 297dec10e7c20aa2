"""Shared pieces of the property-based (hypothesis) tests of bad input: their settings, the values
they draw, and the check of what a command printed.

In the suite every fuzz test runs a fixed, derandomized set of examples (``suite`` examples,
seeded by the test's name), so that it is the same test every time. A developer runs the
longer, random fuzz with an environment variable giving the number of examples per test:

    TAICHIGRAN_FUZZ_EXAMPLES=2000 python3 -m pytest -q -n 0 -p no:randomly \\
        tests/config/test_preset_fuzz.py tests/sweep/test_sweep_fuzz.py \\
        tests/run/test_initial_fuzz.py tests/scripting/test_hooks_fuzz.py tests/cli/test_run_fuzz.py

(docs/testing.md); hypothesis then prints a failing example and the ``@reproduce_failure``
line that replays it.
"""

from __future__ import annotations

import json
import math
import os

from hypothesis import HealthCheck, Phase, settings
from hypothesis import strategies as st

#: examples per test of the long fuzz (0: the suite's fixed sets)
LONG = int(os.environ.get("TAICHIGRAN_FUZZ_EXAMPLES", "0") or 0)


def fuzz_settings(suite: int):
    """``suite`` derandomized examples in the suite (0: only the test's ``@example``s, for the
    whole runs), TAICHIGRAN_FUZZ_EXAMPLES random ones in the long fuzz; no deadline (a run's time is
    not the property), no example database."""
    phases = [Phase.explicit] if not (LONG or suite) else [Phase.explicit, Phase.reuse, Phase.generate, Phase.shrink]
    return settings(max_examples=LONG or suite or 1, derandomize=not LONG, deadline=None, database=None,
                    phases=phases, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                                          HealthCheck.filter_too_much, HealthCheck.data_too_large])


#: the values of the issue's mutations and their neighbours: signs, zero, the ends of f64, NaN and
#: infinities, strings, lists, booleans, inline tables, tiny and huge numbers (TOML text)
SPECIAL = ["-1", "0", "1", "2", "0.5", "1e308", "-1e308", "nan", "inf", "-inf", "1e-30", "1e-300", "5e-324",
           "99999999999", "2147483648", "9223372036854775807", "1e18", '"abc"', '""', "abc", "[]", "[1, 2]",
           "[1, 2, 3]", "[[1, 2, 3]]", "[1e308]", "[0.0, 1e308]", "[-1]", "true", "false", "{a = 1}", "{}",
           "1e-7", "1e-6", "1e-3", "0.01", "3e-5", "1e3", "-0.0", "[0.1, 0.2]", "[0.0, 0.001]",
           '"gaussian"', '"uniform"', '"sine"', '"taps"', '"ramp"', '"two-frequency"', '"horizontal"',
           '"constant"', '"piecewise"', '"function"', '"linear"', '"step"', '"overlapping"', '"insertion"',
           '"centers"', '"surfaces"', '"cuda"', '"vulkan"', '"x:y"', '"math:sqrt"', '"os.path:join"',
           "1979-05-27", "[1, \"a\"]", "[[0, 0, -9.81], [0, 0, -1]]"]


def toml_float(x: float) -> str:
    """A float as TOML text (nan, inf and -inf are TOML's own words)."""
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(x)


#: strings without ':' (no "module:name" but the harmless ones of SPECIAL: a drawn string must
#: never name user code that could act) as TOML basic strings
_text = st.text(st.characters(blacklist_characters=":", blacklist_categories=("Cs",)), max_size=12)
scalars = st.one_of(
    st.sampled_from(SPECIAL),
    st.floats(allow_nan=True, allow_infinity=True).map(toml_float),
    st.integers(min_value=-2**64, max_value=2**64).map(str),
    _text.map(json.dumps),
    st.booleans().map(lambda b: "true" if b else "false"),
)
#: a TOML value: a scalar, a small list of them, or a small inline table
values = st.one_of(
    scalars,
    st.lists(scalars, max_size=4).map(lambda xs: "[" + ", ".join(xs) + "]"),
    st.dictionaries(st.sampled_from(["a", "b", "g", "amplitude"]), scalars, max_size=2).map(
        lambda d: "{" + ", ".join(f"{k} = {v}" for k, v in d.items()) + "}"),
)


def check_outcome(code: int, err: str, allowed=(0, 2)) -> None:
    """The contract of a command on any input: an allowed exit code, no traceback, stderr made of
    the command's own lines (``taichigran...``), and for a failure one line beside the warnings."""
    assert code in allowed, f"exit {code}: {err}"
    assert "Traceback" not in err, err
    lines = [line for line in err.splitlines() if line.strip() and not line.startswith("[Taichi]")]
    assert all(line.startswith("taichigran") for line in lines), err
    if code:
        assert len([line for line in lines if not line.startswith("taichigran: warning:")]) <= 1, err


#: factors that move a number to the neighbourhood of its key's limits
FACTORS = (-1.0, 1e-12, 1e-6, 1e-3, 0.1, 0.5, 0.9, 1.1, 2.0, 10.0, 1e3, 1e6, 1e12)


def near(default):
    """TOML values near a key's default: the default times a factor of :data:`FACTORS` (every
    entry of a list default, an integer for an int default), or any :data:`values` when the default
    is not a number."""
    if isinstance(default, bool) or not isinstance(default, (int, float, list)):
        return values
    if isinstance(default, list):
        if not default or not all(isinstance(x, (int, float)) for x in default):
            return values
        return st.sampled_from(FACTORS).map(lambda f: "[" + ", ".join(toml_float(float(x) * f) for x in default) + "]")
    if isinstance(default, int):
        return st.sampled_from(FACTORS).map(lambda f: str(int(default * f)) if abs(default * f) < 2**63 else "0")
    base = default or 1.0
    return st.sampled_from(FACTORS).map(lambda f: toml_float(base * f))
