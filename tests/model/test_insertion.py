"""Random placement: the overlapping start relaxed by steepest descent (settle.placement)."""

import numpy as np
import pytest

from taichigran.errors import InputError
from taichigran.model.insertion import RELAXED_OVERLAP, overlapping_pairs, relax_overlaps, uniform_positions


def _all_pairs_overlap(pos, radii):
    d = np.linalg.norm(pos[:, None] - pos[None], axis=-1)
    ov = radii[:, None] + radii[None] - d
    np.fill_diagonal(ov, -np.inf)
    return ov


def test_the_cell_grid_finds_exactly_the_overlapping_pairs():
    rng = np.random.default_rng(4)
    radii = rng.uniform(0.8, 1.2, 300) * 70e-6
    pos = uniform_positions(radii, (0, 0, 0), (1.5e-3, 1.5e-3, 1.5e-3), rng)
    i, j, normal, overlap = overlapping_pairs(pos, radii)
    ov = _all_pairs_overlap(pos, radii)
    expect = {(a, b) for a, b in zip(*np.nonzero(np.triu(ov > 0, 1)))}
    assert set(zip(i.tolist(), j.tolist())) == expect and len(expect) > 50
    np.testing.assert_allclose(overlap, ov[i, j], rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(normal, axis=1), 1.0, rtol=1e-12)
    np.testing.assert_allclose(np.sum(normal * (pos[i] - pos[j]), axis=1), np.linalg.norm(pos[i] - pos[j], axis=1))


def test_an_overlapping_placement_relaxes_inside_the_box_and_deterministically():
    """300 spheres uniform in a box at solid fraction 0.45 (heavy overlaps): after relaxation no
    overlap with a neighbour or a wall exceeds RELAXED_OVERLAP d; the same input relaxes the same."""
    rng = np.random.default_rng(1)
    d, n = 140e-6, 300
    side = (n * np.pi * d**3 / 6 / 0.45) ** (1 / 3)
    radii = np.full(n, d / 2)
    hi = (side, side, side)
    start = uniform_positions(radii, (0, 0, 0), hi, rng)
    assert _all_pairs_overlap(start, radii).max() > 0.3 * d
    pos, iterations = relax_overlaps(start, radii, (0, 0, 0), hi)
    assert iterations > 10
    assert _all_pairs_overlap(pos, radii).max() <= RELAXED_OVERLAP * d
    assert np.all(pos - radii[:, None] >= -RELAXED_OVERLAP * d) and np.all(pos + radii[:, None] <= side + RELAXED_OVERLAP * d)
    again, _ = relax_overlaps(start, radii, (0, 0, 0), hi)
    assert np.array_equal(pos, again)


def test_a_placement_above_close_packing_cannot_relax():
    rng = np.random.default_rng(2)
    d, n = 140e-6, 200
    side = (n * np.pi * d**3 / 6 / 0.75) ** (1 / 3)  # above the densest packing of spheres
    radii = np.full(n, d / 2)
    start = uniform_positions(radii, (0, 0, 0), (side,) * 3, rng)
    with pytest.raises(InputError, match="did not relax"):
        relax_overlaps(start, radii, (0, 0, 0), (side,) * 3, max_iterations=300)
