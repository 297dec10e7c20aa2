"""The bundled presets: where they are found, copies to edit (never overwriting a file), and the
error for a preset that is not there, which says how to get them."""

import os

import pytest

from taichigran.config import bundled_files, copy_presets, is_sweep_file, load_preset, presets_dir
from taichigran.errors import InputError
from taichigran.sweep.spec import load_sweep

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))


def test_a_source_tree_finds_its_presets_folder():
    assert presets_dir() == os.path.join(ROOT, "presets")  # no taichigran/presets/ in a source tree
    names = [os.path.basename(p) for p in bundled_files()]
    assert "quick.toml" in names and "sweep-quick.toml" in names and names == sorted(names)


def test_copies_hold_every_bundled_file_and_resolve_among_themselves(tmp_path):
    folder = tmp_path / "mine" / "presets"  # created
    written = copy_presets(folder)
    assert sorted(os.listdir(folder)) == sorted(os.path.basename(p) for p in bundled_files()) == \
        sorted(os.path.basename(p) for p in written)
    for path in written:
        assert open(path, "rb").read() == open(os.path.join(presets_dir(), os.path.basename(path)), "rb").read()
    assert any(is_sweep_file(p) for p in written)
    sweep = load_sweep(folder / "sweep-quick.toml", out_dir=tmp_path / "runs")
    assert {os.path.dirname(m.base) for m in sweep.members} == {str(folder)}


def test_a_copy_never_overwrites(tmp_path):
    (tmp_path / "quick.toml").write_text("# mine\n")
    with pytest.raises(InputError, match="already holds quick.toml: nothing copied"):
        copy_presets(tmp_path)
    assert os.listdir(tmp_path) == ["quick.toml"] and (tmp_path / "quick.toml").read_text() == "# mine\n"
    (tmp_path / "file").write_text("")
    with pytest.raises(InputError, match="is a file, not a directory"):
        copy_presets(tmp_path / "file")


def test_a_preset_not_found_says_how_to_get_the_bundled_ones(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(InputError) as exc:
        load_preset("presets/quick.toml")
    text = str(exc.value)
    assert text.startswith("preset not found: presets/quick.toml (")
    assert "the bundled 'quick' is named without a folder: quick" in text and "taichigran presets --copy DIR" in text
    with pytest.raises(InputError, match="apps/ and docs/ come with taichigran's source tree"):
        load_preset("apps/examples/drag.toml")
    with pytest.raises(InputError, match=r"sweep file not found: .*named without a folder: sweep-quick"):
        load_sweep("presets/sweep-quick.toml")
    assert load_preset("quick").particles.count == 1500  # the bundled one, by its name
