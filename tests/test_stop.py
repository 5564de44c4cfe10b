"""The one search budget: iterations, seconds, both, and shares of it."""

from __future__ import annotations

import math

import pytest

from tourplan.stop import Deadline, OutOfTime, Stop


class FakeClock:
    """A clock the test moves by hand, so that no test depends on wall time."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def test_iterations_alone_never_read_the_clock():
    """A pure iteration budget grants exactly its count, and never calls the clock."""
    calls = []

    def clock() -> float:
        calls.append(1)
        return 0.0

    stop = Stop(iterations=5, clock=clock)
    calls.clear()
    assert not stop.clocked
    assert [stop() for _ in range(7)] == [False] * 5 + [True] * 2
    assert stop.grant(3) == 0
    assert calls == []


def test_seconds_stop_at_the_clock():
    """A clocked budget stops once its seconds have passed, whatever was counted."""
    clock = FakeClock()
    stop = Stop(seconds=2.0, clock=clock)
    assert stop.grant(1000) == 1000 and not stop()
    clock.now = 2.0
    assert stop() and stop.remaining_seconds() == 0.0
    assert stop.remaining_iterations() == math.inf


def test_both_the_first_reached_stops():
    """With seconds and iterations, whichever runs out first ends the loop."""
    clock = FakeClock()
    stop = Stop(seconds=10.0, iterations=3, clock=clock)
    assert stop.grant(2) == 2 and stop.grant(5) == 1 and stop()
    other = Stop(seconds=1.0, iterations=100, clock=clock)
    clock.now += 1.0
    assert other()


def test_spent_is_the_larger_share_of_iterations_or_seconds():
    """What a budget has used (the falling thresholds of the searches): its iterations' share
    without reading any clock, else the larger of that and the clock's share."""
    def clock() -> float:
        raise AssertionError("an iteration budget read the clock")

    counted = Stop(iterations=10, clock=clock)
    counted.grant(3)
    assert counted.spent() == pytest.approx(0.3)
    fake = FakeClock()
    both = Stop(seconds=4.0, iterations=10, clock=fake)
    both.grant(2)
    fake.now = 1.0
    assert both.spent() == pytest.approx(0.25)
    fake.now = 3.0
    both.grant(1)
    assert both.spent() == pytest.approx(0.75)
    fake.now = 9.0
    assert both.spent() == 1.0


def test_a_share_gets_a_fraction_of_what_is_left():
    """A phase's share is a fraction of the remaining seconds and iterations."""
    clock = FakeClock()
    stop = Stop(seconds=10.0, iterations=100, clock=clock)
    stop.grant(20)
    clock.now = 2.0
    part = stop.share(0.5)
    assert part.seconds == pytest.approx(4.0) and part.iterations == 40
    assert Stop(iterations=10).share(0.5, iterations=7).iterations == 7
    assert not Stop(iterations=10).share(0.01).clocked


@pytest.mark.parametrize("kwargs", [{}, {"seconds": 0}, {"seconds": -1}, {"seconds": math.inf},
                                    {"iterations": 0}, {"iterations": 1.5},
                                    {"iterations": True}])
def test_bad_budgets_are_refused(kwargs):
    """A budget that cannot run is a ValueError, not a silent default."""
    with pytest.raises(ValueError):
        Stop(**kwargs)


def test_a_deadline_fires_only_once_armed_and_passed():
    """Unarmed, a deadline never fires and limits no solver; armed, every grant of a Stop
    that carries it is a checkpoint that raises OutOfTime once it has passed."""
    clock = FakeClock()
    deadline = Deadline(5.0, clock=clock)
    stop = Stop(iterations=100, deadline=deadline)
    clock.now = 6.0
    assert stop.grant(3) == 3 and stop.wall_limit() is None  # not armed: work goes on
    deadline.arm()
    with pytest.raises(OutOfTime):
        stop.grant(1)
    with pytest.raises(OutOfTime):
        stop.share(0.5).checkpoint()  # a phase's share carries the deadline
    clock.now = 1.0
    assert stop.wall_limit() == pytest.approx(4.0) and stop.grant(1) == 1
