"""Rope law, capstan law and the slip coupling's friction law against their definitions."""

from __future__ import annotations

import math

import numpy as np
import pytest

import hoisttwin as ht
from hoisttwin.plant.ropes import make_coupling, rope_tension
from hoisttwin.plant.traction import Capstan, groove_factor


def test_tension_only_rope_never_pushes():
    e = np.array([-1e-3, 0.0, 1e-4, 2e-3])
    rate = np.array([0.5, 0.5, 0.0, -0.1])
    k, c = 6e7, 6e3
    np.testing.assert_array_equal(rope_tension(k, c, e, rate),
                                  [0.0, 0.0, k * 1e-4, k * 2e-3 - c * 0.1])


def test_groove_factor_and_capstan_ratio_of_the_shipped_machine():
    # Semicircular groove, β = 90°, γ = 30°: f/μ = 4(cos15° − sin45°)/(π − π/2 − π/6 − 1 + ½).
    b, g = math.radians(90), math.radians(30)
    expected = 4 * (math.cos(g / 2) - math.sin(b / 2)) / (math.pi - b - g - math.sin(b)
                                                          + math.sin(g))
    assert groove_factor("semicircular", b, g) == pytest.approx(expected, rel=1e-15)
    assert expected == pytest.approx(1.892, abs=5e-4)
    cap = Capstan.from_params(ht.thesis_params().traction)
    assert cap.static_ratio == pytest.approx(math.exp(0.1 * expected * math.pi), rel=1e-15)
    assert cap.static_ratio == pytest.approx(1.812, abs=5e-4)
    v_groove = groove_factor("v", 0.0, math.radians(40))
    assert v_groove == pytest.approx(1 / math.sin(math.radians(20)))


def test_traction_section_is_validated():
    p = ht.thesis_params()
    with pytest.raises(ht.ParameterError, match=r"traction\.groove = 'x': expected one of"):
        p.replace({"traction.groove": "x"})
    with pytest.raises(ht.ParameterError, match=r"traction\.wrap_angle_deg = 800.*≤ 720 deg"):
        p.replace({"traction.wrap_angle_deg": 800})
    assert p.replace({"traction.friction_coefficient": 0.12}).traction.friction_coefficient == 0.12


def test_slip_friction_law():
    p = ht.thesis_params().replace({"traction.kinetic_friction_ratio": 0.8})
    sc = make_coupling("slip", p)
    cap = sc.capstan
    t_car, t_cw = 1.4e4, 2.6e4
    f_s, f_k = t_car * (cap.static_ratio - 1), t_car * (cap.kinetic_ratio - 1)
    assert sc.limits(t_car, t_cw) == pytest.approx((f_s, f_k), rel=1e-15)
    # Sliding: kinetic Coulomb friction against the slip; sticking: whatever holds the rope.
    assert sc.friction_force(sc.SLIDE_POS, t_car, t_cw) == pytest.approx(-f_k, rel=1e-15)
    assert sc.friction_force(sc.SLIDE_NEG, t_car, t_cw) == pytest.approx(f_k, rel=1e-15)
    assert sc.friction_force(sc.STICK, t_car, t_cw) == t_cw - t_car
    # A slack side transmits nothing.
    assert sc.friction_force(sc.SLIDE_POS, 0.0, t_cw) == 0.0
    assert sc.limits(-5.0, t_cw) == (0.0, 0.0)
    # The mode after a switch: stick within the static limit, else slide to the heavier side.
    assert sc.mode_after(t_car, t_car * cap.static_ratio * 0.999) == sc.STICK
    assert sc.mode_after(t_car, t_car * cap.static_ratio * 1.001) == sc.SLIDE_NEG
    assert sc.mode_after(t_cw * cap.static_ratio * 1.001, t_cw) == sc.SLIDE_POS
    # Arc mass ρ·A·α·r.
    assert sc.slip_inertia_kg == pytest.approx(p.rope.mass_per_length_kg_m * math.pi * 0.2)
