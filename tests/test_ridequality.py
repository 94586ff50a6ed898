"""Known-answer tests of :mod:`hoisttwin.analysis.ridequality` (ISO 18738-1 / ISO 2631-1 Wk)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hoisttwin.analysis.ridequality import (
    MotionPhases,
    TripRideQuality,
    a95,
    apply_wk,
    lowpass,
    peak_to_peak_values,
    phases_from_acceleration,
    profile_acceleration,
    trip_ride_quality,
    wk_gain,
    wk_weighting_sos,
)
from hoisttwin.plant.trajectory import DEFAULT_LIMITS, Profile, Trip, thesis_profile

# ISO 8041-1:2017 Annex B, Table B.8 (Wk): design-goal factor at the exact one-third-octave
# centre 10**(n/10) Hz, four significant figures (as transcribed in jmrplens/phonometry,
# tests/reference_data/vibration.py).
ISO8041_WK_ANNEX_B = {
    -4: 0.3504,
    0: 0.4825,
    3: 0.5308,
    6: 0.9648,
    8: 1.054,
    9: 1.037,
    12: 0.7743,
    15: 0.4031,
    18: 0.1857,
}

# ISO 2631-1:1997 Table 3 (Wk), factor x 1000 at the *nominal* frequency.
ISO2631_WK_TABLE3 = {
    0.5: 0.418,
    1.0: 0.482,
    2.0: 0.531,
    4.0: 0.967,
    5.0: 1.039,
    6.3: 1.054,
    8.0: 1.036,
    16.0: 0.768,
    31.5: 0.405,
}


def _sine_amplitude(t: np.ndarray, y: np.ndarray, f: float) -> float:
    """Least-squares amplitude of the f-Hz component of y (robust to sample phase)."""
    m = np.column_stack([np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t), np.ones_like(t)])
    c, *_ = np.linalg.lstsq(m, y, rcond=None)
    return float(math.hypot(c[0], c[1]))


def _jerk_limited_trip(
    *,
    jerk: float = 1.0,
    a_max: float = 1.0,
    const_accel_s: float = 1.0,
    cruise_s: float = 3.0,
    fs: float = 200.0,
    rest_s: float = 1.0,
    direction: float = 1.0,
    decel_a_max: float | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact samples of a piecewise-constant-jerk rest-to-rest trip: (t, a, v), SI units."""
    ad = a_max if decel_a_max is None else decel_a_max
    segs = [
        (rest_s, 0.0),
        (a_max / jerk, jerk),
        (const_accel_s, 0.0),
        (a_max / jerk, -jerk),
        (cruise_s, 0.0),
        (ad / jerk, -jerk),
        # hold the deceleration long enough to come to rest exactly
        (None, 0.0),
        (ad / jerk, jerk),
        (rest_s, 0.0),
    ]
    v_peak = a_max * (a_max / jerk + const_accel_s)
    segs[6] = (v_peak / ad - ad / jerk, 0.0)
    t = np.arange(round(sum(d for d, _ in segs) * fs) + 1) / fs
    a = np.zeros_like(t)
    v = np.zeros_like(t)
    t0, a0, v0 = 0.0, 0.0, 0.0
    for dur, j in segs:
        m = (t >= t0) & (t < t0 + dur)
        tau = t[m] - t0
        a[m] = a0 + j * tau
        v[m] = v0 + a0 * tau + 0.5 * j * tau**2
        v0 += a0 * dur + 0.5 * j * dur**2
        a0 += j * dur
        t0 += dur
    return t, direction * a, direction * v


# ------------------------------------------------------------------------------------------
# Wk weighting
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("n", "factor"), sorted(ISO8041_WK_ANNEX_B.items()))
def test_wk_gain_matches_iso8041_annex_b(n: int, factor: float) -> None:
    # 4-significant-figure table: rounding <= 0.05 %; ISO 8041-1 would allow +12 %/-11 %.
    assert wk_gain(10.0 ** (n / 10.0)) == pytest.approx(factor, rel=1e-3)


@pytest.mark.parametrize(("f", "factor"), sorted(ISO2631_WK_TABLE3.items()))
def test_wk_gain_matches_iso2631_table3(f: float, factor: float) -> None:
    # 3-significant-figure table at nominal frequencies: rounding <= 0.25 %.
    assert wk_gain(f) == pytest.approx(factor, rel=3e-3)


def test_wk_gain_shape() -> None:
    f = np.geomspace(0.1, 100.0, 2001)
    g = wk_gain(f)
    i = int(np.argmax(g))
    assert g[i] == pytest.approx(1.054, abs=2e-3)
    assert 5.5 < f[i] < 7.0
    assert wk_gain(0.0) == 0.0
    assert wk_gain(np.array([[1.0, 4.0]])).shape == (1, 2)


@pytest.mark.parametrize("fs", [200.0, 1000.0])
@pytest.mark.parametrize("f", [1.0, 4.0, 8.0, 16.0, 31.5])
def test_apply_wk_sine_steady_state(fs: float, f: float) -> None:
    t = np.arange(0.0, 16.0, 1.0 / fs)
    amp = 0.3
    y = apply_wk(amp * np.sin(2 * np.pi * f * t), fs)
    keep = t > 8.0  # past the 0.4 Hz high-pass transient
    assert _sine_amplitude(t[keep], y[keep], f) == pytest.approx(amp * wk_gain(f), rel=0.02)


def test_wk_direct_filter_at_200hz_and_band_limit_handling() -> None:
    from scipy import signal

    sos200 = wk_weighting_sos(200.0)
    assert sos200.shape == (3, 6)  # 100 Hz band limit omitted: it would sit at Nyquist
    assert wk_weighting_sos(1000.0).shape == (4, 6)
    f = np.array([1.0, 4.0, 8.0, 16.0])
    _, h = signal.sosfreqz(sos200, worN=f, fs=200.0)
    np.testing.assert_allclose(np.abs(h), wk_gain(f), rtol=0.01)
    # corners are prewarped: the 0.4 Hz high pass is exactly -3 dB-ish as in the analog
    _, h04 = signal.sosfreqz(sos200, worN=[0.4], fs=200.0)
    assert abs(h04[0]) == pytest.approx(wk_gain(0.4), rel=1e-3)


def test_apply_wk_constant_offset_has_no_transient() -> None:
    fs = 200.0
    y = apply_wk(np.full(2000, 9.81), fs)
    assert np.max(np.abs(y)) < 1e-6


# ------------------------------------------------------------------------------------------
# ISO 18738 low pass
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("zero_phase", [True, False])
def test_lowpass_minus_3db_at_cutoff_and_unity_dc(zero_phase: bool) -> None:
    fs = 200.0
    t = np.arange(0.0, 10.0, 1.0 / fs)
    y = lowpass(np.sin(2 * np.pi * 10.0 * t), fs, 10.0, zero_phase=zero_phase)
    keep = (t > 2.0) & (t < 8.0)
    assert _sine_amplitude(t[keep], y[keep], 10.0) == pytest.approx(1 / math.sqrt(2), rel=0.01)
    y1 = lowpass(np.sin(2 * np.pi * 1.0 * t), fs, 10.0, zero_phase=zero_phase)
    assert _sine_amplitude(t[keep], y1[keep], 1.0) == pytest.approx(1.0, rel=1e-3)
    assert lowpass(np.full(500, 2.5), fs, zero_phase=zero_phase) == pytest.approx(2.5)


def test_lowpass_zero_phase_does_not_shift_peak() -> None:
    fs = 200.0
    t = np.arange(0.0, 6.0, 1.0 / fs)
    x = np.exp(-(((t - 3.0) / 0.3) ** 2))
    assert t[np.argmax(lowpass(x, fs))] == pytest.approx(3.0, abs=1.0 / fs)


# ------------------------------------------------------------------------------------------
# A95 and peak-to-peak values
# ------------------------------------------------------------------------------------------
def test_a95_is_the_value_95_percent_do_not_exceed() -> None:
    assert a95(np.arange(1.0, 101.0)) == 95.0
    assert a95(np.arange(1.0, 21.0)) == 19.0
    assert a95([3.0]) == 3.0
    assert math.isnan(a95([]))


def test_peak_to_peak_adjacent_peaks_between_zero_crossings() -> None:
    # half-cycles: [1,3,2] (incomplete, dropped) | [-1,-4] | [2,5,1] | [-2] | [3] (dropped)
    w = np.array([1.0, 3.0, 2.0, -1.0, -4.0, 2.0, 5.0, 1.0, -2.0, 3.0])
    np.testing.assert_allclose(peak_to_peak_values(w), [4.0 + 5.0, 5.0 + 2.0])
    assert peak_to_peak_values(np.ones(10)).size == 0


# ------------------------------------------------------------------------------------------
# Trip metrics
# ------------------------------------------------------------------------------------------
def _trip_phases(
    *,
    jerk: float = 1.0,
    a_max: float = 1.0,
    const_accel_s: float = 1.0,
    cruise_s: float = 3.0,
    rest_s: float = 1.0,
    decel_a_max: float | None = None,
) -> MotionPhases:
    """The exact jerk breakpoints of :func:`_jerk_limited_trip` with the same arguments."""
    ad = a_max if decel_a_max is None else decel_a_max
    v_peak = a_max * (a_max / jerk + const_accel_s)
    durations = (a_max / jerk, const_accel_s, a_max / jerk, cruise_s, ad / jerk,
                 v_peak / ad - ad / jerk, ad / jerk)
    return MotionPhases(tuple(rest_s + np.concatenate([[0.0], np.cumsum(durations)])))


def _thesis_trip(fs: float = 200.0) -> tuple[np.ndarray, np.ndarray, np.ndarray, MotionPhases]:
    """Trip 1 of the thesis reference (49.7 m down, j 1.84, a 1, v 6), 0.5 s before/1.5 s after."""
    prof = thesis_profile(DEFAULT_LIMITS)
    trip = prof.trips[0]
    t = np.arange(round((trip.end_s - trip.start_s + 2.0) * fs) + 1) / fs + trip.start_s - 0.5
    return t, prof.accel_m_s2(t), prof.speed_m_s(t), MotionPhases.from_trip(trip)


def test_jerk_limited_trip_known_answers() -> None:
    jerk, a_max = 1.0, 1.0
    t, a, v = _jerk_limited_trip(jerk=jerk, a_max=a_max, cruise_s=3.0)
    exact = _trip_phases(jerk=jerk, a_max=a_max, cruise_s=3.0)
    for phases in (None, exact):  # read from the acceleration, or given
        r = trip_ride_quality(t, a, v, phases=phases)
        assert isinstance(r, TripRideQuality)
        assert r.direction == 1
        assert r.phases.source == ("measured" if phases is None else "reference")
        # the fitted breakpoints are the exact ones (a noise-free trapezoid fits exactly)
        np.testing.assert_allclose(r.phases.times_s, exact.times_s, atol=1e-6)
        # 10 Hz zero-phase filtering: the peak overshoots the plateau by < 0.2 %
        assert r.max_accel_m_s2 == pytest.approx(a_max, rel=5e-3)
        assert r.max_decel_m_s2 == pytest.approx(a_max, rel=5e-3)
        # A95 over the constant-acceleration region between the jerk phases = the plateau
        assert r.a95_accel_m_s2 == pytest.approx(a_max, rel=1e-3)
        assert r.a95_decel_m_s2 == pytest.approx(a_max, rel=1e-3)
        assert r.a95_accel_m_s2 <= r.max_accel_m_s2
        # the filtered jerk overshoots its 1 s steps by ~3.6 % (Butterworth ringing): allow 5 %
        assert r.max_jerk_m_s3 == pytest.approx(jerk, rel=0.05)
        assert r.max_speed_m_s == pytest.approx(2.0, rel=1e-9)
        assert r.v95_speed_m_s == pytest.approx(2.0, rel=1e-9)
        # constant speed from the end of the jerk-out (1 + 1 + 1 + 1 s) to the start of the
        # jerk-in (+ 3 s cruise); constant acceleration from 2 s to 3 s
        assert r.constant_speed_window_s == pytest.approx((4.0, 7.0), abs=1.0 / 200.0)
        assert r.constant_acceleration_window_s == pytest.approx((2.0, 3.0), abs=1.0 / 200.0)
        # no vibration at all: nothing in the constant-speed region
        assert r.max_pk_pk_vibration_m_s2 <= 0.005
        assert r.not_applicable == {}
        assert r.sample_rate_hz == pytest.approx(200.0)


def test_ideal_thesis_reference_has_no_vibration_and_a95_is_a_max() -> None:
    t, a, v, phases = _thesis_trip()
    assert phases.constant_speed_s == pytest.approx((8.2935, 10.0333), abs=1e-4)
    for kw in ({}, {"phases": phases}, {"phases": phases, "reference_accel_m_s2": a}):
        r = trip_ride_quality(t, a, v, **kw)
        assert r.max_pk_pk_vibration_m_s2 <= 0.005, kw
        assert r.a95_pk_pk_vibration_m_s2 <= 0.005, kw
        assert r.a95_accel_m_s2 == pytest.approx(1.0, rel=0.01)
        assert r.a95_decel_m_s2 == pytest.approx(1.0, rel=0.01)
        assert r.constant_speed_window_s == pytest.approx((8.295, 10.03), abs=0.006)
    # The plain Wk of an instrument sees the 0.4 Hz high pass's response to the jerk-out in
    # the same region (≈ 0.25 m/s², no complete half-cycle): what the profile removes.
    plain = trip_ride_quality(t, a, v, phases=phases, subtract_profile=False)
    assert plain.max_pk_pk_vibration_m_s2 > 0.2
    assert plain.n_pk_pk == 0


@pytest.mark.parametrize("where", ["whole trip", "constant speed only"])
def test_sinusoid_in_the_constant_speed_region_is_recovered(where: str) -> None:
    t, a, v, phases = _thesis_trip()
    amp, f = 0.05, 5.0
    s = amp * np.sin(2 * np.pi * f * t)
    if where == "constant speed only":
        cs0, cs1 = phases.constant_speed_s
        s = np.where((t >= cs0) & (t <= cs1), s, 0.0)
    expected = 2.0 * amp * float(wk_gain(f))  # |Wk(5 Hz)| = 1.039: 0.1039 m/s²
    for kw in ({}, {"phases": phases}, {"phases": phases, "reference_accel_m_s2": a}):
        r = trip_ride_quality(t, a + s, v, **kw)
        assert r.max_pk_pk_vibration_m_s2 == pytest.approx(expected, rel=0.03), kw
        assert r.a95_pk_pk_vibration_m_s2 == pytest.approx(expected, rel=0.03), kw
        assert r.n_pk_pk >= int(2 * f * 1.6)  # ≥ 16 half-cycle pairs in 1.74 s


def test_short_trip_without_constant_speed_reports_vibration_not_applicable() -> None:
    # 3 m at the thesis limits: peak speed 1.48 m/s < 6 m/s, no cruise (a_max is reached)
    trip = Trip(0.5, -3.0, DEFAULT_LIMITS)
    assert not trip.reaches_speed_max and trip.reaches_accel_max
    prof = Profile([trip])
    t = np.arange(0.0, trip.end_s + 1.0, 1.0 / 200.0)
    for phases in (None, MotionPhases.from_trip(trip)):
        r = trip_ride_quality(t, prof.accel_m_s2(t), prof.speed_m_s(t), phases=phases)
        for key in ("max_pk_pk_vibration_m_s2", "a95_pk_pk_vibration_m_s2", "v95_speed_m_s"):
            assert getattr(r, key) is None
            assert "no constant-speed phase" in r.not_applicable[key]
        assert r.constant_speed_window_s is None and r.n_pk_pk == 0
        assert r.as_dict()["max_pk_pk_vibration_m_s2"] is None
        assert r.a95_accel_m_s2 == pytest.approx(1.0, rel=0.01)  # its plateau is 0.98 s
    # a trip that does not reach a_max either has no A95 acceleration
    tiny = Trip(0.5, 0.4, DEFAULT_LIMITS)
    assert not tiny.reaches_accel_max
    pt = Profile([tiny])
    t = np.arange(0.0, tiny.end_s + 1.0, 1.0 / 200.0)
    r = trip_ride_quality(t, pt.accel_m_s2(t), pt.speed_m_s(t),
                          phases=MotionPhases.from_trip(tiny))
    assert r.a95_accel_m_s2 is None
    assert "no constant-acceleration phase" in r.not_applicable["a95_accel_m_s2"]
    # the 10 Hz low pass rounds the triangle's tip by about j·9 ms = 0.017 m/s²: allow 3 %
    assert r.max_accel_m_s2 == pytest.approx(tiny.peak_accel_m_s2, rel=0.03)


def test_a95_covers_the_whole_plateau_despite_ripple() -> None:
    # Issue: 'contiguous samples >= 90 % of the peak' was cut by an overshoot's ripple, so the
    # A95 region was a few samples around the overshoot and A95 = max. Here: a 1 s plateau at
    # 1.0 m/s² with a decaying 8.7 Hz ripple of 0.15 m/s² (τ = 0.2 s) after the jerk-in.
    t, a, v = _jerk_limited_trip(fs=200.0)
    phases = _trip_phases()
    t1, t2 = phases.constant_acceleration_s
    tau = np.clip(t - t1, 0.0, None)
    ripple = np.where(t >= t1, 0.15 * np.exp(-tau / 0.2) * np.sin(2 * np.pi * 8.7 * tau), 0.0)
    r = trip_ride_quality(t, a + ripple, v + np.cumsum(ripple) / 200.0, phases=phases)
    assert r.constant_acceleration_window_s == pytest.approx((t1, t2), abs=1.0 / 200.0)
    assert r.max_accel_m_s2 > 1.05  # the overshoot
    # A95 of the whole plateau: the raw plateau's A95 with the ripple scaled by the 10 Hz
    # filter's gain at 8.7 Hz, 1/(1 + (8.7/12.47)^4) = 0.808 (zero-phase, design 12.47 Hz)
    plateau = (t >= t1 - 1e-9) & (t <= t2 + 1e-9)
    gain = 1.0 / (1.0 + (8.7 / (10.0 / (math.sqrt(2.0) - 1.0) ** 0.25)) ** 4)
    expected = 1.0 + gain * (a95((a + ripple)[plateau]) - 1.0)
    assert r.a95_accel_m_s2 == pytest.approx(expected, abs=0.005)
    assert r.a95_accel_m_s2 < r.max_accel_m_s2 - 0.03  # not the overshoot's maximum


def test_phases_read_from_a_vibrating_trip() -> None:
    # The breakpoints come from a least-squares trapezoid fit, which averages vibration out:
    # with 0.05 m/s² at 8.7 Hz on the whole trip they stay within 5 ms of the exact ones.
    t, a, v = _jerk_limited_trip(cruise_s=3.0)
    vib = 0.05 * np.sin(2 * np.pi * 8.7 * t)
    phases, la, ld = phases_from_acceleration(t, a + vib, v)
    np.testing.assert_allclose(phases.times_s, _trip_phases(cruise_s=3.0).times_s, atol=5e-3)
    assert la == pytest.approx(1.0, abs=5e-3) and ld == pytest.approx(1.0, abs=5e-3)
    # and the profile through them is the trip's acceleration
    prof = profile_acceleration(t, phases, la, ld, 1)
    assert np.abs(prof - a).max() < 0.02


def test_downward_trip_accel_is_in_direction_of_travel() -> None:
    # accelerate at 1.0, brake at 0.7 m/s^2; going down, the first phase is still acceleration
    t, a, v = _jerk_limited_trip(decel_a_max=0.7, direction=-1.0)
    r = trip_ride_quality(t, a, v)
    assert r.direction == -1
    assert r.max_accel_m_s2 == pytest.approx(1.0, rel=5e-3)
    assert r.max_decel_m_s2 == pytest.approx(0.7, rel=5e-3)
    assert r.a95_decel_m_s2 == pytest.approx(0.7, rel=1e-3)
    np.testing.assert_allclose(r.phases.times_s, _trip_phases(decel_a_max=0.7).times_s,
                               atol=1e-6)
    up = trip_ride_quality(t, -a, -v)
    assert up.direction == 1
    assert up.max_accel_m_s2 == pytest.approx(r.max_accel_m_s2)
    assert up.max_decel_m_s2 == pytest.approx(r.max_decel_m_s2)


def test_speed_is_integrated_when_not_given() -> None:
    t, a, v = _jerk_limited_trip(direction=-1.0)
    r_given = trip_ride_quality(t, a, v)
    r_int = trip_ride_quality(t, a)
    assert r_int.direction == -1
    assert r_int.max_speed_m_s == pytest.approx(r_given.max_speed_m_s, rel=1e-6)
    assert r_int.constant_speed_window_s == pytest.approx(r_given.constant_speed_window_s)


@pytest.mark.parametrize("f", [1.0, 4.0, 8.0, 16.0])
def test_constant_speed_vibration_pk_pk_is_twice_weighted_amplitude(f: float) -> None:
    fs, amp = 200.0, 0.1
    t = np.arange(0.0, 10.0, 1.0 / fs)
    fade = 0.5 - 0.5 * np.cos(np.pi * np.clip(t / 2.0, 0.0, 1.0))  # no filter start-up kick
    cruise = MotionPhases((0.0, 0.0, 0.0, 0.0, float(t[-1]), *[float(t[-1])] * 3))
    r = trip_ride_quality(t, amp * fade * np.sin(2 * np.pi * f * t), np.full_like(t, 2.5),
                          phases=cruise)
    expected = 2.0 * amp * float(wk_gain(f))  # the pk-pk metric is Wk-weighted
    assert r.constant_speed_window_s == pytest.approx((0.0, t[-1]))
    assert r.max_pk_pk_vibration_m_s2 == pytest.approx(expected, rel=0.02)
    assert r.a95_pk_pk_vibration_m_s2 == pytest.approx(expected, rel=0.02)
    assert r.a95_pk_pk_vibration_m_s2 <= r.max_pk_pk_vibration_m_s2
    assert r.n_pk_pk >= int(2 * f * 7)


@pytest.mark.parametrize("f", [1.0, 2.0, 4.0, 8.0, 16.0])
def test_vibration_during_trip_cruise(f: float) -> None:
    fs, amp = 200.0, 0.1
    t, a, v = _jerk_limited_trip(cruise_s=4.0, fs=fs)
    vib = a + amp * np.sin(2 * np.pi * f * t)
    expected = 2.0 * amp * float(wk_gain(f))
    # with the reference's breakpoints: within 1 % at every frequency
    given = trip_ride_quality(t, vib, v, phases=_trip_phases(cruise_s=4.0))
    assert given.constant_speed_window_s == pytest.approx((4.0, 8.0), abs=1.0 / fs)
    assert given.max_pk_pk_vibration_m_s2 == pytest.approx(expected, rel=0.01)
    assert given.a95_pk_pk_vibration_m_s2 == pytest.approx(expected, rel=0.01)
    # phases read from the vibrating acceleration: a 0.1 m/s² vibration (10 % of a_max) at
    # 1–2 Hz is not orthogonal to the trapezoid and biases the fit (measured +7 % at 1 Hz,
    # +4 % at 2 Hz; docs/ride_quality.md §3); from 4 Hz up within 3 %.
    r = trip_ride_quality(t, vib, v)
    assert r.constant_speed_window_s == pytest.approx((4.0, 8.0), abs=0.15)
    rel = 0.08 if f < 4.0 else 0.03
    assert r.max_pk_pk_vibration_m_s2 == pytest.approx(expected, rel=rel)
    assert r.a95_pk_pk_vibration_m_s2 == pytest.approx(expected, rel=rel)


def test_gravity_offset_does_not_change_vibration_metrics() -> None:
    fs, f, amp = 200.0, 8.0, 0.1
    t, a, v = _jerk_limited_trip(cruise_s=8.0, fs=fs)
    phases = _trip_phases(cruise_s=8.0)
    vib = a + amp * np.sin(2 * np.pi * f * t)
    ref = trip_ride_quality(t, vib, v, phases=phases, reference_accel_m_s2=a)
    off = trip_ride_quality(t, vib + 9.81, v, phases=phases, reference_accel_m_s2=a)
    assert off.max_pk_pk_vibration_m_s2 == pytest.approx(ref.max_pk_pk_vibration_m_s2, rel=1e-6)
    assert off.a95_pk_pk_vibration_m_s2 == pytest.approx(ref.a95_pk_pk_vibration_m_s2, rel=1e-6)


def test_as_dict_is_flat_numbers() -> None:
    t, a, v = _jerk_limited_trip()
    d = trip_ride_quality(t, a, v).as_dict()
    assert all(isinstance(x, float) for x in d.values())
    for key in (
        "max_accel_m_s2",
        "max_decel_m_s2",
        "a95_accel_m_s2",
        "a95_decel_m_s2",
        "max_jerk_m_s3",
        "max_pk_pk_vibration_m_s2",
        "a95_pk_pk_vibration_m_s2",
        "constant_speed_window_start_s",
        "constant_speed_window_end_s",
        "constant_acceleration_window_start_s",
        "constant_deceleration_window_end_s",
        "phase_start_s",
        "phase_stop_s",
        "max_speed_m_s",
        "v95_speed_m_s",
        "direction",
    ):
        assert key in d


def test_other_uniform_sample_rates() -> None:
    for fs in (100.0, 500.0):
        t, a, v = _jerk_limited_trip(fs=fs)
        r = trip_ride_quality(t, a, v)
        assert r.sample_rate_hz == pytest.approx(fs)
        assert r.max_accel_m_s2 == pytest.approx(1.0, rel=5e-3)
        assert r.a95_accel_m_s2 == pytest.approx(1.0, rel=1e-3)
        assert r.max_jerk_m_s3 == pytest.approx(1.0, rel=0.05)
        assert r.max_pk_pk_vibration_m_s2 <= 0.005


# ------------------------------------------------------------------------------------------
# Bad input
# ------------------------------------------------------------------------------------------
def _good() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return _jerk_limited_trip()


def test_non_uniform_time_raises() -> None:
    t, a, v = _good()
    t = t.copy()
    t[100] += 0.002
    with pytest.raises(ValueError, match=r"time_s.*uniform"):
        trip_ride_quality(t, a, v)
    t2 = _good()[0].copy()
    t2[50] = t2[49]
    with pytest.raises(ValueError, match=r"time_s.*increasing"):
        trip_ride_quality(t2, a, v)


def test_nan_raises_naming_the_field() -> None:
    t, a, v = _good()
    a_bad = a.copy()
    a_bad[7] = np.nan
    with pytest.raises(ValueError, match=r"accel_m_s2.*non-finite.*accel_m_s2\[7\]"):
        trip_ride_quality(t, a_bad, v)
    v_bad = v.copy()
    v_bad[3] = np.inf
    with pytest.raises(ValueError, match=r"speed_m_s.*non-finite"):
        trip_ride_quality(t, a, v_bad)
    t_bad = t.copy()
    t_bad[0] = np.nan
    with pytest.raises(ValueError, match=r"time_s.*non-finite"):
        trip_ride_quality(t_bad, a, v)


def test_too_short_windows_raise() -> None:
    t, a, v = _good()
    with pytest.raises(ValueError, match=r"time_s has 10 samples; expected at least 32"):
        trip_ride_quality(t[:10], a[:10], v[:10])
    with pytest.raises(ValueError, match=r"time_s spans .* at least 1 s"):
        trip_ride_quality(t[:100], a[:100], v[:100])


def test_mismatched_and_degenerate_inputs_raise() -> None:
    t, a, v = _good()
    with pytest.raises(ValueError, match=r"accel_m_s2 has .* expected"):
        trip_ride_quality(t, a[:-1], v)
    with pytest.raises(ValueError, match=r"speed_m_s has .* expected"):
        trip_ride_quality(t, a, v[:-1])
    with pytest.raises(ValueError, match=r"speed_m_s is zero"):
        trip_ride_quality(t, np.zeros_like(a), np.zeros_like(v))
    with pytest.raises(ValueError, match=r"accel_m_s2 must be 1-D"):
        trip_ride_quality(t, np.stack([a, a]), v)
    with pytest.raises(ValueError, match=r"min_constant_speed_s=-1"):
        trip_ride_quality(t, a, v, min_constant_speed_s=-1.0)
    with pytest.raises(ValueError, match=r"phases span .* expected them within the window"):
        trip_ride_quality(t, a, v, phases=_trip_phases(rest_s=5.0))
    with pytest.raises(ValueError, match=r"reference_accel_m_s2 has .* expected"):
        trip_ride_quality(t, a, v, phases=_trip_phases(), reference_accel_m_s2=a[:-1])
    with pytest.raises(ValueError, match=r"no acceleration pulse followed by a deceleration"):
        trip_ride_quality(t, np.abs(a), v)
    with pytest.raises(ValueError, match=r"times_s=.* non-decreasing"):
        MotionPhases((0.0, 2.0, 1.0, 3.0, 4.0, 5.0, 6.0, 7.0))
    with pytest.raises(ValueError, match=r"times_s=.* 8 finite"):
        MotionPhases((0.0, 1.0))


def test_filter_argument_errors() -> None:
    with pytest.raises(ValueError, match=r"fs_hz=20.0 is invalid"):
        wk_weighting_sos(20.0)
    with pytest.raises(ValueError, match=r"fs_hz=nan"):
        apply_wk(np.zeros(100), float("nan"))
    with pytest.raises(ValueError, match=r"freq_hz"):
        wk_gain([-1.0])
    with pytest.raises(ValueError, match=r"order=0"):
        lowpass(np.zeros(100), 200.0, order=0)
    with pytest.raises(ValueError, match=r"fs_hz=20.0 is invalid"):
        lowpass(np.zeros(100), 20.0, 10.0)
    t = np.arange(0.0, 2.0, 1.0 / 20.0)
    with pytest.raises(ValueError, match=r"fs_hz="):
        trip_ride_quality(t, np.sin(t), np.ones_like(t))
