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


def test_slip_friction_law_limits_and_gradient():
    p = ht.thesis_params().replace({"traction.kinetic_friction_ratio": 0.8})
    sc = make_coupling("slip", p)
    cap = sc.capstan
    t_car, t_cw = 1.4e4, 2.6e4
    f_s, f_k = t_car * (cap.static_ratio - 1), t_car * (cap.kinetic_ratio - 1)
    v_reg = cap.regularisation_speed_m_s
    # Far above the regularisation speed: kinetic Coulomb friction opposing the slip.
    assert sc.friction_force(1.0, t_car, t_cw) == pytest.approx(-f_k, rel=1e-12)
    assert sc.friction_force(-1.0, t_car, t_cw) == pytest.approx(f_k, rel=1e-12)
    # Near zero slip speed: viscous with the static limit's slope F_s/v_reg.
    assert sc.friction_force(1e-3 * v_reg, t_car, t_cw) == pytest.approx(-f_s * 1e-3, rel=1e-6)
    # A slack side transmits nothing.
    assert sc.friction_force(1.0, 0.0, t_cw) == 0.0
    # Arc mass ρ·A·α·r.
    assert sc.slip_inertia_kg == pytest.approx(p.rope.mass_per_length_kg_m * math.pi * 0.2)
    # Gradient against central differences in the slip speed and in T_car.
    unit = np.eye(3)
    for v in (0.3 * v_reg, 4 * v_reg, 30 * v_reg):
        F, grad = sc.friction_force_gradient(v, t_car, t_cw, unit[0], unit[1], unit[2])
        h = 1e-6 * v_reg
        dv = (sc.friction_force(v + h, t_car, t_cw) - sc.friction_force(v - h, t_car, t_cw))
        dT = (sc.friction_force(v, t_car + 1.0, t_cw) - sc.friction_force(v, t_car - 1.0, t_cw))
        assert F == sc.friction_force(v, t_car, t_cw)
        assert grad[2] == pytest.approx(dv / (2 * h), rel=1e-5)
        assert grad[0] == pytest.approx(dT / 2.0, rel=1e-6)
        assert grad[1] == 0.0
    arr = sc.friction_force_array(np.array([0.3 * v_reg, 30 * v_reg]), np.full(2, t_car),
                                  np.full(2, t_cw))
    assert arr == pytest.approx([sc.friction_force(0.3 * v_reg, t_car, t_cw),
                                 sc.friction_force(30 * v_reg, t_car, t_cw)], rel=1e-14)


def test_slip_is_not_offered_yet():
    with pytest.raises(ht.ParameterError, match="coupling = 'slip': expected one of noslip"):
        ht.build_case(case="case1", coupling="slip")
