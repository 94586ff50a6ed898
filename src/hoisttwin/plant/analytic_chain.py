"""The analytic backend with distributed ropes: :mod:`hoisttwin.plant.core.chain` integrated.

Each rope as N links and N − 1 point masses (docs/ropes.md §2), the same discretisation as
the segmented MuJoCo twin, so that distributed ropes have an analytic reference exactly as
lumped ones do. Everything else — the drive, slip on the sheave, brake, buffers, events —
is the lumped model's, through the same laws, and so is the hoistway (i:1 roping,
compensation ropes and travelling cable on the end bodies, the tie-down, the deflector's
inertia: docs/hoistway.md §6), and the run goes through the same hybrid
integrator (:func:`hoisttwin.plant.analytic.integrate`), with the Jacobian by central
differences of the compiled equations as for the lumped model (21 + 4·(N − 1) states).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from hoisttwin.params import ParameterError
from hoisttwin.plant.analytic import (
    BASE_ATOL,
    STATE_INDEX,
    STATE_NAMES,
    AnalyticModel,
    SolverSettings,
    run_model,
)
from hoisttwin.plant.chain_ropes import (
    DEFAULT_SEGMENTS,
    SegmentedRopes,
    chain_link_columns,
    chain_mechanical_energy,
    stored_energy_beyond_ropes,
)
from hoisttwin.plant.result import RunResult
from hoisttwin.plant.scenario import Scenario

__all__ = ["ChainModel", "simulate_analytic_chain", "node_state_names"]


def node_state_names(segments: int) -> tuple[str, ...]:
    """Names of the node states after :data:`STATE_NAMES`: ``y_car1`` … (m, car side up +),
    ``y_cw1`` … (m, counterweight side down +), then their rates ``vy_car1`` …, ``vy_cw1`` …."""
    j = range(1, segments)
    return (*(f"y_car{k}" for k in j), *(f"y_cw{k}" for k in j),
            *(f"vy_car{k}" for k in j), *(f"vy_cw{k}" for k in j))


class ChainModel(AnalyticModel):
    """:class:`AnalyticModel` with N-link ropes (module docstring).

    Parameters
    ----------
    scenario : Scenario
        The validated run definition.
    segments : int
        Links per rope, N (1 … :data:`~hoisttwin.plant.chain_ropes.MAX_SEGMENTS`).
    """

    def __init__(self, scenario: Scenario, segments: int = DEFAULT_SEGMENTS) -> None:
        if scenario.params.compensation.moving_sheave:  # N-link ropes: the weight model only
            raise ParameterError("compensation.sheave_model = 'moving': the N-link ropes keep "
                                 "the tension sheave's weight only (expected 'weight' with "
                                 "rope = 'segments', or rope = 'lumped')")
        # Before the lumped constructor: its parameter record takes the tie-down's reference
        # from this model's initial state.
        self.chain = SegmentedRopes(scenario.params, scenario.load_kg, segments, hoistway=True)
        self.n = segments
        super().__init__(scenario)
        self.state_names = (*STATE_NAMES, *node_state_names(segments))
        self._work = np.zeros((4, segments))
        from hoisttwin.plant.core import compiled

        self._chain_rhs = compiled.chain_rhs
        from hoisttwin.plant.core import jacobian

        self._jac_kind, self._links = jacobian.CHAIN, segments
        self._chain_work = self._work
        self._jac_work = np.zeros((3, len(self.state_names)))
        self._jac_scale = np.concatenate([self._jac_scale, np.ones(4 * (segments - 1))])
        self.fast_rhs = self._make_fast_rhs()

    def _make_fast_rhs(self) -> Callable[[float, np.ndarray], np.ndarray] | None:
        """:meth:`rhs` as a closure (:meth:`AnalyticModel._make_fast_rhs`), for the chain."""
        if not hasattr(self, "_chain_rhs"):  # (called first by the lumped constructor)
            return None
        f, P, D, n, work = self._chain_rhs, self.P, self.D, self.n, self._work
        starts, speedc, posc, ripple = self._tables
        empty, model = np.empty, self

        def fast_rhs(t: float, x: np.ndarray) -> np.ndarray:
            if model.guard_shaft:
                q4 = float(x[3])
                if not model.q4_min < q4 < model.q4_max:
                    raise model.shaft_error(t, q4)
            out = empty(x.size)
            f(t, x, P, D, n, starts, speedc, posc, ripple, work, out)
            return out

        return fast_rhs

    def atol(self, scale: float = 1.0) -> np.ndarray:
        """Node positions to 10 nm, their rates to 1e-7 m/s, as the lumped positions."""
        m = self.n - 1
        return np.concatenate([BASE_ATOL, np.full(2 * m, 1e-8), np.full(2 * m, 1e-7)]) * scale

    def car_mass(self, x: np.ndarray) -> float:
        """The car body: car + load + the bottom half-node, kg."""
        return self.chain.end_mass("car", float(x[3]))

    def rotor_inertia(self, x: np.ndarray) -> float:
        """J2 plus the rim half-nodes' r²·m, kg·m²."""
        q4 = float(x[3])
        m_top = 0.5 * (self.chain.chain("car", q4).node_mass_kg
                       + self.chain.chain("cw", q4).node_mass_kg)
        return self.J2 + self.r * self.r * m_top

    def rope_tensions(self, x: np.ndarray) -> tuple[float, float]:
        """(T_car, T_cw) of the top links, N: the tensions on the sheave's groove."""
        from hoisttwin.plant.core.chain import chain_links
        from hoisttwin.plant.core.laws import tension

        s, vs = (float(x[11]), float(x[12])) if self.slip is not None else (0.0, 0.0)
        e, ed = np.zeros(self.n), np.zeros(self.n)
        out = []
        for side, name in ((0, "car"), (1, "cw")):
            chain_links(x, self.n, side, self.r, s, vs, e, ed, self.chain.ratio)
            c = self.chain.chain(name, float(x[3]))
            out.append(tension(c.link_stiffness_N_per_m, c.link_damping_N_s_per_m,
                               float(e[0]), float(ed[0])))
        return out[0], out[1]

    def initial_state(self) -> np.ndarray:
        """Static equilibrium with q3 = i·p/r (p the start position, i the roping ratio), or
        the zero start."""
        p = self.scenario.start_position_m
        m = self.n - 1
        i = self.chain.ratio
        if self.scenario.start == "zero":
            x = np.zeros(len(STATE_NAMES) + 4 * (self.n - 1))
            x[STATE_INDEX["q3"]] = i * p / self.r
            x[STATE_INDEX["q4"]] = x[STATE_INDEX["q5"]] = p
            x[21:21 + 2 * m] = i * p  # the nodes in rope coordinates
            return x
        q4 = p
        for _ in range(50):  # the car where the stretched ropes hold it (a fixed point)
            m2, m3 = self.chain.lumped.side_masses(q4)
            q1 = -(float(m2) + float(m3)) * self.g / (i * self.k1)
            new = p + (q1 - float(self.chain.static_elongations("car", q4).sum())) / i
            if new == q4:
                break
            q4 = new
        return self.equilibrium_at(q4, i * p / self.r)

    def equilibrium_at(self, q4: float, rotor_angle_rad: float | None = None) -> np.ndarray:
        """Static equilibrium with the car at ``q4`` (m); the rotor angle follows from the
        rope stretch, or is ``rotor_angle_rad`` (the car, counterweight and nodes then
        shifted rigidly, the rope numbers still those at ``q4`` — only if the rhs were given
        them apart; used with the angle the stretch gives)."""
        x = np.zeros(len(STATE_NAMES) + 4 * (self.n - 1))
        m = self.n - 1
        ro, g, r, i = self.chain, self.g, self.r, self.chain.ratio
        m2, m3 = (float(v) for v in ro.lumped.side_masses(q4))
        # The frame carries both sheave tensions, (m2 + m3)·g/i (the top links and the rim
        # half-nodes); the rope ends sit at i·q4 and i·q5.
        q1 = -(m2 + m3) * g / (i * self.k1)
        e_car, e_cw = ro.static_elongations("car", q4), ro.static_elongations("cw", q4)
        q3 = (i * q4 - q1 + float(e_car.sum())) / r if rotor_angle_rad is None \
            else rotor_angle_rad
        q5 = (-q1 + r * q3 + float(e_cw.sum())) / i
        x[STATE_INDEX["q1"]] = q1
        x[STATE_INDEX["q2"]] = -self.loop.balance_torque(m2, m3) / self.k2
        x[STATE_INDEX["q3"]] = q3
        x[STATE_INDEX["q4"]] = q4
        x[STATE_INDEX["q5"]] = q5
        # Node j carries the links below it: y_j = i·q4 + Σ_{k>j} e_k (car, up +),
        # i·q5 − Σ_{k>j} e_k (counterweight, down +).
        below_c = np.cumsum(e_car[::-1])[::-1]  # Σ_{l≥k} e_l, k = 1…N
        below_w = np.cumsum(e_cw[::-1])[::-1]
        x[21:21 + m] = i * q4 + below_c[1:]
        x[21 + m:21 + 2 * m] = i * q5 - below_w[1:]
        return x

    def node_elongations(self, y: np.ndarray, vy: np.ndarray, q: np.ndarray, v: np.ndarray
                         ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Per side, (u, u̇) of links 2…N at the samples from the node states (the segmented
        twin's node coordinates, for :func:`chain_link_columns`)."""
        m = self.n - 1
        i = self.chain.ratio
        out = {}
        for side, col, sg, off in (("car", 3, 1.0, 0), ("cw", 4, -1.0, m)):
            pos = np.column_stack([y[:, off:off + m], i * q[:, col]])
            vel = np.column_stack([vy[:, off:off + m], i * v[:, col]])
            out[side] = (sg * (pos[:, :-1] - pos[:, 1:]), sg * (vel[:, :-1] - vel[:, 1:]))
        return out


def simulate_analytic_chain(scenario: Scenario, *, segments: int = DEFAULT_SEGMENTS,
                            progress: bool = False, settings: SolverSettings | None = None
                            ) -> RunResult:
    """Run a scenario on the analytic model with N-link ropes and return the RunResult.

    Columns are those of every backend, with the rope tensions at the sheave and the car
    acceleration from the links (:func:`~hoisttwin.plant.chain_ropes.chain_link_columns`),
    as the segmented MuJoCo twin gives them.
    """
    settings = settings or SolverSettings()
    if settings.method not in ("lsoda", "lsoda-nojac"):
        raise ParameterError(f"method = {settings.method!r}: the chain model runs with lsoda")
    model = ChainModel(scenario, segments)
    result, x = run_model(model, settings, "analytic (segments)", progress, {
        "backend": f"analytic with {segments}-link ropes (plant.core.chain, scipy)",
        "rhs": "plant.core.chain, compiled (numba)",
        "rope": "segments", "rope_segments": segments,
        "columns_from_links": ["rope_tension_car_N", "rope_tension_cw_N", "car_accel_m_s2"]})
    result.solver.pop("atol", None)  # per state: 21 + 4(N − 1) numbers
    q = x[:, [STATE_INDEX[n] for n in ("q1", "q2", "q3", "q4", "q5", "s")]]
    v = x[:, [STATE_INDEX[n] for n in ("v1", "v2", "v3", "v4", "v5", "vs")]]
    m = segments - 1
    nodes = model.node_elongations(x[:, 21:21 + 2 * m], x[:, 21 + 2 * m:21 + 4 * m], q, v)
    result.columns.update(chain_link_columns(model.chain, model.r, q, v, nodes,
                                             result.columns))
    result.energy["E_mech"] = chain_mechanical_energy(
        model.chain, scenario.params.machine, q, v, nodes,
        deflector_at_rotor_kg_m2=scenario.params.deflector_inertia_at_rotor_kg_m2) \
        + stored_energy_beyond_ropes(scenario, q)
    return result
