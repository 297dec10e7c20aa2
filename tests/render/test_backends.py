"""Both back-ends against geometry computed independently in numpy: image size, the sphere seen at
each projected centre, background where no ray hits, depth order, cut planes."""

import numpy as np
import pytest

from taichigran.render.camera import Camera, fit_camera
from taichigran.render.scene import Scene, parse_cut

from support.render_fixtures import BACKGROUND, BOX, KNOWN_COLOR, KNOWN_POSITION, KNOWN_RADIUS, known_scene

BG = np.round(np.array(BACKGROUND) * 255).astype(np.uint8)


def nearest_hit(camera: Camera, width: int, height: int, position, radius):
    """Per pixel (height, width): index of the nearest sphere its centre ray hits (-1: none) and the
    distance [pixels] from the pixel centre to the nearest silhouette edge of any sphere."""
    right, up, forward = camera.basis()
    tan_v = np.tan(np.radians(camera.fov) / 2)
    tan_h = tan_v * width / height
    x = ((np.arange(width) + 0.5) / width * 2 - 1) * tan_h
    y = (1 - (np.arange(height) + 0.5) / height * 2) * tan_v
    d = forward + x[None, :, None] * right + y[:, None, None] * up
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    q = np.asarray(position) - np.asarray(camera.eye)  # (N,3)
    b = np.einsum("hwk,nk->hwn", d, q)
    perp2 = np.sum(q * q, axis=1)[None, None, :] - b * b
    h = np.asarray(radius)[None, None, :] ** 2 - perp2
    t = np.where(h >= 0, b - np.sqrt(np.maximum(h, 0)), np.inf)
    hit = np.where(np.isfinite(t).any(axis=-1), np.argmin(t, axis=-1), -1)
    # distance to the silhouette in pixels: angular offset beyond the sphere's angular radius
    dist = np.linalg.norm(q, axis=1)
    angle_centre = np.arccos(np.clip(b / dist[None, None, :], -1, 1))
    angle_radius = np.arcsin(np.clip(np.asarray(radius) / dist, 0, 1))
    pixels_per_radian = 0.5 * height / tan_v
    edge = (np.abs(angle_centre - angle_radius[None, None, :]) * pixels_per_radian).min(axis=-1)
    return hit, edge


def near_box_edges(camera: Camera, width: int, height: int, scene: Scene, margin: float = 3.0):
    """(height, width) mask of the pixels within ``margin`` pixels of a projected box edge."""
    ys, xs = np.mgrid[0:height, 0:width] + 0.5
    mask = np.zeros((height, width), bool)
    for a, b in scene.box_segments():
        (pa, pb), _ = camera.project(np.array([a, b]), width, height)
        ab = pb - pa
        s = np.clip(((xs - pa[0]) * ab[0] + (ys - pa[1]) * ab[1]) / max(ab @ ab, 1e-12), 0, 1)
        mask |= np.hypot(xs - pa[0] - s * ab[0], ys - pa[1] - s * ab[1]) < margin
    return mask


def classify(image, palette):
    """Index of the palette colour (N,3) closest in direction to each pixel (H,W,3) colour."""
    v = image.astype(float) / 255.0
    v /= np.linalg.norm(v, axis=-1, keepdims=True) + 1e-12
    p = palette / np.linalg.norm(palette, axis=-1, keepdims=True)
    return np.argmax(v @ p.T, axis=-1)


@pytest.mark.parametrize("size", [(160, 120), (96, 160)])
def test_image_size_and_sphere_colours(renderer, size):
    width, height = size
    scene = known_scene()
    camera = fit_camera("iso", scene.box_lower, scene.box_upper, width / height)
    image = renderer.render(scene, camera, width, height)
    assert image.shape == (height, width, 3) and image.dtype == np.uint8

    # the pixel at each projected centre shows that sphere's colour (nearest by hue among all)
    hit, gap = nearest_hit(camera, width, height, KNOWN_POSITION, KNOWN_RADIUS)
    pix, _ = camera.project(KNOWN_POSITION, width, height)
    kind = classify(image, KNOWN_COLOR)
    for i, (x, y) in enumerate(pix):
        row, col = int(y), int(x)
        if hit[row, col] == i:  # visible at its centre (not hidden by a nearer sphere)
            assert kind[row, col] == i, f"sphere {i} at pixel ({col}, {row}) rendered as {image[row, col]}"
            assert not np.array_equal(image[row, col], BG)
    assert (hit[pix[:, 1].astype(int), pix[:, 0].astype(int)] >= 0).sum() >= 4

    # every pixel away from silhouette edges and box edges has the colour of the nearest sphere
    # its ray hits, or exactly the background where it hits none
    clear = (gap > 1.5) & ~near_box_edges(camera, width, height, scene)
    inside = clear & (hit >= 0)
    assert inside.sum() > 100
    assert np.mean(kind[inside] == hit[inside]) > 0.99
    outside = clear & (hit < 0)
    assert outside.sum() > 1000
    assert np.all(image[outside] == BG)


def test_nearer_sphere_hides_the_farther(renderer):
    width, height = 120, 120
    camera = Camera(eye=(0.5e-3, -3e-3, 0.5e-3), target=(0.5e-3, 0.5e-3, 0.5e-3), fov=20.0)
    # two spheres on the viewing axis, the red one in front, partly overlapping the blue one
    position = np.array([[0.5e-3, 0.3e-3, 0.5e-3], [0.55e-3, 0.7e-3, 0.5e-3]])
    radius = np.array([0.1e-3, 0.15e-3])
    color = np.array([[0.9, 0.1, 0.1], [0.1, 0.1, 0.9]])
    scene = Scene(position, radius, color, (0, 0, 0), (BOX, BOX, BOX))
    image = renderer.render(scene, camera, width, height)
    hit, gap = nearest_hit(camera, width, height, position, radius)
    kind = classify(image, color)
    both = (gap > 1.5) & (hit >= 0)
    assert (hit[both] == 0).sum() > 50 and (hit[both] == 1).sum() > 50
    assert np.mean(kind[both] == hit[both]) > 0.99
    # the centre pixel: red in front (swapping the draw order changes nothing)
    swapped = Scene(position[::-1], radius[::-1], color[::-1], (0, 0, 0), (BOX, BOX, BOX))
    assert np.array_equal(renderer.render(swapped, camera, width, height)[60, 60], image[60, 60])
    assert kind[60, 60] == 0


def test_cut_plane_removes_spheres_on_its_positive_side(renderer):
    width, height = 160, 120
    scene = known_scene()
    cut = parse_cut("x=0.5e-3")  # removes spheres 1 and 3 (x = 0.75 mm); 0, 2, 4 stay (x <= 0.5 mm)
    cut_scene = scene.cut([cut])
    assert cut_scene.n == 3
    camera = fit_camera("front", scene.box_lower, scene.box_upper, width / height)
    full, cut_image = renderer.render(scene, camera, width, height), renderer.render(cut_scene, camera, width, height)
    hit, gap = nearest_hit(camera, width, height, cut_scene.position, cut_scene.radius)
    pix, _ = camera.project(KNOWN_POSITION, width, height)
    edges = near_box_edges(camera, width, height, scene)
    for i, (x, y) in enumerate(pix):
        row, col = int(y), int(x)
        if i in (1, 3):  # removed: background (or whatever remaining sphere is behind it)
            if hit[row, col] < 0 and not edges[row, col]:
                assert np.array_equal(cut_image[row, col], BG)
            assert not np.array_equal(cut_image[row, col], full[row, col])
        elif hit[row, col] >= 0:
            assert classify(cut_image[row:row + 1, col:col + 1], KNOWN_COLOR)[0, 0] == i
    other = parse_cut("x<0.5e-3")
    assert set(np.flatnonzero(other.keep(KNOWN_POSITION))) == {1, 3, 4}


def test_empty_scene_is_background_and_box(renderer):
    scene = Scene(np.zeros((0, 3)), np.zeros(0), np.zeros((0, 3)), (0, 0, 0), (BOX, BOX, BOX))
    camera = fit_camera("iso", scene.box_lower, scene.box_upper, 1.0)
    image = renderer.render(scene, camera, 64, 64)
    edges = near_box_edges(camera, 64, 64, scene, margin=2.0)
    assert np.all(image[~edges] == BG)
    assert (image[edges] != BG).any(axis=-1).sum() > 40  # the wireframe is drawn
