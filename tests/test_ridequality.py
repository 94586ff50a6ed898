"""Known-answer tests of :mod:`hoisttwin.analysis.ridequality` (ISO 18738-1 / ISO 2631-1 Wk)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hoisttwin.analysis.ridequality import (
    TripRideQuality,
    a95,
    apply_wk,
    lowpass,
    peak_to_peak_values,
    trip_ride_quality,
    wk_gain,
    wk_weighting_sos,
)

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
def test_jerk_limited_trip_known_answers() -> None:
    jerk, a_max = 1.0, 1.0
    t, a, v = _jerk_limited_trip(jerk=jerk, a_max=a_max, cruise_s=3.0)
    r = trip_ride_quality(t, a, v)
    assert isinstance(r, TripRideQuality)
    assert r.direction == 1
    # 10 Hz zero-phase filtering of a 1 s plateau: error < 0.2 %
    assert r.max_accel_m_s2 == pytest.approx(a_max, rel=5e-3)
    assert r.max_decel_m_s2 == pytest.approx(a_max, rel=5e-3)
    assert r.a95_accel_m_s2 <= r.max_accel_m_s2
    assert r.a95_decel_m_s2 <= r.max_decel_m_s2
    assert r.a95_accel_m_s2 == pytest.approx(a_max, rel=5e-3)
    # the filtered jerk overshoots its 1 s steps by ~3.6 % (Butterworth ringing): allow 5 %
    assert r.max_jerk_m_s3 == pytest.approx(jerk, rel=0.05)
    assert r.max_speed_m_s == pytest.approx(2.0, rel=1e-9)
    assert r.v95_speed_m_s == pytest.approx(2.0, rel=1e-9)
    # 95 % speed is reached when the remaining accel is sqrt(2 j 0.05 v) = sqrt(0.2) m/s^2:
    # start = rest 1 s + 2 s + (1 - sqrt(0.2)) s; the window is symmetric about mid-cruise.
    t_start = 1.0 + 2.0 + (1.0 - math.sqrt(0.2))
    t_end = 1.0 + 3.0 + 3.0 + math.sqrt(0.2)
    assert r.constant_speed_window_s[0] == pytest.approx(t_start, abs=1.0 / 200.0)
    assert r.constant_speed_window_s[1] == pytest.approx(t_end, abs=1.0 / 200.0)
    assert r.sample_rate_hz == pytest.approx(200.0)


def test_downward_trip_accel_is_in_direction_of_travel() -> None:
    # accelerate at 1.0, brake at 0.7 m/s^2; going down, the first phase is still acceleration
    t, a, v = _jerk_limited_trip(decel_a_max=0.7, direction=-1.0)
    r = trip_ride_quality(t, a, v)
    assert r.direction == -1
    assert r.max_accel_m_s2 == pytest.approx(1.0, rel=5e-3)
    assert r.max_decel_m_s2 == pytest.approx(0.7, rel=5e-3)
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
    r = trip_ride_quality(t, amp * fade * np.sin(2 * np.pi * f * t), np.full_like(t, 2.5))
    expected = 2.0 * amp * float(wk_gain(f))  # the pk-pk metric is Wk-weighted
    assert r.constant_speed_window_s == pytest.approx((0.0, t[-1]))
    assert r.max_pk_pk_vibration_m_s2 == pytest.approx(expected, rel=0.02)
    assert r.a95_pk_pk_vibration_m_s2 == pytest.approx(expected, rel=0.02)
    assert r.a95_pk_pk_vibration_m_s2 <= r.max_pk_pk_vibration_m_s2
    assert r.n_pk_pk >= int(2 * f * 7)


def test_vibration_during_trip_cruise() -> None:
    fs, f, amp = 200.0, 8.0, 0.1
    t, a, v = _jerk_limited_trip(cruise_s=8.0, fs=fs)
    vib = a + amp * np.sin(2 * np.pi * f * t)
    expected = 2.0 * amp * float(wk_gain(f))
    trimmed = trip_ride_quality(t, vib, v, constant_speed_margin_s=2.0)
    assert trimmed.max_pk_pk_vibration_m_s2 == pytest.approx(expected, rel=0.02)
    assert trimmed.a95_pk_pk_vibration_m_s2 == pytest.approx(expected, rel=0.02)
    w0, w1 = trimmed.constant_speed_window_s
    plain = trip_ride_quality(t, vib, v)
    assert plain.constant_speed_window_s[0] == pytest.approx(w0 - 2.0, abs=1.0 / fs)
    assert plain.constant_speed_window_s[1] == pytest.approx(w1 + 2.0, abs=1.0 / fs)
    # plain V95 window: the Wk response to the jerk-down ramp adds to the pk-pk values
    assert plain.max_pk_pk_vibration_m_s2 >= trimmed.max_pk_pk_vibration_m_s2
    assert plain.a95_pk_pk_vibration_m_s2 == pytest.approx(expected, rel=0.05)


def test_gravity_offset_does_not_change_vibration_metrics() -> None:
    fs, f, amp = 200.0, 8.0, 0.1
    t, a, v = _jerk_limited_trip(cruise_s=8.0, fs=fs)
    vib = a + amp * np.sin(2 * np.pi * f * t)
    ref = trip_ride_quality(t, vib, v, constant_speed_margin_s=2.0)
    off = trip_ride_quality(t, vib + 9.81, v, constant_speed_margin_s=2.0)
    assert off.max_pk_pk_vibration_m_s2 == pytest.approx(ref.max_pk_pk_vibration_m_s2, rel=1e-6)
    assert off.a95_pk_pk_vibration_m_s2 == pytest.approx(ref.a95_pk_pk_vibration_m_s2, rel=1e-6)


def test_noise_free_trip_has_no_complete_vibration_cycles() -> None:
    t, a, v = _jerk_limited_trip()
    r = trip_ride_quality(t, a, v, constant_speed_margin_s=0.5)
    assert r.n_pk_pk == 0
    assert math.isnan(r.max_pk_pk_vibration_m_s2)
    assert math.isnan(r.a95_pk_pk_vibration_m_s2)


def test_as_dict_is_flat_floats() -> None:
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
        assert r.max_jerk_m_s3 == pytest.approx(1.0, rel=0.05)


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
    with pytest.raises(ValueError, match=r"constant_speed_fraction=1.5"):
        trip_ride_quality(t, a, v, constant_speed_fraction=1.5)
    with pytest.raises(ValueError, match=r"constant_speed_margin_s=-1"):
        trip_ride_quality(t, a, v, constant_speed_margin_s=-1.0)
    with pytest.raises(ValueError, match=r"constant_speed_margin_s=3.0 s removes"):
        trip_ride_quality(t, a, v, constant_speed_margin_s=3.0)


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
