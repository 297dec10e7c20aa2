"""The box value type and its conversions to the H5MD and LAMMPS conventions."""

import numpy as np
import pytest

from taichigran.model.box import Box


def test_conversions_round_trip():
    b = Box([0.0, 0.0, 1e-5], [1e-3, 2e-3, 3e-3])
    np.testing.assert_array_equal(b.edges, [1e-3, 2e-3, 3e-3 - 1e-5])
    np.testing.assert_array_equal(b.bounds(), [[0, 1e-3], [0, 2e-3], [1e-5, 3e-3]])
    back = Box.from_bounds(b.bounds())
    np.testing.assert_array_equal(back.lower, b.lower)
    np.testing.assert_array_equal(back.upper, b.upper)
    h = Box.from_h5md(edges=[1e-3, 1e-3, 1e-3], offset=[0.0, 0.0, 2e-5])
    np.testing.assert_array_equal(h.upper, [1e-3, 1e-3, 1e-3 + 2e-5])


def test_boxes_of_frames_index_to_one_box():
    lower = np.zeros((4, 3))
    lower[:, 2] = 1e-5 * np.arange(4)
    boxes = Box(lower, lower + 1e-3)
    assert len(boxes) == 4
    np.testing.assert_array_equal(boxes[2].lower, [0, 0, 2e-5])
    assert Box.from_bounds(boxes.bounds()).lower.shape == (4, 3)
    with pytest.raises(TypeError):
        len(boxes[0])
    with pytest.raises(ValueError, match="shape"):
        Box([0, 0], [1, 1])
