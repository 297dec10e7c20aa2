"""Packing fractions of lattices of known phi, and the exact solid-fraction profile."""

import numpy as np
import pytest

from taichigran.analysis import PackingFraction, SolidFractionProfile, packing_fraction_centers, packing_fraction_surfaces
from taichigran.model.box import Box

D = 140e-6
R = D / 2


def simple_cubic(nx, ny, nz, a=D):
    i, j, k = np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij")
    return (np.stack([i, j, k], axis=-1).reshape(-1, 3) + 0.5) * a


def fcc(n_cells, n_layers_cells, a):
    basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    i, j, k = np.meshgrid(np.arange(n_cells), np.arange(n_cells), np.arange(n_layers_cells), indexing="ij")
    cells = np.stack([i, j, k], axis=-1).reshape(-1, 1, 3)
    return ((cells + basis[None]).reshape(-1, 3) + 0.25) * a


def test_simple_cubic_lattice_all_three_definitions():
    n, m = 5, 40
    pos = simple_cubic(n, n, m)
    v = len(pos) * np.pi / 6 * D**3
    # (a) centres' bounding box: (n-1) a x (n-1) a x (m-1) a
    assert packing_fraction_centers(pos, R) == pytest.approx(v / ((n - 1) ** 2 * (m - 1) * D**3), rel=1e-12)
    # (b) surfaces' bounding box: n a x n a x m a -> pi/6 exactly
    assert packing_fraction_surfaces(pos, R) == pytest.approx(np.pi / 6, rel=1e-12)
    # (c) bulk plateau of the z-profile, container = the lattice's cell boundaries
    pf = PackingFraction().compute(pos, np.full(len(pos), R), box=Box([0, 0, 0], [n * D, n * D, 2 * m * D]))
    assert pf.bulk == pytest.approx(np.pi / 6, rel=1e-3)
    z1, z2 = pf.bulk_range
    assert z1 == pytest.approx(3 * D) and z2 == pytest.approx(m * D - 3 * D, abs=0.2 * D)
    assert pf.bulk_error < 0.01
    # a sequence of frames gives arrays
    pf2 = PackingFraction().compute(np.stack([pos, pos * 1.01]), R)
    assert pf2.centers.shape == (2,) and pf2.centers[1] < pf2.centers[0]


def test_fcc_lattice_bulk_is_pi_over_3_sqrt2():
    a = np.sqrt(2) * D  # touching spheres
    n, layers = 4, 20
    pos = fcc(n, layers, a)
    lo, hi = [0, 0, 0], [n * a, n * a, (layers + 2) * a]
    pf = PackingFraction().compute(pos, R, box=Box(lo, hi))
    assert pf.bulk == pytest.approx(np.pi / (3 * np.sqrt(2)), rel=1e-3)


def test_profile_is_exact_sphere_slab_volumes():
    pos = np.array([[0.5e-3, 0.5e-3, 0.3e-3], [0.2e-3, 0.7e-3, 0.41e-3]])
    r = np.array([70e-6, 50e-6])
    prof = SolidFractionProfile(bin_width=7e-6).compute(pos, r, box=Box([0, 0, 0], [1e-3, 1e-3, 1e-3]))
    area = 1e-6
    total = np.sum(prof.solid_fraction) * area * 7e-6
    assert total == pytest.approx(np.sum(4 / 3 * np.pi * r**3), rel=1e-12)
    # a bin inside the first sphere only: pi int (r^2 - u^2) du over the bin / (A dz)
    edges = np.asarray(prof.bin_edges)
    k = np.searchsorted(edges, 0.28e-3) - 1
    u0, u1 = edges[k] - 0.3e-3, edges[k + 1] - 0.3e-3
    expected = np.pi * ((r[0] ** 2 * u1 - u1**3 / 3) - (r[0] ** 2 * u0 - u0**3 / 3)) / (area * 7e-6)
    assert prof.solid_fraction[k] == pytest.approx(expected, rel=1e-9)
    assert prof.solid_volume_between(0, 1e-3) == pytest.approx(total, rel=1e-12)


def test_a_shallow_bed_still_has_a_plateau_and_empty_input_fails():
    pos = simple_cubic(6, 6, 4)
    pf = PackingFraction().compute(pos, R, box=Box([0, 0, 0], [6 * D, 6 * D, 10 * D]))
    assert np.isfinite(pf.bulk) and 0.3 < pf.bulk < 0.8
    from taichigran.errors import InputError

    with pytest.raises(InputError):
        packing_fraction_centers(np.zeros((0, 3)), R)


def one_layer(n=150, spacing=1.05 * D):
    """n sphere centres on a square grid in the plane z = R (a one-layer bed)."""
    side = int(np.ceil(np.sqrt(n)))
    i, j = np.meshgrid(np.arange(side), np.arange(side), indexing="ij")
    xy = (np.stack([i, j], axis=-1).reshape(-1, 2)[:n] + 0.5) * spacing
    return np.column_stack([xy, np.full(n, R)])


def test_a_one_layer_bed_has_no_centres_packing_fraction_and_says_why():
    from taichigran.analysis.packing import UNDEFINED_REASONS

    pos = one_layer()
    box = Box(np.zeros(3), np.full(3, 0.00169))
    with np.errstate(all="raise"):  # no division by zero on the way
        pf = PackingFraction().compute(pos, R, box)
        series = packing_fraction_centers(np.stack([pos, pos + [0, 0, 0.1 * D]]), R)
    assert np.isnan(pf.centers) and np.isnan(series).all()
    assert np.isfinite(pf.surfaces) and 0 < pf.surfaces < 1
    assert "one-layer" in UNDEFINED_REASONS["centers"]
    pos[0, 2] += D  # a second layer: defined again
    assert np.isfinite(packing_fraction_centers(pos, R))


def test_core_region_counts_centres_exactly_on_lattices():
    from taichigran.analysis import packing_fraction_in_region

    # simple cubic: a region made of whole cells holds one centre per cell -> pi/6
    pos = simple_cubic(10, 10, 10)
    assert packing_fraction_in_region(pos, R, [2 * D, 3 * D, 1 * D], [8 * D, 7 * D, 9 * D]) == pytest.approx(np.pi / 6, rel=1e-12)
    # FCC of touching spheres: 4 centres per cubic cell -> pi / (3 sqrt 2)
    a = np.sqrt(2) * D
    pos = fcc(6, 6, a)
    assert packing_fraction_in_region(pos, R, [a, a, a], [5 * a, 4 * a, 5 * a]) == pytest.approx(np.pi / (3 * np.sqrt(2)), rel=1e-12)
    # a region without volume
    assert np.isnan(packing_fraction_in_region(pos, R, [a, a, a], [a, 4 * a, 5 * a]))


def test_core_ignores_side_wall_layers_that_lower_the_bulk():
    n, m = 12, 30
    pos = simple_cubic(n, n, m)
    box = Box([0, 0, 0], [n * D, n * D, 2 * m * D])
    full = PackingFraction().compute(pos, R, box=box)
    assert full.core == pytest.approx(np.pi / 6, rel=0.02)
    # thin the outermost ring of columns (a loose wall layer): the bulk drops, the core does not
    ring = (pos[:, 0] < D) | (pos[:, 0] > (n - 1) * D) | (pos[:, 1] < D) | (pos[:, 1] > (n - 1) * D)
    keep = ~ring | (np.arange(len(pos)) % 2 == 0)
    thinned = PackingFraction().compute(pos[keep], R, box=box)
    assert thinned.bulk < full.bulk - 0.02
    assert thinned.core == pytest.approx(full.core, rel=1e-12)
    # a box too narrow for a core (less than 2 d left across) gives NaN
    narrow = PackingFraction().compute(simple_cubic(7, 7, m), R, box=Box([0, 0, 0], [7 * D, 7 * D, 2 * m * D]))
    assert np.isnan(narrow.core) and np.isfinite(narrow.bulk)


def test_the_solid_volume_below_equals_the_dense_sum_over_every_sphere():
    """The cumulative form (whole spheres by their tops, caps only where a height cuts a sphere)
    against the plain sum of every sphere's clipped cap at every height."""
    from taichigran.analysis.packing import solid_volume_below

    rng = np.random.default_rng(0)
    zc, r = rng.uniform(0, 3e-3, 3000), rng.uniform(60e-6, 80e-6, 3000)
    z = np.concatenate([np.linspace(-1e-4, 3.2e-3, 97), zc[:5] + r[:5], zc[5:10] - r[5:10], zc[10:15]])
    u = np.clip(z[:, None] - zc[None, :], -r[None, :], r[None, :])
    dense = (np.pi * (r**2 * u - u**3 / 3.0 + 2.0 / 3.0 * r**3)).sum(axis=1)
    got = solid_volume_below(z, zc, r)
    np.testing.assert_allclose(got, dense, rtol=1e-12, atol=1e-14 * dense.max())
    assert got[0] == 0.0 and got[96] == pytest.approx(np.sum(4 / 3 * np.pi * r**3), rel=1e-12)
    assert solid_volume_below(z[:12].reshape(3, 4), zc, r).shape == (3, 4)
