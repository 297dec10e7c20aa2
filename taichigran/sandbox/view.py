"""The sandbox's 3D view, in numpy: where the box sits in the window, which sphere a click hits,
and which spheres can be seen at all (the others are not drawn).

The window draws the spheres with the whole window as GGUI's viewport, between the panel on the
left and the plots on the right; :func:`view_camera` moves a camera fitted to that middle strip
sideways so that the box appears centred in it. :func:`click_ray` and :func:`first_hit` use
the same camera and pixels (:class:`taichigran.render.camera.Camera`: x right, y down from the
top-left corner).

A software renderer (Mesa's lavapipe) shades every pixel of every sphere drawn, hidden or not:
its time grows with the spheres' area on screen, most of them inside the bed.
:func:`front_layer` keeps the spheres that may be seen: those within a few diameters of the
nearest sphere surface around their line of sight, on a grid of the image whose cells are a
sphere's projected radius (a sphere covers its centre's cell and the eight around it).
"""

from __future__ import annotations

import math

import numpy as np

from ..render.camera import Camera, fit_camera

#: how deep behind the nearest sphere of its patch of the image [in mean diameters] a sphere is
#: still drawn (gaps between the spheres of a loose bed let one see about that far in)
FRONT_DEPTH = 2.5


def view_camera(view: str, lower, upper, width: int, height: int, left: float, right: float,
                fov: float = 30.0, orbit=(0.0, 0.0, 1.0)) -> Camera:
    """A camera for a window of width x height pixels showing the box [lower, upper] [m] centred
    in the strip between the fractions ``left`` and ``right`` of the width, fitted to the strip,
    after ``orbit`` = (d_azimuth, d_elevation, zoom) (:meth:`Camera.orbit`)."""
    strip = (right - left) * width / height
    camera = fit_camera(view, lower, upper, strip, fov=fov)
    d_az, d_el, zoom = orbit
    if d_az or d_el or zoom != 1.0:
        camera = camera.orbit(d_azimuth=d_az, d_elevation=d_el, zoom=zoom)
    return shifted(camera, 0.5 * (left + right), width, height)


def shifted(camera: Camera, center: float, width: int, height: int) -> Camera:
    """The camera moved sideways so that its target appears at the fraction ``center`` of the
    image width (instead of the middle)."""
    right, _, _ = camera.basis()
    tan_h = math.tan(math.radians(camera.fov) / 2) * width / height
    offset = -(2.0 * center - 1.0) * camera.distance * tan_h
    move = offset * right
    return Camera(eye=tuple(np.asarray(camera.eye) + move), target=tuple(np.asarray(camera.target) + move),
                  up=camera.up, fov=camera.fov)


def click_ray(camera: Camera, x: float, y: float, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """(origin (3,), unit direction (3,)) of the line of sight through pixel (x, y) (x right,
    y down from the top-left corner)."""
    right, up, forward = camera.basis()
    tan_v = math.tan(math.radians(camera.fov) / 2)
    tan_h = tan_v * width / height
    a = (2.0 * x / width - 1.0) * tan_h
    b = (1.0 - 2.0 * y / height) * tan_v
    d = forward + a * right + b * up
    return np.asarray(camera.eye, float), d / np.linalg.norm(d)


def first_hit(origin, direction, position, radius, candidates=None) -> int | None:
    """The index of the first sphere (position (N,3), radius (N,) [m]) the ray hits, among
    ``candidates`` ((N,) bool, default all); None when it misses them all."""
    q = np.asarray(position, float) - np.asarray(origin, float)
    b = q @ np.asarray(direction, float)
    disc = b * b - (np.einsum("ij,ij->i", q, q) - np.asarray(radius, float) ** 2)
    hit = (disc >= 0) & (b > 0)
    if candidates is not None:
        hit &= np.asarray(candidates, bool)
    if not hit.any():
        return None
    t = np.where(hit, b - np.sqrt(np.where(hit, disc, 0.0)), np.inf)
    return int(np.argmin(t))


def front_layer(position, radius, camera: Camera, width: int, height: int, candidates=None) -> np.ndarray:
    """(N,) bool: the spheres to draw, those that may be seen from ``camera`` (see the module
    docstring); ``candidates``: the spheres to consider (default all, e.g. those a cut keeps)."""
    position = np.asarray(position, float)
    radius = np.asarray(radius, float)
    n = len(radius)
    keep = np.zeros(n, bool)
    idx = np.arange(n) if candidates is None else np.nonzero(candidates)[0]
    if not len(idx):
        return keep
    pixels, depth = camera.project(position[idx], width, height)
    front = depth > 0
    if not front.all():
        keep[idx[~front]] = False
        idx, pixels, depth = idx[front], pixels[front], depth[front]
        if not len(idx):
            return keep
    r = radius[idx]
    tan_v = math.tan(math.radians(camera.fov) / 2)
    r_px = r / (depth * tan_v) * 0.5 * height  # the projected radius [pixels]
    cell = max(1.0, float(np.median(r_px)))
    ij = np.floor(pixels / cell).astype(np.int64)
    ij -= ij.min(axis=0)
    nx = int(ij[:, 0].max()) + 3
    key = (ij[:, 1] + 1) * nx + ij[:, 0] + 1
    cells = int(key.max()) + nx + 2
    nearest = np.full(cells, np.inf)
    np.minimum.at(nearest, key, depth - r)  # the nearest sphere surface centred in each cell
    around = nearest.copy()  # a sphere covers the cells around its centre's (a cell is its projected radius)
    for shift in (-1, 1, -nx, nx, -nx - 1, -nx + 1, nx - 1, nx + 1):
        around = np.minimum(around, np.roll(nearest, shift))
    limit = around[key] + FRONT_DEPTH * 2.0 * float(np.mean(r))
    keep[idx] = depth - r <= limit
    return keep
