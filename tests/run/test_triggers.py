"""taichigran.run.triggers: events and the next event after a step, for each kind of trigger
and their union, and intervals in seconds as whole steps."""

import doctest

import pytest

from taichigran.run import triggers
from taichigran.run.triggers import At, Never, Periodic, Union, every, steps_of


def events(trigger, last: int) -> list:
    return [s for s in range(last + 1) if trigger(s)]


def walk(trigger, start: int = -1) -> list:
    """The events found by jumping from one to the next, as the run loop does."""
    out, s = [], start
    while (s := trigger.next_after(s)) is not None and s < 60:
        out.append(s)
    return out


def test_the_module_doctest_runs():
    assert doctest.testmod(triggers).failed == 0


def test_periodic_fires_at_phase_plus_multiples_and_jumps_to_the_next():
    t = Periodic(7, phase=3)
    assert events(t, 30) == [3, 10, 17, 24]
    assert walk(t) == [3, 10, 17, 24, 31, 38, 45, 52, 59]
    assert t.next_after(0) == 3 and t.next_after(3) == 10 and t.next_after(9) == 10 and t.next_after(10) == 17


def test_periodic_needs_a_period_of_a_step_at_least():
    with pytest.raises(ValueError, match="at least one step"):
        Periodic(0)


def test_at_fires_at_its_steps_only_sorted_and_once():
    t = At([12, 5, 5, 40])
    assert t.steps == [5, 12, 40]
    assert events(t, 50) == [5, 12, 40] and walk(t) == [5, 12, 40]
    assert t.next_after(40) is None


def test_never_fires_and_has_no_next():
    assert events(Never(), 100) == [] and Never().next_after(0) is None


def test_a_union_fires_where_either_does_and_jumps_to_the_nearest():
    t = Periodic(10) | At([15, 25])
    assert isinstance(t, Union)
    assert events(t, 30) == [0, 10, 15, 20, 25, 30]
    assert walk(t, 0) == [10, 15, 20, 25, 30, 40, 50]
    assert (Never() | Never()).next_after(0) is None


def test_intervals_in_seconds_round_to_whole_steps():
    assert steps_of(1e-3, 1e-6) == 1000
    assert steps_of(2.6e-6, 1e-6) == 3  # rounded, not truncated
    assert steps_of(1e-9, 1e-6) == 1  # at least one step
    assert steps_of(0.0, 1e-6) == 0
    assert isinstance(every(0.0, 1e-6), Never)
    assert events(every(3e-6, 1e-6), 10) == [0, 3, 6, 9]
