"""taichigran.config.parsing: TOML tables into sections (types, unknown keys with the closest
known one, the keys of each shaking kind and gravity schedule, hook tables), dotted keys, and
``--set`` text."""

import re

import pytest

from taichigran.config import Gravity, Initial, Particles, Vectors
from taichigran.config.parsing import coerce, override_hook, parse_override, section_objects, split_key
from taichigran.errors import InputError


def test_values_are_coerced_to_their_key_s_type():
    assert coerce("particles", "count", 2.0, int) == 2 and isinstance(coerce("particles", "count", 2.0, int), int)
    assert coerce("box", "insertion_height", 1, float) == 1.0
    assert coerce("output", "msd_waiting_times", 0.5, list) == [0.5]
    values = coerce("gravity", "values", [9.81, [0, 0, -1]], Vectors)
    assert isinstance(values, Vectors) and values == [9.81, [0.0, 0.0, -1.0]]


@pytest.mark.parametrize("value, typ, message", [
    (2.5, int, "particles.count must be an integer (int64), got 2.5"),
    (True, int, "must be an integer (int64), got True"),
    (True, float, "must be a number, got True"),
    ("1", float, "must be a number, got '1'"),
    (1, bool, "must be true or false, got 1"),
    (3, str, "must be a string, got 3"),
    ([1, "a"], list, "must be a list of numbers"),
])
def test_a_value_of_the_wrong_type_names_the_key(value, typ, message):
    with pytest.raises(InputError, match=re.escape(message)):
        coerce("particles", "count", value, typ)


def test_vectors_hold_numbers_or_3_vectors():
    with pytest.raises(InputError, match="gravity.values must hold numbers or 3-vectors"):
        coerce("gravity", "values", [[0, 1]], Vectors)


def test_tables_become_sections_and_the_initial_from_key_its_source():
    sections = section_objects({"particles": {"count": 10}, "initial": {"from": "runs/a"}})
    assert sections["particles"] == Particles(count=10)
    assert sections["initial"] == Initial(source="runs/a")


@pytest.mark.parametrize("data, message", [
    ({"particles": {"cuont": 5}}, "unknown key 'particles.cuont' (did you mean 'count'?)"),
    ({"partcles": {}}, "unknown config section 'partcles' (did you mean 'particles'?)"),
    ({"particles": 5}, "'particles' must be a table ([particles])"),
    ({"shaking": {"kind": "taps", "amplitude": 1e-5}}, "shaking kind 'taps' needs shaking.tap_duration"),
    ({"shaking": {"amplitude2": 1e-5}}, "shaking.amplitude2 is not a parameter of kind 'sine'"),
    ({"shaking": {"kind": "wobble"}}, "shaking.kind must be one of"),
    ({"gravity": {"schedule": "piecewise", "times": [0.0]}}, "gravity schedule 'piecewise' needs gravity.values"),
    ({"gravity": {"times": [0.0]}}, "gravity.times is not a key of schedule 'constant'"),
    ({"gravity": {"schedule": "sometimes"}}, "gravity.schedule must be one of constant, piecewise, function"),
])
def test_a_bad_table_is_one_input_error_naming_the_key(data, message):
    with pytest.raises(InputError) as info:
        section_objects(data)
    assert message in str(info.value)


def test_a_user_motion_class_keeps_its_own_keys_as_parameters():
    shaking = section_objects({"shaking": {"kind": "mine.py:Wobble", "amplitude": 1e-5, "wobble": 3.0}})["shaking"]
    assert shaking.amplitude == 1e-5 and shaking.parameters == {"wobble": 3.0}
    assert section_objects({"gravity": {"schedule": "function", "function": "g.py:g"}})["gravity"] == \
        Gravity(schedule="function", function="g.py:g")


@pytest.mark.parametrize("table, message", [
    ({"a-b": {"force": "f.py:f"}}, "hook name 'a-b' must be an identifier"),
    ({"a": {"force": "f.py:f", "callback": "c.py:c", "every": 1.0}}, "hooks.a must name exactly one of"),
    ({"a": {}}, "got none"),
    ({"a": {"force": "f.py:f", "every": 1e-3}}, "hooks.a.every applies to observables and callbacks"),
    ({"a": {"callback": "c.py:c"}}, "hooks.a needs every (s) or at (s)"),
    ({"a": {"callback": "c.py:c", "every": 1.0, "unit": "m"}}, "hooks.a.unit applies to observables"),
    ({"a": {"observable": "o.py:o", "every": -1.0}}, "hooks.a.every must be >= 0"),
    ({"a": {"observable": "o.py:o", "params": {"x": {"y": 1}}}}, "hooks.a.params.x must be a number"),
    ({"a": {"observable": "o.py:o", "evry": 1.0}}, "unknown key 'hooks.a.evry' (did you mean 'every'?)"),
])
def test_hook_tables_are_checked(table, message):
    with pytest.raises(InputError) as info:
        section_objects({"hooks": table})
    assert message in str(info.value)


def test_hook_params_keep_numbers_lists_strings_and_booleans():
    hook = section_objects({"hooks": {"a": {"observable": "o.py:o", "params": {
        "n": 2, "v": [1, 2], "s": "z", "b": True}}}})["hooks"]["a"]
    assert hook.params == {"n": 2.0, "v": [1.0, 2.0], "s": "z", "b": True} and hook.kind == "observable"


def test_dotted_keys():
    assert split_key("shaking.amplitude") == ("shaking", "amplitude")
    with pytest.raises(InputError, match="must have the form section.key"):
        split_key("shaking")
    with pytest.raises(InputError, match="unknown config section 'shakin' \\(did you mean 'shaking'\\?\\)"):
        split_key("shakin.amplitude")


def test_hook_overrides_reach_the_params_and_timing_of_the_preset_s_hooks():
    tables = {"drag": {"force": "d.py:d", "params": {"gamma": 1.0}}, "top": {"observable": "o.py:o"}}
    override_hook(tables, "hooks.drag.params.gamma", 5.0)
    override_hook(tables, "hooks.top.every", 1e-3)
    override_hook(tables, "hooks.top.params.extra", 2.0)  # an observable may take other keywords
    assert tables["drag"]["params"] == {"gamma": 5.0} and tables["top"]["every"] == 1e-3
    for dotted, message in [("hooks.drag.params.beta", "has no parameter 'beta' (its params: gamma)"),
                            ("hooks.nope.every", "the preset has no hook 'nope' (its hooks: drag, top)"),
                            ("hooks.drag.force", "must have the form hooks.NAME.params.KEY or hooks.NAME.every/at/unit")]:
        with pytest.raises(InputError) as info:
            override_hook(tables, dotted, 1.0)
        assert message in str(info.value)


def test_set_text_is_a_key_and_a_toml_value_bare_words_being_strings():
    assert parse_override("shaking.amplitude=2e-5") == ("shaking.amplitude", 2e-5)
    assert parse_override(" box.size = [1, 2, 3] ") == ("box.size", [1, 2, 3])
    assert parse_override("run.arch=cuda") == ("run.arch", "cuda")
    assert parse_override("output.analyze=false") == ("output.analyze", False)
    with pytest.raises(InputError, match="--set expects key=value, got 'shaking.amplitude'"):
        parse_override("shaking.amplitude")
