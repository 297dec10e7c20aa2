"""taichigran.config.presets: bundled presets and sweep files told apart, a preset found by file
or by name, loading errors, relative user code made absolute, and the times a shortened run
drops."""

import os

import pytest

from taichigran.config import (
    bundled_presets, drop_times_beyond_duration, is_sweep_file, load_preset, presets_dir, resolve_preset_path,
)
from taichigran.errors import InputError


def test_bundled_presets_are_the_run_presets_of_presets_dir():
    presets = bundled_presets()
    assert "quick" in presets and os.path.dirname(presets["quick"]) == presets_dir()
    assert not any(is_sweep_file(p) for p in presets.values())
    assert is_sweep_file(os.path.join(presets_dir(), "sweep-quick.toml")) and "sweep-quick" not in presets


def test_is_sweep_file_says_no_for_what_is_not_one(tmp_path):
    (tmp_path / "broken.toml").write_text("[[family\n")
    assert not is_sweep_file(tmp_path / "broken.toml") and not is_sweep_file(tmp_path / "missing.toml")
    (tmp_path / "s.toml").write_text("[[family]]\nname = 'a'\n")
    assert is_sweep_file(tmp_path / "s.toml")


def test_a_preset_is_a_path_or_a_bundled_name(tmp_path, monkeypatch):
    assert resolve_preset_path("quick") == os.path.join(presets_dir(), "quick.toml")
    assert resolve_preset_path("quick.toml") == os.path.join(presets_dir(), "quick.toml")
    monkeypatch.chdir(tmp_path)
    (tmp_path / "quick.toml").write_text("[particles]\ncount = 7\n")
    assert resolve_preset_path("quick") == os.path.join(presets_dir(), "quick.toml")  # a name is a bundled one
    assert resolve_preset_path("quick.toml") == "quick.toml"  # an existing path is itself
    assert load_preset("quick.toml").particles.count == 7
    assert resolve_preset_path("sub/none") == "sub/none"


def test_loading_errors_name_the_file(tmp_path):
    with pytest.raises(InputError, match="preset not found: "):
        load_preset(tmp_path / "none.toml")
    with pytest.raises(InputError, match="preset is a directory, not a TOML file"):
        load_preset(tmp_path)
    (tmp_path / "latin.toml").write_bytes(b"# caf\xe9\n")
    with pytest.raises(InputError, match="is not UTF-8 text"):
        load_preset(tmp_path / "latin.toml")


def test_user_code_next_to_the_preset_is_recorded_by_its_absolute_path(tmp_path):
    (tmp_path / "drag.py").write_text("")
    (tmp_path / "p.toml").write_text('[hooks.drag]\nforce = "drag.py:drag"\n[hooks.other]\nforce = "pkg.mod:f"\n'
                                     '[shaking]\nkind = "drag:Wobble"\n')
    cfg = load_preset(tmp_path / "p.toml")
    assert cfg.hooks["drag"].force == f"{tmp_path / 'drag.py'}:drag"
    assert cfg.hooks["other"].force == "pkg.mod:f"  # an importable module stays as it is
    assert cfg.shaking.kind == f"{tmp_path / 'drag.py'}:Wobble"
    assert cfg.base_dir == str(tmp_path)


def test_a_shortened_run_drops_the_preset_s_times_beyond_it_unless_set():
    cfg = load_preset("quick", overrides={"shaking.duration": 0.2})
    short, dropped = drop_times_beyond_duration(cfg)
    assert short.output.msd_waiting_times == [0.0, 0.1] and dropped == {"output.msd_waiting_times": [0.3]}
    kept, dropped = drop_times_beyond_duration(cfg, keep={"output.msd_waiting_times"})
    assert kept.output.msd_waiting_times == [0.0, 0.1, 0.3] and dropped == {}
    assert drop_times_beyond_duration(load_preset("quick")) == (load_preset("quick"), {})
