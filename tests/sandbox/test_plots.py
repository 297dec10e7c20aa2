"""The sandbox's plot data: ring buffers of samples and the canvas polylines drawn from them."""

import numpy as np

from taichigran.app.plots import History, polyline_segments, value_range


def test_history_keeps_the_last_samples_oldest_first():
    h = History(("a", "b"), capacity=4)
    assert len(h) == 0 and np.isnan(h.latest("a"))
    for k in range(6):
        h.append(0.1 * k, a=k, b=-k)
    assert len(h) == 4
    np.testing.assert_allclose(h.time, [0.2, 0.3, 0.4, 0.5])
    np.testing.assert_array_equal(h.values("a"), [2, 3, 4, 5])
    np.testing.assert_array_equal(h.values("b"), [-2, -3, -4, -5])
    assert h.latest("b") == -5
    h.clear()
    assert len(h) == 0 and h.time.shape == (0,)


def test_polyline_pairs_segment_ends_inside_the_rectangle():
    seg = polyline_segments([0.0, 1.0, 3.0], [0.5, 1.0, np.nan], (0.1, 0.2), (0.3, 0.6), (0.0, 1.0))
    # the NaN sample is left out: one segment from (t=0, y=0.5) to (t=1, y=1)
    np.testing.assert_allclose(seg, [[0.1, 0.4], [0.3, 0.6]], atol=1e-7)
    seg = polyline_segments([0.0, 1.0, 2.0], [0.0, 2.0, 1.0], (0.0, 0.0), (1.0, 1.0), (0.0, 1.0))
    assert seg.shape == (4, 2) and seg.dtype == np.float32
    np.testing.assert_allclose(seg, [[0, 0], [0.5, 1.0], [0.5, 1.0], [1.0, 1.0]])  # clipped to the range
    assert polyline_segments([1.0], [1.0], (0, 0), (1, 1), (0, 1)).shape == (0, 2)


def test_value_range_pads_and_keeps_a_minimum_span():
    lo, hi = value_range(np.array([0.58, 0.60]), np.array([np.nan, 0.62]), pad=0.0)
    assert (lo, hi) == (0.58, 0.62)
    lo, hi = value_range(np.array([0.6, 0.6]), min_span=0.01, pad=0.0)
    np.testing.assert_allclose([lo, hi], [0.595, 0.605])
    assert value_range(np.array([np.nan])) == (0.0, 1.0)
