"""The sandbox's view in numpy (taichigran.sandbox.view): the box centred between the panel and
the plots, a click's ray hits the sphere drawn under it, and only spheres that may be seen are
drawn (none hidden behind the front layer of a dense block, every one of a single layer)."""

import numpy as np

from taichigran.sandbox import view

W, H = 1280, 800


def _block(n_side=12, r=1.0):
    """A simple cubic block of n_side^3 touching spheres of radius r."""
    g = (np.arange(n_side) + 0.5) * 2 * r
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    return x, np.full(len(x), r), np.full(3, 2 * r * n_side)


def test_the_box_appears_centred_in_the_strip_between_panel_and_plots():
    x, r, box = _block()
    camera = view.view_camera("iso", np.zeros(3), box, W, H, 0.26, 0.70)
    (px, py), = camera.project([box / 2], W, H)[0]
    assert abs(px - 0.48 * W) < 1.0 and abs(py - H / 2) < 1.0
    corners = np.array([[a, b, c] for a in (0, box[0]) for b in (0, box[1]) for c in (0, box[2])])
    pixels, _ = camera.project(corners, W, H)
    assert pixels[:, 0].min() > 0.26 * W and pixels[:, 0].max() < 0.70 * W  # the whole box in the strip


def test_a_click_hits_the_nearest_sphere_on_its_line_of_sight():
    x, r, box = _block(4)
    camera = view.view_camera("iso", np.zeros(3), box, W, H, 0.26, 0.70, orbit=(20.0, -10.0, 1.2))
    for i in (0, 17, 63):
        pixels, depth = camera.project(x, W, H)
        origin, direction = view.click_ray(camera, *pixels[i], W, H)
        np.testing.assert_allclose(np.cross(direction, x[i] - origin), 0.0, atol=1e-9 * np.linalg.norm(x[i]))
        hit = view.first_hit(origin, direction, x, r)
        assert depth[hit] <= depth[i] + 1e-12  # it, or a sphere in front of it
        only = np.zeros(len(r), bool)
        only[i] = True
        assert view.first_hit(origin, direction, x, r, candidates=only) == i
    origin, direction = view.click_ray(camera, 5.0, 5.0, W, H)  # a corner of the window: nothing there
    assert view.first_hit(origin, direction, x, r) is None


def test_the_front_layer_drops_hidden_spheres_and_keeps_a_single_layer():
    x, r, box = _block(12)
    camera = view.view_camera("iso", np.zeros(3), box, W, H, 0.26, 0.70)
    keep = view.front_layer(x, r, camera, W, H)
    inner = np.all((x > 2 * 3.5) & (x < box - 2 * 3.5), axis=1)  # more than 3 spheres deep on every side
    assert inner.any() and not keep[inner].any()
    outer = np.any((x < 2.0) | (x > box - 2.0), axis=1)
    faces = outer & (x[:, 2] > box[2] - 2.0)  # the top layer faces the camera: every sphere drawn
    assert keep[faces].all()
    assert keep.sum() < 0.6 * len(r)
    layer = x[x[:, 2] < 2.0]
    assert view.front_layer(layer, np.ones(len(layer)), camera, W, H).all()
    cut = x[:, 1] < box[1] / 2  # a cut keeps half: its face is drawn
    keep_cut = view.front_layer(x, r, camera, W, H, candidates=cut)
    assert not keep_cut[~cut].any() and keep_cut[cut & (x[:, 1] > box[1] / 2 - 2.0)].sum() > 0
