"""The neighbour list's capacity bound: the Tammes angles it uses are those of the known optimal
configurations, and no packing, however dense, lists more partners than it allows."""

import itertools
import math

import numpy as np
import pytest

from taichigran.model.sizing import TAMMES_ANGLE, list_capacity

R = 70e-6  # the paper's spheres
SPARE = 2  # the slots list_capacity adds to its bound


def _min_angle_deg(directions):
    u = np.asarray(directions, dtype=float)
    u = u / np.linalg.norm(u, axis=1)[:, None]
    c = np.clip(u @ u.T, -1.0, 1.0)
    np.fill_diagonal(c, -1.0)
    return math.degrees(math.acos(c.max()))


def test_the_tammes_angles_are_those_of_the_optimal_polyhedra():
    g = (1.0 + math.sqrt(5.0)) / 2.0
    icosahedron = [p for a, b in itertools.product((-1, 1), repeat=2) for p in ((0, a, b * g), (a, b * g, 0), (b * g, 0, a))]
    octahedron = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]
    tetrahedron = [(1, 1, 1), (1, -1, -1), (-1, 1, -1), (-1, -1, 1)]
    assert _min_angle_deg(icosahedron) == pytest.approx(TAMMES_ANGLE[12], abs=1e-6)
    assert _min_angle_deg(octahedron) == pytest.approx(TAMMES_ANGLE[6], abs=1e-6)
    assert _min_angle_deg(tetrahedron) == pytest.approx(TAMMES_ANGLE[4], abs=1e-6)
    angles = [TAMMES_ANGLE[n] for n in sorted(TAMMES_ANGLE)]
    assert all(a >= b for a, b in zip(angles, angles[1:]))  # more points never lie farther apart


def test_the_paper_spheres_get_13_partners_plus_spare_slots():
    """Skin 0.03 d: partners are at least 56.8 degrees apart, more than 14 points can be (55.7),
    so at most 13; the cap-area bound alone allowed 16."""
    assert list_capacity(R, R, 0.03 * 2 * R) == 13 + SPARE
    assert list_capacity(R, R, 0.0) == 12 + SPARE  # touching only: the kissing number


@pytest.mark.parametrize("skin_d", [0.0, 0.03, 0.1, 0.3, 0.45, 0.8])
def test_no_lattice_packing_lists_more_partners_than_the_bound(skin_d):
    """FCC and HCP (the densest packings) and simple cubic, spheres touching: the partners within
    2 r + skin of a sphere never exceed the bound (without its spare slots)."""
    d = 2 * R
    cutoff = d + skin_d * d
    n = np.arange(-3, 4)
    cube = np.array(list(itertools.product(n, n, n)), dtype=float)
    fcc = cube[(cube.sum(axis=1) % 2) == 0] * (d / math.sqrt(2.0))
    hcp = [np.array([i + 0.5 * (j + k % 2), (j + (k % 2) / 3.0) * math.sqrt(3.0) / 2.0,
                     k * math.sqrt(2.0 / 3.0)]) * d for i, j, k in itertools.product(n, n, n)]
    hcp = np.array(hcp)
    hcp -= hcp[np.argmin(np.linalg.norm(hcp - hcp.mean(axis=0), axis=1))]
    bound = list_capacity(R, R, skin_d * d) - SPARE
    for lattice in (fcc, hcp, cube * d):
        r = np.linalg.norm(lattice, axis=1)
        listed = int(((r > 0.5 * d) & (r < cutoff)).sum())
        assert listed <= bound, (skin_d, listed, bound)
