"""Runs into ensembles: members differ only by seed (and run-time settings)."""

import numpy as np

from taichigran.analysis.grouping import RunParameters, ensemble_key, ensembles, load_run
from taichigran.config import Config


def test_seed_and_output_do_not_split_an_ensemble_but_physics_does():
    cfg = Config()
    same = cfg.replace({"run.seed": 7, "output.frame_interval": 0.5, "run.threads": 3})
    other = cfg.replace({"shaking.amplitude": 1e-5})
    assert ensemble_key(cfg, "a") == ensemble_key(same, "b")
    assert ensemble_key(cfg, "a") != ensemble_key(other, "a")
    assert ensemble_key(None, "a") != ensemble_key(None, "b")  # runs without a config stand alone


def test_ensembles_keep_members_in_order_and_sort_by_amplitude(make_run):
    runs = [load_run(make_run(name, amplitude=a, seed=s, with_frames=False))
            for name, a, s in (("small1", 1e-5, 1), ("big1", 3e-5, 1), ("small2", 1e-5, 2))]
    groups = ensembles(runs)
    assert [[r.label for r in g.runs] for g in groups] == [["big1"], ["small1", "small2"]]
    assert groups[1].params.seed == 1 and [r.params.seed for r in groups[1].runs] == [1, 2]
    assert groups[0].label(tex=False).startswith("A = 3e-05 m, Gamma = ")


def test_ensembles_of_the_same_label_are_told_apart_by_the_values_they_differ_in(make_run):
    runs = [load_run(make_run(name, xmu=0.1, seed=s, with_frames=False, extra=extra))
            for name, s, extra in (("paper1", 1, {}), ("paper2", 2, {}),
                                   ("scaled1", 1, {"wall.kt": 12.2, "run.dt": 2e-6, "shaking.duration": 0.2}),
                                   ("other_a", 1, {"shaking.amplitude": 3e-5}))]
    labels = {tuple(r.label for r in g.runs): g.label(tex=False) for g in ensembles(runs)}
    assert labels[("paper1", "paper2")].endswith(", run.dt = 1e-07, wall.kt = 12200")
    assert labels[("scaled1",)].endswith(", run.dt = 2e-06, wall.kt = 12.2")
    assert labels[("other_a",)] == "A = 3e-05 m, Gamma = 1.21, xmu = 0.1"  # its label is unique: no suffix


def test_a_run_is_read_with_its_msd_and_packing_fractions(make_run):
    on_the_fly = load_run(make_run("otf"))
    assert on_the_fly.msd.source == "on-the-fly" and on_the_fly.notes == []
    assert set(on_the_fly.phi) == {"centers", "surfaces", "bulk", "core"}
    assert on_the_fly.diameter == 2 * np.mean(on_the_fly.data.radius)
    frames_only = load_run(make_run("frames", with_msd=False, frames=16))
    assert frames_only.msd.source == "frames"
    assert any("from the stored frames" in n for n in frames_only.notes)
    assert load_run(make_run("no_fallback", with_msd=False), frame_fallback=False).msd is None


def test_parameter_labels():
    p = RunParameters(amplitude=2e-5, gamma=0.8, xmu=0.1, dense_start=True, start_packing_fraction=0.604)
    assert p.label(tex=False) == "A = 2e-05 m, Gamma = 0.80, xmu = 0.1, from phi = 0.604"
    assert p.label(tex=True).endswith(r"from $\phi$ = 0.604")
    assert RunParameters().label(tex=False) == ""
    assert list(p.as_dict()) == ["amplitude", "frequency", "gamma", "xmu", "wall_xmu", "dense_start", "seed",
                                 "start_packing_fraction"]
