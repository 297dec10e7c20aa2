"""Where the sandbox's edits put spheres and which they take away (taichigran.sandbox.edits)."""

import numpy as np
import pytest

from taichigran.errors import InputError
from taichigran.sandbox import edits

BOX = np.array([1e-3, 1e-3, 1.5e-3])
R = 7e-5


def _bed(rng, n=40, top=5e-4):
    """n spheres of radius R at random below ``top`` (overlaps do not matter here)."""
    x = np.column_stack([rng.uniform(R, BOX[0] - R, n), rng.uniform(R, BOX[1] - R, n), rng.uniform(R, top - R, n)])
    v = rng.normal(0, 1e-3, (n, 3))
    return edits.Spheres(x, v, rng.normal(0, 10, (n, 3)), np.tile([1.0, 0, 0, 0], (n, 1)), np.full(n, R))


def test_spheres_come_into_the_container_frame():
    state = {"position": np.array([[1e-4, 2e-4, 3e-4]]), "velocity": np.array([[0.0, 0.0, 0.01]]),
             "angular_velocity": np.zeros((1, 3)), "orientation": np.array([[1.0, 0, 0, 0]]), "radius": np.array([R]),
             "container_offset_vector": np.array([0.0, 0.0, 2e-5]), "container_velocity_vector": np.array([0, 0, 0.004])}
    s = edits.Spheres.from_state(state)
    np.testing.assert_allclose(s.position, [[1e-4, 2e-4, 2.8e-4]], rtol=1e-14)
    np.testing.assert_allclose(s.velocity, [[0.0, 0.0, 0.006]], rtol=1e-14)


def test_poured_spheres_lie_above_the_bed_below_the_lid_apart_and_at_rest(rng):
    bed = _bed(rng)
    radii = np.full(25, R)
    out = edits.pour(bed, radii, BOX, BOX[2], rng)
    assert out.n == bed.n + 25
    np.testing.assert_array_equal(out.position[:bed.n], bed.position)  # the bed's ids and state kept
    new = out.position[bed.n:]
    assert np.all(new[:, 2] - R >= bed.top()) and np.all(new[:, 2] + R <= BOX[2])
    assert np.all(new[:, :2] >= R) and np.all(new[:, :2] <= BOX[:2] - R)
    d = np.linalg.norm(new[:, None] - new[None], axis=-1) + np.eye(25)
    assert d.min() >= 2 * R
    assert not out.velocity[bed.n:].any() and not out.angular_velocity[bed.n:].any()
    with pytest.raises(InputError, match="no room to pour 2000 spheres"):
        edits.pour(bed, np.full(2000, R), BOX, BOX[2], rng)


def test_an_intruder_on_the_floor_takes_the_place_of_the_spheres_it_overlaps(rng):
    bed = _bed(rng, n=200)
    radius = 3 * R
    out, index = edits.intruder(bed, radius, BOX, BOX[2], "bottom")
    assert index == out.n - 1 and out.radius[index] == radius
    c = out.position[index]
    np.testing.assert_allclose(c[:2], BOX[:2] / 2) and abs(c[2] - radius) < 1e-3 * radius
    others = out.position[:index]
    assert np.all(np.linalg.norm(others - c, axis=1) >= radius + R)
    removed = bed.n - (out.n - 1)
    assert removed == np.count_nonzero(np.linalg.norm(bed.position - c, axis=1) < radius + R) > 0
    top, _ = edits.intruder(bed, radius, BOX, BOX[2], "top")
    assert top.n == bed.n + 1 and top.position[-1, 2] - radius > bed.top()
    with pytest.raises(InputError, match="does not fit in the box"):
        edits.intruder(bed, 0.6e-3, BOX, BOX[2])
    with pytest.raises(InputError, match="below the lid"):
        edits.intruder(bed, radius, BOX, 6e-4, "top")


def test_regions_mark_the_spheres_whose_centres_lie_inside(rng):
    bed = _bed(rng)
    near = edits.inside_sphere(bed, bed.position[3], 2 * R)
    assert near[3] and near.sum() == np.count_nonzero(np.linalg.norm(bed.position - bed.position[3], axis=1) < 2 * R)
    inside = edits.inside_box(bed, [0, 0, 0], [5e-4, 1e-3, 1e-3])
    np.testing.assert_array_equal(inside, bed.position[:, 0] <= 5e-4)
    kept = bed.keep(~inside)
    assert kept.n == bed.n - inside.sum() and np.all(kept.position[:, 0] > 5e-4)
