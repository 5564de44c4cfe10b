"""Loiters per vehicle: each flown at its vehicle's own circle, by the vehicle fastest at it."""

from __future__ import annotations

import numpy as np
import pytest

from tourplan import Mission, Sensor, Target, Vehicle, plan
from tourplan.geometry import pass_radii
from tourplan.planner.loiters import (
    DEFAULT_LOITER_FRACTION,
    assign_loiters,
    initial_state,
    loiter_circle,
)
from tourplan.sensing import pass_through_capacity


def _mixed_fleet() -> Mission:
    """Shannon targets beyond one pass, two free-turn drones and a slow 15 m-radius vehicle."""
    targets = tuple(Target(f"t{i}", x, y, k=3.0, info=3.0 * float(pass_through_capacity(3.0)) / 10)
                    for i, (x, y) in enumerate(((60, 40), (140, 80), (220, 30))))
    fleet = (Vehicle("a", 0, 0, 10.0, 1.0), Vehicle("b", 300, 0, 10.0, 1.0),
             Vehicle("slow", 150, 0, 5.0, 1.0, turn_radius=15.0))
    return Mission(targets, fleet, Sensor.SHANNON)


def test_a_loiter_is_flown_on_the_serving_vehicles_own_circle():
    """Free turns: the loiter radius asked for, else k/2; a turn radius: that radius."""
    free, wide = Vehicle("f", 0, 0, 1.0, 1.0), Vehicle("w", 0, 0, 1.0, 1.0, turn_radius=15.0)
    assert loiter_circle(free, 4.0, None) == DEFAULT_LOITER_FRACTION * 4.0
    assert loiter_circle(free, 4.0, 1.5) == 1.5 and loiter_circle(wide, 4.0, 1.5) == 15.0


def test_loiters_go_to_the_vehicle_that_flies_them_fastest():
    """Routed onto the slow wide-circle vehicle, a loiter moves to a free-turn drone and is
    sized for it (k/2 circle, that drone's gain)."""
    mission = _mixed_fleet()
    state = initial_state(mission, pass_radii(mission), None)
    assert (state.loiter_sweep > 0).all()
    assert np.allclose(state.loiter_radius, 1.5)  # sized for the fastest: a drone at k/2
    orders = [[0], [2], [1]]
    assign_loiters(mission, orders, state, None)
    assert orders[2] == [] and sorted(orders[0] + orders[1]) == [0, 1, 2]
    assert np.allclose(state.loiter_radius, 1.5) and np.allclose(state.loiter_gain, 0.1)


def test_the_first_loiters_go_to_the_vehicle_fastest_on_its_own_circle():
    """A wide circle's lap averages one pass per lap, but a loiter that needs little more
    than one pass flies only its first radians: the slow wide-circle vehicle with the larger
    gain is then the fastest, and routing sees its loiter (the lap-averaged rate said the
    drone's, 0.66 s against 16 s; integrated along the circles, 0.64 s against 0.22 s)."""
    k = 2.0
    fleet = (Vehicle("a", 0, 0, 10.0, 1.0), Vehicle("wide", 150, 0, 3.0, 2.0, turn_radius=25.0))
    info = 3.7  # beyond a pass at the drone's gain 0.1, within one at the other's 2/3
    assert 0.1 * float(pass_through_capacity(k)) < info < 2 / 3 * float(pass_through_capacity(k))
    mission = Mission((Target("t", 60, 40, k=k, info=info),), fleet, Sensor.SHANNON)
    state = initial_state(mission, pass_radii(mission), 0.5)
    assert state.loiter_sweep[0] > 0
    assert state.loiter_radius[0] == 25.0 and state.loiter_gain[0] == pytest.approx(2 / 3)
    assert state.loiter_sweep[0] < 0.5  # the first radians past the target


def test_the_slow_wide_vehicle_does_not_make_the_mission_many_times_slower():
    """The anomaly of every loiter on the fleet's widest circle (6.3 x slower with a third,
    slow vehicle) is gone: its plan stays within twice the two-drone plan's t_f."""
    mission = _mixed_fleet()
    two = plan(mission.replace(vehicles=mission.vehicles[:2]), iterations=20)
    three = plan(mission, iterations=20)
    assert two.ok and three.ok
    assert three.mission_time <= 2.0 * two.mission_time
    served_by_slow = three.tours[2].target_ids
    assert served_by_slow == ()


@pytest.mark.parametrize("radius", [None, 0.8])
def test_free_turn_loiters_use_the_given_radius(radius):
    """--loiter-radius is honoured for free-turn vehicles (not raised to another vehicle's
    turn radius)."""
    mission = _mixed_fleet()
    state = initial_state(mission, pass_radii(mission), radius)
    assert np.allclose(state.loiter_radius, 1.5 if radius is None else radius)


def test_the_loiter_rate_is_the_lap_average_through_the_target():
    """loiter_rate (tabulated, with asymptotes outside the table) against the lap average
    computed by mpmath, from circles far tighter than k to far wider, arrays and scalars."""
    import math

    import mpmath

    from tourplan.planner.loiters import loiter_rate

    def lap_average(u: float) -> float:
        u = mpmath.mpf(u)
        breaks = [b for b in (0.1 / u, 1 / u, 10 / u) if b < mpmath.pi]
        integral = mpmath.quad(lambda t: mpmath.log1p((2 * u * mpmath.sin(t / 2)) ** -4),
                               [0, *breaks, mpmath.pi])
        return float(integral / mpmath.pi)

    k = 2.0
    radii = k * np.logspace(-5, 5, 41)
    rates = loiter_rate(Sensor.SHANNON, np.full(len(radii), k), radii)
    expected = np.array([lap_average(r / k) for r in radii])
    np.testing.assert_allclose(rates, expected, rtol=3e-4)
    # Wide circles: one pass straight through per lap; tight ones: always within r << k.
    assert float(loiter_rate(Sensor.SHANNON, 1.0, 1e4)) == pytest.approx(math.sqrt(2) / 1e4,
                                                                        rel=1e-6)
    assert float(loiter_rate(Sensor.SHANNON, 1.0, 1e-4)) == pytest.approx(-4 * math.log(1e-4),
                                                                         rel=1e-6)


def test_a_loiter_whose_approach_collects_is_shortened_and_still_verified():
    """A loiter is sized as if its circle alone collected the requirement; flown at the end
    of a long straight approach it collects more. trim_loiters shortens the sweep while the
    plan verifies and gets faster, and it never keeps a plan that misses a target."""
    from tourplan.planner.repair import repair, trim_loiters
    from tourplan.planner.tours import refine_and_verify
    from tourplan.stop import Stop

    mission = Mission((Target("far", 200.0, 0.0, k=2.0, info=40.0),
                       Target("near", 20.0, 5.0, k=2.0, info=1.0)),
                      (Vehicle("v", 0.0, 0.0, speed=1.0, bandwidth=1.0),), Sensor.SHANNON)
    radii = pass_radii(mission, mission.vehicles[0].gain)
    state = initial_state(mission, radii, None)
    assert state.loiter_sweep[0] > 0 and state.loiter_sweep[1] == 0
    orders = [[1, 0]]
    tours, result = refine_and_verify(mission, orders, state)
    while not result.satisfied.all():
        repair(mission, state, result, radii)
        tours, result = refine_and_verify(mission, orders, state)
    sweep = float(state.loiter_sweep[0])
    assert result.ratios[0] > 1.001  # the approach collected part of it
    trimmed_tours, trimmed = trim_loiters(mission, orders, state, tours, result,
                                          Stop(iterations=100))
    assert trimmed.ok and trimmed.mission_time < result.mission_time
    assert 0 < state.loiter_sweep[0] < sweep
    assert trimmed.ratios[0] < result.ratios[0]


@pytest.mark.parametrize("u", [0.3, 0.5, 7.5, 40.0])
def test_the_circle_collects_what_a_direct_quadrature_says_and_the_sweep_inverts_it(u):
    """loiter_collected against mpmath's integral along the circle through the target, from
    a sliver to more than a lap; loiter_sweep_for returns the sweep it was given."""
    import math

    import mpmath

    from tourplan.planner.loiters import loiter_collected, loiter_rate, loiter_sweep_for

    k = 2.0
    radius = u * k

    def direct(sweep: float) -> float:
        breaks = sorted({b for b in (0.1 / u, 1 / u, 10 / u, math.pi, 2 * math.pi,
                                     2 * math.pi - 1 / u) if 0 < b < sweep})
        integral = mpmath.quad(
            lambda t: mpmath.log1p((2 * u * mpmath.sin(t / 2)) ** -4), [0, *breaks, sweep])
        return float(radius * integral)

    for sweep in (0.01, 0.3, 1.0, math.pi, 4.0, 2 * math.pi - 0.05, 9.0):
        collected = loiter_collected(Sensor.SHANNON, k, radius, sweep)
        assert collected == pytest.approx(direct(sweep), rel=1e-4)
        assert loiter_sweep_for(Sensor.SHANNON, k, radius, collected) == pytest.approx(
            sweep, rel=1e-6)
    lap = float(loiter_rate(Sensor.SHANNON, k, radius)) * 2 * math.pi * radius
    assert loiter_collected(Sensor.SHANNON, k, radius, 2 * math.pi) == pytest.approx(
        lap, rel=3e-4)


def test_a_wide_circle_keeps_only_the_radians_its_pass_needs():
    """A slow vehicle with a 15 m turn radius ends on a target that one pass straight through
    satisfies but the approach alone does not (loiters_mixed #2's slow vehicle): the loiter
    keeps the first radians past the target, which collect the most, not the lap that the
    circle's average rate asks for."""
    target = Target("t", 20.0, 130.0, k=2.0, info=0.9 * float(pass_through_capacity(2.0)) / 5)
    mission = Mission((target,), (Vehicle("slow", 0.0, 0.0, 5.0, 1.0, turn_radius=15.0),),
                      Sensor.SHANNON)
    result = plan(mission, iterations=20)
    assert result.ok
    straight = float(np.hypot(20.0, 130.0)) / 5.0
    assert result.mission_time < 1.1 * straight  # a lap of the 15 m circle would add 19 s
