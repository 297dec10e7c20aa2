"""The sandbox's plots (taichigran.sandbox.plots): ring buffers of samples, axis limits that grow
with room to spare, the MSD lag curves of the on-the-fly accumulator, and an image whose curves
move at every redraw while its axes are drawn again only when their limits change."""

import numpy as np

from taichigran.sandbox.plots import History, LivePlots, grown_limits, msd_curves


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


def test_limits_hold_the_values_keep_while_they_fit_and_grow_with_room():
    lo, hi = grown_limits([0.58, 0.60, np.nan])
    assert lo <= 0.58 and hi >= 0.60 and hi - lo < 0.1
    assert grown_limits([0.59], (lo, hi)) == (lo, hi)  # still holds them: kept (no new axes)
    t0, t1 = grown_limits([0.0, 1.0], grow=0.3)
    assert t0 <= 0.0 and t1 >= 1.3
    assert grown_limits([0.0, 1.2], (t0, t1)) == (t0, t1)
    assert grown_limits([0.0, 5.0], (t0, t1))[1] >= 5.0
    a, b = grown_limits([3e-7, 2e-3], log=True)
    assert (a, b) == (1e-7, 1e-2)
    assert grown_limits([], (2.0, 3.0)) == (2.0, 3.0) and grown_limits([-1.0], log=True) == (1e-3, 1.0)


class _Accumulator:
    waiting_times = np.array([0.0, 0.1])
    lags = np.array([1e-3, 1e-2, 1e-1])
    means = {"translational": np.array([[1e-12, 4e-12, np.nan], [np.nan, np.nan, np.nan]])}


def test_msd_curves_are_the_lags_reached_so_far_over_d_squared():
    curves = msd_curves(_Accumulator(), diameter=1e-6)
    assert [c[0] for c in curves] == [0.0, 0.1]
    np.testing.assert_array_equal(curves[0][1], [1e-3, 1e-2])
    np.testing.assert_allclose(curves[0][2], [1.0, 4.0])
    assert len(curves[1][1]) == 0 and msd_curves(None, 1.0) == []


def test_the_curves_move_on_an_image_whose_axes_are_drawn_again_only_when_needed():
    plots = LivePlots(capacity=50, profile_share=0.0, draw_share=0.0)
    for k in range(10):
        plots.phi.append(0.01 * k, centers=0.55 + 0.001 * k, bulk=0.6)
        plots.energy.append(0.01 * k, ratio=10.0 ** -k)
    plots.profile = (np.linspace(0, 5, 50), np.full(50, 0.6))
    first = plots.image(300, 600)
    assert first.shape == (600, 300, 4) and first.dtype == np.uint8 and plots.draws == 1
    plots.phi.append(0.095, centers=0.5555, bulk=0.6)  # within the limits: the curves move, the axes stay
    second = plots.image(300, 600)
    assert plots.draws == 1 and not np.array_equal(first, second)
    plots.phi.append(2.0, centers=0.7, bulk=0.6)  # beyond them: new axes
    plots.image(300, 600)
    assert plots.draws == 2
    red = np.all(np.abs(second[:, :, :3].astype(int) - [214, 39, 40]) < 40, axis=-1)  # tab:red, the paper's phi
    assert red[: 600 // 4].sum() > 20  # in the top panel
