"""Colour values, coordination counts, colour ranges and the camera fit, against hand-computed cases."""

import numpy as np
import pytest

from taichigran.errors import InputError
from taichigran.model.box import Box
from taichigran.render.camera import VIEWS, fit_camera, parse_view
from taichigran.render.colors import color_values, coordination, display_unit, value_range
from taichigran.render.frames import Frame
from taichigran.render.scene import box_segments, parse_cut


def test_coordination_of_a_simple_cubic_lattice():
    d = 1.0e-4
    g = np.arange(3) * d
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    counts = coordination(pos, np.full(len(pos), d / 2))
    # touching neighbours on the lattice: 3 at a corner, 4 on an edge, 5 on a face, 6 inside
    faces_touching = np.sum((pos == 0) | (pos == 2 * d), axis=1)  # how many outer faces the site is on
    assert np.array_equal(counts, 6 - faces_touching)
    # 2 % apart counts (within 1.02 (r_i + r_j)), 3 % apart does not
    assert np.array_equal(coordination(pos * 1.019, np.full(len(pos), d / 2)), counts)
    assert np.all(coordination(pos * 1.03, np.full(len(pos), d / 2)) == 0)


def test_coordination_matches_brute_force_polydisperse():
    rng = np.random.default_rng(3)
    pos = rng.uniform(0, 1e-3, (400, 3))
    radius = rng.uniform(2e-5, 6e-5, 400)
    dist = np.linalg.norm(pos[:, None] - pos[None], axis=-1)
    brute = ((dist < 1.02 * (radius[:, None] + radius[None])) & ~np.eye(400, dtype=bool)).sum(axis=1)
    assert brute.sum() > 100
    assert np.array_equal(coordination(pos, radius), brute)


def _frame(**kw):
    base = dict(position=np.array([[1e-3, 2e-3, 3e-3], [0.0, 0.0, 1e-3]]), radius=np.full(2, 1e-4),
                box=Box([0.0, 0.0, 2e-5], [4e-3, 4e-3, 4.02e-3]),
                velocity=np.array([[0.0, 0.0, 0.5], [3e-3, 4e-3, 0.5]]),
                angular_velocity=np.array([[1.0, -2.0, 2.0], [0.0, 3.0, 0.0]]), container_velocity=0.5)
    base.update(kw)
    return Frame(**base)


def test_color_values_by_hand():
    f = _frame()
    assert np.allclose(color_values("height", f), [3e-3 - 2e-5, 1e-3 - 2e-5])
    assert np.allclose(color_values("speed", f), [0.0, 5e-3])  # container velocity subtracted
    assert np.allclose(color_values("spin", f), [3.0, 3.0])
    assert np.allclose(color_values("omega_y", f), [-2.0, 3.0])
    # displacement from a reference: the container's own shift (2e-5 -> 5e-5) does not count
    moved = _frame(position=f.position + [[3e-6, 4e-6, 3e-5], [0, 0, 3e-5]], box=Box([0.0, 0.0, 5e-5], [4e-3, 4e-3, 4.05e-3]))
    assert np.allclose(color_values("displacement", moved, reference=f), [5e-6, 0.0])
    # horizontal shaking moves the container along x (box/offset (u, 0, 0)): that shift does not count either
    side = _frame(position=f.position + [[3e-5 + 3e-6, 4e-6, 0.0], [3e-5, 0, 0]],
                  box=Box([3e-5, 0.0, 2e-5], [4.03e-3, 4e-3, 4.02e-3]))
    assert np.allclose(color_values("displacement", side, reference=f), [5e-6, 0.0], rtol=1e-9, atol=1e-15)
    assert np.array_equal(color_values("coordination", f), [0.0, 0.0])
    with pytest.raises(InputError, match="velocity"):
        color_values("speed", _frame(velocity=None))
    with pytest.raises(InputError, match="colour mode"):
        color_values("temperature", f)


def test_value_ranges_and_units():
    assert value_range("height", [np.array([1.0, 3.0]), np.array([2.0])]) == (1.0, 3.0)
    lo, hi = value_range("omega_y", np.linspace(-5, 2, 101))
    assert lo == -hi and hi == pytest.approx(np.percentile(np.abs(np.linspace(-5, 2, 101)), 99))
    assert value_range("speed", np.zeros(10)) == (0.0, 1.0)
    assert display_unit("m", 0.0, 2e-3) == (1e3, "mm")
    assert display_unit("m", 0.0, 5e-6) == (1e6, "µm")
    assert display_unit("m/s", 0.0, 0.02) == (1e3, "mm/s")
    assert display_unit("rad/s", 0.0, 0.02) == (1.0, "rad/s")


@pytest.mark.parametrize("view", list(VIEWS) + ["30,45"])
@pytest.mark.parametrize("aspect", [16 / 9, 0.6])
def test_fit_camera_frames_the_box(view, aspect):
    lower, upper = np.array([0.0, 0.0, 1e-5]), np.array([4e-3, 3e-3, 4.01e-3])
    cam = fit_camera(view, lower, upper, aspect, margin=0.06)
    width, height = int(round(400 * aspect)), 400
    corners = box_segments(lower, upper).reshape(-1, 3)
    pix, depth = cam.project(corners, width, height)
    assert np.all(depth > 0)
    assert np.all(pix >= -1e-6) and np.all(pix[:, 0] <= width + 1e-6) and np.all(pix[:, 1] <= height + 1e-6)
    # tight: some corner touches the margin (6 % of the half-size) on one axis
    rel = np.abs(pix - [width / 2, height / 2]) / [width / 2, height / 2]
    assert rel.max() == pytest.approx(0.94, abs=1e-6)
    centre, _ = cam.project(0.5 * (lower + upper), width, height)
    assert np.allclose(centre, [width / 2, height / 2])


def test_views_and_cuts_parse():
    assert parse_view("front") == (-90.0, 0.0)
    assert parse_view("10,-20") == (10.0, -20.0)
    for bad in ("diagonal", "1,2,3", "0,95"):
        with pytest.raises(InputError):
            parse_view(bad)
    c = parse_cut("z=1.5e-3")
    assert (c.axis, c.value, c.keep_below) == (2, 1.5e-3, True)
    assert parse_cut(" y < 0.002 ").keep_below is False
    for bad in ("w=1", "x=", "x=abc", "x=inf", "x~1"):
        with pytest.raises(InputError):
            parse_cut(bad)
