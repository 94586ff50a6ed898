"""Lift ride-quality metrics of one trip, after ISO 18738-1 with ISO 2631-1 Wk weighting.

What is computed, from the vertical car acceleration of one trip (see ``docs/ride_quality.md``
for every definition, its source and how sure we are of it):

* **Performance parameters** from the acceleration low-pass filtered at 10 Hz
  (:func:`lowpass`): maximum acceleration and deceleration, their A95 values, and the maximum
  jerk (time derivative of the filtered acceleration, optionally smoothed once more).
* **Vertical vibration** from the Wk-weighted acceleration (:func:`apply_wk`, ISO 2631-1
  Annex A / ISO 8041-1): maximum and A95 peak-to-peak value inside the constant-speed window,
  with peak-to-peak values taken between adjacent peaks of opposite sign, one peak per
  half-cycle between successive zero crossings (:func:`peak_to_peak_values`).

Sign convention: "acceleration" is the acceleration **in the direction of travel**, so the
first phase of a downward trip is acceleration, not deceleration; the direction is the sign of
the speed where its magnitude is largest. Reported decelerations are positive magnitudes.

ISO 18738-1:2012 itself could not be consulted, only secondary sources (see the docs). The
constants marked *uncertain* below encode the readings chosen; they are module constants and
keyword arguments so that a reader holding the standard can change them in one place.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import signal
from scipy.integrate import cumulative_trapezoid

__all__ = [
    "A95_FRACTION",
    "ACCEL_LOWPASS_HZ",
    "ACCEL_LOWPASS_ORDER",
    "ACCEL_REGION_FRACTION",
    "CONSTANT_SPEED_FRACTION",
    "JERK_LOWPASS_HZ",
    "MIN_TRIP_DURATION_S",
    "MIN_TRIP_SAMPLES",
    "WK_INTERNAL_MIN_FS_HZ",
    "WK_PARAMETERS",
    "TripRideQuality",
    "a95",
    "apply_wk",
    "lowpass",
    "peak_to_peak_values",
    "trip_ride_quality",
    "wk_gain",
    "wk_weighting_sos",
]

# --------------------------------------------------------------------------------------------
# ISO 2631-1:1997 Annex A (Table A.2) / ISO 8041-1:2017: the Wk weighting (vertical, z).
# --------------------------------------------------------------------------------------------
_Q_BUTTERWORTH: Final = 1.0 / math.sqrt(2.0)

#: Wk parameters: band limiting (f1, f2 with Butterworth Q), acceleration-velocity transition
#: (f3, f4, Q4) and upward step (f5, Q5, f6, Q6). Frequencies in Hz.
WK_PARAMETERS: Final[dict[str, float]] = {
    "f1": 0.4,
    "q1": _Q_BUTTERWORTH,
    "f2": 100.0,
    "q2": _Q_BUTTERWORTH,
    "f3": 12.5,
    "f4": 12.5,
    "q4": 0.63,
    "f5": 2.37,
    "q5": 0.91,
    "f6": 3.35,
    "q6": 0.91,
}

#: The 100 Hz band-limiting low pass is realised only while f2 < this fraction of fs; above it
#: (e.g. fs = 200 Hz, where 100 Hz *is* the Nyquist frequency) the section is omitted, which
#: changes |Wk| by < 0.4 % below 30 Hz.
_BAND_LIMIT_MAX_FS_FRACTION: Final = 0.45

#: :func:`apply_wk` filters at an integer multiple of fs that is at least this rate, so that the
#: bilinear transform stays within ~0.5 % of the analog |Wk| up to 50 Hz.
WK_INTERNAL_MIN_FS_HZ: Final = 1000.0

# --------------------------------------------------------------------------------------------
# ISO 18738-1 readings (see docs/ride_quality.md for the certainty of each).
# --------------------------------------------------------------------------------------------
#: Cut-off of the acceleration low pass used for acceleration and jerk, Hz (ISO 18738: 10 Hz).
ACCEL_LOWPASS_HZ: Final = 10.0
#: Butterworth order of that low pass (uncertain: the standard's order was not established).
ACCEL_LOWPASS_ORDER: Final = 2
#: Additional low pass on the jerk signal, Hz; ``None`` disables it (uncertain).
JERK_LOWPASS_HZ: Final[float | None] = 5.0
#: "A95": the value that 95 % of the values inside the boundaries do not exceed.
A95_FRACTION: Final = 0.95
#: A95 acceleration region: the contiguous samples around the acceleration (deceleration) peak
#: where it is at least this fraction of its maximum (uncertain).
ACCEL_REGION_FRACTION: Final = 0.9
#: Constant-speed (vibration) window: first to last sample with |v| >= this fraction of max |v|.
CONSTANT_SPEED_FRACTION: Final = 0.95
#: Shortest trip window accepted by :func:`trip_ride_quality`.
MIN_TRIP_DURATION_S: Final = 1.0
#: Fewest samples accepted by :func:`trip_ride_quality`.
MIN_TRIP_SAMPLES: Final = 32

_UNIFORM_RTOL: Final = 1e-4


# --------------------------------------------------------------------------------------------
# Validation helpers
# --------------------------------------------------------------------------------------------
def _check_fs(fs_hz: float, minimum_hz: float = 0.0, what: str = "") -> float:
    fs = float(fs_hz)
    if not math.isfinite(fs) or fs <= minimum_hz:
        reason = f" ({what})" if what else ""
        msg = f"fs_hz={fs_hz!r} is invalid: expected a finite value > {minimum_hz:g} Hz{reason}."
        raise ValueError(msg)
    return fs


def _as_signal(values: ArrayLike, name: str, min_samples: int = 1) -> NDArray[np.float64]:
    arr = np.asarray(values, dtype=np.float64)
    if arr.ndim != 1:
        msg = f"{name} must be 1-D; got shape {arr.shape}."
        raise ValueError(msg)
    if arr.size < min_samples:
        msg = f"{name} has {arr.size} samples; expected at least {min_samples}."
        raise ValueError(msg)
    bad = ~np.isfinite(arr)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        msg = (
            f"{name} contains {int(bad.sum())} non-finite value(s) (first {name}[{i}]={arr[i]}); "
            "expected finite values only."
        )
        raise ValueError(msg)
    return arr


# --------------------------------------------------------------------------------------------
# Wk frequency weighting
# --------------------------------------------------------------------------------------------
def _wk_sections(
    include_band_limit_lp: bool = True,
) -> list[tuple[list[float], list[float], float]]:
    """Analog Wk as second-order sections ``(b, a, prewarp_hz)`` in descending powers of s."""
    p = WK_PARAMETERS
    w1, w2, w3, w4, w5, w6 = (2.0 * math.pi * p[k] for k in ("f1", "f2", "f3", "f4", "f5", "f6"))
    sections = [
        # band limiting, high pass: s^2 / (s^2 + s w1/Q1 + w1^2)
        ([1.0, 0.0, 0.0], [1.0, w1 / p["q1"], w1**2], p["f1"]),
    ]
    if include_band_limit_lp:
        # band limiting, low pass: w2^2 / (s^2 + s w2/Q2 + w2^2)
        sections.append(([0.0, 0.0, w2**2], [1.0, w2 / p["q2"], w2**2], p["f2"]))
    sections += [
        # a-v transition: (1 + s/w3) / (1 + s/(Q4 w4) + s^2/w4^2)
        ([0.0, w4**2 / w3, w4**2], [1.0, w4 / p["q4"], w4**2], p["f4"]),
        # upward step: (1 + s/(Q5 w5) + s^2/w5^2) / (1 + s/(Q6 w6) + s^2/w6^2) * (w5/w6)^2
        ([1.0, w5 / p["q5"], w5**2], [1.0, w6 / p["q6"], w6**2], math.sqrt(p["f5"] * p["f6"])),
    ]
    return sections


def wk_gain(freq_hz: ArrayLike) -> NDArray[np.float64]:
    """Analog magnitude |Wk(f)| of the ISO 2631-1 vertical weighting, band limiting included.

    Parameters
    ----------
    freq_hz : array_like
        Frequencies in Hz (>= 0, finite).

    Returns
    -------
    numpy.ndarray
        Dimensionless weighting factor, same shape as `freq_hz` (0 at 0 Hz). Matches ISO 8041-1
        Annex B (e.g. 0.4825 at 1 Hz, 1.054 at 6.31 Hz) to < 0.05 %.

    Raises
    ------
    ValueError
        If a frequency is negative or not finite.
    """
    f = np.asarray(freq_hz, dtype=np.float64)
    if f.size and not np.all(np.isfinite(f) & (f >= 0.0)):
        msg = "freq_hz must be finite and >= 0 Hz."
        raise ValueError(msg)
    s = 1j * 2.0 * math.pi * f
    h = np.ones(f.shape, dtype=np.complex128)
    for b, a, _ in _wk_sections():
        h *= np.polyval(b, s) / np.polyval(a, s)
    return np.abs(h)


def wk_weighting_sos(fs_hz: float) -> NDArray[np.float64]:
    """Digital Wk weighting filter at sample rate `fs_hz`, as second-order sections.

    Each analog section of ISO 2631-1 Annex A is mapped by the bilinear transform, prewarped at
    its own characteristic frequency (0.4 Hz, 100 Hz, 12.5 Hz, sqrt(2.37 * 3.35) Hz) so that
    the corner frequencies are exact. The 100 Hz band-limiting low pass is omitted when
    100 Hz >= 0.45 * fs (e.g. fs = 200 Hz, where it would sit at the Nyquist frequency); its
    effect below 30 Hz is < 0.4 %.

    Parameters
    ----------
    fs_hz : float
        Sample rate in Hz; must exceed 25 Hz (twice the 12.5 Hz a-v transition).

    Returns
    -------
    numpy.ndarray
        SOS array of shape (n_sections, 6) for :func:`scipy.signal.sosfilt`.

    Raises
    ------
    ValueError
        If `fs_hz` is not finite or not above 25 Hz.

    Notes
    -----
    At fs = 200 Hz the bilinear mapping is within 1 % of |Wk| up to 16 Hz but -1.8 % at 20 Hz
    and -7 % at 31.5 Hz; :func:`apply_wk` therefore filters at an oversampled rate.
    """
    fs = _check_fs(fs_hz, 2.0 * WK_PARAMETERS["f4"], "Nyquist must exceed the 12.5 Hz transition")
    include_lp = WK_PARAMETERS["f2"] < _BAND_LIMIT_MAX_FS_FRACTION * fs
    rows = []
    for b, a, f_warp in _wk_sections(include_lp):
        # bilinear(..., fs_eff) with fs_eff = pi f / tan(pi f / fs) maps f exactly onto itself.
        fs_eff = math.pi * f_warp / math.tan(math.pi * f_warp / fs)
        bz, az = signal.bilinear(b, a, fs=fs_eff)
        rows.append(np.concatenate([np.pad(bz, (3 - bz.size, 0)), np.pad(az, (3 - az.size, 0))]))
    sos = np.asarray(rows, dtype=np.float64)
    sos[:, :3] /= sos[:, 3:4]
    sos[:, 3:] /= sos[:, 3:4]
    return sos


def apply_wk(
    accel_m_s2: ArrayLike, fs_hz: float, *, oversample: bool = True
) -> NDArray[np.float64]:
    """Apply the ISO 2631-1 Wk weighting to a uniformly sampled acceleration.

    The filter is causal (as in a weighting instrument, ISO 8041-1) and starts in the steady
    state of the first sample, so a constant offset (e.g. gravity) produces no transient.

    Parameters
    ----------
    accel_m_s2 : array_like
        Acceleration in m/s^2, 1-D.
    fs_hz : float
        Sample rate in Hz (> 25 Hz).
    oversample : bool, optional
        If True (default) and ``fs_hz < WK_INTERNAL_MIN_FS_HZ`` (1 kHz), the signal is upsampled
        by the smallest integer factor reaching 1 kHz (polyphase FIR), weighted there with
        :func:`wk_weighting_sos` and taken back at the original instants. At fs = 200 Hz this
        keeps the gain within 0.7 % of the analog |Wk| up to 60 Hz (1.3 % at 80 Hz), against
        -1.8 % at 20 Hz and -7 % at 31.5 Hz without it. If False, the filter runs at `fs_hz`.

    Returns
    -------
    numpy.ndarray
        Wk-weighted acceleration in m/s^2, same length as the input.

    Raises
    ------
    ValueError
        For a non-1-D or non-finite signal or an invalid sample rate.
    """
    fs = _check_fs(fs_hz, 2.0 * WK_PARAMETERS["f4"], "Nyquist must exceed the 12.5 Hz transition")
    x = _as_signal(accel_m_s2, "accel_m_s2")
    factor = 1
    if oversample and fs < WK_INTERNAL_MIN_FS_HZ:
        factor = math.ceil(WK_INTERNAL_MIN_FS_HZ / fs)
    # Wk has zero gain at DC, so removing the first sample changes nothing but keeps a large
    # offset (gravity) out of the polyphase resampler, whose branches differ slightly in DC gain.
    work = x - x[0]
    if factor > 1:
        work = signal.resample_poly(work, factor, 1, padtype="line")
    sos = wk_weighting_sos(fs * factor)
    zi = signal.sosfilt_zi(sos) * work[0]
    y, _ = signal.sosfilt(sos, work, zi=zi)
    return np.asarray(y[::factor], dtype=np.float64)


# --------------------------------------------------------------------------------------------
# ISO 18738 acceleration low pass
# --------------------------------------------------------------------------------------------
def lowpass(
    accel_m_s2: ArrayLike,
    fs_hz: float,
    cutoff_hz: float = ACCEL_LOWPASS_HZ,
    order: int = ACCEL_LOWPASS_ORDER,
    *,
    zero_phase: bool = True,
) -> NDArray[np.float64]:
    """Butterworth low pass used for the ISO 18738 acceleration and jerk parameters.

    Parameters
    ----------
    accel_m_s2 : array_like
        Signal to filter (acceleration in m/s^2, or jerk in m/s^3), 1-D.
    fs_hz : float
        Sample rate in Hz; must exceed ``2 * cutoff_hz`` (with margin, see Raises).
    cutoff_hz : float, optional
        -3 dB frequency of the *overall* response in Hz (default 10 Hz, ISO 18738).
    order : int, optional
        Butterworth order of the designed filter (default 2; the order prescribed by the
        standard was not established).
    zero_phase : bool, optional
        If True (default) filter forward and backward (:func:`scipy.signal.sosfiltfilt`): no time
        shift of the acceleration peaks and boundaries, appropriate for post-processing a
        recorded trip. The design cut-off is raised so that the doubled filter is still -3 dB
        at `cutoff_hz`; the result is a zero-phase filter of order ``2 * order``. If False,
        a causal single pass (as in a real-time instrument) with steady-state initial conditions.

    Returns
    -------
    numpy.ndarray
        Filtered signal, same units and length as the input.

    Raises
    ------
    ValueError
        For a bad signal, ``order < 1``, or a cut-off that is not below the Nyquist frequency.
    """
    x = _as_signal(accel_m_s2, "accel_m_s2")
    if int(order) != order or order < 1:
        msg = f"order={order!r} is invalid: expected an integer >= 1."
        raise ValueError(msg)
    fc = float(cutoff_hz)
    if not math.isfinite(fc) or fc <= 0.0:
        msg = f"cutoff_hz={cutoff_hz!r} is invalid: expected a finite value > 0 Hz."
        raise ValueError(msg)
    design_hz = fc
    if zero_phase:
        # |H|^4 of the doubled Butterworth = 1/2 at fc  <=>  (fc/fd)^(2n) = sqrt(2) - 1
        design_hz = fc / (math.sqrt(2.0) - 1.0) ** (1.0 / (2 * int(order)))
    fs = _check_fs(
        fs_hz, 2.0 * design_hz, f"Nyquist must exceed the {design_hz:.3g} Hz design cut-off"
    )
    sos = signal.butter(int(order), design_hz, btype="low", fs=fs, output="sos")
    if zero_phase:
        return np.asarray(signal.sosfiltfilt(sos, x), dtype=np.float64)
    y, _ = signal.sosfilt(sos, x, zi=signal.sosfilt_zi(sos) * x[0])
    return np.asarray(y, dtype=np.float64)


# --------------------------------------------------------------------------------------------
# A95 and peak-to-peak values
# --------------------------------------------------------------------------------------------
def a95(values: ArrayLike, fraction: float = A95_FRACTION) -> float:
    """Value that `fraction` (default 95 %) of `values` are less than or equal to.

    The smallest sample ``x`` with ``count(values <= x) >= fraction * n`` (inverted empirical
    CDF, no interpolation), so the result is always one of the values.

    Parameters
    ----------
    values : array_like
        Sample values (any unit), 1-D.
    fraction : float, optional
        Fraction in (0, 1], default 0.95.

    Returns
    -------
    float
        The A95 value in the unit of `values`; NaN for an empty input.
    """
    v = np.asarray(values, dtype=np.float64).ravel()
    if not 0.0 < fraction <= 1.0:
        msg = f"fraction={fraction!r} is invalid: expected 0 < fraction <= 1."
        raise ValueError(msg)
    if v.size == 0:
        return math.nan
    return float(np.quantile(v, fraction, method="inverted_cdf"))


def peak_to_peak_values(weighted_m_s2: ArrayLike) -> NDArray[np.float64]:
    """Peak-to-peak values of a vibration signal, adjacent-peak method (ISO 18738 Annex A).

    The signal is cut at its zero crossings (sign changes, a sample equal to 0 counts as
    positive); every complete half-cycle between two successive crossings contributes one peak,
    the sample of largest magnitude in it. Each pair of adjacent peaks (which have opposite
    signs) gives one peak-to-peak value ``|p_i| + |p_{i+1}|``. The incomplete half-cycles before
    the first and after the last crossing are discarded.

    Parameters
    ----------
    weighted_m_s2 : array_like
        Frequency-weighted acceleration in m/s^2, 1-D (normally restricted to the evaluation
        window).

    Returns
    -------
    numpy.ndarray
        Peak-to-peak values in m/s^2, in time order (empty if fewer than two complete
        half-cycles).
    """
    w = np.asarray(weighted_m_s2, dtype=np.float64).ravel()
    if w.size < 3:
        return np.empty(0)
    positive = w >= 0.0
    starts = np.flatnonzero(positive[1:] != positive[:-1]) + 1  # first sample of a new half-cycle
    if starts.size < 3:
        return np.empty(0)
    mags = np.abs(w)
    peaks = np.maximum.reduceat(mags[starts[0] : starts[-1]], starts[:-1] - starts[0])
    return peaks[:-1] + peaks[1:]


# --------------------------------------------------------------------------------------------
# Trip metrics
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TripRideQuality:
    """Ride-quality metrics of one trip (all magnitudes positive, SI units).

    Attributes
    ----------
    max_accel_m_s2, max_decel_m_s2 : float
        Largest 10 Hz-filtered acceleration and deceleration in the direction of travel.
    a95_accel_m_s2, a95_decel_m_s2 : float
        A95 of the filtered acceleration (deceleration) over its A95 region: the contiguous
        samples around the peak where it is >= ``ACCEL_REGION_FRACTION`` of the peak.
    max_jerk_m_s3 : float
        Largest |jerk|, jerk = d/dt of the filtered acceleration (then low passed at
        ``JERK_LOWPASS_HZ`` unless disabled).
    max_pk_pk_vibration_m_s2, a95_pk_pk_vibration_m_s2 : float
        Maximum and A95 of the Wk-weighted peak-to-peak values inside the constant-speed window
        (NaN if the window holds fewer than two complete half-cycles).
    constant_speed_window_s : tuple[float, float]
        Start and end time (s, on the input time axis) of the constant-speed window.
    max_speed_m_s, v95_speed_m_s : float
        Largest |speed| of the trip and the A95 of |speed| inside the constant-speed window.
    direction : int
        +1 for an upward (positive-speed) trip, -1 for a downward one.
    n_pk_pk : int
        Number of peak-to-peak values behind the vibration metrics.
    sample_rate_hz : float
        Sample rate of the input.
    """

    max_accel_m_s2: float
    max_decel_m_s2: float
    a95_accel_m_s2: float
    a95_decel_m_s2: float
    max_jerk_m_s3: float
    max_pk_pk_vibration_m_s2: float
    a95_pk_pk_vibration_m_s2: float
    constant_speed_window_s: tuple[float, float]
    max_speed_m_s: float
    v95_speed_m_s: float
    direction: int
    n_pk_pk: int
    sample_rate_hz: float

    def as_dict(self) -> dict[str, float]:
        """Flat mapping of every metric to a float.

        The window becomes ``constant_speed_window_start_s`` / ``constant_speed_window_end_s``;
        integers (direction, count) are converted to float.

        Returns
        -------
        dict[str, float]
            Metric name to value, in SI units as in the attribute names.
        """
        out: dict[str, float] = {}
        for name, value in self.__dict__.items():
            if name == "constant_speed_window_s":
                out["constant_speed_window_start_s"] = float(value[0])
                out["constant_speed_window_end_s"] = float(value[1])
            else:
                out[name] = float(value)
        return out


def _uniform_fs(time_s: NDArray[np.float64]) -> float:
    dt = np.diff(time_s)
    if np.any(dt <= 0.0):
        i = int(np.flatnonzero(dt <= 0.0)[0])
        msg = (
            f"time_s is not strictly increasing at index {i + 1} "
            f"(time_s[{i}]={float(time_s[i])!r}, time_s[{i + 1}]={float(time_s[i + 1])!r}); "
            "expected uniformly increasing sample times."
        )
        raise ValueError(msg)
    step = float(np.median(dt))
    dev = np.abs(dt - step)
    if float(dev.max()) > _UNIFORM_RTOL * step:
        i = int(np.argmax(dev))
        msg = (
            f"time_s is not uniformly sampled: step time_s[{i + 1}]-time_s[{i}]={float(dt[i])!r} s "
            f"differs from the median step {step!r} s by more than {_UNIFORM_RTOL:g} relative; "
            "expected a uniform sample step."
        )
        raise ValueError(msg)
    return 1.0 / step


def _region_around_peak(x: NDArray[np.float64], fraction: float) -> tuple[float, float]:
    """Peak of `x` and the A95 of the contiguous run around it where ``x >= fraction * peak``."""
    i_pk = int(np.argmax(x))
    peak = float(x[i_pk])
    if peak <= 0.0:
        return 0.0, 0.0
    inside = x >= fraction * peak
    lo = i_pk
    while lo > 0 and inside[lo - 1]:
        lo -= 1
    hi = i_pk
    while hi < x.size - 1 and inside[hi + 1]:
        hi += 1
    return peak, a95(x[lo : hi + 1])


def trip_ride_quality(
    time_s: ArrayLike,
    accel_m_s2: ArrayLike,
    speed_m_s: ArrayLike | None = None,
    *,
    accel_cutoff_hz: float = ACCEL_LOWPASS_HZ,
    jerk_cutoff_hz: float | None = JERK_LOWPASS_HZ,
    accel_region_fraction: float = ACCEL_REGION_FRACTION,
    constant_speed_fraction: float = CONSTANT_SPEED_FRACTION,
    constant_speed_margin_s: float = 0.0,
) -> TripRideQuality:
    """Ride-quality metrics of one trip from its vertical car acceleration.

    Parameters
    ----------
    time_s : array_like
        Uniformly spaced sample times in s covering one trip (rest to rest, or at least
        including its acceleration, cruise and deceleration), >= 1 s and >= 32 samples.
    accel_m_s2 : array_like
        Vertical car acceleration in m/s^2, positive up, gravity excluded (a constant offset
        does not disturb the vibration metrics but does bias the acceleration metrics).
    speed_m_s : array_like, optional
        Vertical car speed in m/s, positive up. If omitted it is the trapezoidal integral of
        `accel_m_s2` from 0 at the first sample (the window must then start at rest).
    accel_cutoff_hz : float, optional
        Cut-off of the zero-phase acceleration low pass, Hz (default 10, ISO 18738).
    jerk_cutoff_hz : float or None, optional
        Cut-off of the additional zero-phase low pass applied to the jerk, Hz (default 5);
        None for none.
    accel_region_fraction : float, optional
        Fraction of the peak bounding the A95 acceleration/deceleration regions (default 0.9).
    constant_speed_fraction : float, optional
        Fraction of max |speed| bounding the constant-speed window (default 0.95).
    constant_speed_margin_s : float, optional
        Time in s removed from each end of that window before V95 and the vibration metrics are
        evaluated (default 0, the plain reading of the V95 boundaries). The window opens while
        the acceleration is still ramping down (at 95 % speed a jerk-limited profile still has
        a = sqrt(0.1 j v_max), 0.45 m/s^2 for j = 1 m/s^3 and v_max = 2 m/s), and Wk, whose
        0.4 Hz high pass rings for ~1-2 s,
        turns that ramp into a slow component of order 0.1 m/s^2 per m/s^3 of jerk that inflates
        peak-to-peak values; a margin of ~2 s removes it. This option is not from the standard.

    Returns
    -------
    TripRideQuality
        The metrics; see its attributes for definitions.

    Raises
    ------
    ValueError
        Naming the field, value and expectation, for: non-1-D or mismatched arrays, NaN/inf,
        non-increasing or non-uniform `time_s`, a window shorter than 1 s or 32 samples, a
        sample rate too low for the filters, a trip with zero speed, fractions outside (0, 1),
        or a margin that is negative or leaves no sample of the constant-speed window.
    """
    t = _as_signal(time_s, "time_s", MIN_TRIP_SAMPLES)
    a = _as_signal(accel_m_s2, "accel_m_s2", MIN_TRIP_SAMPLES)
    if a.size != t.size:
        msg = f"accel_m_s2 has {a.size} samples; expected {t.size} (the length of time_s)."
        raise ValueError(msg)
    duration = float(t[-1] - t[0])
    if duration < MIN_TRIP_DURATION_S:
        msg = (
            f"time_s spans {duration!r} s; expected a trip window of at least "
            f"{MIN_TRIP_DURATION_S:g} s."
        )
        raise ValueError(msg)
    fs = _uniform_fs(t)
    for name, frac in (
        ("accel_region_fraction", accel_region_fraction),
        ("constant_speed_fraction", constant_speed_fraction),
    ):
        if not 0.0 < frac < 1.0:
            msg = f"{name}={frac!r} is invalid: expected 0 < {name} < 1."
            raise ValueError(msg)
    margin = float(constant_speed_margin_s)
    if not math.isfinite(margin) or margin < 0.0:
        msg = (
            f"constant_speed_margin_s={constant_speed_margin_s!r} is invalid: "
            "expected a finite value >= 0 s."
        )
        raise ValueError(msg)

    if speed_m_s is None:
        v = cumulative_trapezoid(a, t, initial=0.0)
    else:
        v = _as_signal(speed_m_s, "speed_m_s")
        if v.size != t.size:
            msg = f"speed_m_s has {v.size} samples; expected {t.size} (the length of time_s)."
            raise ValueError(msg)
    speed = np.abs(v)
    i_vmax = int(np.argmax(speed))
    v_max = float(speed[i_vmax])
    if v_max <= 0.0:
        msg = "speed_m_s is zero throughout (max |speed| = 0.0 m/s); expected a moving trip."
        raise ValueError(msg)
    direction = 1 if v[i_vmax] > 0.0 else -1

    # --- performance parameters (10 Hz low-passed acceleration) -----------------------------
    a_lp = lowpass(a, fs, accel_cutoff_hz)
    a_travel = direction * a_lp
    max_acc, a95_acc = _region_around_peak(a_travel, accel_region_fraction)
    max_dec, a95_dec = _region_around_peak(-a_travel, accel_region_fraction)
    jerk = np.gradient(a_lp, 1.0 / fs)
    if jerk_cutoff_hz is not None:
        jerk = lowpass(jerk, fs, jerk_cutoff_hz)
    max_jerk = float(np.max(np.abs(jerk)))

    # --- constant-speed window and vibration ------------------------------------------------
    cruise = np.flatnonzero(speed >= constant_speed_fraction * v_max)
    i0 = int(np.searchsorted(t, t[cruise[0]] + margin - 0.5 / fs))
    i1 = int(np.searchsorted(t, t[cruise[-1]] - margin + 0.5 / fs)) - 1
    if i1 < i0:
        msg = (
            f"constant_speed_margin_s={margin!r} s removes the whole constant-speed window "
            f"({float(t[cruise[0]]):.6g} s to {float(t[cruise[-1]]):.6g} s); "
            "expected a margin below half its length."
        )
        raise ValueError(msg)
    weighted = apply_wk(a, fs)
    pk_pk = peak_to_peak_values(weighted[i0 : i1 + 1])
    max_pk = float(pk_pk.max()) if pk_pk.size else math.nan

    return TripRideQuality(
        max_accel_m_s2=max_acc,
        max_decel_m_s2=max_dec,
        a95_accel_m_s2=a95_acc,
        a95_decel_m_s2=a95_dec,
        max_jerk_m_s3=max_jerk,
        max_pk_pk_vibration_m_s2=max_pk,
        a95_pk_pk_vibration_m_s2=a95(pk_pk),
        constant_speed_window_s=(float(t[i0]), float(t[i1])),
        max_speed_m_s=v_max,
        v95_speed_m_s=a95(speed[i0 : i1 + 1]),
        direction=direction,
        n_pk_pk=int(pk_pk.size),
        sample_rate_hz=fs,
    )
