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


# ---------------------------------------------------------------------------------------------
# Landing approach: creep speed, creep distance, softer final stop (docs/control.md §7)
# ---------------------------------------------------------------------------------------------
CREEP = MotionLimits(approach="creep", creep_speed_m_s=0.1, creep_distance_m=0.05,
                     approach_jerk_m_s3=0.5)


def _creep_minimum_m(lim: MotionLimits) -> float:
    """Shortest creep trip, closed form: accelerate to v_c and back to 0 acceleration
    (covers v_c·T/2), creep d_c, stop from v_c at the approach jerk (v_c·T_s/2)."""
    def duration(dv: float, j: float, a: float) -> float:
        return 2.0 * math.sqrt(dv / j) if dv <= a * a / j else dv / a + a / j
    vc = lim.creep_speed_m_s
    return (0.5 * vc * duration(vc, lim.jerk_max_m_s3, lim.accel_max_m_s2)
            + lim.creep_distance_m
            + 0.5 * vc * duration(vc, lim.stop_jerk_m_s3, lim.accel_max_m_s2))


@pytest.mark.parametrize("limits", [
    CREEP,
    MotionLimits(approach="creep", creep_speed_m_s=0.3, creep_distance_m=0.2,
                 approach_jerk_m_s3=0.0),  # 0: the stop uses jerk_max
    MotionLimits(approach="creep", creep_speed_m_s=1.5, creep_distance_m=0.0,
                 approach_jerk_m_s3=1.0),  # the stop from 1.5 m/s holds a_max (1.5 > 1²/1)
])
@pytest.mark.parametrize("distance", [-49.7, 49.7, 39.26, 12.0, -3.5, 1.0, 0.35])
def test_creep_trip_lands_exactly_and_respects_the_limits(limits, distance):
    """End position = distance within 1e-12 m; position, speed and acceleration continuous
    at every breakpoint (1e-12); |jerk| ≤ jerk_max, the final stop at the approach jerk;
    |a| ≤ a_max, |v| ≤ v_max; creep at exactly v_c over exactly d_c; the car never reverses."""
    if abs(distance) < _creep_minimum_m(limits):
        with pytest.raises(ValueError, match="creep approach needs at least"):
            s_curve_trip(distance, limits=limits)
        return
    trip = s_curve_trip(distance, limits=limits, start_s=0.5)
    prof = Profile([trip])
    segs = prof.segments
    assert len(segs) == 2 + 11 - sum(d == 0.0 for d in trip.jerk_durations_s)
    # continuity: each segment's polynomial at its end equals the next one's start
    for seg, nxt in zip(segs[:-1], segs[1:], strict=True):
        p, v, a = seg.state_at(nxt.t0_s)
        assert abs(p - nxt.p0_m) < 1e-12 and abs(v - nxt.v0_m_s) < 1e-12
        assert abs(a - nxt.a0_m_s2) < 1e-12
    last_moving = segs[-2]
    p_end, v_end, a_end = last_moving.state_at(trip.end_s)
    assert abs(p_end - distance) < 1e-12 and abs(v_end) < 1e-12 and abs(a_end) < 1e-12
    assert prof.position_m(trip.end_s + 1.0) == distance
    t = _grid(prof, trip.end_s + 1.0)
    _assert_within_limits(prof, t, limits)
    s = prof.sample(t)
    sigma = math.copysign(1.0, distance)
    assert np.min(sigma * s["speed_m_s"]) >= -1e-12  # no reversal
    stop = (t >= trip.stop_start_s) & (t < trip.end_s)
    assert np.max(np.abs(s["jerk_m_s3"][stop])) == pytest.approx(limits.stop_jerk_m_s3,
                                                                 rel=1e-12)
    creep = (t >= trip.creep_start_s) & (t < trip.stop_start_s)
    if limits.creep_distance_m > 0.0:
        np.testing.assert_allclose(sigma * s["speed_m_s"][creep], limits.creep_speed_m_s,
                                   rtol=1e-12)
    crept = prof.position_m(trip.stop_start_s) - prof.position_m(trip.creep_start_s)
    assert sigma * crept == pytest.approx(limits.creep_distance_m, abs=1e-12)
    # phases: eight boundaries, the creep and the stop inside the last (decelerating) phase
    times = trip.segment_times_s
    assert len(times) == SEGMENTS_PER_TRIP + 1 and times[-1] == trip.end_s
    assert times[4] == trip.decel_start_s <= times[6] <= trip.creep_start_s
    assert trip.duration_s == pytest.approx(sum(trip.jerk_durations_s), rel=1e-14)
    # the approach costs time: longer than the time-optimal trip
    assert trip.duration_s > s_curve_trip(distance).duration_s


def test_creep_trip_peak_speed_solves_the_distance():
    """Without a cruise the peak speed is the root of the distance equation; a long trip
    cruises at v_max; the duration is the sum of the closed-form speed changes."""
    long_trip = s_curve_trip(-49.7, limits=CREEP)
    assert long_trip.peak_speed_m_s == V and long_trip.reaches_speed_max
    short = s_curve_trip(3.5, limits=CREEP)
    assert short.peak_speed_m_s < V and short.jerk_durations_s[3] == 0.0
    # Closed-form duration of a trip that holds a_max in both main speed changes.
    d = 30.0
    trip = s_curve_trip(d, limits=CREEP)
    vp, vc = trip.peak_speed_m_s, CREEP.creep_speed_m_s
    dist = (vp / 2 * (vp / A + A / J) + (vp + vc) / 2 * ((vp - vc) / A + A / J)
            + CREEP.creep_distance_m + vc / 2 * 2 * math.sqrt(vc / CREEP.approach_jerk_m_s3))
    assert dist == pytest.approx(d, rel=1e-14)


def test_no_approach_keeps_the_time_optimal_profile_bit_identical():
    """approach = "none" ignores the creep keys: the profile equals the default's bit for bit."""
    other = MotionLimits(creep_speed_m_s=0.5, creep_distance_m=1.0, approach_jerk_m_s3=0.1)
    a, b = thesis_profile(), thesis_profile(other)
    t = _grid(a, THESIS_DURATION_S)
    for key, value in a.sample(t).items():
        assert np.array_equal(value, b.sample(t)[key]), key
    assert all(tr.creep_start_s is None for tr in b.trips)
    assert [len(tr.segments()) for tr in b.trips] == [SEGMENTS_PER_TRIP] * 2


@pytest.mark.parametrize("key,value,words", [
    ("approach", "glide", ["profile.approach = 'glide'", "none, creep"]),
    ("creep_speed_m_s", 0.0, ["profile.creep_speed_m_s = 0.0", "> 0", "m/s"]),
    ("creep_speed_m_s", 1.5, ["profile.creep_speed_m_s = 1.5", "speed_max_m_s = 1 m/s"]),
    ("creep_distance_m", -0.1, ["profile.creep_distance_m = -0.1", "≥ 0", "m"]),
    ("approach_jerk_m_s3", 2.0, ["profile.approach_jerk_m_s3 = 2.0", "jerk_max_m_s3"]),
])
def test_approach_keys_are_validated_with_one_line(key, value, words):
    from hoisttwin.params import ParameterError
    from hoisttwin.plant.scenario import build_case

    over = {"profile.approach": "creep", "profile.speed_max_m_s": 1.0, f"profile.{key}": value}
    with pytest.raises(ParameterError) as exc:
        build_case(case="case1", overrides=over)
    msg = str(exc.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg, msg


def test_too_short_trip_for_the_creep_is_refused_naming_the_keys():
    from hoisttwin.params import ParameterError
    from hoisttwin.plant.scenario import build_case

    with pytest.raises(ParameterError, match=r"trips: .*creep_speed_m_s.*approach = 'none'"):
        build_case(case="case1", trips=[(1.0, -0.05)], overrides={"profile.approach": "creep"})


def test_ride_quality_and_comparison_phases_read_creep_trips():
    """MotionPhases of a creep trip: its deceleration phase runs from the start of the
    deceleration to rest, creep included; the comparison's windows follow the same phases."""
    from hoisttwin.analysis.compare import phase_windows
    from hoisttwin.analysis.ridequality import MotionPhases
    from hoisttwin.plant.scenario import build_case

    sc = build_case(case="case1", overrides={"profile.approach": "creep"})
    for tr in sc.reference.trips:
        ph = MotionPhases.from_trip(tr)
        start, end = ph.deceleration_phase_s
        assert start == tr.decel_start_s and end == tr.end_s > tr.stop_start_s
        c0, c1 = ph.constant_deceleration_s
        assert c0 < c1 <= tr.creep_start_s  # the plateau at a_max, before the creep
        assert np.all(np.abs(sc.reference.accel_m_s2(np.linspace(c0, c1, 50)[1:-1])) == A)
    windows = [w for w in phase_windows(sc) if w.phase == "decelerating"]
    assert [(w.start_s, w.end_s) for w in windows] == [
        (tr.decel_start_s, tr.end_s) for tr in sc.reference.trips]


# ---------------------------------------------------------------------------------------------
# Floor table ([landings]) and trips between floors
# ---------------------------------------------------------------------------------------------
FLOORS = {"landings.heights_m": [0.0, 4.5, 8.0, 11.5, 49.7],
          "landings.names": ["B", "1", "2", "3", "PH"]}


def _params(**over):
    import hoisttwin as ht

    return ht.thesis_params().replace(over or None)


def test_empty_floor_table_is_the_two_terminal_landings():
    from hoisttwin.plant.landings import floor_position_m, floor_trips, landings

    p = _params()
    assert [(f.name, f.height_m, f.position_m) for f in landings(p)] == [
        ("bottom", 0.0, -49.7), ("top", 49.7, 0.0)]
    assert floor_position_m(p, "bottom") == -p.rope.travel_m == floor_position_m(p, 0)
    assert floor_trips(p, [(1.75, "top", "bottom"), (23.75, "bottom", "top")]) == \
        list(THESIS_TRIPS)


def test_floor_trips_build_the_reference_between_landings():
    """Each trip stops at its landing: the reference position after it is the landing's car
    position height − travel (1e-12 m), by name or by index, up and down."""
    from hoisttwin.plant.landings import floor_trips, landings
    from hoisttwin.plant.scenario import build_case

    p = _params(**FLOORS)
    plan = [(1.0, "PH", "2"), (16.0, 2, "B"), (26.0, "B", 3), (36.0, "3", "3"),
            (37.0, "3", "PH")]
    trips = floor_trips(p, plan)
    assert trips[0] == (1.0, 8.0 - 49.7) and trips[3] == (36.0, 0.0)
    sc = build_case(case="case2", params=p, trips=trips, duration_s=70.0)
    pos = {f.name: f.position_m for f in landings(p)}
    for (_start, _src, dst), tr in zip(plan, sc.reference.trips, strict=True):
        name = dst if isinstance(dst, str) else p.landings.names[dst]
        assert sc.reference.position_at(tr.end_s + 0.1) == pytest.approx(pos[name], abs=1e-12)
    # with the creep approach the stops are the same landings
    creep = build_case(case="case2", params=p, trips=trips, duration_s=70.0,
                       overrides={"profile.approach": "creep"})
    assert creep.reference.position_at(69.0) == pytest.approx(0.0, abs=1e-12)
    assert creep.reference.position_at(creep.reference.trips[1].end_s) == \
        pytest.approx(-49.7, abs=1e-12)


@pytest.mark.parametrize("plan,words", [
    ([(1.0, "PH", "7")], ["trips[0].to_floor = '7'", "B, 1, 2, 3, PH", "0 … 4"]),
    ([(1.0, "PH", 5)], ["trips[0].to_floor = 5", "index 0 … 4"]),
    ([(1.0, "PH", True)], ["trips[0].to_floor = True"]),
    ([(1.0, "roof", "B")], ["trips[0].from_floor = 'roof'", "B, 1, 2, 3, PH"]),
    ([(1.0, "B", "PH")], ["trips[0].from_floor = 'B'", "'PH'", "where the car starts",
                          "start_floor"]),
    ([(1.0, "PH", "2"), (9.0, "3", "B")], ["trips[1].from_floor = '3'", "'2'",
                                           "where trips[0] stops"]),
    ([(1.0, "PH")], ["trips[0] = (1.0, 'PH')", "(start_s, from_floor, to_floor)"]),
])
def test_bad_floors_name_the_field_and_the_valid_floors(plan, words):
    from hoisttwin.params import ParameterError
    from hoisttwin.plant.landings import floor_trips

    with pytest.raises(ParameterError) as exc:
        floor_trips(_params(**FLOORS), plan)
    msg = str(exc.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg, msg


@pytest.mark.parametrize("over,words", [
    ({"landings.heights_m": [1.0, 49.7]}, ["landings.heights_m = [1.0, 49.7]", "first 0"]),
    ({"landings.heights_m": [0.0, 9.0, 8.0, 49.7]}, ["landings.heights_m", "strictly"]),
    ({"landings.heights_m": [0.0, 40.0]}, ["landings.heights_m", "rope.travel_m = 49.7",
                                           "40"]),
    ({"landings.heights_m": [0.0, "x", 49.7]}, ["landings.heights_m[1] = 'x'", "m"]),
    ({"landings.heights_m": [0.0, 49.7], "landings.names": ["a", "a"]},
     ["landings.names", "unique"]),
    ({"landings.heights_m": [0.0, 3.0, 49.7], "landings.names": ["a", "b"]},
     ["landings.names", "3 names"]),
    ({"landings.names": ["a b", "c"]}, ["landings.names[0] = 'a b'", "letters"]),
])
def test_floor_table_is_validated_with_one_line(over, words):
    from hoisttwin.params import ParameterError

    with pytest.raises(ParameterError) as exc:
        _params(**over)
    msg = str(exc.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg, msg


def test_floor_table_round_trips_through_the_machine_file(tmp_path):
    """to_dict → TOML-like dict → from_dict keeps the table; a file without [landings] is
    refused naming the section (every section is required)."""
    import hoisttwin as ht
    from hoisttwin.params import HoistParams, ParameterError

    p = _params(**FLOORS)
    back = HoistParams.from_dict(p.to_dict())
    assert back.landings == p.landings and back.to_dict() == p.to_dict()
    data = ht.thesis_params().to_dict()
    del data["landings"]
    with pytest.raises(ParameterError, match=r"missing section \[landings\]"):
        HoistParams.from_dict(data)


def test_floor_trips_from_a_start_floor_and_a_start_position_run():
    """``floor_trips(start_floor=...)`` leaves from that landing; a run starting there (start
    position at the landing) is in static equilibrium at t = 0 in both models: the car stays
    at its start within the static rope stretch, and its error is constant until the trip."""
    from hoisttwin.params import thesis_params
    from hoisttwin.plant.landings import floor_position_m, floor_trips
    from hoisttwin.plant.scenario import build_case
    from hoisttwin.plant.simulate import simulate

    p = thesis_params().replace({"landings.heights_m": [0.0, 20.0, 49.7],
                                 "landings.names": ["B", "M", "T"]})
    trips = floor_trips(p, [(1.0, "M", "T"), (14.0, "T", "B")], start_floor="M")
    assert np.allclose(trips, [(1.0, 29.7), (14.0, -49.7)], rtol=0, atol=1e-12)
    start = floor_position_m(p, "M")
    sc = build_case(load_kg=500.0, params=p, trips=trips, start_position_m=start,
                    duration_s=1.0)
    for model in ("analytic", "mujoco"):
        r = simulate(sc, model)
        err = r["car_position_error_m"]
        assert r["car_position_ref_m"][0] == start
        assert np.ptp(err) < 1e-9 and -5e-3 < err[0] < 0.0  # static stretch, mm
