"""Numerical robustness of the sensing model at the extremes (issue 7, part 6), against mpmath.

References are evaluated at 120 digits from the closed forms (or quadrature) on the exact
float64 inputs. Where float64 itself is the limit - the miss distance computed from far-off
coordinates - the test pins the error to the input's conditioning instead of faking accuracy.
"""

from __future__ import annotations

import warnings

import mpmath as mp
import numpy as np
import pytest

from tourplan.sensing import (
    approach_radius,
    pass_capacity,
    pass_radius,
    pass_through_capacity,
    rate,
    segment_integrals,
)

EPS = np.finfo(float).eps


@pytest.fixture(autouse=True)
def _high_precision():
    """120 digits for every reference here (mpmath's precision is global: restore it)."""
    with mp.workdps(120):
        yield


def _low_snr_exact(k, d, s0, s1) -> mp.mpf:
    """k^4 * integral of 1/(d^2+s^2)^2 over [s0, s1], from the spec's closed form."""
    k, d, s0, s1 = (mp.mpf(float(v)) for v in (k, d, s0, s1))
    if d == 0:
        return mp.inf if s0 < 0 < s1 else k**4 * (1 / (3 * s0**3) - 1 / (3 * s1**3))

    def antiderivative(s):
        return s / (2 * d**2 * (d**2 + s**2)) + mp.atan(s / d) / (2 * d**3)

    return k**4 * (antiderivative(s1) - antiderivative(s0))


def _shannon_exact(k, d, s0, s1) -> mp.mpf:
    """Integral of ln(1 + k^4/(d^2+s^2)^2) over [s0, s1], from its antiderivative."""
    k, d, s0, s1 = (mp.mpf(float(v)) for v in (k, d, s0, s1))
    alpha = mp.sqrt(d * d + 1j * k * k)

    def antiderivative(s):
        r2 = d * d + s * s
        log_term = s * mp.log1p(k**4 / r2**2) if r2 > 0 else 0
        return log_term + 4 * mp.re(alpha * mp.atan(s / alpha)) - 4 * d * mp.atan2(s, d)

    return antiderivative(s1) - antiderivative(s0)


EXACT = {"low-snr": _low_snr_exact, "shannon": _shannon_exact}


def _relative(got: float, want: mp.mpf) -> float:
    if mp.isinf(want):
        return 0.0 if np.isinf(got) else 1.0
    return float(abs((mp.mpf(float(got)) - want) / want))


def _along_x(sensor: str, k: float, d: float, s0: float, s1: float) -> float:
    """The segment (s0, 0) -> (s1, 0) about a target at (0, d): d, s0, s1 enter exactly."""
    return float(segment_integrals(sensor, [[s0, 0.0]], [[s1, 0.0]], [[0.0, d]], [k])[0, 0])


def _extreme_geometries(seed: int, count: int):
    """Scales 1e-6..1e7 m, k 1e-3..1e3 m, miss distances down to 1e-8 of the scale (and 0),
    segments from 1e-12 of their offset to 1e8 of the scale long."""
    rng = np.random.default_rng(seed)
    for trial in range(count):
        scale = 10 ** rng.uniform(-6, 7)
        k = 10 ** rng.uniform(-3, 3)
        kind = trial % 5
        d = 0.0 if kind == 4 else scale * 10 ** rng.uniform(-8, 1)
        s0 = rng.normal() * scale * 10 ** rng.uniform(-3, 2)
        if kind == 1:  # very short, far along the line
            length = abs(s0) * 10 ** rng.uniform(-12, -3) + 1e-300
        elif kind == 2:  # very long
            length = scale * 10 ** rng.uniform(2, 8)
        else:
            length = scale * 10 ** rng.uniform(-3, 2)
        if kind == 4:  # through-target lines: keep the segment on one side (low-snr is inf)
            s0 = abs(s0)
        yield k, d, s0, s0 + length


@pytest.mark.parametrize("sensor", ["low-snr", "shannon"])
def test_segment_integrals_at_extreme_scales_match_120_digits(sensor):
    """Across 1e-6..1e7 m and k 1e-3..1e3 the integrals agree with mpmath to 1e-11."""
    worst = max(_relative(_along_x(sensor, *geometry), EXACT[sensor](*geometry))
                for geometry in _extreme_geometries(11 if sensor == "shannon" else 12, 400))
    assert worst < 1e-11


@pytest.mark.parametrize(("k", "d", "s0", "s1"), [
    # deep near field, a piece much shorter than k starting next to the target: the closed
    # form was replaced by quadrature across the log singularity (3.7e-5 off before the fix)
    (493.73145005793805, 0.0, 3.5250067896167854e-09, 2.594549067923335e-06),
    (56.2231684349784, 1.0017519845985023e-11, -3.05956994520171e-08, 1.9199209919180826e-07),
    # medium field, a piece far longer than its distance: must stay on the closed form
    (15.861461312651413, 59.43037051993311, 32.332308758621714, 295841.04758181644),
])
def test_shannon_near_field_regressions(k, d, s0, s1):
    """Geometries that once chose the wrong shannon formula now agree to 1e-12."""
    assert _relative(_along_x("shannon", k, d, s0, s1), _shannon_exact(k, d, s0, s1)) < 1e-12


@pytest.mark.parametrize("k", [1e-3, 1.0, 1e3])
@pytest.mark.parametrize("r", [0.0, 5e-324, 1e-300, 1e-80, 1e-6, 1.0, 1e7])
def test_rate_near_zero_range_stays_exact_and_quiet(k, r):
    """ln(1 + (k/r)^4) is 4 ln(k/r) where (k/r)^4 overflows: finite, exact, and no warnings."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        shannon = float(rate("shannon", k, r))
        low_snr = float(rate("low-snr", k, r))
    if r == 0:
        assert shannon == np.inf and low_snr == np.inf
        return
    ratio = mp.mpf(k) / mp.mpf(r)
    assert _relative(shannon, mp.log1p(ratio**4)) < 4 * EPS
    want = ratio**4
    assert low_snr == np.inf if want > mp.mpf(np.finfo(float).max) else (
        _relative(low_snr, want) < 8 * EPS)


@pytest.mark.parametrize("k", [1e-3, 1.0, 1e3])
@pytest.mark.parametrize("d", [1e-300, 1e-12, 1e-6])
def test_shannon_segment_grazing_the_target(k, d):
    """A segment passing within d of the target (d -> 0) under shannon, vs 120 digits."""
    for s0, s1 in ((-1.0, 1.0), (0.0, 1e-9), (-1e7, 3.0)):
        got = _along_x("shannon", k, d, s0, s1)
        assert np.isfinite(got)
        assert _relative(got, _shannon_exact(k, d, s0, s1)) < 1e-12


def test_segments_through_and_from_the_target():
    """Through the target: low-snr inf, shannon finite; a segment starting on it likewise."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert np.isinf(_along_x("low-snr", 2.0, 0.0, -1.0, 1.0))
        assert np.isinf(_along_x("low-snr", 2.0, 0.0, 0.0, 1.0))
        for s0, s1 in ((-1.0, 1.0), (0.0, 1.0), (-3e6, 0.0)):
            got = _along_x("shannon", 2.0, 0.0, s0, s1)
            assert _relative(got, _shannon_exact(2.0, 0.0, s0, s1)) < 1e-13


@pytest.mark.parametrize("sensor", ["low-snr", "shannon"])
@pytest.mark.parametrize("d", [1e-6, 1.0, 1e7])
def test_very_long_segments(sensor, d):
    """Segments 2e12 m long (the readers' coordinate range) approach the infinite pass."""
    k = 3.0
    got = _along_x(sensor, k, d, -1e12, 1e12)
    assert _relative(got, EXACT[sensor](k, d, -1e12, 1e12)) < 1e-13
    # and the piece of such a line beyond 1e11 m is its far-field tail ~ k^4 / (3 s^3)
    tail = _along_x(sensor, k, d, 1e11, 1e12)
    assert _relative(tail, EXACT[sensor](k, d, 1e11, 1e12)) < 1e-13


@pytest.mark.parametrize("sensor", ["low-snr", "shannon"])
@pytest.mark.parametrize("offset", [1e3, 1e7])
def test_far_off_coordinates_lose_only_what_the_input_geometry_loses(sensor, offset):
    """Moving a mission to coordinates ~offset keeps the integral to a few eps * offset / d:
    the miss distance is recovered from coordinates with absolute error ~eps * offset, so this
    conditioning is inherent to float64 inputs (documented, not hidden)."""
    rng = np.random.default_rng(int(offset))
    for _ in range(60):
        k = 10 ** rng.uniform(-1, 1)
        d = 10 ** rng.uniform(-3, 1)
        start = np.array([offset, offset]) + rng.normal(size=2)
        direction = rng.normal(size=2)
        direction /= np.hypot(*direction)
        end = start + direction * 10 ** rng.uniform(0, 2)
        normal = np.array([-direction[1], direction[0]])
        target = start + direction * rng.uniform(-5, 5) + normal * d
        got = float(segment_integrals(sensor, start[None], end[None], target[None], [k])[0, 0])
        # exact geometry of the float64 inputs, at 120 digits
        p0, p1, t = ([mp.mpf(float(v)) for v in p] for p in (start, end, target))
        length = mp.sqrt((p1[0] - p0[0]) ** 2 + (p1[1] - p0[1]) ** 2)
        ux, uy = (p1[0] - p0[0]) / length, (p1[1] - p0[1]) / length
        s0 = (p0[0] - t[0]) * ux + (p0[1] - t[1]) * uy
        miss = abs((p0[0] - t[0]) * uy - (p0[1] - t[1]) * ux)
        want = EXACT[sensor](k, miss, s0, s0 + length)
        # d enters as d^-3 (low-snr) or weaker; 32 eps * offset / d bounds the rounding
        assert _relative(got, want) < 32 * EPS * offset / float(miss) + 1e-12


def _stable_shannon_capacity(k, d) -> mp.mpf:
    """4 pi (Re sqrt(d^2 + i k^2) - d) without cancellation, at 120 digits."""
    k, d = mp.mpf(float(k)), mp.mpf(float(d))
    modulus = mp.sqrt(d**4 + k**4)
    return 2 * mp.pi * k**4 / ((modulus + d * d) * (mp.sqrt((modulus + d * d) / 2) + d))


@pytest.mark.parametrize("k", [1e-12, 1e-3, 1.0, 1e3, 1e12, 1e100])
@pytest.mark.parametrize("d", [0.0, 1e-300, 1e-9, 1.0, 1e9, 1e150])
def test_pass_capacity_over_the_whole_range(k, d):
    """Both pass capacities to a few eps, including k^4 and d^3 past float64 (no warnings)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        low_snr = float(pass_capacity("low-snr", k, d))
        shannon = float(pass_capacity("shannon", k, d))
    huge, tiny = mp.mpf(np.finfo(float).max), mp.mpf(np.finfo(float).tiny)
    want = mp.inf if d == 0 else mp.pi * mp.mpf(k) ** 4 / (2 * mp.mpf(d) ** 3)
    if want > huge:
        assert low_snr == np.inf
    elif want < tiny:
        assert low_snr < 1e-300
    else:
        assert _relative(low_snr, want) < 8 * EPS
    want = _stable_shannon_capacity(k, d)
    if want < tiny:
        assert shannon < 1e-300
    else:
        assert _relative(shannon, want) < 16 * EPS
    assert shannon <= float(pass_through_capacity(k)) * (1 + 4 * EPS)


NEEDED = [5e-324, 1e-300, 1e-12, 1e-3, 1.0, 10.0, 1e12]


@pytest.mark.parametrize("k", [1e-3, 1.0, 1e3, 1e80])
@pytest.mark.parametrize("needed", NEEDED)
def test_pass_radius_inverts_the_capacity_at_the_extremes(k, needed):
    """pass_capacity(pass_radius(I)) == I to 1e-13 over I from 5e-324 up, k 1e-3..1e80."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        low_snr = pass_radius("low-snr", k, needed)
        shannon = pass_radius("shannon", k, needed)
    want = mp.cbrt(mp.pi * mp.mpf(k) ** 4 / (2 * mp.mpf(needed)))
    assert _relative(low_snr, want) < 8 * EPS
    if needed >= float(pass_through_capacity(k)):
        assert shannon == 0.0
    else:
        assert 0.0 < shannon <= low_snr
        assert _relative(needed, _stable_shannon_capacity(k, shannon)) < 1e-13


def _head_on(k: float, r: float) -> mp.mpf:
    """Integral of ln(1 + k^4/s^4) over s >= r, by quadrature (series where r >> k)."""
    k, r = mp.mpf(k), mp.mpf(r)
    if r > 100 * k:
        x = (k / r) ** 4
        return r * sum((-1) ** (n + 1) * x**n / (n * (4 * n - 1)) for n in range(1, 40))
    return mp.quad(lambda s: mp.log1p(k**4 / s**4), [r, r + k, r + 100 * k, mp.inf])


@pytest.mark.parametrize("k", [1e-3, 1.0, 1e3, 1e80])
@pytest.mark.parametrize("needed", NEEDED)
def test_approach_radius_at_the_extremes(k, needed):
    """Flying head-on from afar, the approach radius collects `needed`, to 1e-12."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        low_snr = approach_radius("low-snr", k, needed)
        shannon = approach_radius("shannon", k, needed)
    assert _relative(low_snr, mp.cbrt(mp.mpf(k) ** 4 / (3 * mp.mpf(needed)))) < 8 * EPS
    if needed >= float(pass_through_capacity(k)) / 2:  # head-on collects half a pass-through
        assert shannon == 0.0
    else:
        assert 0.0 < shannon <= low_snr
        with mp.workdps(30):
            assert _relative(needed, _head_on(k, shannon)) < 1e-12
