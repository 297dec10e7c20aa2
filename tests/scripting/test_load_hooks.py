"""The [hooks] schema and the loading checks: every bad hook is a one-line InputError naming it,
found before anything runs."""

import textwrap

import pytest

from taichigran.config import config_from_toml, load_preset
from taichigran.errors import InputError
from taichigran.scripting.hooks import load_hooks

MODULE = textwrap.dedent('''
    import taichi as ti

    @ti.func
    def drag(i, x, v, omega, radius, mass, t, p):
        return -p.gamma * mass * v, ti.Vector([0.0, 0.0, 0.0])

    @ti.func
    def short(i, x, v):
        return v, v

    def not_a_func(i, x, v, omega, radius, mass, t, p):
        return 0

    def top(ctx, fraction=0.5):
        return 1.0

    def takes_nothing():
        return 1.0
''')


def preset(tmp_path, hooks: str, module=MODULE):
    (tmp_path / "code.py").write_text(module)
    path = tmp_path / "p.toml"
    path.write_text("[particles]\ncount = 10\n\n" + textwrap.dedent(hooks))
    return path


@pytest.mark.parametrize("hooks, message", [
    ('[hooks.a]\nforce = "code.py:drag"\nevery = 1.0\n', "hooks.a.every applies to observables and callbacks"),
    ('[hooks.a]\nforc = "code.py:drag"\n', "unknown key 'hooks.a.forc' (did you mean 'force'?)"),
    ('[hooks.a]\nforce = "code.py:drag"\nobservable = "code.py:top"\n', "hooks.a must name exactly one of"),
    ('[hooks.a]\ncallback = "code.py:top"\n', "hooks.a needs every (s) or at (s)"),
    ('[hooks.a]\nobservable = "code.py:top"\nevery = -1.0\n', "hooks.a.every must be >= 0"),
    ('[hooks.a]\nobservable = "code.py:top"\nparams = {x = {y = 1}}\n', "hooks.a.params.x must be a number"),
    ('[hooks]\na = 1\n', "'hooks.a' must be a table"),
])
def test_schema_errors_name_the_key(tmp_path, hooks, message):
    with pytest.raises(InputError) as err:
        load_preset(preset(tmp_path, hooks))
    assert message in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("hooks, message", [
    ('[hooks.a]\nforce = "missing.py:drag"\n', "hooks.a 'missing.py:drag': no such file"),
    ('[hooks.a]\nforce = "code.py:dreg"\n', "has no 'dreg'"),
    ('[hooks.a]\nforce = "code.py:not_a_func"\n', "code.py:not_a_func': an extra force must be a @ti.func"),
    ('[hooks.a]\nforce = "code.py:short"\n', "code.py:short': an extra force takes 8 arguments"),
    ('[hooks.a]\nforce = "code.py:drag"\nparams = {gamma = "fast"}\n', "parameter gamma must be a number"),
    ('[hooks.a]\nobservable = "code.py:drag"\n', "must be a Python function f(ctx, **params)"),
    ('[hooks.a]\nobservable = "code.py:takes_nothing"\n', "takes_nothing() cannot be called as f(ctx)"),
    ('[hooks.a]\nobservable = "code.py:top"\nparams = {fractoin = 0.9}\n', "cannot be called as f(ctx, fractoin=...)"),
])
def test_loading_errors_name_the_hook(tmp_path, hooks, message):
    cfg = load_preset(preset(tmp_path, hooks))
    with pytest.raises(InputError) as err:
        load_hooks(cfg)
    assert "hooks.a" in str(err.value) and message in str(err.value) and "\n" not in str(err.value)


def test_an_observable_may_not_take_a_built_in_name(tmp_path):
    cfg = load_preset(preset(tmp_path, '[hooks.coordination_number]\nobservable = "code.py:top"\n'))
    with pytest.raises(InputError, match="hooks.coordination_number: the name is taken by a built-in observable"):
        load_hooks(cfg)


def test_specs_next_to_the_preset_become_absolute_and_round_trip(tmp_path):
    cfg = load_preset(preset(tmp_path, '[hooks.drag]\nforce = "code.py:drag"\nparams = {gamma = 2.0}\n'
                                       '[hooks.top]\nobservable = "code:top"\nevery = 1e-3\nunit = "m"\n'))
    assert cfg.hooks["drag"].force == f"{tmp_path / 'code.py'}:drag"
    assert cfg.hooks["top"].observable == f"{tmp_path / 'code.py'}:top"
    assert config_from_toml(cfg.to_toml(), "t") == cfg
    hooks = load_hooks(cfg)
    assert [h.name for h in hooks.forces] == ["drag"] and [h.name for h in hooks.observables] == ["top"]
    assert {r.name for r in hooks.records} == {"hooks.drag", "hooks.top"}
    assert len({r.sha256 for r in hooks.records}) == 1 and len(hooks.records[0].sha256) == 64


def test_a_config_without_hooks_writes_the_same_toml():
    cfg = config_from_toml("[particles]\ncount = 10\n", "t")
    assert "hooks" not in cfg.to_toml() and "hooks" not in cfg.to_dict()
