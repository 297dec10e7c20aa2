"""taichigran.config.code: "module:name" lookup and its one-line errors."""

import hashlib
import sys

import pytest

from taichigran.errors import InputError
from taichigran.config.code import load


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_file_next_to_preset_with_and_without_suffix(tmp_path):
    p = write(tmp_path, "drag.py", "GAMMA = 3\ndef air_drag():\n    return GAMMA\n")
    for spec in ("drag.py:air_drag", "drag:air_drag"):
        fn, src = load(spec, tmp_path)
        assert fn() == 3
        assert src.path == str(p.resolve()) or src.path == str(p)
        assert src.sha256 == hashlib.sha256(p.read_bytes()).hexdigest()
        assert (src.module, src.name) == (spec.split(":")[0], "air_drag")


def test_dotted_name_and_importable_module(tmp_path):
    write(tmp_path, "shapes.py", "class Motion:\n    KIND = 'taps'\n")
    obj, _ = load("shapes:Motion.KIND", tmp_path)
    assert obj == "taps"
    fn, src = load("math:sqrt", tmp_path)
    assert fn(4.0) == 2.0
    assert src.module == "math"


@pytest.mark.parametrize("spec, needle", [
    ("nomodule_xyz:f", "no module 'nomodule_xyz'"),
    ("missing.py:f", "no such file"),
    ("good:absent", "has no 'absent'"),
    ("bad:f", "importing"),
    ("no_colon", "expected \"module:name\""),
    ("a:b:c", "expected \"module:name\""),
])
def test_errors_are_one_line_naming_the_spec(tmp_path, spec, needle):
    write(tmp_path, "good.py", "def f():\n    pass\n")
    write(tmp_path, "bad.py", "raise RuntimeError('boom')\n")
    with pytest.raises(InputError) as err:
        load(spec, tmp_path, what="hooks.drag")
    msg = str(err.value)
    assert "\n" not in msg and needle in msg and msg.startswith(f"hooks.drag {spec!r}")
    assert not any(m.startswith("taichigran_user_bad") for m in sys.modules)
