"""The traction sheave's friction: groove friction factor and the capstan (Euler–Eytelwein) law.

The ropes hold on the sheave while ``T_high/T_low ≤ e^(f·α)``, f the groove friction factor and
α the wrap angle. EN 81-50:2014 §5.11 (formerly EN 81-1:1998 Annex M) gives f from the
rope–groove friction coefficient μ and the groove shape; the formulas below are our reading
of it (the standard's text was not at hand; see docs/virtual_sensors.md §4):

* semicircular groove with undercut angle β and groove angle γ (β = 0: no undercut)::

      f = μ · 4·(cos(γ/2) − sin(β/2)) / (π − β − γ − sin β + sin γ)

* hardened V-groove of angle γ: ``f = μ / sin(γ/2)``;
* unhardened V-groove (it wears into an undercut seat): for the conditions in which the
  ropes must hold (car loading, emergency braking, and the running check)
  ``f = μ · 4·(1 − sin(β/2)) / (π − β − sin β)``, for the car-stalled condition, in which
  they must slip, ``f = μ / sin(γ/2)``.

Bounds (:func:`hoisttwin.params.check_groove`): β ≤ 105° (1.83 rad), γ ≥ 25° for
semicircular and ≥ 35° for V-grooves.

On a massless rope arc the friction force the sheave can transmit is the tension difference
the capstan law allows, ``F_max = T_low·(e^(f·α) − 1)`` (T_low the smaller end tension, 0 when
that side is slack). The slip coupling (:mod:`hoisttwin.plant.ropes`) uses it as the
Coulomb limit; the traction sensor (:mod:`hoisttwin.analysis.sensors`) reports the ratio.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from hoisttwin.params import TractionParams

__all__ = ["GROOVE_CONDITIONS", "groove_factor", "Capstan"]

#: The two kinds of EN 81-50 condition the groove factor depends on: "holding" (car loading,
#: emergency braking; also used for normal running and the slip model) and "stalled".
GROOVE_CONDITIONS = ("holding", "stalled")


def groove_factor(groove: str, undercut_angle_rad: float, groove_angle_rad: float,
                  condition: str = "holding") -> float:
    """f/μ of a groove shape (–): 1.892 for a semicircular groove with β = 90°, γ = 30°.

    Parameters
    ----------
    groove : {"semicircular", "v", "v_unhardened"}
        Groove shape ("v": hardened V-groove).
    undercut_angle_rad : float
        β in rad (semicircular and unhardened V-grooves).
    groove_angle_rad : float
        γ in rad.
    condition : {"holding", "stalled"}
        Which EN 81-50 formula: only the unhardened V-groove has a different one for the
        car-stalled condition.

    Returns
    -------
    float
        f/μ (–).

    Raises
    ------
    ValueError
        For an unknown groove or condition.
    """
    if condition not in GROOVE_CONDITIONS:
        raise ValueError(f"condition = {condition!r}: expected one of "
                         f"{', '.join(GROOVE_CONDITIONS)}")
    b, g = undercut_angle_rad, groove_angle_rad
    if groove == "v" or (groove == "v_unhardened" and condition == "stalled"):
        return 1.0 / math.sin(g / 2.0)
    if groove == "v_unhardened":
        return 4.0 * (1.0 - math.sin(b / 2.0)) / (math.pi - b - math.sin(b))
    if groove == "semicircular":
        return 4.0 * (math.cos(g / 2.0) - math.sin(b / 2.0)) / (
            math.pi - b - g - math.sin(b) + math.sin(g))
    raise ValueError(f"groove = {groove!r}: expected semicircular, v or v_unhardened")


class Capstan(NamedTuple):
    """The capstan law of one machine file's ``[traction]`` section, static and kinetic.

    Attributes
    ----------
    friction_factor : float
        f = μ·(f/μ of the groove), static (–).
    kinetic_friction_factor : float
        f while the ropes slide (–): f · ``kinetic_friction_ratio``.
    wrap_angle_rad : float
        α in rad.
    """

    friction_factor: float
    kinetic_friction_factor: float
    wrap_angle_rad: float

    @classmethod
    def from_params(cls, traction: TractionParams) -> Capstan:
        """From the ``[traction]`` section of a machine file."""
        f = traction.friction_coefficient * groove_factor(
            traction.groove, math.radians(traction.undercut_angle_deg),
            math.radians(traction.groove_angle_deg))
        return cls(f, f * traction.kinetic_friction_ratio,
                   math.radians(traction.wrap_angle_deg))

    @property
    def static_ratio(self) -> float:
        """e^(f·α): the largest tension ratio the sheave holds without slip (–)."""
        return math.exp(self.friction_factor * self.wrap_angle_rad)

    @property
    def kinetic_ratio(self) -> float:
        """e^(f_kinetic·α): the tension ratio while the ropes slide (–)."""
        return math.exp(self.kinetic_friction_factor * self.wrap_angle_rad)
