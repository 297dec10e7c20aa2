"""``taichigran analyze`` never reports a packing fraction above 1: overlapping walkers (ratios far
above 1 for the boxes around them) get "not a packing: overlapping spheres" in summary.json, and
a run whose recorded values go above 1 at some times leaves those times out, saying why."""

import json

import h5py
import numpy as np

from taichigran.analysis.grouping import load_run
from taichigran.cli import main
from taichigran.model.packing import EXCEEDS_ITS_VOLUME, OVERLAPPING

D = 140e-6


def overlapping_walkers(run):
    """The run's frames replaced by random walkers that overlap (200 um clouds of 120 spheres of
    140 um), its recorded packing fractions removed (the analysis computes them from the frames)."""
    with h5py.File(f"{run}/trajectory.h5", "a") as f:
        for d in ("centers", "surfaces", "bulk"):
            del f[f"observables/packing_fraction_{d}"]
        pos = f["particles/all/position/value"]
        rng = np.random.default_rng(7)
        steps = 0.05 * D * rng.standard_normal(pos.shape)
        pos[...] = 5 * D + 0.4 * D * rng.standard_normal(pos.shape[1:])[None] + np.cumsum(steps, axis=0)
    return run


def test_overlapping_walkers_have_no_packing_fraction(make_run, tmp_path, capsys):
    run = overlapping_walkers(make_run("walkers", with_msd=False))
    loaded = load_run(run)
    for d in ("centers", "surfaces"):
        assert d not in loaded.phi and loaded.undefined[d] == OVERLAPPING
    assert np.all(loaded.phi["bulk"][1] < 1)  # the cloud in the container's wide slab: a number, below 1
    assert main(["analyze", run, "--figures", "phi", "--out", str(tmp_path / "out"), "--quiet"]) == 0
    with open(tmp_path / "out" / "summary.json") as fh:
        final = json.load(fh)["groups"][0]["final_phi"]
    for d in ("centers", "surfaces"):
        assert final[d]["undefined"] == "not a packing: overlapping spheres" and final[d]["mean"] is None, final[d]


def test_recorded_values_above_one_are_left_out_with_the_reason(make_run):
    run = make_run("spikes", with_msd=False)
    with h5py.File(f"{run}/trajectory.h5", "a") as f:
        centers = f["observables/packing_fraction_centers/value"]
        good = centers[...]
        centers[3:5] = 754113.0  # as the centres' box of walkers gave
        f["observables/packing_fraction_surfaces/value"][4] = 2.5
    loaded = load_run(run)
    t, v = loaded.phi["centers"]
    assert len(v) == len(good) - 2 and np.all(v <= 1) and np.array_equal(v, np.delete(good, [3, 4]))
    note = next(n for n in loaded.notes if n.startswith("packing fraction (centers) undefined at 2 of"))
    assert note.endswith(EXCEEDS_ITS_VOLUME)  # the first left out: the surfaces' box held the spheres
    t_s, v_s = loaded.phi["surfaces"]
    assert len(v_s) == len(good) - 1
    assert any(n.startswith("packing fraction (surfaces) undefined at 1 of") and n.endswith(OVERLAPPING)
               for n in loaded.notes)
