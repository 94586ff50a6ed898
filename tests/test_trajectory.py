"""Tests of the jerk-limited reference trajectory against closed-form theory.

Tolerances are stated next to each check. ``EPS_LIMIT`` is the slack allowed on the limits:
the profile is exact up to float rounding (~1e-15 relative), so 1e-12 is generous.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from hoisttwin.constants import THESIS_DURATION_S
from hoisttwin.plant.trajectory import (
    DEFAULT_LIMITS,
    SEGMENTS_PER_TRIP,
    THESIS_TRIPS,
    MotionLimits,
    Profile,
    s_curve_trip,
    static_profile,
    thesis_profile,
    trip_sequence,
)

J = DEFAULT_LIMITS.jerk_max_m_s3  # 1.84 m/s^3
A = DEFAULT_LIMITS.accel_max_m_s2  # 1 m/s^2
V = DEFAULT_LIMITS.speed_max_m_s  # 6 m/s
EPS_LIMIT = 1e-12
# Regime boundaries for the default limits (see s_curve_trip):
D_RAMPS_ONLY_M = 2.0 * A**3 / J**2  # 0.5907 m: shorter trips reach neither a_max nor v_max
D_SPEED_MAX_M = V * (V / A + A / J)  # 39.26 m: longer trips cruise at v_max


def _grid(profile: Profile, t_end: float, n: int = 200_001) -> np.ndarray:
    """Dense time grid over [-1, t_end] s with every breakpoint inserted."""
    return np.union1d(np.linspace(-1.0, t_end, n), profile.breakpoints_s)


def _assert_within_limits(profile: Profile, t: np.ndarray, limits: MotionLimits) -> None:
    s = profile.sample(t)
    assert np.max(np.abs(s["jerk_m_s3"])) <= limits.jerk_max_m_s3 + EPS_LIMIT
    assert np.max(np.abs(s["accel_m_s2"])) <= limits.accel_max_m_s2 + EPS_LIMIT
    assert np.max(np.abs(s["speed_m_s"])) <= limits.speed_max_m_s + EPS_LIMIT


def _closed_form_duration(d: float, limits: MotionLimits = DEFAULT_LIMITS) -> float:
    """Time-optimal rest-to-rest duration for |distance| d (default-limit regimes only)."""
    j, a, v = limits.jerk_max_m_s3, limits.accel_max_m_s2, limits.speed_max_m_s
    if d <= 2.0 * a**3 / j**2:
        return 4.0 * (d / (2.0 * j)) ** (1.0 / 3.0)
    if d < v * (v / a + a / j):
        vp = (-(a * a / j) + math.sqrt((a * a / j) ** 2 + 4.0 * a * d)) / 2.0
        return 2.0 * (vp / a + a / j)
    return d / v + v / a + a / j


# ---------------------------------------------------------------------------------------------
# Thesis profile
# ---------------------------------------------------------------------------------------------


def test_thesis_limits_respected_on_dense_grid() -> None:
    profile = thesis_profile()
    _assert_within_limits(profile, _grid(profile, THESIS_DURATION_S), DEFAULT_LIMITS)


def test_thesis_reaches_all_limits() -> None:
    # 49.7 m > D_SPEED_MAX_M = 39.26 m, so both trips cruise at v_max after holding a_max.
    profile = thesis_profile()
    s = profile.sample(_grid(profile, THESIS_DURATION_S))
    assert np.max(np.abs(s["speed_m_s"])) == pytest.approx(V, abs=1e-12)
    assert np.max(np.abs(s["accel_m_s2"])) == pytest.approx(A, abs=1e-12)
    assert np.max(np.abs(s["jerk_m_s3"])) == pytest.approx(J, abs=1e-12)
    for trip in profile.trips:
        assert trip.reaches_speed_max and trip.reaches_accel_max
        assert trip.peak_speed_m_s == V and trip.peak_accel_m_s2 == A


def test_thesis_end_positions_are_exact() -> None:
    profile = thesis_profile()
    trip1, trip2 = profile.trips
    # Exactly (==) the target: the rest state is snapped to the float sum of the distances.
    assert profile.position_at(trip1.end_s) == -49.7
    assert profile.position_at(trip2.end_s) == 0.0
    rest1 = np.linspace(trip1.end_s, trip2.start_s, 101)[:-1]  # trip 2's jerk starts at its start
    rest2 = np.linspace(trip2.end_s, THESIS_DURATION_S, 101)
    np.testing.assert_array_equal(profile.position_m(rest1), -49.7)
    np.testing.assert_array_equal(profile.position_m(rest2), 0.0)
    for rest in (rest1, rest2):
        for key in ("speed_m_s", "accel_m_s2", "jerk_m_s3"):
            np.testing.assert_array_equal(profile.sample(rest)[key], 0.0)
    # The polynomial of the last moving segment lands on the target to rounding (< 1e-12 m).
    # Thesis segments: 0 rest, 1-7 trip 1, 8 rest, 9-15 trip 2, 16 rest.
    for k_rest in (8, 16):
        last_moving, rest = profile.segments[k_rest - 1], profile.segments[k_rest]
        p, v, a = last_moving.state_at(last_moving.t1_s)
        assert abs(p - rest.p0_m) < 1e-12
        assert abs(v) < 1e-12
        assert abs(a) < 1e-12


def test_thesis_timing_matches_closed_form_and_thesis() -> None:
    trip1, trip2 = thesis_profile().trips
    # Full-limit regime: T = d / v + v / a + a / j = 8.2833 + 6 + 0.5435 = 14.8268 s and the
    # deceleration starts d / v = 8.2833 s after the start.
    duration = 49.7 / V + V / A + A / J
    for trip, start in zip((trip1, trip2), (1.75, 23.75), strict=True):
        assert trip.start_s == start
        assert trip.end_s == pytest.approx(start + duration, rel=1e-14)
        assert trip.decel_start_s == pytest.approx(start + 49.7 / V, rel=1e-14)
    # Thesis values, to the stated 0.1 s and to the quoted ~16.58 / ~10.03 (0.01 s).
    assert abs(trip1.end_s - 16.5) < 0.1 and abs(trip2.end_s - 38.5) < 0.1
    assert abs(trip1.end_s - 16.58) < 0.01 and abs(trip2.end_s - 38.58) < 0.01
    assert abs(trip1.decel_start_s - 10.0) < 0.1 and abs(trip2.decel_start_s - 32.0) < 0.1
    assert abs(trip1.decel_start_s - 10.03) < 0.01 and abs(trip2.decel_start_s - 32.03) < 0.01


def test_thesis_speed_changes_begin_at_expected_times() -> None:
    profile = thesis_profile()
    # Speed is constant (0 or -6 or +6) just before and changes just after these instants.
    for t_change in (1.75, 1.75 + 49.7 / V, 23.75, 23.75 + 49.7 / V):
        dt = 1e-3
        before = profile.speed_m_s(np.array([t_change - 2 * dt, t_change - dt]))
        assert before[0] == before[1]
        assert profile.speed_at(t_change + dt) != profile.speed_at(t_change)


def test_thesis_segment_jerk_pattern() -> None:
    profile = thesis_profile()
    assert len(profile.breakpoints_s) == 2 * (SEGMENTS_PER_TRIP + 1)
    assert np.all(np.diff(profile.breakpoints_s) > 0.0)
    for trip in profile.trips:
        times = np.array(trip.segment_times_s)
        mid = 0.5 * (times[:-1] + times[1:])
        expected = np.sign(trip.distance_m) * J * np.array([1, 0, -1, 0, -1, 0, 1])
        np.testing.assert_array_equal(profile.jerk_m_s3(mid), expected)
        np.testing.assert_array_equal(
            profile.breakpoints_s[np.isin(profile.breakpoints_s, times)], times
        )
    # Trip 1 goes down: the speed is negative while it moves.
    assert profile.speed_at(5.0) < 0.0 < profile.speed_at(27.0)


# ---------------------------------------------------------------------------------------------
# Derivative consistency and continuity
# ---------------------------------------------------------------------------------------------


def test_numerical_derivatives_match() -> None:
    profile = thesis_profile()
    h = 1e-3
    t = np.linspace(0.0, THESIS_DURATION_S, 20_001)
    # Keep points whose stencil [t - h, t + h] stays inside one segment.
    near = np.min(np.abs(t[:, None] - profile.breakpoints_s[None, :]), axis=1) <= 1.5 * h
    t = t[~near]
    # Position is cubic per segment: central difference error h^2 |j| / 6 = 3.1e-7 m/s, plus
    # rounding ~ eps * 50 m / h ~ 1e-11 m/s. Tolerance 5e-7 m/s.
    dp = (profile.position_m(t + h) - profile.position_m(t - h)) / (2 * h)
    np.testing.assert_allclose(dp, profile.speed_m_s(t), rtol=0, atol=5e-7)
    # Speed is quadratic per segment: central difference exact up to rounding (~6/1e-3 * eps).
    dv = (profile.speed_m_s(t + h) - profile.speed_m_s(t - h)) / (2 * h)
    np.testing.assert_allclose(dv, profile.accel_m_s2(t), rtol=0, atol=1e-10)
    da = (profile.accel_m_s2(t + h) - profile.accel_m_s2(t - h)) / (2 * h)
    np.testing.assert_allclose(da, profile.jerk_m_s3(t), rtol=0, atol=1e-10)


def test_integrals_match() -> None:
    """Integrate jerk -> accel -> speed -> position on a grid containing every breakpoint.

    The midpoint rule is exact for the piecewise-constant jerk and piecewise-linear accel,
    Simpson's rule for the piecewise-quadratic speed, so only rounding remains (tolerance 1e-9
    over 1e5 cells).
    """
    profile = thesis_profile()
    t = np.union1d(np.linspace(0.0, THESIS_DURATION_S, 100_001), profile.breakpoints_s)
    dt = np.diff(t)
    mid = 0.5 * (t[:-1] + t[1:])
    accel = np.concatenate(([0.0], np.cumsum(profile.jerk_m_s3(mid) * dt)))
    np.testing.assert_allclose(accel, profile.accel_m_s2(t), rtol=0, atol=1e-9)
    speed = np.concatenate(([0.0], np.cumsum(profile.accel_m_s2(mid) * dt)))
    np.testing.assert_allclose(speed, profile.speed_m_s(t), rtol=0, atol=1e-9)
    v = profile.speed_m_s
    simpson = dt / 6.0 * (v(t[:-1]) + 4.0 * v(mid) + v(t[1:]))
    position = np.concatenate(([0.0], np.cumsum(simpson)))
    np.testing.assert_allclose(position, profile.position_m(t), rtol=0, atol=1e-9)


@pytest.mark.parametrize(
    "profile",
    [thesis_profile(), trip_sequence([(0.0, 0.05), (1.0, -2.0), (10.0, 10.0), (30.0, -0.5)])],
    ids=["thesis", "short-trips"],
)
def test_continuity_at_breakpoints(profile: Profile) -> None:
    # Each segment's polynomial, evaluated at its end, gives the next segment's initial state
    # (closed-form accumulation): rounding only, < 1e-12.
    for seg, nxt in zip(profile.segments[:-1], profile.segments[1:], strict=True):
        p, v, a = seg.state_at(seg.t1_s)
        assert abs(p - nxt.p0_m) < 1e-12
        assert abs(v - nxt.v0_m_s) < 1e-12
        assert abs(a - nxt.a0_m_s2) < 1e-12
    # Left/right limits +-eps around each breakpoint: |dp| <= 2 eps v_max, |dv| <= 2 eps a_max,
    # |da| <= 2 eps j_max (all ~1e-8 for eps = 1e-9); tolerance 2e-8 each.
    eps = 1e-9
    left = profile.sample(profile.breakpoints_s - eps)
    right = profile.sample(profile.breakpoints_s + eps)
    for key in ("position_m", "speed_m_s", "accel_m_s2"):
        np.testing.assert_allclose(left[key], right[key], rtol=0, atol=2e-8)


# ---------------------------------------------------------------------------------------------
# Short and general trips
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("distance", "reaches_accel", "reaches_speed"),
    [
        (0.05, False, False),
        (0.5, False, False),
        (-0.5, False, False),
        (2.0, True, False),
        (10.0, True, False),
        (-3.0, True, False),
        (39.0, True, False),
        (49.7, True, True),
        (-120.0, True, True),
    ],
)
def test_trip_regimes(distance: float, reaches_accel: bool, reaches_speed: bool) -> None:
    trip = s_curve_trip(distance, start_s=0.5)
    profile = Profile([trip])
    t = _grid(profile, trip.end_s + 1.0, n=50_001)
    _assert_within_limits(profile, t, DEFAULT_LIMITS)
    assert trip.reaches_accel_max is reaches_accel
    assert trip.reaches_speed_max is reaches_speed
    # Exact end state.
    assert profile.position_at(trip.end_s) == distance
    assert profile.speed_at(trip.end_s) == 0.0 and profile.accel_at(trip.end_s) == 0.0
    # Peak values as sampled agree with the trip's report (grid includes the breakpoints,
    # where the peak accel is reached; peak speed is reached on a whole segment).
    s = profile.sample(t)
    assert np.max(np.abs(s["speed_m_s"])) == pytest.approx(trip.peak_speed_m_s, rel=1e-12)
    assert np.max(np.abs(s["accel_m_s2"])) == pytest.approx(trip.peak_accel_m_s2, rel=1e-12)
    assert (trip.peak_accel_m_s2 == A) is reaches_accel
    assert (trip.peak_speed_m_s == V) is reaches_speed
    # Motion in the commanded direction only (no overshoot): position monotonic.
    p = s["position_m"] * math.copysign(1.0, distance)
    assert np.all(np.diff(p) >= -1e-15)
    assert p.min() >= 0.0 and p.max() <= abs(distance) + 1e-15


@pytest.mark.parametrize("distance", [1e-6, 0.05, 0.5, 2.0, 10.0, -3.0, 39.0, 49.7, 300.0])
def test_trip_duration_is_closed_form_optimum(distance: float) -> None:
    trip = s_curve_trip(distance)
    assert trip.duration_s == pytest.approx(_closed_form_duration(abs(distance)), rel=1e-12)
    if abs(distance) <= D_RAMPS_ONLY_M:
        assert trip.duration_s == pytest.approx(4 * (abs(distance) / (2 * J)) ** (1 / 3), 1e-12)


def test_some_limit_is_active_at_every_instant() -> None:
    """Necessary condition for time optimality (bang-bang in jerk).

    While the car moves, at every instant the jerk is at +-j_max, or the acceleration is
    held at +-a_max, or the speed is held at +-v_max (tolerance 1e-9).
    """
    for distance in (0.05, 2.0, 10.0, -3.0, 49.7):
        trip = s_curve_trip(distance)
        profile = Profile([trip])
        t = np.linspace(trip.start_s, trip.end_s, 20_001)[:-1]
        s = profile.sample(t)
        active = (
            np.isclose(np.abs(s["jerk_m_s3"]), J, rtol=0, atol=1e-9)
            | np.isclose(np.abs(s["accel_m_s2"]), A, rtol=0, atol=1e-9)
            | np.isclose(np.abs(s["speed_m_s"]), V, rtol=0, atol=1e-9)
        )
        assert active.all()


def test_duration_continuous_and_increasing_across_regimes() -> None:
    # Durations from the three closed forms must join at the regime boundaries.
    for boundary in (D_RAMPS_ONLY_M, D_SPEED_MAX_M):
        below = s_curve_trip(boundary * (1 - 1e-12)).duration_s
        above = s_curve_trip(boundary * (1 + 1e-12)).duration_s
        assert above == pytest.approx(below, rel=1e-9)
    distances = np.geomspace(1e-4, 500.0, 400)
    durations = np.array([s_curve_trip(d).duration_s for d in distances])
    assert np.all(np.diff(durations) > 0.0)


def test_speed_limited_without_reaching_accel_limit() -> None:
    # v_max < a_max^2 / j (0.3 < 0.5435 m/s): a long trip cruises at v_max, peak accel
    # sqrt(v_max j) = 0.743 m/s^2 < a_max, ramps tj = sqrt(v / j), T = 4 tj + (d - 2 v tj) / v.
    limits = MotionLimits(speed_max_m_s=0.3)
    d = 5.0
    trip = s_curve_trip(-d, limits=limits)
    tj = math.sqrt(0.3 / J)
    assert trip.reaches_speed_max and not trip.reaches_accel_max
    assert trip.peak_accel_m_s2 == pytest.approx(math.sqrt(0.3 * J), rel=1e-14)
    assert trip.duration_s == pytest.approx(4 * tj + (d - 2 * 0.3 * tj) / 0.3, rel=1e-12)
    profile = Profile([trip])
    _assert_within_limits(profile, _grid(profile, trip.end_s + 1.0, n=20_001), limits)
    assert profile.position_at(trip.end_s + 1.0) == -d


def test_zero_distance_trip() -> None:
    trip = s_curve_trip(0.0, start_s=3.0)
    assert trip.end_s == trip.start_s == 3.0
    assert trip.durations_s == (0.0,) * SEGMENTS_PER_TRIP
    assert trip.peak_speed_m_s == trip.peak_accel_m_s2 == 0.0
    profile = trip_sequence([(3.0, 0.0), (3.0, 1.0)])
    assert profile.position_at(100.0) == 1.0


def test_back_to_back_trips() -> None:
    first = s_curve_trip(2.0)
    profile = trip_sequence([(0.0, 2.0), (first.end_s, -2.0)])
    assert profile.position_at(profile.end_s) == 0.0
    # The zero-length rest between them is dropped: breakpoints are strictly increasing.
    assert np.all(np.diff(profile.breakpoints_s) > 0.0)
    assert profile.position_at(first.end_s) == pytest.approx(2.0, abs=1e-12)
    # Before t = 0 (the first trip starts at 0) the car is at rest.
    np.testing.assert_array_equal(profile.jerk_m_s3(np.array([-1.0, -1e-12])), 0.0)
    assert profile.position_at(-1.0) == 0.0


# ---------------------------------------------------------------------------------------------
# Scalar fast path and API shape
# ---------------------------------------------------------------------------------------------


def test_scalar_path_matches_vectorised() -> None:
    profile = thesis_profile()
    rng = np.random.default_rng(20180601)
    t = np.concatenate(
        (rng.uniform(-5.0, 55.0, 2000), profile.breakpoints_s, [-1.0, 0.0, 1.75, 1e3])
    )
    p_vec, v_vec = profile.position_m(t), profile.speed_m_s(t)
    a_vec = profile.accel_m_s2(t)
    for k, tk in enumerate(t.tolist()):
        assert abs(profile.speed_at(tk) - v_vec[k]) <= 1e-12
        assert abs(profile.position_at(tk) - p_vec[k]) <= 1e-12
        assert abs(profile.accel_at(tk) - a_vec[k]) <= 1e-12
    assert isinstance(profile.speed_at(5.0), float)
    assert isinstance(profile.position_at(5.0), float)


def test_scalar_and_array_shapes() -> None:
    profile = thesis_profile()
    assert isinstance(profile.position_m(5.0), float)  # numpy float64 is a float
    assert np.shape(profile.speed_m_s(5.0)) == ()
    assert profile.accel_m_s2(np.zeros((3, 4))).shape == (3, 4)
    s = profile.sample([1.0, 2.0])
    assert set(s) == {"position_m", "speed_m_s", "accel_m_s2", "jerk_m_s3"}
    assert all(v.shape == (2,) for v in s.values())
    assert profile.speed_at(5.0) == profile.speed_m_s(5.0)
    with pytest.raises(ValueError):
        profile.breakpoints_s[0] = 0.0  # read-only


def test_static_profile_is_zero() -> None:
    profile = static_profile()
    assert profile.trips == () and profile.breakpoints_s.size == 0
    t = np.linspace(-10.0, 100.0, 1001)
    for values in profile.sample(t).values():
        np.testing.assert_array_equal(values, 0.0)
    assert profile.speed_at(3.0) == 0.0 and profile.position_at(3.0) == 0.0


def test_thesis_trips_constant() -> None:
    assert THESIS_TRIPS == ((1.75, -49.7), (23.75, 49.7))
    assert [(t.start_s, t.distance_m) for t in thesis_profile().trips] == list(THESIS_TRIPS)


# ---------------------------------------------------------------------------------------------
# Validation
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "unit"),
    [("jerk_max_m_s3", "m/s^3"), ("accel_max_m_s2", "m/s^2"), ("speed_max_m_s", "m/s")],
)
@pytest.mark.parametrize("value", [-1.0, 0.0, math.nan, math.inf])
def test_bad_limits_rejected_with_named_field(name: str, unit: str, value: float) -> None:
    expected = f"{name} = {value!r}: expected a finite value > 0 {unit}"
    with pytest.raises(ValueError, match=re.escape(expected)):
        MotionLimits(**{name: value})


def test_bad_limit_message_example() -> None:
    with pytest.raises(ValueError) as info:
        MotionLimits(jerk_max_m_s3=-1.0)
    assert str(info.value) == "jerk_max_m_s3 = -1.0: expected a finite value > 0 m/s^3"


def test_overlapping_trips_rejected() -> None:
    first_end = s_curve_trip(10.0).end_s  # starts at 0 s
    with pytest.raises(ValueError) as info:
        trip_sequence([(0.0, 10.0), (5.0, -10.0)])
    message = str(info.value)
    assert "trips[1]" in message and "5.0 s" in message
    assert "trips[0]" in message and f"{first_end!r} s" in message


def test_negative_start_and_non_finite_trip_rejected() -> None:
    with pytest.raises(ValueError, match=r"trips\[0\] starts at -1.0 s"):
        trip_sequence([(-1.0, 1.0)])
    with pytest.raises(ValueError, match="distance_m = nan"):
        s_curve_trip(math.nan)
    with pytest.raises(ValueError, match="start_s = inf"):
        s_curve_trip(1.0, start_s=math.inf)


def test_scenario_explicit_trips_build_the_reference_and_refuse_bad_lists():
    """build_case(trips=...) gives the trip_sequence reference; bad lists name the field."""
    from hoisttwin.params import ParameterError
    from hoisttwin.plant.scenario import build_case

    sc = build_case(case="case1", trips=[(1.0, -10.0), (12.0, 4.0)], duration_s=20.0)
    ref = trip_sequence([(1.0, -10.0), (12.0, 4.0)], limits=sc.params.profile)
    t = np.linspace(0.0, 20.0, 401)
    assert sc.profile_name == "trips"
    assert np.array_equal(sc.reference.position_m(t), ref.position_m(t))
    assert sc.reference.position_at(20.0) == pytest.approx(-6.0, abs=1e-12)
    for trips, field in (([(-1.0, -10.0)], "trips[0].start_s"),
                         ([(1.0, float("nan"))], "trips[0].distance_m"),
                         ([(1.0, -10.0), (3.0, 5.0)], "trips:"),
                         ([(1.0, -100.0)], "rope.travel_m")):
        with pytest.raises(ParameterError, match=field.replace("[", r"\[").replace("]", r"\]")):
            build_case(case="case1", trips=trips)
