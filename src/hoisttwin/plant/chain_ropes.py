"""Distributed ropes: the numbers of a rope cut into N links, shared by both backends.

The discretisation of docs/ropes.md §2 (a moving mesh of N equal links per free rope, node
masses ρ·A·ℓ, half-nodes on the end body and at the rim): :class:`SegmentedRopes` gives the
link stiffness, damping and node masses at a car position and the static equilibrium;
with the hoistway of docs/hoistway.md (i:1 roping, what hangs below car and counterweight,
the tie-down) as docs/hoistway.md §6 derives it, for both backends (docs/hoistway_chain.md);
:func:`chain_link_columns` the output columns that come from the links (the tension where
the rope leaves the sheave, the car's acceleration from the bottom link). The analytic
model (:class:`hoisttwin.plant.analytic_chain.ChainModel`) and the segmented MuJoCo twin
(:mod:`hoisttwin.plant.segmented`) both use them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from hoisttwin.params import HoistParams, ParameterError
from hoisttwin.plant.ropes import RopeModel

__all__ = ["DEFAULT_SEGMENTS", "MAX_SEGMENTS", "ChainState", "SegmentedRopes",
           "chain_link_columns", "link_elongations", "chain_mechanical_energy",
           "hoistway_beyond_chain", "stored_energy_beyond_ropes"]

#: Links per rope by default (docs/ropes.md: the first two modes within 0.2 % at N = 20).
DEFAULT_SEGMENTS = 20
#: Most links per rope accepted.
MAX_SEGMENTS = 200
#: Sides: car, counterweight.
SIDES = ("car", "cw")


@dataclass(frozen=True)
class ChainState:
    """One rope of N links at one car position.

    Attributes
    ----------
    length_m : float
        Rope length along the chain, i·L (L the free length of one fall, i the roping
        ratio), m.
    link_length_m : float
        ℓ = i·L/N, m.
    link_stiffness_N_per_m, link_damping_N_s_per_m : float
        N·E·A/(i·L) and d·N·E·A/(i·L).
    node_mass_kg : float
        Inertia of each interior node in rope coordinates, ρ·A·L/(i·N) (the end body and
        the sheave carry half of it each).
    node_gravity_mass_kg : float
        The mass whose weight acts on each node along the chain, ρ·A·L/N. With i:1 roping
        the chain is the bundle of i falls seen in rope coordinates (docs/hoistway.md §6):
        every fall's point at one depth moves vertically by w, the chain's node there by
        u = i·w, so i·ρA·(L/N) of rope has inertia i·ρA·(L/N)/i² and weight force
        i·ρA·g·(L/N)/i in u. Equal at 1:1.
    """

    length_m: float
    link_length_m: float
    link_stiffness_N_per_m: float
    link_damping_N_s_per_m: float
    node_mass_kg: float
    node_gravity_mass_kg: float = float("nan")

    def __post_init__(self) -> None:
        if self.node_gravity_mass_kg != self.node_gravity_mass_kg:  # not given: 1:1
            object.__setattr__(self, "node_gravity_mass_kg", self.node_mass_kg)


def hoistway_beyond_chain(params: HoistParams) -> str:
    """What of the machine's hoistway a 1:1-only caller of :class:`SegmentedRopes` cannot
    model ('' if nothing): 2:1 roping, a deflector sheave, compensation ropes, a travelling
    cable (docs/hoistway.md). Both backends' N-link ropes model all of them (the analytic
    chain model and the segmented MuJoCo twin, docs/hoistway_chain.md)."""
    parts = []
    if params.roping.ratio != 1:
        parts.append(f"roping.ratio = {params.roping.ratio}")
    if params.roping.has_deflector:
        parts.append("a deflector sheave")
    if params.compensation.fitted:
        parts.append("compensation ropes")
    if params.travelling_cable.mass_per_length_kg_m > 0.0:
        parts.append("a travelling cable")
    return ", ".join(parts)


class SegmentedRopes:
    """Rope numbers of both sides at a car position (the segmented :class:`RopeModel`).

    Parameters
    ----------
    params : HoistParams
        Machine parameters.
    load_kg : float
        Load in the car, kg.
    segments : int
        Links per rope, N.
    hoistway : bool
        True for a caller that models the hoistway (both backends do); otherwise a machine
        with one (:func:`hoistway_beyond_chain`) is refused.
    """

    def __init__(self, params: HoistParams, load_kg: float, segments: int, *,
                 hoistway: bool = False) -> None:
        if isinstance(segments, bool) or not isinstance(segments, int) or \
                not 1 <= segments <= MAX_SEGMENTS:
            raise ParameterError(f"rope_segments = {segments!r}: expected a whole number from "
                                 f"1 to {MAX_SEGMENTS}")
        beyond = hoistway_beyond_chain(params)
        if beyond and not hoistway:
            raise ParameterError(f"rope = 'segments': these N-link ropes are 1:1 only; this "
                                 f"machine has {beyond} (expected rope = 'lumped')")
        self.n = segments
        self.lumped = RopeModel(params, load_kg)
        self.EA_N = self.lumped.EA_N
        self.rho_A_kg_m = self.lumped.rho_A_kg_m
        self.d_s = self.lumped.damping_per_stiffness_s
        self.g = params.environment.gravity_m_s2
        #: Roping ratio i: the chain runs over the i falls of a side in rope coordinates.
        self.ratio = float(self.lumped.ratio)
        self.end_fixed_kg = {"car": self.lumped.car_side_fixed_kg,
                             "cw": self.lumped.cw_side_fixed_kg}
        #: What hangs below car / counterweight and grows as they rise (compensation,
        #: travelling cable), kg/m: the lumped model's HC, HW.
        self.hang_kg_m = {"car": self.lumped.hang_car_kg_m, "cw": self.lumped.hang_cw_kg_m}

    def lengths(self, q4: float) -> dict[str, float]:
        """Free rope lengths by side at car position ``q4`` (m)."""
        L_car, L_cw = self.lumped.lengths(q4)
        return {"car": float(L_car), "cw": float(L_cw)}

    def chain(self, side: str, q4: float) -> ChainState:
        """The :class:`ChainState` of rope ``side`` at car position ``q4`` (m)."""
        L = self.lengths(q4)[side]
        ell = self.ratio * L / self.n
        k = self.EA_N / ell
        m = self.rho_A_kg_m * L / self.n  # one fall's rope per node: i falls in i² inertia
        return ChainState(self.ratio * L, ell, k, self.d_s * k, m / self.ratio, m)

    def body_mass(self, side: str, q4: float) -> float:
        """The end body without its half-node: car + load (or counterweight) and what hangs
        below it at car position ``q4`` (the lumped side mass without the hoist rope), kg."""
        grow = (self.lumped.travel_m + q4) if side == "car" else -q4
        return self.end_fixed_kg[side] + self.hang_kg_m[side] * grow

    def end_mass(self, side: str, q4: float) -> float:
        """Mass of the end body (car + load + what hangs below it, or counterweight + what
        hangs below it) with its half-node, in its own coordinate (q4 or q5), kg: inertia
        and weight alike M + i·ρA·L/(2N) (the half-node of the fall bundle on the body)."""
        return self.body_mass(side, q4) + 0.5 * self.ratio \
            * self.chain(side, q4).node_gravity_mass_kg

    def static_tensions(self, side: str, q4: float) -> np.ndarray:
        """Link tensions in static equilibrium, N, from the sheave down (shape (N,)):
        the weight below each link per fall, T_k = g·(M/i + m_n/2 + (N − k)·m_n), m_n the
        node's gravity mass ρA·L/N."""
        c = self.chain(side, q4)
        k = np.arange(1, self.n + 1)
        mg = c.node_gravity_mass_kg
        return self.g * (self.body_mass(side, q4) / self.ratio + (self.n - k + 0.5) * mg)

    def static_elongations(self, side: str, q4: float) -> np.ndarray:
        """Link elongations in static equilibrium, m (shape (N,))."""
        return self.static_tensions(side, q4) / self.chain(side, q4).link_stiffness_N_per_m


def link_elongations(side: str, r: float, q: np.ndarray, qn: np.ndarray,
                     ratio: float = 1.0) -> np.ndarray:
    """Link elongations (m), shape (samples, N), from the thesis coordinates ``q`` (samples ×
    5, or 6 with the slip s) and the node coordinates ``qn`` (samples × (N − 1)) of rope
    ``side``, where node j's coordinate is the elongation of the link below it (u_j =
    e_{j+1}: the segmented MuJoCo twin's joints). The same for rates: pass the velocities.
    With roping ratio ``ratio`` = i the rope end at the car (counterweight) is at i·q4
    (i·q5), as in the lumped elongations."""
    q, qn = np.atleast_2d(q), np.atleast_2d(qn)
    s = q[:, 5] if q.shape[1] > 5 else 0.0
    if side == "car":
        e1 = q[:, 0] + r * q[:, 2] - ratio * q[:, 3] - s - qn.sum(axis=1)
    else:
        e1 = q[:, 0] - r * q[:, 2] + ratio * q[:, 4] + s - qn.sum(axis=1)
    return np.column_stack([e1, qn])


def chain_link_columns(ropes: SegmentedRopes, r: float, q: np.ndarray, v: np.ndarray,
                       nodes: dict[str, tuple[np.ndarray, np.ndarray]],
                       columns: dict[str, np.ndarray] | None = None
                       ) -> dict[str, np.ndarray]:
    """The columns that come from the links rather than the lumped formulas.

    ``nodes``: per side, (u, u̇) of the link elongations 2…N (samples × (N − 1)). Returns
    ``rope_tension_car_N``, ``rope_tension_cw_N`` — the tension where the rope leaves the
    sheave (the top link's, plus the weight of the half-node at the rim) — and
    ``car_accel_m_s2`` — from the bottom link's tension on the car body, (i·T_N + F)/m − g
    with the buffer's and the safety gear's forces and the tie-down's pull in F (from the
    run's ``columns``, where they are), m the end body (:meth:`SegmentedRopes.end_mass`),
    and 0 while it is held.
    """
    q4 = q[:, 3]
    g = ropes.g
    i = ropes.ratio
    out = {}
    tensions = {}
    for s in SIDES:
        e = link_elongations(s, r, q, nodes[s][0], i)
        ed = link_elongations(s, r, v, nodes[s][1], i)
        c = [ropes.chain(s, float(x)) for x in q4]
        k = np.array([x.link_stiffness_N_per_m for x in c])[:, None]
        cd = np.array([x.link_damping_N_s_per_m for x in c])[:, None]
        tensions[s] = np.where(e > 0.0, k * e + cd * ed, 0.0)  # laws.tension over arrays
        out[f"rope_tension_{s}_N"] = tensions[s][:, 0] + g * 0.5 * np.array(
            [x.node_gravity_mass_kg for x in c])
    m_car = np.array([ropes.end_mass("car", float(x)) for x in q4])
    cols = columns or {}
    force = i * tensions["car"][:, -1] + cols.get("car_buffer_force_N", 0.0) \
        + cols.get("safety_gear_force_N", 0.0) - 0.5 * cols.get("tie_down_force_N", 0.0)
    accel = force / m_car - g
    if "car_held" in cols:
        accel = np.where(np.asarray(cols["car_held"]) != 0.0, 0.0, accel)
    out["car_accel_m_s2"] = accel
    return out


def chain_mechanical_energy(ropes: SegmentedRopes, machine: Any, q: np.ndarray, v: np.ndarray,
                            nodes: dict[str, tuple[np.ndarray, np.ndarray]], *,
                            deflector_at_rotor_kg_m2: float = 0.0) -> np.ndarray:
    """Kinetic + elastic energy (J) at the samples, with the masses and link stiffness at
    each sample's car position (what the model holds); ``nodes`` as for
    :func:`chain_link_columns`. The elastic energy of the supports and the links; the rim
    half-nodes move with the sheave (q1 inertia, r²·m on J2, and the deflector's
    ``deflector_at_rotor_kg_m2`` turns with it); the nodes in rope coordinates
    (i·q̇4 + Σu̇ with roping ratio i). Buffers and the tie-down store energy too:
    :func:`stored_energy_beyond_ropes`."""
    r = machine.sheave_radius_m
    ratio = ropes.ratio
    out = np.empty(q.shape[0])
    speeds, elong = {}, {}
    for s, col in (("car", 3), ("cw", 4)):
        un, vn = nodes[s]
        below = np.cumsum(np.atleast_2d(vn)[:, ::-1], axis=1)[:, ::-1]  # Σ_{k ≥ j} u̇_k
        speeds[s] = ratio * v[:, [col]] + below if s == "car" else ratio * v[:, [col]] - below
        elong[s] = link_elongations(s, r, q, un, ratio)
    for i, q4 in enumerate(q[:, 3]):
        c = {s: ropes.chain(s, float(q4)) for s in SIDES}
        m_top = 0.5 * (c["car"].node_mass_kg + c["cw"].node_mass_kg)
        e = 0.5 * ((machine.frame_mass_kg + m_top) * v[i, 0] ** 2
                   + machine.stator_inertia_kg_m2 * v[i, 1] ** 2
                   + (machine.rotor_inertia_kg_m2 + deflector_at_rotor_kg_m2 + r * r * m_top)
                   * v[i, 2] ** 2
                   + machine.support_stiffness_N_per_m * q[i, 0] ** 2
                   + machine.support_rotational_stiffness_N_m_per_rad * q[i, 1] ** 2)
        for s, j in (("car", 3), ("cw", 4)):
            w = speeds[s][i]
            e += 0.5 * (ropes.end_mass(s, float(q4)) * v[i, j] ** 2
                        + c[s].node_mass_kg * float(w @ w)
                        + c[s].link_stiffness_N_per_m
                        * float(np.sum(np.maximum(elong[s][i], 0.0) ** 2)))
        out[i] = e
    return out


def stored_energy_beyond_ropes(scenario: Any, q: np.ndarray) -> np.ndarray:
    """Elastic energy of the buffers and of the tie-down's loop at the samples, J.

    The conservative parts of :func:`~hoisttwin.plant.core.laws.buffer_force` (½·k·x²) or
    :func:`~hoisttwin.plant.core.laws.hydraulic_buffer_spring`, and ½·k·e² of
    :func:`~hoisttwin.plant.core.laws.tie_down_tension` with its reference from the first
    sample (the run's initial state) — what the lumped model's mechanical energy holds
    beside its ropes, for the N-link ropes' (``q``: samples × 5 or more, thesis order).
    """
    from hoisttwin.plant.core.laws import hydraulic_buffer_spring
    from hoisttwin.plant.ropes import tie_down_reference_m, tie_down_stiffness

    p = scenario.params
    q = np.atleast_2d(q)
    out = np.zeros(q.shape[0])
    if not q.shape[0]:
        return out
    td = tie_down_stiffness(p)
    if td is not None:
        e0 = tie_down_reference_m(p, float(q[0, 3]), float(q[0, 4]))
        out += 0.5 * td[0] * np.maximum(q[:, 3] - q[:, 4] - e0, 0.0) ** 2
    buf = p.buffers if scenario.buffers_active else None
    if buf is not None:
        kb = buf.stiffness_N_m
        xc = -p.rope.travel_m - buf.car_runby_m - q[:, 3]
        xw = q[:, 4] - buf.counterweight_runby_m
        if buf.type == "hydraulic":
            out += np.array([hydraulic_buffer_spring(kb, buf.car_stroke_m, float(x))[1]
                             + hydraulic_buffer_spring(kb, buf.counterweight_stroke_m,
                                                       float(y))[1]
                             for x, y in zip(xc, xw, strict=True)])
        else:
            out += 0.5 * kb * (np.maximum(xc, 0.0) ** 2 + np.maximum(xw, 0.0) ** 2)
    return out
