"""The sweep file: expansion into members, names, ranges, zips, overrides, dependencies, errors."""

import pytest

from taichigran.errors import InputError
from taichigran.sweep.spec import load_sweep

BASE = """
[particles]
count = 100
[box]
size = [0.0008, 0.0008, 0.0008]
[run]
dt = 1e-6
seed = 7
"""


def write(tmp_path, text, name="sweep.toml"):
    (tmp_path / "base.toml").write_text(BASE)
    path = tmp_path / name
    path.write_text(text)
    return path


def test_product_of_vary_zip_and_seeds_with_names_and_overrides(tmp_path):
    path = write(tmp_path, """
[[family]]
name = "f"
base = "base.toml"
seeds = [1, 2]
set = { "shaking.duration" = 0.5 }
vary = { "shaking.amplitude" = { start = 1e-5, stop = 2e-5, num = 3 } }
[[family.zip]]
"contact.xmu" = [0.0, 0.1]
"wall.xmu" = [0.0, 0.2]
[[family.override]]
where = { "shaking.amplitude" = 2e-5, "run.seed" = 2 }
set = { "shaking.duration" = 4.0 }
""")
    sweep = load_sweep(path, out_dir=tmp_path / "out", threads=3)
    assert len(sweep.members) == 3 * 2 * 2
    names = [m.name for m in sweep.members]
    assert names[0] == "f_amplitude-1e-05_contact.xmu-0_wall.xmu-0_seed-1"
    assert "f_amplitude-1.5e-05_contact.xmu-0.1_wall.xmu-0.2_seed-2" in names
    assert len(set(names)) == len(names)
    durations = {(m.config.shaking.amplitude, m.config.run.seed): m.config.shaking.duration for m in sweep.members}
    assert durations[(2e-5, 2)] == 4.0 and durations[(2e-5, 1)] == 0.5 and durations[(1e-5, 2)] == 0.5
    assert {(m.config.contact.xmu, m.config.wall.xmu) for m in sweep.members} == {(0.0, 0.0), (0.1, 0.2)}
    assert all(m.config.run.threads == 3 and m.config.particles.count == 100 for m in sweep.members)
    assert sweep.out_dir == str(tmp_path / "out")


def test_step_range_includes_stop_and_default_seed_is_the_base_one(tmp_path):
    path = write(tmp_path, """
[[family]]
name = "g"
base = "base.toml"
vary = { "shaking.amplitude" = { start = 1e-5, stop = 3.5e-5, step = 5e-6 } }
""")
    sweep = load_sweep(path)
    assert [m.config.shaking.amplitude for m in sweep.members] == [1e-5, 1.5e-5, 2e-5, 2.5e-5, 3e-5, 3.5e-5]
    assert {m.config.run.seed for m in sweep.members} == {7}
    assert sweep.out_dir.endswith("runs/sweep")


def test_dependent_family_is_ordered_after_its_source_and_paired_by_seed(tmp_path):
    path = write(tmp_path, """
[[family]]
name = "on"
base = "base.toml"
seeds = 2
from = { family = "src", where = { "shaking.amplitude" = 3e-5 } }
set = { "initial.at_packing_fraction" = 0.6 }
[[family]]
name = "src"
base = "base.toml"
seeds = 2
vary = { "shaking.amplitude" = [2e-5, 3e-5] }
""")
    sweep = load_sweep(path, out_dir=tmp_path / "out")
    names = [m.name for m in sweep.members]
    assert names[:4] == ["src_amplitude-2e-05_seed-1", "src_amplitude-2e-05_seed-2",
                         "src_amplitude-3e-05_seed-1", "src_amplitude-3e-05_seed-2"]
    on2 = sweep.member("on_seed-2")
    assert on2.source == "src_amplitude-3e-05_seed-2"
    assert on2.config.initial.source == str(tmp_path / "out" / "src_amplitude-3e-05_seed-2")
    assert on2.config.initial.at_packing_fraction == 0.6


def test_an_invalid_member_keeps_its_error_and_the_others_are_valid(tmp_path):
    path = write(tmp_path, """
[[family]]
name = "f"
base = "base.toml"
vary = { "shaking.amplitude" = [-1.0, 3e-5] }
""")
    sweep = load_sweep(path)
    bad, good = sweep.members
    assert bad.config is None and "shaking.amplitude must be >= 0" in bad.error
    assert good.error is None and good.config.shaking.amplitude == 3e-5


@pytest.mark.parametrize("text, message", [
    ("[[family]]\nname = 'f'\nbase = 'base.toml'\nvary = { 'shaking.amplitude' = { start = 1, stop = 2 } }",
     "a range is"),
    ("[[family]]\nname = 'f'\nbase = 'base.toml'\n[[family.zip]]\n'contact.xmu' = [0.0, 0.1]\n'wall.xmu' = [0.0]",
     "differ in length"),
    ("[[family]]\nname = 'f'\nbase = 'base.toml'\nfrom = { family = 'nope' }", "is not a family"),
    ("[[family]]\nname = 'a'\nbase = 'base.toml'\nfrom = { family = 'b' }\n"
     "[[family]]\nname = 'b'\nbase = 'base.toml'\nfrom = { family = 'a' }", "cycle"),
    ("[[family]]\nname = 'a'\nbase = 'base.toml'\nseeds = 2\n"
     "[[family]]\nname = 'b'\nbase = 'base.toml'\nseeds = 3\nfrom = { family = 'a' }", "0 members of family 'a'"),
    ("[[family]]\nname = 'f'\nbase = 'missing.toml'", "base preset: preset not found"),
    ("[[family]]\nname = 'f'\nbase = 'base.toml'\nseedz = 2", "unknown key 'seedz'"),
    ("[sweep]\nout = 'x'", "needs at least one [[family]]"),
    ("[[family]]\nname = 'f'\nbase = 'base.toml'\nvary = { 'run.seed' = [1, 2] }", "run.seed is varied"),
])
def test_malformed_sweep_files_fail_with_one_line(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(InputError, match=message.replace("[", r"\[").replace("]", r"\]")) as info:
        load_sweep(path)
    assert "\n" not in str(info.value)


def test_bundled_sweeps_expand_without_errors():
    quick = load_sweep("presets/sweep-quick.toml")
    assert len(quick.members) == 4 and all(m.error is None for m in quick.members)
    paper = load_sweep("presets/sweep-paper.toml")
    frictionless = [m for m in paper.members if m.family == "frictionless"]
    assert len(frictionless) == 15 and {m.config.shaking.amplitude for m in frictionless} == {1e-5, 2e-5, 3e-5}
    on = [m for m in paper.members if m.family == "friction-on"]
    assert len(on) == 5 and all(m.source == f"frictionless_amplitude-2e-05_seed-{m.config.run.seed}" for m in on)
    assert all(m.config.contact.xmu == 0.1 and m.config.initial.at_packing_fraction_rise == 0.001
               and m.config.initial.packing_definition == "bulk" for m in on)
    gamma = load_sweep("presets/sweep-paper-gamma.toml")
    gammas = sorted({round(m.config.gamma, 2) for m in gamma.members})
    assert gammas[0] == 0.4 and gammas[-1] == 1.41 and len(gammas) == 6 and all(m.error is None for m in gamma.members)


def test_sweep_files_are_told_from_presets():
    from taichigran.config import is_sweep_file

    assert is_sweep_file("presets/sweep-quick.toml") and is_sweep_file("presets/sweep-paper.toml")
    assert not is_sweep_file("presets/quick.toml") and not is_sweep_file("presets/missing.toml")


def test_the_study_presets_expand_to_valid_ensembles_of_five_seeds():
    """The reduced study (docs/reproduction.md): the paper's aspect at N = 2,000, >= 5 seeds per
    ensemble, Gamma 0.4-1.4 including 1.41, the switch-on from the densifying amplitude."""
    comp = load_sweep("presets/study-compaction.toml")
    assert all(m.error is None for m in comp.members)
    fl = [m for m in comp.members if m.family == "frictionless"]
    gammas = sorted({round(m.config.gamma, 2) for m in fl})
    assert gammas == [0.4, 0.6, 0.8, 1.01, 1.21, 1.41]
    for g in gammas:
        assert len([m for m in fl if round(m.config.gamma, 2) == g]) == 5
    paper = [m for m in fl if m.config.shaking.amplitude in (1e-5, 2e-5, 3e-5)]
    assert len(paper) == 15 and all(m.config.shaking.duration >= 1.0 for m in paper)
    for m in fl:
        c = m.config
        assert c.particles.count == 2000 and c.contact.xmu == 0 and c.run.dt == 2e-6
        # the paper's aspect: L scaled with N^(1/3) from 20,000 spheres in 4 mm
        assert c.box.size[0] == pytest.approx(0.004 * (2000 / 20000) ** (1 / 3), rel=1e-3)
        assert all(tw < c.shaking.duration for tw in c.output.msd_waiting_times)
    on = [m for m in comp.members if m.family == "friction-on"]
    assert len(on) == 5 and all(m.source == f"frictionless_amplitude-2e-05_seed-{m.config.run.seed}" for m in on)
    assert all(m.config.contact.xmu == 0.1 and m.config.shaking.amplitude == 3e-5 and m.config.initial.at_packing_fraction_rise > 0
               and m.config.initial.packing_definition == "bulk" for m in on)
    fr = load_sweep("presets/study-friction.toml")
    assert all(m.error is None for m in fr.members) and len(fr.members) == 15
    fams = {f: [m.config for m in fr.members if m.family == f] for f in ("friction", "wall-kt-scaled", "frictionless-walls")}
    assert all(len(v) == 5 for v in fams.values())
    assert all(c.wall.kt == 1.22e4 and c.wall.xmu == 0.1 and c.run.dt == 2e-7 for c in fams["friction"])
    assert all(c.wall.kt == 12.2 and c.wall.xmu == 0.1 and c.run.dt == 2e-6 for c in fams["wall-kt-scaled"])
    assert all(c.wall.xmu == 0.0 and c.contact.xmu == 0.1 and c.run.dt == 2e-6 for c in fams["frictionless-walls"])
    for name in ("study-dt", "study-dt-friction"):
        dt = load_sweep(f"presets/{name}.toml")
        assert all(m.error is None for m in dt.members)
        steps = sorted({m.config.run.dt for m in dt.members})
        assert len(steps) >= 2 and all(b == pytest.approx(2 * a) for a, b in zip(steps, steps[1:]))


def test_the_time_steps_of_the_presets_respect_their_stability_limits():
    from taichigran.config import load_preset
    from taichigran.model.stability import stability_limit

    for name in ("paper-frictionless-A1", "paper-friction", "paper-friction-from-dense", "paper-friction-wall-kt-scaled",
                 "paper-friction-frictionless-walls", "reduced-frictionless", "reduced-friction", "reduced-friction-from-dense"):
        cfg = load_preset(name)
        limit, _ = stability_limit(cfg)
        assert cfg.run.dt <= 0.5 * limit, name
    assert load_preset("paper-friction-wall-kt-scaled").wall.kt == 12.2
    assert load_preset("paper-friction-frictionless-walls").wall.xmu == 0.0
