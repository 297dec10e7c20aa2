"""initial.at_packing_fraction: the frame reached by densification (first crossing from below
after shaking started), refusals, and the record of what was chosen (no Taichi needed)."""

import json

import numpy as np
import pytest

from taichigran.analysis.packing import PackingFraction
from taichigran.config import Config
from taichigran.errors import InputError
from taichigran.io.h5md import OBSERVABLE_UNITS, TrajectoryWriter
from taichigran.run.densification import first_crossing
from taichigran.run.initial import load_initial_state

D = 140e-6
N_SIDE, LAYERS = 10, 8
BOX = [N_SIDE * D, N_SIDE * D, 2 * LAYERS * D]


def test_first_crossing_is_the_first_shaking_frame_reaching_the_threshold_from_below():
    t = np.array([-0.02, -0.01, 0.0, 0.1, 0.2, 0.3, 0.4])
    phi = np.array([0.70, 0.50, 0.55, 0.58, 0.61, 0.59, 0.62])  # settle frames first: ignored
    assert first_crossing(t, phi, 0.60, "core", "src") == 4
    assert first_crossing(t, phi, 0.58, "core", "src") == 3  # reaching counts (>=)
    with pytest.raises(InputError, match=r"starts at packing fraction 0.5500 \(core\) at t = 0 s, at or above"):
        first_crossing(t, phi, 0.55, "core", "src")
    with pytest.raises(InputError, match=r"never reaches packing fraction 0.63 \(core\) during shaking \(from 0.5500, "
                                         r"highest 0.6200 at t = 0.4 s\)"):
        first_crossing(t, phi, 0.63, "core", "src")
    with pytest.raises(InputError, match="no frame of the shaking"):
        first_crossing(t[:2], phi[:2], 0.6, "core", "src")


def _lattice(spacing_z):
    """A simple-cubic bed, spacing D in x and y, ``spacing_z`` in z, resting on the floor."""
    i, j, k = np.meshgrid(np.arange(N_SIDE), np.arange(N_SIDE), np.arange(LAYERS), indexing="ij")
    pos = np.stack([(i + 0.5) * D, (j + 0.5) * D, 0.5 * D + k * spacing_z], axis=-1).reshape(-1, 3)
    return pos.astype(np.float64)


def _cfg(**over):
    base = {"particles.count": N_SIDE * N_SIDE * LAYERS, "box.size": BOX, "run.threads": 1,
            "shaking.duration": 1e-3, "output.analyze": False}
    base.update(over)
    return Config().replace(base)


@pytest.fixture
def densifying(tmp_path):
    """A trajectory: a settle frame (t < 0, dense) then a bed compacting during shaking; the
    container offset w(t) differs per frame (positions are stored in the lab frame)."""
    cfg = _cfg()
    n = cfg.particles.count
    radius = np.full(n, D / 2)
    spacings = [1.0 * D, 1.3 * D, 1.2 * D, 1.1 * D, 1.05 * D, 1.08 * D]
    times = [-0.01, 0.0, 0.1, 0.2, 0.3, 0.4]
    offsets = [0.0, 1e-5, -2e-5, 2.5e-5, 0.0, 1e-5]
    path = tmp_path / "src.h5"
    truth = []
    with TrajectoryWriter(path, radius=radius, mass=np.full(n, 2.3e-9), config=cfg) as w:
        for k, (s, t, off) in enumerate(zip(spacings, times, offsets)):
            pos = _lattice(s)
            lab = pos.copy()
            lab[:, 2] += off
            w.write_frame(1000 * k, t, position=lab, velocity=np.zeros_like(pos), angular_velocity=np.zeros_like(pos),
                          orientation=np.tile([1.0, 0, 0, 0], (n, 1)), box_edges=np.asarray(BOX), box_offset=[0, 0, off])
            obs = dict.fromkeys(OBSERVABLE_UNITS, 0.0)
            w.write_observables(1000 * k, t, obs)
            pf = PackingFraction().compute(lab, radius, _box(off))
            truth.append({d: float(getattr(pf, d)) for d in ("centers", "surfaces", "bulk", "core")})
    return path, truth


def _box(off):
    from taichigran.model.box import Box

    return Box([0, 0, off], [BOX[0], BOX[1], BOX[2] + off])


def test_the_chosen_frame_lies_on_the_rising_part_and_is_recorded(densifying):
    path, truth = densifying
    centers = [p["centers"] for p in truth]
    assert centers[1] < centers[2] < centers[3] < centers[4] and centers[5] < centers[4] and centers[0] > centers[4]
    target = 0.5 * (centers[2] + centers[3])
    s = load_initial_state(_cfg(**{"initial.from": str(path), "initial.at_packing_fraction": target}))
    # frame 3: the first shaking frame at or above the threshold; the dense settle frame 0 is ignored
    assert s.record["frame"] == 3 and s.record["time"] == pytest.approx(0.2) and s.record["step"] == 3000
    assert s.record["threshold"] == target and s.record["threshold_definition"] == "centers"
    assert s.record["phi_at_shaking_start"] == pytest.approx(centers[1], rel=1e-12)
    for d, v in truth[3].items():
        assert s.record["packing_fraction"][d] == pytest.approx(v, rel=1e-12)
    assert s.packing_fraction == pytest.approx(centers[3], rel=1e-12)
    np.testing.assert_allclose(s.position, _lattice(1.1 * D), rtol=0, atol=1e-18)  # container frame
    assert "frame 3 (t = 0.2 s)" in s.description and "core" in s.description
    json.dumps(s.record)  # what initial_state.json holds


def test_the_threshold_in_another_definition(densifying):
    path, truth = densifying
    surfaces = [p["surfaces"] for p in truth]
    assert surfaces[1] < surfaces[2] < surfaces[3]
    target = 0.5 * (surfaces[1] + surfaces[2])
    s = load_initial_state(_cfg(**{"initial.from": str(path), "initial.at_packing_fraction": target,
                                   "initial.packing_definition": "surfaces"}))
    assert s.record["frame"] == 2 and s.record["threshold_definition"] == "surfaces"
    assert s.packing_fraction == pytest.approx(surfaces[2], rel=1e-12)


def test_sources_that_do_not_densify_across_the_threshold_are_refused(densifying, tmp_path):
    path, truth = densifying
    above = truth[1]["centers"] - 1e-6  # the first shaking frame is already above
    with pytest.raises(InputError, match="at or above initial.at_packing_fraction") as err:
        load_initial_state(_cfg(**{"initial.from": str(path), "initial.at_packing_fraction": above}))
    assert "\n" not in str(err.value)
    with pytest.raises(InputError, match="never reaches packing fraction 0.74 \\(centers\\) during shaking"):
        load_initial_state(_cfg(**{"initial.from": str(path), "initial.at_packing_fraction": 0.74}))
    with pytest.raises(InputError, match="initial.packing_definition must be one of"):
        _cfg(**{"initial.packing_definition": "volume"})


def test_a_threshold_given_as_a_rise_over_the_start_of_shaking(densifying):
    path, truth = densifying
    centers = [p["centers"] for p in truth]
    rise = 0.5 * (centers[2] + centers[3]) - centers[1]
    s = load_initial_state(_cfg(**{"initial.from": str(path), "initial.at_packing_fraction_rise": rise}))
    assert s.record["frame"] == 3 and s.record["threshold_rise"] == rise
    assert s.record["threshold"] == pytest.approx(centers[1] + rise, rel=1e-12)
    with pytest.raises(InputError, match="never reaches packing fraction"):
        load_initial_state(_cfg(**{"initial.from": str(path), "initial.at_packing_fraction_rise": 0.2}))
    with pytest.raises(InputError, match="set one, not both"):
        _cfg(**{"initial.at_packing_fraction": 0.6, "initial.at_packing_fraction_rise": 0.01})
