"""Lift ride-quality metrics of one trip, after ISO 18738-1 with ISO 2631-1 Wk weighting.

What is computed, from the vertical car acceleration of one trip (see ``docs/ride_quality.md``
for every definition, the clause it follows and how sure we are of it):

* **Motion phases** (:class:`MotionPhases`): the seven phases of a jerk-limited trip (jerk-in,
  constant acceleration, jerk-out, constant speed, jerk-in, constant deceleration, jerk-out),
  from the reference's jerk breakpoints when the trip has a reference, else read from the
  measured acceleration (:func:`phases_from_acceleration`). Every region below is one of them.
* **Performance parameters** from the acceleration low-pass filtered at 10 Hz
  (:func:`lowpass`): maximum acceleration and deceleration over their phases, their A95 over
  the constant-acceleration (-deceleration) region between the two jerk phases, and the
  maximum jerk (time derivative of the filtered acceleration, smoothed once more at 5 Hz).
* **Vertical vibration** from the Wk-weighted acceleration (:func:`apply_wk`, ISO 2631-1
  Annex A / ISO 8041-1): maximum and A95 peak-to-peak value over the constant-speed region
  (end of jerk-out to start of jerk-in), peak-to-peak values taken between adjacent peaks of
  opposite sign, one peak per half-cycle between zero crossings (:func:`peak_to_peak_values`).
  The Wk response of the vibration-free motion profile is subtracted first, because the Wk
  0.4 Hz high pass carries the jerk-out into the region for 1–2 s. A trip without a
  constant-speed region reports the vibration as not applicable (None, with the reason).

Sign convention: "acceleration" is the acceleration **in the direction of travel**, so the
first phase of a downward trip is acceleration, not deceleration; the direction is the sign of
the speed where its magnitude is largest. Reported decelerations are positive magnitudes.

ISO 18738-1:2012 itself could not be consulted, only secondary sources (see the docs). The
constants marked *uncertain* below encode the readings chosen; they are module constants and
keyword arguments so that a reader holding the standard can change them in one place.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Final

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import signal
from scipy.integrate import cumulative_trapezoid

__all__ = [
    "A95_FRACTION",
    "ACCEL_LOWPASS_HZ",
    "ACCEL_LOWPASS_ORDER",
    "JERK_LOWPASS_HZ",
    "MIN_CONSTANT_SPEED_S",
    "MIN_REGION_SAMPLES",
    "MIN_TRIP_DURATION_S",
    "MIN_TRIP_SAMPLES",
    "PHASE_BOUNDARIES",
    "PHASE_DETECTION_LOWPASS_HZ",
    "WK_INTERNAL_MIN_FS_HZ",
    "WK_PARAMETERS",
    "MotionPhases",
    "TripRideQuality",
    "a95",
    "apply_wk",
    "lowpass",
    "peak_to_peak_values",
    "phases_from_acceleration",
    "profile_acceleration",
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
#: Shortest constant-speed region (end of jerk-out to start of jerk-in) the vibration metrics
#: are evaluated on, s (uncertain: our reading; one period of 1 Hz, the lowest frequency Wk
#: weights by about half, 0.48). Shorter regions report the vibration as not applicable.
MIN_CONSTANT_SPEED_S: Final = 1.0
#: Fewest samples a constant-acceleration or constant-speed region must hold for its A95
#: (with 20 samples the A95 is the 19th smallest, i.e. at least one value lies above it).
MIN_REGION_SAMPLES: Final = 20
#: Low pass used only to read the motion phases from a measured acceleration, Hz: passes the
#: jerk ramps (0.5 s on the thesis trip) and removes rope/car vibration (7.5 Hz and up).
PHASE_DETECTION_LOWPASS_HZ: Final = 2.0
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
# Motion phases of a trip
# --------------------------------------------------------------------------------------------
#: Names of the eight phase boundaries of :class:`MotionPhases`, in time order.
PHASE_BOUNDARIES: Final = (
    "start_s",               # t0: motion starts, acceleration jerk-in begins
    "accel_reached_s",       # t1: jerk-in ends, constant acceleration begins
    "accel_jerk_out_s",      # t2: constant acceleration ends, jerk-out begins
    "constant_speed_s",      # t3: jerk-out ends, constant speed begins
    "decel_jerk_in_s",       # t4: constant speed ends, deceleration jerk-in begins
    "decel_reached_s",       # t5: constant deceleration begins
    "decel_jerk_out_s",      # t6: constant deceleration ends
    "stop_s",                # t7: the car is at rest
)


@dataclass(frozen=True)
class MotionPhases:
    """The eight boundaries of a rest-to-rest trip's motion phases (jerk breakpoints), s.

    A jerk-limited trip is seven phases: jerk-in, constant acceleration, jerk-out, constant
    speed, jerk-in, constant deceleration, jerk-out. Phases a trip does not reach have zero
    length (``t1 == t2`` without an acceleration plateau, ``t3 == t4`` without a cruise).

    Attributes
    ----------
    times_s : tuple of float
        t0 … t7 in s, non-decreasing (names in :data:`PHASE_BOUNDARIES`).
    source : str
        ``"reference"`` (the trip's commanded jerk breakpoints) or ``"measured"``
        (:func:`phases_from_acceleration`).
    """

    times_s: tuple[float, ...]
    source: str = "reference"

    def __post_init__(self) -> None:
        t = tuple(float(x) for x in self.times_s)
        if len(t) != len(PHASE_BOUNDARIES) or not all(math.isfinite(x) for x in t):
            msg = (f"times_s={self.times_s!r} is invalid: expected {len(PHASE_BOUNDARIES)} "
                   "finite boundary times in s (t0 … t7).")
            raise ValueError(msg)
        if any(b < a for a, b in zip(t, t[1:], strict=False)):
            msg = f"times_s={t!r} is invalid: expected non-decreasing boundary times."
            raise ValueError(msg)
        object.__setattr__(self, "times_s", t)

    @classmethod
    def from_trip(cls, trip: Any) -> MotionPhases:
        """From a :class:`hoisttwin.plant.trajectory.Trip` (its ``segment_times_s``)."""
        return cls(tuple(trip.segment_times_s), "reference")

    @property
    def acceleration_phase_s(self) -> tuple[float, float]:
        """(t0, t3): jerk-in, constant acceleration and jerk-out, s."""
        return self.times_s[0], self.times_s[3]

    @property
    def constant_acceleration_s(self) -> tuple[float, float]:
        """(t1, t2): between the two jerk phases of the acceleration, s."""
        return self.times_s[1], self.times_s[2]

    @property
    def constant_speed_s(self) -> tuple[float, float]:
        """(t3, t4): from the end of the jerk-out to the start of the jerk-in, s."""
        return self.times_s[3], self.times_s[4]

    @property
    def constant_deceleration_s(self) -> tuple[float, float]:
        """(t5, t6): between the two jerk phases of the deceleration, s."""
        return self.times_s[5], self.times_s[6]

    @property
    def deceleration_phase_s(self) -> tuple[float, float]:
        """(t4, t7), s."""
        return self.times_s[4], self.times_s[7]


def _crossing(t: NDArray[np.float64], x: NDArray[np.float64], level: float, i0: int, i1: int,
              *, first: bool) -> float:
    """Time where ``x`` crosses ``level`` between samples i0..i1, linearly interpolated.

    ``first``: the first sample at or above ``level`` scanning forward from ``i0``, else the
    last one scanning backward from ``i1``; interpolated against its neighbour outside.
    """
    seg = np.flatnonzero(x[i0 : i1 + 1] >= level)
    if first:
        i = i0 + int(seg[0])
        j = i - 1
    else:
        i = i0 + int(seg[-1])
        j = i + 1
    if j < 0 or j >= x.size or x[i] == x[j]:
        return float(t[i])
    return float(t[j] + (level - x[j]) * (t[i] - t[j]) / (x[i] - x[j]))


#: Crossings (fractions of a pulse's level) that define a ramp's straight line; away from the
#: corners, which the detection low pass rounds off (uncertain: our reading).
_RAMP_FRACTIONS: Final = (0.2, 0.8)


def _pulse_boundaries(t: NDArray[np.float64], x: NDArray[np.float64]
                      ) -> tuple[tuple[float, float, float, float], float]:
    """Ramp boundaries (start, level reached, level left, end) of the largest positive pulse.

    The level L is the median of the pulse's samples >= 90 % of its peak (the plateau, or the
    top of a triangle). Each ramp is the straight line through its crossings of
    ``_RAMP_FRACTIONS`` of L, extended to 0 % and 100 %; returns those four times and L.
    """
    lo_f, hi_f = _RAMP_FRACTIONS
    i_pk = int(np.argmax(x))
    lo = i_pk
    while lo > 0 and x[lo - 1] > 0.0:
        lo -= 1
    hi = i_pk
    while hi < x.size - 1 and x[hi + 1] > 0.0:
        hi += 1
    top = x[lo : hi + 1]
    level = float(np.median(top[top >= 0.9 * x[i_pk]]))
    r_lo = _crossing(t, x, lo_f * level, lo, i_pk, first=True)
    r_hi = _crossing(t, x, hi_f * level, lo, i_pk, first=True)
    f_hi = _crossing(t, x, hi_f * level, i_pk, hi, first=False)
    f_lo = _crossing(t, x, lo_f * level, i_pk, hi, first=False)
    # The line through the two crossings reaches 0 % and 100 % this far beyond them:
    span = hi_f - lo_f
    start = r_lo - lo_f / span * (r_hi - r_lo)
    reached = r_hi + (1.0 - hi_f) / span * (r_hi - r_lo)
    left = f_hi - (1.0 - hi_f) / span * (f_lo - f_hi)
    end = f_lo + lo_f / span * (f_lo - f_hi)
    if reached > left:  # no plateau: the ramps meet at the top
        reached = left = 0.5 * (reached + left)
    return (start, reached, left, end), level


def phases_from_acceleration(time_s: ArrayLike, accel_m_s2: ArrayLike,
                             speed_m_s: ArrayLike | None = None, *,
                             smoothing_hz: float = PHASE_DETECTION_LOWPASS_HZ
                             ) -> tuple[MotionPhases, float, float]:
    """Motion phases of a trip read from its measured acceleration (no reference needed).

    The acceleration is low passed (zero phase) at `smoothing_hz` so that rope and car
    vibration (here 7.5–34 Hz) do not cut the pulses; then the acceleration pulse (largest
    value in the direction of travel) and the deceleration pulse (largest against it) each
    give their ramps by :func:`_pulse_boundaries`: the straight line through the 20 % and
    80 % crossings of the pulse's level, extended to 0 % and 100 %.
    These first estimates are then refined by a least-squares fit of the trapezoidal profile
    (:func:`profile_acceleration`) to the unfiltered acceleration, which on an exact
    jerk-limited trip recovers the jerk breakpoints to < 1 ms (tested).

    Parameters
    ----------
    time_s, accel_m_s2 : array_like
        Uniform sample times (s) and vertical acceleration (m/s², up positive) of one trip.
    speed_m_s : array_like, optional
        Vertical speed (m/s, up positive) for the direction of travel; integrated from the
        acceleration if omitted.
    smoothing_hz : float, optional
        −3 dB frequency of the detection low pass, Hz (default 2).

    Returns
    -------
    phases : MotionPhases
        With ``source = "measured"``.
    accel_level_m_s2, decel_level_m_s2 : float
        Plateau levels (magnitudes) of the acceleration and the deceleration pulse, m/s².

    Raises
    ------
    ValueError
        If the trip has no acceleration pulse followed by a deceleration pulse.
    """
    t = _as_signal(time_s, "time_s", MIN_TRIP_SAMPLES)
    a = _as_signal(accel_m_s2, "accel_m_s2", MIN_TRIP_SAMPLES)
    fs = _uniform_fs(t)
    v = cumulative_trapezoid(a, t, initial=0.0) if speed_m_s is None else \
        _as_signal(speed_m_s, "speed_m_s")
    i_vmax = int(np.argmax(np.abs(v)))
    direction = 1.0 if v[i_vmax] >= 0.0 else -1.0
    x = direction * lowpass(a, fs, smoothing_hz)
    # Both pulses must stand out of the filter's ringing (10 % of the other pulse) and come
    # in the order of a rest-to-rest trip.
    if x.max() <= 0.1 * -x.min() or -x.min() <= 0.1 * x.max() \
            or int(np.argmax(x)) >= int(np.argmin(x)):
        msg = ("accel_m_s2 has no acceleration pulse followed by a deceleration pulse in the "
               "direction of travel; expected one rest-to-rest trip.")
        raise ValueError(msg)
    acc, level_a = _pulse_boundaries(t, x)
    dec, level_d = _pulse_boundaries(t, -x)
    if dec[0] < acc[3]:  # the phases touch (no cruise): meet halfway
        acc = (*acc[:3], 0.5 * (acc[3] + dec[0]))
        dec = (acc[3], *dec[1:])
    guess = MotionPhases((*acc, *dec), "measured")
    return _fit_profile(t, a, int(direction), guess, level_a, level_d)


def _fit_profile(t: NDArray[np.float64], a: NDArray[np.float64], direction: int,
                 guess: MotionPhases, level_a: float, level_d: float
                 ) -> tuple[MotionPhases, float, float]:
    """Least-squares fit of the trapezoidal profile to the unfiltered acceleration.

    Unknowns: t0, the seven phase durations (>= 0) and the two plateau levels. The crossing
    estimate is the start; the fit removes its bias (the detection low pass rounds the ramp
    corners, which moves the crossings by ~5 ms on the thesis trip) and, being a projection,
    averages vibration out instead of reading it at single samples.
    """
    from scipy.optimize import least_squares

    times = np.asarray(guess.times_s)
    x0 = np.concatenate([[times[0]], np.diff(times), [level_a, level_d]])
    lower = np.concatenate([[t[0]], np.zeros(7), [0.0, 0.0]])
    upper = np.concatenate([[t[-1]], np.full(7, t[-1] - t[0]), [np.inf, np.inf]])
    x0 = np.clip(x0, lower, upper)

    def unpack(p: NDArray[np.float64]) -> MotionPhases:
        return MotionPhases(tuple(p[0] + np.concatenate([[0.0], np.cumsum(p[1:8])])),
                            "measured")

    def residual(p: NDArray[np.float64]) -> NDArray[np.float64]:
        return profile_acceleration(t, unpack(p), p[8], p[9], direction) - a

    sol = least_squares(residual, x0, bounds=(lower, upper), x_scale="jac",
                        diff_step=1e-6, xtol=1e-12, ftol=1e-12)
    phases = unpack(sol.x)
    if phases.times_s[-1] > t[-1]:  # bounded durations may overrun the window: clip
        phases = MotionPhases(tuple(min(x, float(t[-1])) for x in phases.times_s), "measured")
    return phases, float(sol.x[8]), float(sol.x[9])


def profile_acceleration(time_s: ArrayLike, phases: MotionPhases, accel_level_m_s2: float,
                         decel_level_m_s2: float, direction: int) -> NDArray[np.float64]:
    """The ideal jerk-limited acceleration through the phase boundaries (trapezoids), m/s².

    0 before t0, a linear ramp to ``direction·accel_level`` at t1, held to t2, back to 0 at
    t3, 0 to t4, down to ``−direction·decel_level`` at t5, held to t6, 0 again at t7.

    Parameters
    ----------
    time_s : array_like
        Sample times, s.
    phases : MotionPhases
        Boundaries.
    accel_level_m_s2, decel_level_m_s2 : float
        Plateau magnitudes, m/s².
    direction : int
        +1 up, −1 down.

    Returns
    -------
    numpy.ndarray
        The profile at `time_s`, m/s² (up positive).
    """
    la, ld = direction * accel_level_m_s2, -direction * decel_level_m_s2
    values = (0.0, la, la, 0.0, 0.0, ld, ld, 0.0)
    xp, fp = [], []
    for tb, val in zip(phases.times_s, values, strict=True):
        if xp and tb <= xp[-1]:  # a phase of zero length: both boundaries carry the same value
            continue
        xp.append(tb)
        fp.append(val)
    return np.interp(np.asarray(time_s, dtype=np.float64), xp, fp, left=0.0, right=0.0)


# --------------------------------------------------------------------------------------------
# Trip metrics
# --------------------------------------------------------------------------------------------
_NUMERIC_FIELDS: Final = (
    "max_accel_m_s2", "max_decel_m_s2", "a95_accel_m_s2", "a95_decel_m_s2", "max_jerk_m_s3",
    "max_pk_pk_vibration_m_s2", "a95_pk_pk_vibration_m_s2", "max_speed_m_s", "v95_speed_m_s",
    "direction", "n_pk_pk", "sample_rate_hz",
)
_WINDOW_FIELDS: Final = ("constant_acceleration_window_s", "constant_speed_window_s",
                         "constant_deceleration_window_s")


@dataclass(frozen=True)
class TripRideQuality:
    """Ride-quality metrics of one trip (all magnitudes positive, SI units).

    A metric that does not apply to the trip is ``None`` and :attr:`not_applicable` says why
    (never a number from a window the trip does not have).

    Attributes
    ----------
    max_accel_m_s2, max_decel_m_s2 : float
        Largest 10 Hz-filtered acceleration over the acceleration phase (t0–t3) and largest
        deceleration over the deceleration phase (t4–t7), in the direction of travel.
    a95_accel_m_s2, a95_decel_m_s2 : float or None
        A95 of the filtered acceleration (deceleration) over the constant-acceleration
        (-deceleration) region between its two jerk phases (t1–t2, t5–t6); None if that
        region holds fewer than ``MIN_REGION_SAMPLES`` samples.
    max_jerk_m_s3 : float
        Largest |jerk| over the window, jerk = d/dt of the filtered acceleration (then low
        passed at ``JERK_LOWPASS_HZ`` unless disabled).
    max_pk_pk_vibration_m_s2, a95_pk_pk_vibration_m_s2 : float or None
        Maximum and A95 of the Wk-weighted peak-to-peak values over the constant-speed region
        t3–t4 (end of jerk-out to start of jerk-in); None if the trip has no constant-speed
        region of at least ``MIN_CONSTANT_SPEED_S``.
    constant_acceleration_window_s, constant_speed_window_s, constant_deceleration_window_s
        (start, end) in s on the input time axis, or None where the region does not apply.
    phases : MotionPhases
        The phase boundaries used, with their source ("reference" or "measured").
    max_speed_m_s : float
        Largest |speed| of the trip.
    v95_speed_m_s : float or None
        A95 of |speed| over the constant-speed region.
    direction : int
        +1 for an upward (positive-speed) trip, -1 for a downward one.
    n_pk_pk : int
        Number of peak-to-peak values behind the vibration metrics.
    sample_rate_hz : float
        Sample rate of the input.
    profile_subtracted : bool
        Whether the Wk response of the trip's motion profile was removed before the vibration
        metrics (docs/ride_quality.md §8).
    not_applicable : dict[str, str]
        Metric name -> the reason it is None.
    """

    max_accel_m_s2: float
    max_decel_m_s2: float
    a95_accel_m_s2: float | None
    a95_decel_m_s2: float | None
    max_jerk_m_s3: float
    max_pk_pk_vibration_m_s2: float | None
    a95_pk_pk_vibration_m_s2: float | None
    constant_acceleration_window_s: tuple[float, float] | None
    constant_speed_window_s: tuple[float, float] | None
    constant_deceleration_window_s: tuple[float, float] | None
    phases: MotionPhases
    max_speed_m_s: float
    v95_speed_m_s: float | None
    direction: int
    n_pk_pk: int
    sample_rate_hz: float
    profile_subtracted: bool = True
    not_applicable: dict[str, str] = field(default_factory=dict)

    def as_dict(self) -> dict[str, float | None]:
        """Flat mapping of every numeric metric to a float (None where not applicable).

        Each window becomes ``<name>_start_s`` / ``<name>_end_s`` (``…_window_s`` →
        ``…_window_start_s``); the phase boundaries are ``phase_<name>`` with the names of
        :data:`PHASE_BOUNDARIES`; integers (direction, count) are converted to float. The
        reasons for None values are in :attr:`not_applicable`, the phase source in
        :attr:`phases`.

        Returns
        -------
        dict[str, float or None]
            Metric name to value, in SI units as in the names.
        """
        out: dict[str, float | None] = {}
        for name in _NUMERIC_FIELDS:
            value = getattr(self, name)
            out[name] = None if value is None else float(value)
        for name in _WINDOW_FIELDS:
            win = getattr(self, name)
            stem = name[: -len("_s")]
            out[f"{stem}_start_s"] = None if win is None else float(win[0])
            out[f"{stem}_end_s"] = None if win is None else float(win[1])
        for name, value in zip(PHASE_BOUNDARIES, self.phases.times_s, strict=True):
            out[f"phase_{name}"] = float(value)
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


def _inside(t: NDArray[np.float64], span: tuple[float, float]) -> NDArray[np.bool_]:
    """Samples with span[0] <= t <= span[1] (a tolerance of 1e-9 s for boundaries on samples)."""
    return (t >= span[0] - 1e-9) & (t <= span[1] + 1e-9)


def trip_ride_quality(
    time_s: ArrayLike,
    accel_m_s2: ArrayLike,
    speed_m_s: ArrayLike | None = None,
    *,
    phases: MotionPhases | None = None,
    reference_accel_m_s2: ArrayLike | None = None,
    subtract_profile: bool = True,
    accel_cutoff_hz: float = ACCEL_LOWPASS_HZ,
    jerk_cutoff_hz: float | None = JERK_LOWPASS_HZ,
    min_constant_speed_s: float = MIN_CONSTANT_SPEED_S,
) -> TripRideQuality:
    """Ride-quality metrics of one trip from its vertical car acceleration (ISO 18738-1).

    The regions come from the trip's **motion phases**: the reference's jerk breakpoints when
    `phases` is given (e.g. :meth:`MotionPhases.from_trip`), otherwise the phases read from
    the measured acceleration (:func:`phases_from_acceleration`). See docs/ride_quality.md for
    each definition and the clause it follows.

    Parameters
    ----------
    time_s : array_like
        Uniformly spaced sample times in s covering one trip from rest to rest, >= 1 s and
        >= 32 samples.
    accel_m_s2 : array_like
        Vertical car acceleration in m/s^2, positive up, gravity excluded (a constant offset
        does not disturb the vibration metrics but does bias the acceleration metrics).
    speed_m_s : array_like, optional
        Vertical car speed in m/s, positive up. If omitted it is the trapezoidal integral of
        `accel_m_s2` from 0 at the first sample (the window must then start at rest).
    phases : MotionPhases, optional
        Phase boundaries; read from the acceleration if omitted. They must lie within the
        window.
    reference_accel_m_s2 : array_like, optional
        The commanded acceleration (m/s^2, up positive) at `time_s`: the motion profile whose
        Wk response is subtracted before the vibration metrics. If omitted, a trapezoidal
        profile through `phases` with plateau levels fitted to the measurement is used.
    subtract_profile : bool, optional
        If True (default) the vibration metrics are taken from Wk(a − profile); the profile
        is vibration-free, and in the constant-speed region it is zero, so this removes only
        the tail of the Wk 0.4 Hz high pass's response to the preceding jerk-out (~0.2 m/s²
        on the thesis trip). False gives the plain Wk(a) of an instrument.
    accel_cutoff_hz : float, optional
        Cut-off of the zero-phase acceleration low pass, Hz (default 10, ISO 18738).
    jerk_cutoff_hz : float or None, optional
        Cut-off of the additional zero-phase low pass applied to the jerk, Hz (default 5);
        None for none.
    min_constant_speed_s : float, optional
        Shortest constant-speed region the vibration metrics are evaluated on, s (default 1).

    Returns
    -------
    TripRideQuality
        The metrics; metrics that do not apply are None with the reason in
        ``not_applicable``.

    Raises
    ------
    ValueError
        Naming the field, value and expectation, for: non-1-D or mismatched arrays, NaN/inf,
        non-increasing or non-uniform `time_s`, a window shorter than 1 s or 32 samples, a
        sample rate too low for the filters, a trip with zero speed, phases outside the
        window, or (phases not given) no acceleration/deceleration pulse to read them from.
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
    min_cs = float(min_constant_speed_s)
    if not math.isfinite(min_cs) or min_cs < 0.0:
        msg = (f"min_constant_speed_s={min_constant_speed_s!r} is invalid: expected a finite "
               "value >= 0 s.")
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

    a_lp = lowpass(a, fs, accel_cutoff_hz)
    a_travel = direction * a_lp
    if phases is None:
        phases, level_a, level_d = phases_from_acceleration(t, a, v)
    else:
        tol = 0.5 / fs
        if phases.times_s[0] < t[0] - tol or phases.times_s[-1] > t[-1] + tol:
            msg = (f"phases span {phases.times_s[0]:.6g} s to {phases.times_s[-1]:.6g} s; "
                   f"expected them within the window {float(t[0]):.6g} s to "
                   f"{float(t[-1]):.6g} s.")
            raise ValueError(msg)
        level_a = level_d = math.nan  # fitted below if a profile is needed
    not_applicable: dict[str, str] = {}

    # --- acceleration, deceleration (10 Hz low-passed acceleration) -------------------------
    max_acc = float(np.max(a_travel[_inside(t, phases.acceleration_phase_s)], initial=0.0))
    max_dec = float(np.max(-a_travel[_inside(t, phases.deceleration_phase_s)], initial=0.0))
    a95s: dict[str, float | None] = {}
    windows: dict[str, tuple[float, float] | None] = {}
    for key, span, x, what in (
        ("a95_accel_m_s2", phases.constant_acceleration_s, a_travel, "acceleration"),
        ("a95_decel_m_s2", phases.constant_deceleration_s, -a_travel, "deceleration"),
    ):
        inside = _inside(t, span)
        if int(inside.sum()) < MIN_REGION_SAMPLES:
            a95s[key] = None
            windows[key] = None
            not_applicable[key] = (
                f"no constant-{what} phase: {int(inside.sum())} samples between the jerk "
                f"phases ({span[0]:.3f} s to {span[1]:.3f} s), fewer than "
                f"{MIN_REGION_SAMPLES}; the trip does not reach a constant {what}")
        else:
            a95s[key] = a95(x[inside])
            windows[key] = (float(t[inside][0]), float(t[inside][-1]))

    jerk = np.gradient(a_lp, 1.0 / fs)
    if jerk_cutoff_hz is not None:
        jerk = lowpass(jerk, fs, jerk_cutoff_hz)
    max_jerk = float(np.max(np.abs(jerk)))

    # --- constant-speed region and vibration ------------------------------------------------
    cs0, cs1 = phases.constant_speed_s
    cruise = _inside(t, (cs0, cs1))
    max_pk: float | None = None
    a95_pk: float | None = None
    v95: float | None = None
    n_pk = 0
    cs_window: tuple[float, float] | None = None
    if cs1 - cs0 < min_cs or int(cruise.sum()) < MIN_REGION_SAMPLES:
        reason = (f"no constant-speed phase of at least {min_cs:g} s: {max(cs1 - cs0, 0.0):.3f} s "
                  f"from the end of the jerk-out ({cs0:.3f} s) to the start of the jerk-in "
                  f"({cs1:.3f} s)")
        for key in ("max_pk_pk_vibration_m_s2", "a95_pk_pk_vibration_m_s2", "v95_speed_m_s",
                    "constant_speed_window_s"):
            not_applicable[key] = reason
    else:
        cs_window = (float(t[cruise][0]), float(t[cruise][-1]))
        x = a
        if subtract_profile:
            if reference_accel_m_s2 is not None:
                ref = _as_signal(reference_accel_m_s2, "reference_accel_m_s2")
                if ref.size != t.size:
                    msg = (f"reference_accel_m_s2 has {ref.size} samples; expected {t.size} "
                           "(the length of time_s).")
                    raise ValueError(msg)
            else:
                if math.isnan(level_a):
                    level_a = _plateau_level(t, a_travel, phases.constant_acceleration_s,
                                             phases.acceleration_phase_s)
                    level_d = _plateau_level(t, -a_travel, phases.constant_deceleration_s,
                                             phases.deceleration_phase_s)
                ref = profile_acceleration(t, phases, level_a, level_d, direction)
            x = a - ref
        weighted = apply_wk(x, fs)
        pk_pk = peak_to_peak_values(weighted[cruise])
        n_pk = int(pk_pk.size)
        if n_pk:
            max_pk, a95_pk = float(pk_pk.max()), a95(pk_pk)
        else:
            # Fewer than two complete half-cycles: the signal does not oscillate in the region;
            # its range bounds any peak-to-peak value it could hold (0 for a silent region).
            max_pk = a95_pk = float(np.ptp(weighted[cruise]))
        v95 = a95(speed[cruise])

    return TripRideQuality(
        max_accel_m_s2=max_acc,
        max_decel_m_s2=max_dec,
        a95_accel_m_s2=a95s["a95_accel_m_s2"],
        a95_decel_m_s2=a95s["a95_decel_m_s2"],
        max_jerk_m_s3=max_jerk,
        max_pk_pk_vibration_m_s2=max_pk,
        a95_pk_pk_vibration_m_s2=a95_pk,
        constant_acceleration_window_s=windows["a95_accel_m_s2"],
        constant_speed_window_s=cs_window,
        constant_deceleration_window_s=windows["a95_decel_m_s2"],
        phases=phases,
        max_speed_m_s=v_max,
        v95_speed_m_s=v95,
        direction=direction,
        n_pk_pk=n_pk,
        sample_rate_hz=fs,
        profile_subtracted=bool(subtract_profile),
        not_applicable=not_applicable,
    )


def _plateau_level(t: NDArray[np.float64], x: NDArray[np.float64], plateau: tuple[float, float],
                   phase: tuple[float, float]) -> float:
    """Median of ``x`` over the plateau, or its peak over the phase if there is no plateau."""
    inside = _inside(t, plateau)
    if int(inside.sum()) >= MIN_REGION_SAMPLES:
        return float(np.median(x[inside]))
    return float(np.max(x[_inside(t, phase)], initial=0.0))
